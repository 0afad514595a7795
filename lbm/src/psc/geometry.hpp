// The skipped interior cells of the partially saturated cells: fully covered cells whose 18
// neighbours are all fully covered. Their fluid never reaches the outside (links from them
// bounce back at fully covered cells), so they are not updated; the spheres' force comes from
// the cells that are.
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
                                 const Coupling<T>& cp) {
    using L = D3Q19;
    std::vector<std::uint8_t> keeps_interior(static_cast<size_t>(p.size()), 1);
    for (long q = 0; q < p.size(); ++q)
        for (int k = 0; k < 3; ++k) {
            if (cfg.boundary[k] == Boundary::Periodic) continue;
            const double x = p.pos[3 * q + k], r = p.radius[q] + 1.5;
            if (x - r < 0.0 || x + r > double(cfg.shape[k])) keeps_interior[q] = 0;
        }
    const unsigned closed_axes = non_periodic_axes(cfg);
    // per thread, in cell order: the threads' parts follow each other (static schedule)
    std::vector<std::vector<long>> found(static_cast<size_t>(detail::max_threads()));
    const long nc = static_cast<long>(cp.coupled.size());
#pragma omp parallel
    {
        std::vector<long>& mine = found[static_cast<size_t>(detail::thread_num())];
#pragma omp for schedule(static)
        for (long s = 0; s < nc; ++s) {
            const CoupledCell& cc = cp.coupled[s];
            if (cc.eps < 1.0 || (lk.flags[cc.cell] & kSolid)) continue;
            bool skippable = true;
            for (int q = 0; q < cc.count; ++q) skippable = skippable && keeps_interior[cp.shares[cc.first + q].pid];
            if (!skippable) continue;
            const long c = cc.cell;
            int pos[3];
            g.decode(c, pos);
            bool inner = true;
            for (int i = 1; i < L::Q && inner; ++i) {
                int q[3];
                if (g.neighbour(pos, i, 1, q) & closed_axes) {
                    inner = false;
                    break;
                }
                const int sl = cp.slot[g.idx(q[0], q[1], q[2])];
                inner = sl >= 0 && cp.coupled[sl].eps >= 1.0;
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
