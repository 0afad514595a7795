// The collision of partially saturated cells (paper Eqs. 8-10): the per-cell sums over the
// covering spheres (SolidTerm), the expanded coupled collision (collide_partial) and the
// moving-wall links of skipped interior cells (moving_wall).
#pragma once

#include <cstdint>

#include "detail/simd.hpp"
#include "kernels/collide.hpp"
#include "lbm/d3q19.hpp"

namespace lbm::kernels {

// The solid term of a block of partially saturated cells (paper Eq. 8 with Eq. 9 and Eq. 10),
// summed over the spheres s that cover each cell, with weights B_s (sum B):
//   sum_s B_s Omega^s_i = B (f_opp(i) - f^eq_opp(i)(rho, u) - f_i) + sum_s B_s f^eq_i(rho, v_s,i),
// v_s,i = u_s + omega_s x c_i / 2 the sphere's velocity at the link midpoint. Since
// c_i . (omega x c_i) = 0 and v_s,i^2 = u_s^2 + c_i . (u_s x omega_s) + |omega_s x c_i|^2 / 4,
//   sum_s B_s f^eq_i(v_s,i) = w_i [B drho + rho (c_i . L + c_i . T c_i - S - |c_i|^2 R)]
// with L = sum B_s (3 u_s - 1.5 u_s x omega_s), T = sum B_s (4.5 u_s u_s + 0.375 omega_s omega_s),
// S = sum B_s 1.5 u_s^2 and R = sum B_s 0.375 omega_s^2: one evaluation per direction whatever
// the number of spheres. The isotropic mass correction w_i (rho - sum_i f^eq_i(v_s,i)) of
// per-link velocities is, summed over i, rho |omega_s|^2 / 4 for each sphere: w_i rho Mc with
// Mc = sum B_s |omega_s|^2 / 4. S and Mc only enter as Mc - S, which is R - tr(T) / 3 (since
// tr T = 3 S + R and Mc = (2/3) R), so neither is stored: MS = R - tr(T) / 3 is computed from
// the rounded T and R, and the solid term then conserves mass to round-off. (The per-sphere
// momentum, also closed form, is in Coupling::reduce_forces.)
template <class T, int W>
struct SolidTerm {
    T B[W];
    T L[3][W];
    T Txx[W], Tyy[W], Tzz[W], Txy[W], Txz[W], Tyz[W];
    T R[W], MS[W];  // MS = Mc - S
    // Out: the cell's rho - 1 and sum c_i f_i (before collision).
    T drho[W], j[3][W];
};

// relax_covered_cells weighs the relaxation of the even non-equilibrium part by eps^256
// (2^kRelaxSquarings): nearly all of it in cells within 0.3% of full cover, little in the cells
// at a sphere's surface, whose drag it would lower (eps^16, with kRelaxSquarings = 4, and
// eps^65536, with 16, measured beside it: doc/design/2026-12-17-covered-cells.md).
constexpr int kRelaxSquarings = 8;

// The collision of a block of W partially saturated cells: the same update as collide<>
// followed by the solid term (paper Eq. 8 with SolidTerm), in a form with fewer operations per
// direction. Per direction pair (i, o = opp(i)), with fp, fm the pair's symmetric and
// antisymmetric parts, the update f_i* = f_i + (1 - B) Omega^f_i + sum_s B_s Omega^s_i is
//   fp* = (1 - a) fp + w (K_|c|^2 + c . M c),  fm* = (1 - (1 - B) om_m - 2 B) fm + w c . V,
// a = (1 - B) om_p, the per-lane terms collected once per cell (every term of the pair is a
// constant, linear or quadratic in c):
//   K_n = (a - B)(drho - rho 1.5 u^2) - (1 - B) sp 3 u.F + B drho + rho MS - n rho R,
//   M = 4.5 (a - B) rho u u + 9 (1 - B) sp sym(u F) + rho T,
//   V = 3 rho ((1 - B) om_m + B) u + 3 (1 - B) sm F + rho L,
// sp = 1 - om_p / 2, sm = 1 - om_m / 2 (Guo's forcing, F the force per volume of each lane).
// The rest population is f0* = (1 - a) f0 + w0 K_0. This is the expanded form of
//   fp* = fp + (1 - B) dp - B eqp + w (E + c.T c),  fm* = fm + (1 - B) dm + B (eqm - 2 fm) + w c.L
// (E = B drho + rho (MS - |c|^2 R), T and L scaled by rho, see SolidTerm), with dp, dm the fluid
// collision's pair parts and eqp, eqm those of f^eq(rho, u) (see collide). Each direction pair
// then costs 6 to 8 operations (8 to 10 flops) instead of about 35, and the per-lane terms
// about 130 flops per cell. The result differs from the unexpanded form by round-off only.
// With relax_full = 1 (LatticeConfig::relax_covered_cells) the solid term also relaxes the even
// non-equilibrium part, - om_p B eps^256 (fp - eqp) more (a = om_p in a fully covered cell; mass
// and momentum unchanged). eps is recovered from B through the Noble-Torczynski weighting.
// With Les, the fluid part of each lane relaxes at the rates of the Smagorinsky model `les`
// (smagorinsky_rates, from the cell's populations as a whole); om_p still gives the tau of the
// weighting that B was computed with (relax_full).
// Returns the number of lanes whose density is outside (lo, hi) or not finite; st.drho and st.j
// receive the cell's rho - 1 and sum c_i f_i before collision.
template <class T, bool Forced, int W, bool Les = false>
__attribute__((always_inline)) inline int collide_partial(T (&f)[Q][W], T om_p, T om_m, const T (&F)[3][W], T lo,
                                                          T hi, SolidTerm<T, W>& st, T relax_full = T(0),
                                                          const Smagorinsky<T>& les = {}) {
    T rho[W], u[3][W];
    [[maybe_unused]] T lp[W], lm[W];  // the lanes' rates (Les)
    for (int l = 0; l < W; ++l) st.drho[l] = f[0][l];
#pragma GCC unroll 18
    for (int i = 1; i < Q; ++i)
        for (int l = 0; l < W; ++l) st.drho[l] += f[i][l];
    int bad = 0;
    for (int l = 0; l < W; ++l) {
        first_moment<T, W>(f, l, st.j[0][l], st.j[1][l], st.j[2][l]);
        rho[l] = T(1) + st.drho[l];
        bad += ((rho[l] > lo) & (rho[l] < hi)) ? 0 : 1;  // no branch: the loop stays SIMD
        const T inv_rho = T(1) / rho[l];
        for (int k = 0; k < 3; ++k) u[k][l] = (Forced ? st.j[k][l] + T(0.5) * F[k][l] : st.j[k][l]) * inv_rho;
    }
    if constexpr (Les) smagorinsky_rates<T, W>(f, st.drho, rho, u[0], u[1], u[2], les, lp, lm);
    const T t = T(1) / om_p - T(0.5), t1 = T(1) + t;  // tau - 1/2 and tau + 1/2 (relax_full)
    const T w0 = T(L::w[0]), w1 = T(L::w[1]), w2 = T(L::w[7]);
    // Per lane: the factors of fp and fm, K_0, and, premultiplied by the directions' weight,
    // the even part of the axis directions (A = w1 (K_1 + M_kk)), of the diagonal ones
    // (S = w2 (K_2 + M_aa + M_bb), D = w2 2 M_ab) and the odd part (V1 = w1 V, V2 = w2 V).
    T hp[W], hm[W], f0k[W], A[3][W], S[3][W], D[3][W], V1[3][W], V2[3][W];
    for (int l = 0; l < W; ++l) {
        T op = om_p, omm = om_m;
        if constexpr (Les) op = lp[l], omm = lm[l];
        const T sp = T(1) - T(0.5) * op;
        const T sm = T(1) - T(0.5) * omm;
        const T B = st.B[l];
        const T ob = T(1) - B;
        // relax_full = 1 (LatticeConfig::relax_covered_cells): the solid term also relaxes the
        // even non-equilibrium part with the weight B eps^256, eps = B (1 + t) / (B + t) (the
        // inverse of the Noble-Torczynski weighting, t = tau - 1/2): a = om_p in a fully covered
        // cell, and a weight that grows continuously towards it as the cell fills
        T a = ob * op;
        if (relax_full != T(0)) {
            const T e = B * t1 / (B + t);
            T w = e;
            for (int q = 0; q < kRelaxSquarings; ++q) w *= w;  // eps^(2^kRelaxSquarings)
            a += relax_full * op * B * w;
        }
        const T P2 = a - B;
        const T r = rho[l];
        const T usq15 = T(1.5) * (u[0][l] * u[0][l] + u[1][l] * u[1][l] + u[2][l] * u[2][l]);
        T K0 = P2 * (st.drho[l] - r * usq15) + (B * st.drho[l] + r * st.MS[l]);
        const T G9 = T(9) * ob * sp;
        if constexpr (Forced) K0 -= ob * sp * T(3) * (u[0][l] * F[0][l] + u[1][l] * F[1][l] + u[2][l] * F[2][l]);
        const T rR = r * st.R[l];
        const T K1 = K0 - rR;
        const T K2 = K1 - rR;
        hp[l] = T(0.5) * (T(1) - a);
        hm[l] = T(0.5) * (T(1) - ob * omm - T(2) * B);
        f0k[l] = w0 * K0;
        const T q = T(4.5) * P2 * r;
        const T* const Td[3] = {st.Txx, st.Tyy, st.Tzz};
        T Mkk[3];
        for (int k = 0; k < 3; ++k) {
            Mkk[k] = q * u[k][l] * u[k][l] + r * Td[k][l];
            if constexpr (Forced) Mkk[k] += G9 * u[k][l] * F[k][l];
            A[k][l] = w1 * (K1 + Mkk[k]);
        }
        // pairs (x, y), (x, z), (y, z): index 0, 1, 2
        const int pa[3] = {0, 0, 1}, pb[3] = {1, 2, 2};
        const T* const To[3] = {st.Txy, st.Txz, st.Tyz};
        for (int p = 0; p < 3; ++p) {
            const int i = pa[p], k = pb[p];
            T m2 = T(2) * (q * u[i][l] * u[k][l] + r * To[p][l]);
            if constexpr (Forced) m2 += G9 * (u[i][l] * F[k][l] + u[k][l] * F[i][l]);
            S[p][l] = w2 * (K2 + Mkk[i] + Mkk[k]);
            D[p][l] = w2 * m2;
        }
        const T vm = T(3) * r * (ob * omm + B);
        for (int k = 0; k < 3; ++k) {
            T v = vm * u[k][l] + r * st.L[k][l];
            if constexpr (Forced) v += T(3) * ob * sm * F[k][l];
            V1[k][l] = w1 * v;
            V2[k][l] = w2 * v;
        }
    }
    for (int l = 0; l < W; ++l) f[0][l] = T(2) * hp[l] * f[0][l] + f0k[l];
#pragma GCC unroll 9
    for (int k = 1; k <= 9; ++k) {
        const int i = 2 * k - 1;
        const int o = 2 * k;
        const int cx = L::c[i][0], cy = L::c[i][1], cz = L::c[i][2];
        const bool diag = cx * cx + cy * cy + cz * cz == 2;
        // the plane of a diagonal direction and the sign of its cross term, or the axis
        const int p = !cz ? 0 : (!cy ? 1 : 2);
        const int ax = cx ? 0 : (cy ? 1 : 2);
        const bool same = diag && (p == 0 ? cx == cy : (p == 1 ? cx == cz : cy == cz));
        for (int l = 0; l < W; ++l) {
            const T even = diag ? (same ? S[p][l] + D[p][l] : S[p][l] - D[p][l]) : A[ax][l];
            const T odd = diag ? cdot(cx, cy, cz, V2[0][l], V2[1][l], V2[2][l])
                               : cdot(cx, cy, cz, V1[0][l], V1[1][l], V1[2][l]);
            const T ps = hp[l] * (f[i][l] + f[o][l]) + even;
            const T ms = hm[l] * (f[i][l] - f[o][l]) + odd;
            f[i][l] = ps + ms;
            f[o][l] = ps - ms;
        }
    }
    return bad;
}

// Links bounced back from skipped interior cells get the moving-wall term of the sphere's
// velocity at the half-way point, f_i += 2 w_i rho0 (c_i . u_w) / cs^2 (rho0 = 1); the momentum
// the fluid takes from that wall, (f_i + f*_opp(i)) c_i, is returned in dP so that it is booked
// on the sphere and momentum is conserved. At the half-way point x - c_i / 2,
// u_w = u_s - omega x c_i / 2 with u_s at the cell centre, and c_i . (omega x c_i) = 0, so
// c_i . u_w = c_i . u_s. For W lanes: lane l of direction i takes the term where bit l of
// lanes[i] is set; us[q lanes<T> + l] is field q of lane l's u_s at the cell centre.
template <class T, int W>
inline void moving_wall(T (&f)[Q][W], const unsigned (&lanes)[Q], const float* us, T (&dP)[3][W]) {
    for (int k = 0; k < 3; ++k)
        for (int l = 0; l < W; ++l) dP[k][l] = T(0);
#pragma GCC unroll 18
    for (int i = 1; i < Q; ++i) {
        if (!lanes[i]) continue;
        const int cx = L::c[i][0], cy = L::c[i][1], cz = L::c[i][2];
        const T w6 = T(6.0 * L::w[i]), w2 = T(2.0 * L::w[i]);
        for (int l = 0; l < W; ++l) {
            const T cu = cdot(cx, cy, cz, T(us[l]), T(us[simd::lanes<T> + l]), T(us[2 * simd::lanes<T> + l]));
            const T f_bb = f[i][l];
            const T fw = f_bb + w6 * cu;
            const bool on = (lanes[i] >> l) & 1u;
            f[i][l] = on ? fw : f_bb;
            const T add = on ? fw + f_bb + w2 : T(0);  // unshifted f_i + f*_opp
            if (cx) dP[0][l] += cx > 0 ? add : -add;
            if (cy) dP[1][l] += cy > 0 ? add : -add;
            if (cz) dP[2][l] += cz > 0 ? add : -add;
        }
    }
}

}  // namespace lbm::kernels
