// What the partially saturated cells' tests share: the report line of a measured figure and
// spheres at rest from (x, y, z, r) rows.
#pragma once

#include <array>
#include <cstdio>
#include <vector>

#include "lbm/psc.hpp"

namespace psc_test {

inline void report(const char* what, double measured, double tol) {
    std::printf("  %-60s measured %.3e  tolerance %.1e\n", what, measured, tol);
}

inline lbm::ParticleSet spheres(const std::vector<std::array<double, 4>>& s) {
    lbm::ParticleSet p;
    for (const auto& q : s) {
        p.pos.insert(p.pos.end(), {q[0], q[1], q[2]});
        p.radius.push_back(q[3]);
        p.vel.insert(p.vel.end(), {0.0, 0.0, 0.0});
        p.omega.insert(p.omega.end(), {0.0, 0.0, 0.0});
    }
    return p;
}

}  // namespace psc_test
