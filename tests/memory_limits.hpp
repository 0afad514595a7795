// Memory figures of this process and machine for the tests of the resource checks, and a cap
// on the address space, so that a check that fails to refuse an allocation too large for the
// memory meets bad_alloc instead of the out-of-memory killer.
#pragma once

#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace yadelbm_test {

// A number from /proc: the value after `key` in `file` (kB), in bytes; -1 if not there.
inline double proc_bytes(const char* file, const char* key) {
    std::FILE* f = std::fopen(file, "r");
    if (!f) return -1.0;
    char line[256];
    double v = -1.0;
    const size_t len = std::strlen(key);
    while (std::fgets(line, sizeof line, f))
        if (std::strncmp(line, key, len) == 0) {
            v = 1024.0 * std::atof(line + len);
            break;
        }
    std::fclose(f);
    return v;
}

// Caps the address space of this process at its current size plus `extra` bytes while it
// lives: a check that fails to refuse a lattice too large for the memory then meets bad_alloc
// instead of the out-of-memory killer.
struct AddressSpaceCap {
    rlimit old{};
    bool set = false;
    explicit AddressSpaceCap(double extra) {
        const double now = proc_bytes("/proc/self/status", "VmSize:");
        if (now < 0 || getrlimit(RLIMIT_AS, &old) != 0) return;
        const double cap = now + extra;
        if (old.rlim_cur != RLIM_INFINITY && double(old.rlim_cur) <= cap) return;
        rlimit r = old;
        r.rlim_cur = static_cast<rlim_t>(cap);
        set = setrlimit(RLIMIT_AS, &r) == 0;
    }
    ~AddressSpaceCap() {
        if (set) setrlimit(RLIMIT_AS, &old);
    }
};

}  // namespace yadelbm_test
