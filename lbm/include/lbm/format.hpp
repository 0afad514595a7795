// Number formatting for messages and files: the one place that decides how many digits a
// value shows.
#pragma once

#include <cstdio>
#include <string>

namespace lbm {

// Six significant digits (printf %.6g): the form of every number in an error message.
inline std::string fmt(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

// Seventeen significant digits (%.17g): enough to read a double back bit for bit (files).
inline std::string fmt_exact(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

// "x", "y" or "z" for axis 0, 1 or 2.
inline const char* axis_name(int a) { return a == 0 ? "x" : (a == 1 ? "y" : "z"); }

}  // namespace lbm
