// Link classification of the cells (see links.hpp).
#include "boundary/links.hpp"

namespace lbm {

void CellLinks::classify_cell(const Grid& g, const LatticeConfig& cfg, long c) {
    using L = D3Q19;
    int p[3];
    g.decode(c, p);
    flags[c] &= std::uint8_t(kSolid | kCoupled | kInterior);
    bool face = cfg.sweep.general_links_only, closed = false, wrapx = false;
    std::uint32_t bounce = 0, inner = 0;
    for (int i = 1; i < L::Q && !face; ++i) {
        int s[3];
        const unsigned crossed = g.neighbour(p, i, -1, s);
        bool wall = false, pressure = false;
        for (int k = 0; k < 3; ++k) {
            if (!((crossed >> k) & 1u)) continue;
            if (cfg.boundary[k] == Boundary::Wall) wall = true;
            if (cfg.boundary[k] == Boundary::Pressure) pressure = true;
            if (k == 0 && cfg.boundary[k] == Boundary::Periodic) wrapx = true;
        }
        // A link through a wall face is bounced back (also when it crosses a pressure face
        // too), like a link from a closed cell: the SIMD blocks take it from the masks.
        // A link through a pressure face only needs the general rules (kFace).
        if (wall) {
            closed = true;
            bounce |= 1u << i;
            continue;
        }
        face = face || pressure;
        const std::uint8_t fs = face ? 0 : flags[g.idx(s[0], s[1], s[2])];
        if (fs & kClosed) {
            closed = true;
            bounce |= 1u << i;
            if (fs & kInterior) inner |= 1u << i;
        }
    }
    // the links of a SIMD block's cell with closed neighbours (see the sweep's closed_links)
    if (!bounce_mask.empty()) {
        bounce_mask[c] = face ? 0u : bounce;
        interior_mask[c] = face ? 0u : inner;
    }
    // (a cell with closed neighbours whose links also wrap around x keeps kWrapX: the SIMD
    // gather then wraps its upstream x before the closed links are set)
    if (face)
        flags[c] |= kSlow | kFace;
    else if (closed)
        flags[c] |= wrapx ? kSlow | kWrapX : kSlow;
    else if (wrapx)
        flags[c] |= kWrapX;
}

void CellLinks::classify(const Grid& g, const LatticeConfig& cfg) {
#pragma omp parallel for schedule(static)
    for (long c = 0; c < g.n; ++c) classify_cell(g, cfg, c);
}

void CellLinks::link_masks(long n, int lanes) {
    if (!bounce_mask.empty()) return;
    bounce_mask.assign(static_cast<size_t>(n + lanes), 0u);
    interior_mask.assign(static_cast<size_t>(n + lanes), 0u);
}

}  // namespace lbm
