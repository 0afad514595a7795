// Moments and the equilibrium (paper Eqs. 2-4), the one place they are written. Populations are
// stored shifted by their rest weight, f~_i = f_i - w_i, so the density is rho = 1 + sum f~_i
// and the shifted equilibrium is
//   f^eq_i - w_i = w_i [(rho - 1) + rho (3 c_i.u + 4.5 (c_i.u)^2 - 1.5 u^2)]   (Eq. 3, cs^2 = 1/3).
// The collision takes it in the pair form of a direction i and its opposite: the even part
// (equilibrium_even) and the odd part (equilibrium_odd), whose sum is the above.
#pragma once

#include "lbm/d3q19.hpp"

namespace lbm::kernels {

// j = sum_i c_i f_i of lane l (the first moment; the rest population does not enter).
template <class T, int W>
__attribute__((always_inline)) inline void first_moment(const T (&f)[D3Q19::Q][W], int l, T& jx, T& jy, T& jz) {
    jx = f[1][l] - f[2][l] + f[7][l] - f[8][l] + f[9][l] - f[10][l] + f[11][l] - f[12][l] + f[13][l] - f[14][l];
    jy = f[3][l] - f[4][l] + f[7][l] - f[8][l] - f[9][l] + f[10][l] + f[15][l] - f[16][l] + f[17][l] - f[18][l];
    jz = f[5][l] - f[6][l] + f[11][l] - f[12][l] - f[13][l] + f[14][l] + f[15][l] - f[16][l] - f[17][l] + f[18][l];
}

// Shifted equilibrium f^eq_i - w_i of density rho = 1 + drho and velocity u, cu = c_i.u, usq = u^2.
template <class T>
__attribute__((always_inline)) inline T shifted_equilibrium(T w, T drho, T rho, T cu, T usq) {
    return w * (drho + rho * (T(3) * cu + T(4.5) * cu * cu - T(1.5) * usq));
}

// The even part of the shifted equilibrium of a direction pair, usq15 = 1.5 u^2 (for the rest
// direction, cu = 0: equilibrium_rest).
template <class T>
__attribute__((always_inline)) inline T equilibrium_even(T w, T drho, T rho, T cu, T usq15) {
    return w * (drho + rho * (T(4.5) * cu * cu - usq15));
}
template <class T>
__attribute__((always_inline)) inline T equilibrium_rest(T w0, T drho, T rho, T usq15) {
    return w0 * (drho - rho * usq15);
}
// The odd part: f^eq_i - f^eq_opp(i) = 2 equilibrium_odd.
template <class T>
__attribute__((always_inline)) inline T equilibrium_odd(T w, T rho, T cu) {
    return w * rho * T(3) * cu;
}

// f^eq_i(rho + drho, u) - f^eq_i(rho, u) = drho w_i (1 + 3 c_i.u + 4.5 (c_i.u)^2 - 1.5 u^2): the
// equilibrium is linear in the density at a fixed velocity (the pressure faces' ghost cells).
template <class T>
__attribute__((always_inline)) inline T equilibrium_density_change(T drho, T w, T cu, T usq) {
    return drho * w * (T(1) + T(3) * cu + T(4.5) * cu * cu - T(1.5) * usq);
}

}  // namespace lbm::kernels
