// The hydrodynamic force and torque on each sphere (paper Eqs. 11-12) from the moments that
// the last sweep left in the records, and the spheres' order in the sums.
#pragma once

#include <algorithm>
#include <cmath>

#include "detail/threads.hpp"
#include "psc/coupling.hpp"

namespace lbm {

// Force and torque on each sphere from the last sweep (paper Eqs. 11-12, on the particle):
// F_p = -sum_cells dP, T_p = -sum_cells (x - x_p) x dP. dP, the momentum that sphere s gave the
// fluid of a cell, B_s sum_i Omega^s_i c_i, is closed form on D3Q19:
// sum_i (f_opp - f^eq_opp(rho, u) - f_i) c_i = rho u - 2 j and
// sum_i f^eq_i(v_s,i) c_i = rho (u_s - (u_s x omega_s) / 2), so
//   dP_s = B_s (F/2 - j + rho (u_s - (u_s x omega_s) / 2))   (j = sum c_i f_i, rho u = j + F/2)
// with the cell's moments before collision (moments) and u_s = u_p + omega_s x r at the
// cell centre (u_s alone without link_velocity), plus, for the first sphere, the
// moving-wall momentum of the links from skipped interior cells (the sweep's interior_wall_links).
// The reduction runs over force_shares and wall_shares (built with the solid sums): flat
// loops without the per-cell loop over a varying number of spheres, the lookups of the
// cell's flags and record, or entries for cells that are not updated; each entry holds
// u_s - (u_s x omega_s) / 2, so that the loop reads no sphere velocities.
// The sums go by z plane: each plane's entries, in cell order, are summed by one thread into
// per-sphere sums kept by the spheres' rank (rank_spheres: the entries update sums that lie
// close together), and the planes' sums are then added in plane order. The result does not
// depend on the number of threads, nor on how the planes are shared between the lattices of
// a slab decomposition (lbm/slab.hpp), which add the same planes' sums in the same order.
template <class T>
void Coupling<T>::reduce_forces(const Grid& g) {
    const int threads = detail::max_threads();
    if (thread_sums.size() < size_t(threads)) thread_sums.resize(static_cast<size_t>(threads));
    if (thread_marks.size() < size_t(threads)) thread_marks.resize(static_cast<size_t>(threads));
    const long z0 = force_z0, z1 = force_z1 < 0 ? g.nz : force_z1;
    partial_sphere.resize(static_cast<size_t>(g.nz));
    partial.resize(static_cast<size_t>(g.nz));
    totals.resize(static_cast<size_t>(6 * np));
    const T* mom0 = moments.data();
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
        // each thread's sums (forces, then torques, per rank) and marks are kept from one
        // reduction to the next, zero and -1 between planes: no allocation or fill per step
        std::vector<double>& sums = thread_sums[size_t(detail::thread_num())];
        if (sums.size() != size_t(6 * np)) sums.assign(static_cast<size_t>(6 * np), 0.0);
        std::vector<int>& mark = thread_marks[size_t(detail::thread_num())];
        if (mark.size() != size_t(np)) mark.assign(static_cast<size_t>(np), -1);
        double* const S = sums.data();
#pragma omp for schedule(dynamic, 1)
        for (long u = 0; u < g.nz; ++u) {
            std::vector<int>& who = partial_sphere[size_t(u)];
            std::vector<double>& val = partial[size_t(u)];
            who.clear();
            val.clear();
            if (u < z0 || u >= z1) continue;
            const auto touch = [&](int rank) {
                if (mark[size_t(rank)] != int(u)) {
                    mark[size_t(rank)] = int(u);
                    who.push_back(rank);
                }
                return S + 6 * rank;
            };
            for (long k = plane_shares[size_t(u)]; k < plane_shares[size_t(u) + 1]; ++k) {
                const ForceShare& fs = force_shares[k];
                const T* mom = mom0 + fs.mom;
                const double rho = double(mom[3 * kLanes]);
                const double Bs = fs.Bs;
                const double r[3] = {fs.r[0], fs.r[1], fs.r[2]};
                double d[3];
                for (int q = 0; q < 3; ++q) d[q] = Bs * (double(mom[q * kLanes]) + rho * double(fs.v[q]));
                double* const t = touch(fs.rank);
                add(t, t + 3, r, d);
            }
            for (long k = plane_walls[size_t(u)]; k < plane_walls[size_t(u) + 1]; ++k) {
                const WallShare& ws = wall_shares[k];
                const double r[3] = {ws.r[0], ws.r[1], ws.r[2]};
                double d[3];
                for (int q = 0; q < 3; ++q) d[q] = double(wall[long(ws.wall) + q * kLanes]);
                double* const t = touch(ws.rank);
                add(t, t + 3, r, d);
            }
            // the plane's sums, by sphere rank, and the thread's sums and marks reset
            val.resize(6 * who.size());
            for (size_t m = 0; m < who.size(); ++m) {
                double* const t = S + 6 * who[m];
                for (int i = 0; i < 6; ++i) {
                    val[6 * m + size_t(i)] = t[i];
                    t[i] = 0.0;
                }
                mark[size_t(who[m])] = -1;
            }
        }
        // the planes' sums added in plane order, each thread for its range of ranks
        const long team = detail::team_size(), me = detail::thread_num();
        const long r0 = np * me / team, r1 = np * (me + 1) / team;
        std::fill(totals.begin() + 6 * r0, totals.begin() + 6 * r1, 0.0);
        for (long u = z0; u < z1; ++u) {
            const std::vector<int>& who = partial_sphere[size_t(u)];
            const double* v = partial[size_t(u)].data();
            for (size_t m = 0; m < who.size(); ++m) {
                const long r = who[m];
                if (r < r0 || r >= r1) continue;
                for (int i = 0; i < 6; ++i) totals[size_t(6 * r + i)] += v[6 * m + size_t(i)];
            }
        }
        for (long r = r0; r < r1; ++r) {
            const size_t q = size_t(3 * long(rank_sphere[size_t(r)]));
            for (int i = 0; i < 3; ++i) {
                forces[q + size_t(i)] = totals[size_t(6 * r + i)];
                torques[q + size_t(i)] = totals[size_t(6 * r + 3 + i)];
            }
        }
    }
}

// Each plane's entries in force_shares and wall_shares: the entries come in cell order, one
// per sphere of each updated coupled cell (where every coupled cell is updated and none has a
// wall entry, at the index of its share) and one per cell with links from skipped interior cells.
template <class T>
void Coupling<T>::plane_entries(const Grid& g, const CellLinks& links, bool dense) {
    const long nz = g.nz, plane = long(g.nx) * g.ny, nc = static_cast<long>(coupled.size());
    plane_shares.assign(static_cast<size_t>(nz) + 1, 0);
    plane_walls.assign(static_cast<size_t>(nz) + 1, 0);
    std::vector<long> first(static_cast<size_t>(nz) + 1, nc);  // each plane's first coupled cell
    for (long u = 0; u < nz; ++u)
        first[size_t(u)] = std::lower_bound(coupled.begin(), coupled.end(), u * plane,
                                            [](const CoupledCell& c, long cell) { return c.cell < cell; }) -
                           coupled.begin();
    if (dense) {
        for (long u = 0; u <= nz; ++u)
            plane_shares[size_t(u)] = first[size_t(u)] < nc ? long(coupled[size_t(first[size_t(u)])].first)
                                                            : static_cast<long>(force_shares.size());
        return;
    }
#pragma omp parallel for schedule(dynamic, 1)
    for (long u = 0; u < nz; ++u) {
        long ns = 0, nw = 0;
        for (long c = first[size_t(u)]; c < first[size_t(u) + 1]; ++c) {
            const CoupledCell& cc = coupled[size_t(c)];
            const std::uint8_t fl = links.flags[cc.cell];
            if (!(fl & kCoupled) || (fl & kClosed) || cc.count == 0) continue;
            ns += cc.count;
            nw += wall_links && links.has_interior_links(cc.cell);
        }
        plane_shares[size_t(u) + 1] = ns;
        plane_walls[size_t(u) + 1] = nw;
    }
    for (long u = 0; u < nz; ++u) {
        plane_shares[size_t(u) + 1] += plane_shares[size_t(u)];
        plane_walls[size_t(u) + 1] += plane_walls[size_t(u)];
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
