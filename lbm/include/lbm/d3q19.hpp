// D3Q19 lattice descriptor: discrete velocities, weights, opposite directions and sound speed
// (paper Eq. 2). Direction numbering follows the paper: 0 rest, 1-6 axis directions
// (w = 1/18), 7-18 face diagonals (w = 1/36). Opposite directions are adjacent pairs:
// opp(i) = i + 1 for odd i, i - 1 for even i > 0.
#pragma once

#include <array>
#include <cstdint>

namespace lbm {

struct D3Q19 {
    static constexpr int Q = 19;
    static constexpr int D = 3;
    // Lattice speed of sound squared, cs^2 = 1/3 (paper Eq. 5: p = cs^2 rho).
    static constexpr double cs2 = 1.0 / 3.0;

    static constexpr std::array<std::array<int, 3>, Q> c{{
        {0, 0, 0},
        {1, 0, 0},  {-1, 0, 0}, {0, 1, 0},  {0, -1, 0}, {0, 0, 1},  {0, 0, -1},
        {1, 1, 0},  {-1, -1, 0}, {1, -1, 0}, {-1, 1, 0},
        {1, 0, 1},  {-1, 0, -1}, {1, 0, -1}, {-1, 0, 1},
        {0, 1, 1},  {0, -1, -1}, {0, 1, -1}, {0, -1, 1},
    }};

    static constexpr std::array<double, Q> w{
        1.0 / 3.0,
        1.0 / 18.0, 1.0 / 18.0, 1.0 / 18.0, 1.0 / 18.0, 1.0 / 18.0, 1.0 / 18.0,
        1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0,
        1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0, 1.0 / 36.0,
    };

    static constexpr int opp(int i) { return i == 0 ? 0 : ((i & 1) ? i + 1 : i - 1); }
};

namespace detail {
constexpr bool close(double a, double b) { return (a - b) < 1e-15 && (b - a) < 1e-15; }

constexpr bool weights_sum_to_one() {
    double s = 0;
    for (int i = 0; i < D3Q19::Q; ++i) s += D3Q19::w[i];
    return close(s, 1.0);
}
constexpr bool first_moment_vanishes() {
    for (int a = 0; a < 3; ++a) {
        double s = 0;
        for (int i = 0; i < D3Q19::Q; ++i) s += D3Q19::w[i] * D3Q19::c[i][a];
        if (!close(s, 0.0)) return false;
    }
    return true;
}
constexpr bool second_moment_isotropic() {
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
            double s = 0;
            for (int i = 0; i < D3Q19::Q; ++i) s += D3Q19::w[i] * D3Q19::c[i][a] * D3Q19::c[i][b];
            if (!close(s, a == b ? D3Q19::cs2 : 0.0)) return false;
        }
    return true;
}
constexpr bool opposites_consistent() {
    for (int i = 0; i < D3Q19::Q; ++i) {
        const int o = D3Q19::opp(i);
        if (D3Q19::opp(o) != i) return false;
        for (int a = 0; a < 3; ++a)
            if (D3Q19::c[o][a] != -D3Q19::c[i][a]) return false;
        if (!close(D3Q19::w[o], D3Q19::w[i])) return false;
    }
    return true;
}
}  // namespace detail

static_assert(detail::weights_sum_to_one(), "D3Q19: sum of weights must be 1");
static_assert(detail::first_moment_vanishes(), "D3Q19: sum w c must vanish");
static_assert(detail::second_moment_isotropic(), "D3Q19: sum w c c must be cs^2 I");
static_assert(detail::opposites_consistent(), "D3Q19: opp must be an involution with c_opp = -c");

}  // namespace lbm
