// The fluid collision of a block of W cells: BGK (paper Eq. 1) or TRT, with Guo's forcing, on
// the shifted populations f~ = f - w. W = 1 is the per-cell collision of the general path,
// W = simd::lanes<T> a SIMD block; every operation is a loop over the lanes.
#pragma once

#include "kernels/equilibrium.hpp"
#include "kernels/smagorinsky.hpp"
#include "lbm/d3q19.hpp"

namespace lbm::kernels {

using L = D3Q19;
constexpr int Q = L::Q;

// c_a v_a for a lattice direction c (components -1, 0 or 1, known at compile time once the
// direction loops are unrolled): the zero components are left out rather than multiplied (a
// product with 0 is not folded away, since 0 * inf is not 0).
template <class T>
inline T cdot(int cx, int cy, int cz, T vx, T vy, T vz) {
    T s = T(0);
    if (cx) s = cx > 0 ? vx : -vx;
    if (cy) s = cy > 0 ? s + vy : s - vy;
    if (cz) s = cz > 0 ? s + vz : s - vz;
    return s;
}

// The collision of a block of W cells (paper Eq. 1 for BGK; TRT otherwise) with Guo's
// second-order forcing. Populations are shifted (f~ = f - w). The pair form below is TRT; BGK is
// the case omega_minus == omega_plus. With forcing, the velocity is u = (sum c f + F/2) / rho
// and the source term S_i = (1 - omega/2) w_i [3 (c_i - u).F + 9 (c_i.u)(c_i.F)] is split into
// its symmetric part (relaxed with omega_plus) and antisymmetric part (omega_minus).
// Every operation is a loop over the W lanes, which the compiler turns into SIMD instructions
// (W = 1 is the scalar collision of the general path). F is the force per volume of each lane.
// With Les, each lane relaxes at its own rates from the Smagorinsky model `les`
// (smagorinsky_rates), and om_p, om_m are not used.
// Returns the number of lanes whose density is outside (lo, hi) or not finite.
template <class T, bool Forced, int W, bool Les = false>
__attribute__((always_inline)) inline int collide(T (&f)[Q][W], T om_p, T om_m, const T (&F)[3][W], T lo, T hi,
                                                  const Smagorinsky<T>& les = {}) {
    T drho[W], rho[W], ux[W], uy[W], uz[W], usq15[W], uF3[W];
    [[maybe_unused]] T lp[W], lm[W];  // the lanes' rates (Les)
    for (int l = 0; l < W; ++l) drho[l] = f[0][l];
#pragma GCC unroll 18
    for (int i = 1; i < Q; ++i)
        for (int l = 0; l < W; ++l) drho[l] += f[i][l];
    int bad = 0;
    for (int l = 0; l < W; ++l) {
        T jx, jy, jz;
        first_moment<T, W>(f, l, jx, jy, jz);
        rho[l] = T(1) + drho[l];
        bad += ((rho[l] > lo) & (rho[l] < hi)) ? 0 : 1;  // no branch: the loop stays SIMD
        const T inv_rho = T(1) / rho[l];
        if constexpr (Forced) {
            ux[l] = (jx + T(0.5) * F[0][l]) * inv_rho;
            uy[l] = (jy + T(0.5) * F[1][l]) * inv_rho;
            uz[l] = (jz + T(0.5) * F[2][l]) * inv_rho;
            uF3[l] = T(3) * (ux[l] * F[0][l] + uy[l] * F[1][l] + uz[l] * F[2][l]);
        } else {
            ux[l] = jx * inv_rho;
            uy[l] = jy * inv_rho;
            uz[l] = jz * inv_rho;
            uF3[l] = T(0);
        }
        usq15[l] = T(1.5) * (ux[l] * ux[l] + uy[l] * uy[l] + uz[l] * uz[l]);
    }
    if constexpr (Les) smagorinsky_rates<T, W>(f, drho, rho, ux, uy, uz, les, lp, lm);
    // the rates of lane l and (1 - omega/2) of Guo's forcing
    const auto rp = [&](int l) -> T {
        if constexpr (Les) return lp[l];
        return om_p;
    };
    const auto rm = [&](int l) -> T {
        if constexpr (Les) return lm[l];
        return om_m;
    };
    const auto sp = [&](int l) -> T { return T(1) - T(0.5) * rp(l); };
    const auto sm = [&](int l) -> T { return T(1) - T(0.5) * rm(l); };
    {
        const T w0 = T(L::w[0]);
        for (int l = 0; l < W; ++l) {
            const T eq0 = equilibrium_rest(w0, drho[l], rho[l], usq15[l]);
            T d0 = -rp(l) * (f[0][l] - eq0);
            if constexpr (Forced) d0 -= sp(l) * w0 * uF3[l];
            f[0][l] += d0;
        }
    }
#pragma GCC unroll 9
    for (int k = 1; k <= 9; ++k) {
        const int i = 2 * k - 1;
        const int o = 2 * k;
        const T w = T(L::w[i]);
        const int cx = L::c[i][0], cy = L::c[i][1], cz = L::c[i][2];
        for (int l = 0; l < W; ++l) {
            const T cu = cdot(cx, cy, cz, ux[l], uy[l], uz[l]);
            const T eqp = equilibrium_even(w, drho[l], rho[l], cu, usq15[l]);
            const T eqm = equilibrium_odd(w, rho[l], cu);
            const T fp = T(0.5) * (f[i][l] + f[o][l]);
            const T fm = T(0.5) * (f[i][l] - f[o][l]);
            T dp = -rp(l) * (fp - eqp);
            T dm = -rm(l) * (fm - eqm);
            if constexpr (Forced) {
                const T cF = cdot(cx, cy, cz, F[0][l], F[1][l], F[2][l]);
                dp += sp(l) * w * (T(9) * cu * cF - uF3[l]);
                dm += sm(l) * w * T(3) * cF;
            }
            f[i][l] += dp + dm;
            f[o][l] += dp - dm;
        }
    }
    return bad;
}

}  // namespace lbm::kernels
