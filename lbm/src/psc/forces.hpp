// The hydrodynamic force and torque on each sphere (paper Eqs. 11-12) from the moments that
// the last sweep left in the records, and the spheres' order in the sums.
#pragma once

#include <algorithm>
#include <cmath>

#include "detail/threads.hpp"
#include "psc/coupling.hpp"

namespace lbm {

// Force and torque on each sphere from the last sweep (paper Eqs. 11-12, on the particle):
// F_p = -sum_cells dP, T_p = -sum_cells (x - x_p) x dP, summed per thread, then combined.
// dP, the momentum that sphere s gave the fluid of a cell, B_s sum_i Omega^s_i c_i, is
// closed form on D3Q19: sum_i (f_opp - f^eq_opp(rho, u) - f_i) c_i = rho u - 2 j and
// sum_i f^eq_i(v_s,i) c_i = rho (u_s - (u_s x omega_s) / 2), so
//   dP_s = B_s (F/2 - j + rho (u_s - (u_s x omega_s) / 2))   (j = sum c_i f_i, rho u = j + F/2)
// with the cell's moments before collision (moments) and u_s = u_p + omega_s x r at the
// cell centre (u_s alone without link_velocity), plus, for the first sphere, the
// moving-wall momentum of the links from skipped interior cells (the sweep's interior_wall_links).
// The reduction runs over force_shares and wall_shares (built with the solid sums): flat
// loops without the per-cell loop over a varying number of spheres, the lookups of the
// cell's flags and record, or entries for cells that are not updated; each entry holds
// u_s - (u_s x omega_s) / 2, so that the loop reads no sphere velocities. The sums are kept by the
// spheres' rank (rank_spheres), force and torque side by side, so that the entries, which
// come in cell order, update sums that lie close together.
template <class T>
void Coupling<T>::reduce_forces() {
    if (thread_sums.size() < size_t(detail::max_threads()))
        thread_sums.resize(static_cast<size_t>(detail::max_threads()));
    const T* mom0 = moments.data();
    const long ns = static_cast<long>(force_shares.size());
    const long nw = static_cast<long>(wall_shares.size());
    const auto add = [](double* fp, double* tp, const double (&r)[3], const double (&d)[3]) {
        fp[0] -= d[0];
        fp[1] -= d[1];
        fp[2] -= d[2];
        tp[0] -= r[1] * d[2] - r[2] * d[1];
        tp[1] -= r[2] * d[0] - r[0] * d[2];
        tp[2] -= r[0] * d[1] - r[1] * d[0];
    };
#pragma omp parallel
    {
        // each thread's sums (forces, then torques) are kept from one reduction to the
        // next, zero between them: no allocation, page faults or fill per step
        std::vector<double>& sums = thread_sums[size_t(detail::thread_num())];
        if (sums.size() != size_t(6 * np)) sums.assign(static_cast<size_t>(6 * np), 0.0);
        double* const S = sums.data();  // per rank: force, then torque
#pragma omp for schedule(static) nowait
        for (long k = 0; k < ns; ++k) {
            const ForceShare& fs = force_shares[k];
            const T* mom = mom0 + fs.mom;
            const double rho = double(mom[3 * kLanes]);
            const double Bs = fs.Bs;
            const double r[3] = {fs.r[0], fs.r[1], fs.r[2]};
            double d[3];
            for (int q = 0; q < 3; ++q) d[q] = Bs * (double(mom[q * kLanes]) + rho * double(fs.v[q]));
            add(S + 6 * fs.rank, S + 6 * fs.rank + 3, r, d);
        }
#pragma omp for schedule(static) nowait
        for (long k = 0; k < nw; ++k) {
            const WallShare& ws = wall_shares[k];
            const double r[3] = {ws.r[0], ws.r[1], ws.r[2]};
            double d[3];
            for (int q = 0; q < 3; ++q) d[q] = double(wall[long(ws.wall) + q * kLanes]);
            add(S + 6 * ws.rank, S + 6 * ws.rank + 3, r, d);
        }
        // the threads' sums combined in parallel, each component in thread order, and
        // set back to zero
#pragma omp barrier
        const int team = detail::team_size();
#pragma omp for schedule(static)
        for (long q = 0; q < np; ++q) {
            double a[6] = {};
            for (int u = 0; u < team; ++u) {
                double* const t = thread_sums[size_t(u)].data() + 6 * q;
                for (int i = 0; i < 6; ++i) {
                    a[i] += t[i];
                    t[i] = 0.0;
                }
            }
            const size_t p = size_t(3 * long(rank_sphere[size_t(q)]));
            for (int i = 0; i < 3; ++i) {
                forces[p + i] = a[i];
                torques[p + i] = a[3 + i];
            }
        }
    }
}
// The spheres' order in the force reduction's sums (sphere_rank, and its inverse
// rank_sphere): by the row (y, z) of the cell holding the centre, in the order of the
// sweep, and by index within a row. The entries come in cell order, so that one stretch of
// them updates the sums of the spheres near one stretch of rows, which then stay in the
// caches (in sphere order, as YADE numbers them, the spheres near a row are spread over all
// the sums). A counting sort: linear in the spheres and the rows.
template <class T>
void Coupling<T>::rank_spheres(const ParticleSet& p, const std::array<bool, 3>& periodic, const Grid& g) {
    const long ny = g.ny, nz = g.nz;
    const auto cell_of = [&](double x, int k, long n) {
        double v = periodic[k] ? x - double(n) * std::floor(x / double(n)) : x;
        v = std::min(std::max(v, 0.0), double(n - 1));
        return static_cast<long>(v);
    };
    std::vector<long> row(static_cast<size_t>(np)), first(static_cast<size_t>(ny * nz + 1), 0);
    for (long q = 0; q < np; ++q) {
        const double* x = &p.pos[3 * q];
        row[size_t(q)] = cell_of(x[1], 1, ny) + ny * cell_of(x[2], 2, nz);
        ++first[size_t(row[size_t(q)] + 1)];
    }
    for (size_t r = 1; r < first.size(); ++r) first[r] += first[r - 1];
    sphere_rank.resize(static_cast<size_t>(np));
    rank_sphere.resize(static_cast<size_t>(np));
    for (long q = 0; q < np; ++q) {
        const long k = first[size_t(row[size_t(q)])]++;
        sphere_rank[size_t(q)] = int(k);
        rank_sphere[size_t(k)] = int(q);
    }
}

}  // namespace lbm
