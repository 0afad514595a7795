// The configuration of a lattice: its physics in lattice units (dx = dt = 1, reference density
// 1), and apart from it the options of the sweep that change only its speed.
#pragma once

#include <array>
#include <cstdint>

#include "lbm/psc.hpp"
#include "lbm/units.hpp"

namespace lbm {

enum class Boundary : std::uint8_t { Periodic = 0, Wall = 1, Pressure = 2 };
enum class Precision { Double, Float };

// How the sweep runs, apart from the physics: a test switch and a tuning choice. The results
// are the same whatever is chosen (to round-off for general_links_only); only the speed differs.
struct SweepOptions {
    // Every cell takes the general link rules instead of the SIMD blocks and the periodic
    // shortcuts: the reference the tests compare the SIMD paths with.
    bool general_links_only = false;
    // Streaming (non-temporal) stores for the SIMD sweep's full blocks: -1 when the two
    // population arrays are larger than the last-level cache (the default), 0 never, 1 always.
    int streaming_stores = -1;
    // One population array streamed in place (the AA pattern, storage.hpp) instead of two:
    // half the population memory. The flow is the same; a step that leaves the density range
    // then keeps the failing step's state (there is no other copy).
    bool in_place = false;
};

// Everything that defines a lattice, in lattice units (dx = dt = 1, reference density 1).
struct LatticeConfig {
    std::array<int, 3> shape{1, 1, 1};
    double tau = 1.0;                      // relaxation time of BGK, tau+ of TRT; > 1/2
    Collision collision = Collision::BGK;
    double magic = 3.0 / 16.0;             // TRT magic parameter (tau+ - 1/2)(tau- - 1/2)
    std::array<Boundary, 3> boundary{Boundary::Periodic, Boundary::Periodic, Boundary::Periodic};
    double rho_low = 1.0;                  // density on the low face of the pressure axis
    double rho_high = 1.0;                 // density on the high face of the pressure axis
    std::array<double, 3> body_force{0.0, 0.0, 0.0};  // force per volume on every fluid cell
    double rho_min = 0.5;                  // instability detector: allowed density range
    double rho_max = 2.0;
    // Partially saturated cells (spheres): weighting function of the solid term, whether the
    // solid velocity is taken at the link midpoint (paper Eq. 10) or at the cell centre, and
    // whether cells deep inside a sphere (fully covered, all neighbours fully covered) are
    // skipped (faster, but the flow around the sphere changes where the interior appears:
    // off by default).
    Weighting weighting = Weighting::NobleTorczynski;
    // The spheres' radius in the solid fractions: calibrated (hydrodynamic_radius_offset) or
    // their own.
    SolidRadius solid_radius = SolidRadius::Calibrated;
    // The largest weight B in a cell that two or more spheres overlap in (their fractions
    // summing above 1), in (0, 1]; 1: no cap. Below 1 the fluid there answers to pressure, which
    // keeps overlapping spheres that move apart within the density range longer
    // (scripts/psc_hard_cases.py --overlap-weight-cap); not validated for drag, not the default.
    double overlap_weight_cap = 1.0;
    // The solid term also relaxes the even non-equilibrium part of a coupled cell's fluid, at
    // the fluid's rate times B eps^256 (all of it in a fully covered cell): it keeps the
    // fictitious fluid inside spinning and overlapping moving spheres within the density range
    // (scripts/psc_hard_cases.py). It lowers the drag at a given radius; the calibrated radius
    // has its own table for it (hydrodynamic_radius_offset). For the Noble-Torczynski weighting
    // (eps is recovered from B through it).
    bool relax_covered_cells = true;
    bool link_velocity = true;
    bool skip_interior_cells = false;
    // The Smagorinsky constant C of the subgrid model (kernels/smagorinsky.hpp), in [0, 0.5]:
    // each cell relaxes at tau0 + 3 (C dx)^2 |S| (|S| its strain rate), which keeps flows whose
    // shear the lattice does not resolve near tau = 1/2 stable. 0 (the default): no model.
    double smagorinsky = 0.0;
    // How the sweep runs; the flow is the same whatever is chosen.
    SweepOptions sweep;
};

// Validates a configuration; throws ConfigError naming the parameter, its value and the range.
void validate(const LatticeConfig& config);

}  // namespace lbm
