// The Smagorinsky subgrid model (Smagorinsky 1963; in lattice Boltzmann form Hou, Sterling,
// Chen & Doolen 1996): each cell relaxes with its own tau+ = tau0 + 3 nu_t, the eddy viscosity
// nu_t = (C dx)^2 |S| taken from the cell's strain rate |S| = sqrt(2 S:S). The strain rate is
// local in the lattice Boltzmann method: the even non-equilibrium second moment is
//   Pi_ab = sum_i c_ia c_ib (f_i - f^eq_i) = -2 rho cs^2 tau S_ab   (first order),
// (cs^2 = 1/3, dx = dt = 1), |S| = 3 sqrt(2) |Pi| / (2 rho tau) with |Pi| = sqrt(Pi:Pi), and
// tau - tau0 = 3 C^2 |S| is a quadratic in tau whose positive root is
//   tau = (tau0 + sqrt(tau0^2 + 18 sqrt(2) C^2 |Pi| / rho)) / 2.
// The force term's share of Pi (of order u F) is left out. TRT keeps its magic parameter,
// tau- = 1/2 + magic / (tau+ - 1/2). With C = 0 the sweep does not call these (the lattice's
// own rates); where |Pi| = 0, tau = tau0.
#pragma once

#include <cmath>

#include "lbm/d3q19.hpp"

namespace lbm::kernels {

// The model's constants for a lattice: tau0, c18 = 18 sqrt(2) C^2, the TRT magic parameter
// (trt false: BGK, tau- = tau+).
template <class T>
struct Smagorinsky {
    T tau0 = T(1);
    T c18 = T(0);
    T magic = T(3.0 / 16.0);
    bool trt = false;
};

// The relaxation rates om_p[l] = 1 / tau+ and om_m[l] = 1 / tau- of the W lanes, from their
// shifted populations f~ = f - w before the collision, rho - 1, rho and velocity u. One loop
// over the lanes, the TRT choice outside it, so that it stays SIMD.
template <class T, int W>
__attribute__((always_inline)) inline void smagorinsky_rates(const T (&f)[D3Q19::Q][W], const T (&drho)[W],
                                                             const T (&rho)[W], const T (&ux)[W], const T (&uy)[W],
                                                             const T (&uz)[W], const Smagorinsky<T>& s, T (&om_p)[W],
                                                             T (&om_m)[W]) {
    using L = D3Q19;
    T tau[W];
    for (int l = 0; l < W; ++l) {
        // second moments of f~ (sum_i w_i c_ia c_ib = cs^2 delta_ab moves into the equilibrium's)
        T sxx = T(0), syy = T(0), szz = T(0), sxy = T(0), sxz = T(0), syz = T(0);
#pragma GCC unroll 18
        for (int i = 1; i < L::Q; ++i) {
            const int cx = L::c[i][0], cy = L::c[i][1], cz = L::c[i][2];
            const T v = f[i][l];
            if (cx) sxx += v;
            if (cy) syy += v;
            if (cz) szz += v;
            if (cx * cy > 0) sxy += v;
            if (cx * cy < 0) sxy -= v;
            if (cx * cz > 0) sxz += v;
            if (cx * cz < 0) sxz -= v;
            if (cy * cz > 0) syz += v;
            if (cy * cz < 0) syz -= v;
        }
        const T r = rho[l];
        const T d3 = drho[l] * T(1.0 / 3.0);
        const T pxx = sxx - d3 - r * ux[l] * ux[l], pyy = syy - d3 - r * uy[l] * uy[l], pzz = szz - d3 - r * uz[l] * uz[l];
        const T pxy = sxy - r * ux[l] * uy[l], pxz = sxz - r * ux[l] * uz[l], pyz = syz - r * uy[l] * uz[l];
        const T pi2 = pxx * pxx + pyy * pyy + pzz * pzz + T(2) * (pxy * pxy + pxz * pxz + pyz * pyz);
        tau[l] = T(0.5) * (s.tau0 + std::sqrt(s.tau0 * s.tau0 + s.c18 * std::sqrt(pi2) / r));
        om_p[l] = T(1) / tau[l];
    }
    if (s.trt) {
        for (int l = 0; l < W; ++l) om_m[l] = T(1) / (T(0.5) + s.magic / (tau[l] - T(0.5)));
    } else {
        for (int l = 0; l < W; ++l) om_m[l] = om_p[l];
    }
}

}  // namespace lbm::kernels
