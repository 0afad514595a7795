// The cells' kinds and their links: a small bit field per cell (solid, coupled, skipped
// interior, and what its links need: the general rules, a wrap around periodic x), and per
// cell with closed neighbours or wall faces the masks of its bounced-back links.
//
// Links whose upstream cell lies outside the domain or in a closed cell are closed by a rule
// (see lattice.hpp): periodic axes wrap; wall faces and closed cells bounce back half-way;
// pressure faces take the ghost cell of the general rules (boundary/rules.hpp).
#pragma once

#include <cstdint>
#include <vector>

#include "grid.hpp"
#include "lbm/config.hpp"

namespace lbm {

constexpr std::uint8_t kSolid = 1;      // cell is solid: not updated, links into it bounce back
constexpr std::uint8_t kSlow = 2;       // cell has links with rules: a closed upstream cell, a wall or a pressure face (kFace)
constexpr std::uint8_t kWrapX = 4;      // cell has links that wrap around a periodic x axis (kSlow too if it has closed neighbours)
constexpr std::uint8_t kCoupled = 8;    // partially saturated cell: collision with the solid term
constexpr std::uint8_t kInterior = 16;  // inside a sphere, all neighbours fully covered: skipped
constexpr std::uint8_t kClosed = kSolid | kInterior;  // not updated; links from it bounce back
constexpr std::uint8_t kFace = 32;      // with kSlow: a link crosses a pressure face (wall links are in the masks)

struct CellLinks {
    std::vector<std::uint8_t> flags;  // per cell, the bits above
    // Per cell with closed neighbours or wall links: bit i set if the link of direction i is
    // bounced back (its upstream cell is closed or beyond a wall face: bounce_mask) or comes
    // from a skipped interior cell (interior_mask). Empty while the lattice has neither
    // (link_masks).
    std::vector<std::uint32_t> bounce_mask, interior_mask;

    // Whether cell c can have links from skipped interior cells, whose moving-wall momentum the
    // force reduction books: per the link masks, or always for a cell with a pressure-face link
    // (kFace: general rules, no masks kept).
    bool has_interior_links(long c) const {
        return (flags[c] & kFace) || (!interior_mask.empty() && interior_mask[c] != 0);
    }

    // Marks whether cell c needs the general link rules (a link through a pressure face), has
    // bounced-back links (from a closed cell or through a wall face, in the masks) or links
    // that wrap around a periodic x axis. Blocks of cells without any such flag are swept by
    // the SIMD loop as they are; periodic wrap along y and z is in the per-row source offsets.
    void classify_cell(const Grid& g, const LatticeConfig& cfg, long c);
    // All cells, in parallel.
    void classify(const Grid& g, const LatticeConfig& cfg);
    // Makes the link masks (once a lattice has closed cells or walls; all zero, and the cells
    // concerned are classified next), `lanes` entries longer than the lattice so that a SIMD
    // block's lanes can be read whole.
    void link_masks(long n, int lanes);
};

}  // namespace lbm
