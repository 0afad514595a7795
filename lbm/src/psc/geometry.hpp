// The skipped interior cells of the partially saturated cells: fully covered cells whose 18
// neighbours are all fully covered, the cell and its neighbours by one and the same sphere
// alone. Their fluid never reaches the outside (links from them bounce back at fully covered
// cells), so they are not updated; the spheres' force comes from the cells that are. With one
// sphere around an interior, the moving-wall terms of the two links where a lattice line enters
// and leaves it cancel (the same c . u_s at both), so mass is conserved to round-off; where
// overlapping spheres met at the links, they did not.
#pragma once

#include <algorithm>
#include <vector>

#include "boundary/links.hpp"
#include "detail/threads.hpp"
#include "grid.hpp"
#include "lbm/config.hpp"
#include "psc/coupling.hpp"

namespace lbm {

// Bit k set for each axis whose faces are not periodic.
inline unsigned non_periodic_axes(const LatticeConfig& cfg) {
    unsigned m = 0;
    for (int k = 0; k < 3; ++k)
        if (cfg.boundary[k] != Boundary::Periodic) m |= 1u << k;
    return m;
}

// The interior cells of the current coupling table, in cell order. Spheres that reach within
// 1.5 cells of a wall or pressure face keep their interior cells updated: the fully covered
// cells between such an interior and the face would have no fluid neighbour to refill the mass
// that the moving-wall bounce-back moves (a coarse grain pushed against a servo wall drains
// them until the lattice goes unstable).
template <class T>
std::vector<long> interior_cells(const ParticleSet& p, const LatticeConfig& cfg, const Grid& g, const CellLinks& lk,
                                 Coupling<T>& cp) {
    using L = D3Q19;
    std::vector<std::uint8_t> keeps_interior(static_cast<size_t>(p.size()), 1);
    for (long q = 0; q < p.size(); ++q)
        for (int k = 0; k < 3; ++k) {
            if (cfg.boundary[k] == Boundary::Periodic) continue;
            const double x = p.pos[3 * q + k], r = p.radius[q] + 1.5;
            if (x - r < 0.0 || x + r > double(cfg.shape[k])) keeps_interior[q] = 0;
        }
    const unsigned closed_axes = non_periodic_axes(cfg);
    const long nc = static_cast<long>(cp.coupled.size());
    // per cell: fully covered (a coupled cell with eps >= 1), so that the neighbours' test
    // reads bytes near each other instead of their records
    std::vector<std::uint8_t>& full = cp.full;
    full.resize(static_cast<size_t>(g.n));
    // per thread, in cell order: the threads' parts follow each other (static schedule)
    std::vector<std::vector<long>> found(static_cast<size_t>(detail::max_threads()));
    // the neighbours' offsets of a cell away from the lattice's faces
    long offset[L::Q];
    for (int i = 0; i < L::Q; ++i) offset[i] = L::c[i][0] + long(g.nx) * (L::c[i][1] + long(g.ny) * L::c[i][2]);
#pragma omp parallel
    {
#pragma omp for schedule(static)
        for (long c = 0; c < g.n; ++c) full[size_t(c)] = 0;
#pragma omp for schedule(static)
        for (long s = 0; s < nc; ++s)
            if (cp.slot[size_t(cp.coupled[s].cell)] >= 0 && cp.coupled[s].eps >= 1.0f) full[size_t(cp.coupled[s].cell)] = 1;
        std::vector<long>& mine = found[static_cast<size_t>(detail::thread_num())];
#pragma omp for schedule(static)
        for (long s = 0; s < nc; ++s) {
            const CoupledCell& cc = cp.coupled[s];
            if (cc.eps < 1.0 || cc.count != 1 || (lk.flags[cc.cell] & kSolid)) continue;
            const int pid = cp.shares[cc.first].pid;
            if (!keeps_interior[size_t(pid)]) continue;
            const long c = cc.cell;
            // a neighbour fully covered by this cell's sphere alone
            const auto same = [&](long n) {
                if (!full[size_t(n)]) return false;
                const CoupledCell& other = cp.coupled[size_t(cp.slot[size_t(n)])];
                return other.count == 1 && cp.shares[other.first].pid == pid;
            };
            int pos[3];
            g.decode(c, pos);
            bool inner = true;
            if (pos[0] > 0 && pos[0] < g.nx - 1 && pos[1] > 0 && pos[1] < g.ny - 1 && pos[2] > 0 && pos[2] < g.nz - 1) {
                for (int i = 1; i < L::Q && inner; ++i) inner = same(c + offset[i]);
            } else {
                for (int i = 1; i < L::Q && inner; ++i) {
                    int q[3];
                    if (g.neighbour(pos, i, 1, q) & closed_axes) {
                        inner = false;
                        break;
                    }
                    inner = same(g.idx(q[0], q[1], q[2]));
                }
            }
            if (inner) mine.push_back(c);
        }
    }
    std::vector<long> cells;
    for (const auto& v : found) cells.insert(cells.end(), v.begin(), v.end());
    if (!std::is_sorted(cells.begin(), cells.end())) std::sort(cells.begin(), cells.end());
    return cells;
}

}  // namespace lbm
