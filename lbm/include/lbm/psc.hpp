// Partially saturated cells (Noble & Torczynski 1998; paper Eqs. 8-12): spheres in the lattice.
//
// Geometry: the solid fraction eps of every cell covered by every sphere, and the table of
// coupled cells (cells with eps > 0) that the collision sweep reads. Lattice coordinates: cell
// (i, j, k) is the unit cube [i, i+1) x [j, j+1) x [k, k+1), its centre at (i+1/2, j+1/2, k+1/2).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "lbm/units.hpp"

namespace lbm {

// Particles as plain arrays, lattice units: positions (3n, lattice coordinates), radii (n),
// velocities (3n, cells per step), angular velocities (3n, radians per step).
struct ParticleSet {
    std::vector<double> pos, radius, vel, omega;
    long size() const { return static_cast<long>(radius.size()); }
};

// Weighting function B(eps, tau) of the solid collision term.
enum class Weighting {
    NobleTorczynski,  // B = eps (tau - 1/2) / ((1 - eps) + (tau - 1/2))   (paper, after Eq. 9)
    Linear            // B = eps
};

double weighting(Weighting w, double eps, double tau);

// The radius at which a sphere enters the solid-fraction computation.
enum class SolidRadius {
    Geometric,   // the sphere's own radius
    Calibrated   // its hydrodynamic radius: the radius plus hydrodynamic_radius_offset
};

// Cells added to a sphere's radius R (cells) so that the drag of the partially saturated
// cells (Noble-Torczynski weighting) matches Stokes flow at low resolution: the coupling
// puts the no-slip surface inside the sphere, by an amount that depends on R and on the
// relaxation time (tau, tau+ of TRT) and hardly on the solid fraction around the sphere.
// Measured offsets on simple cubic arrays (scripts/calibrate_radius.py, R = 1 to 8 cells, tau
// = 0.51 to 1.5), interpolated linearly in 1/R and in log(tau - 1/2); beyond R = 8 continued
// linearly in 1/R towards 1/R = 0, below R = 1 and outside the range of tau held at the
// nearest value. 0 for the linear weighting, which is not calibrated. relax_covered picks the
// table measured with LatticeConfig::relax_covered_cells.
double hydrodynamic_radius_offset(double R, double tau, Collision collision, Weighting weighting,
                                  bool relax_covered);

// Solid fraction of the unit cell whose centre is at `d` (signed distance of the centre to the
// sphere surface, > 0 outside) with the outward unit normal n (from the sphere centre to the
// cell centre), for a sphere of radius r: the exact volume fraction of the cube below the
// tangent plane, with the plane moved inwards by 1/(12 r) to correct for curvature at leading
// order (the sum over cells then reproduces the sphere volume to about 0.2% at r = 3).
// Fully covered cells (d <= -sqrt(3)/2) give exactly 1 and cells entirely outside exactly 0.
double cell_solid_fraction(double d, const std::array<double, 3>& n, double r);

// One sphere's share of a coupled cell.
struct Share {
    int pid = 0;          // particle index
    float eps = 0.0f;     // this sphere's solid fraction of the cell
    float r[3] = {};      // cell centre minus sphere centre (minimum image), cells
    float us[3] = {};     // solid velocity at the cell centre, u_p + omega x r
    double Bs = 0.0;      // B * eps_s / sum eps: the sphere's share of the weight
};

// One coupled cell: its shares are shares[first .. first + count).
struct CoupledCell {
    static constexpr int kMaxShare = 4;  // spheres kept per cell (the largest fractions)
    long cell = 0;
    float eps = 0.0f;  // total solid fraction, min(1, sum of the spheres' fractions)
    float B = 0.0f;    // total weight B(eps)
    int first = 0;
    int count = 0;
};

// Scratch memory of build_coupled_cells, kept by the caller so repeated updates reuse it.
struct CouplingWorkspace {
    struct Entry {
        int cell;  // the cell's place in its z plane
        int pid;
        float eps;
        float r[3];
    };
    struct PlaneSphere {
        long z;   // the plane's z in the sphere's box (unwrapped)
        int pid;
    };
    std::vector<std::vector<Entry>> local;  // per z plane
    std::vector<long> plane_first;          // per z plane: its first in plane_spheres
    std::vector<PlaneSphere> plane_spheres; // the spheres of each plane, in sphere order
    std::vector<double> scale;              // per sphere: the scale of its fractions
};

// Wall time of the parts of one geometry update (seconds; 0 for a part that did not run).
struct GeometryTimes {
    double spheres = 0;   // per z plane: its spheres' cells and fractions, spheres per cell counted
    double fill = 0;      // per z plane: records and shares placed, put in order, weighed
    double flags = 0;     // the coupled cells flagged, the others' flags cleared
    double interior = 0;  // interior cells, their restarts and the link rules they change
    double rank = 0;      // rank_spheres
    double sums = 0;      // solid_sums: the records of the sweep and the force entries
};

struct CouplingStats {
    long particles = 0;
    long coupled_cells = 0;  // cells updated with the solid term (0 < eps)
    long covered_cells = 0;  // of which fully covered (eps = 1)
    long interior_cells = 0; // fully covered cells whose neighbours are all fully covered: skipped
    long overflow_cells = 0; // cells covered by more than kMaxShare spheres (smallest dropped)
    int max_share = 0;       // most spheres seen in one cell
    double solid_volume = 0; // sum of eps over the lattice (cells)
    double update_seconds = 0;  // wall time of the last geometry update
    GeometryTimes times;        // of which its parts
};

// Throws ConfigError naming the particle and the value unless the arrays have matching sizes,
// every value is finite, every radius > 0 and every speed below one cell per step.
void check_particles(const ParticleSet& particles);

// Throws ConfigError naming the particle, the value and the limit unless every sphere fits the
// lattice of the given shape: on a periodic axis a radius of at most half the lattice's size
// along it (a larger sphere overlaps its own periodic image) and a centre within 1e12 cells
// of the origin. Non-periodic axes take any radius and position (the cells outside are left out).
void check_particles_fit(const std::array<int, 3>& shape, const std::array<bool, 3>& periodic,
                         const ParticleSet& particles);

// Builds the coupled-cell table for the particles on a lattice of the given shape. Axes marked
// periodic wrap spheres around; on other axes the cells outside the domain are left out.
// `slot` has one entry per lattice cell (its values on entry are not read); on return slot[cell]
// is the index of the cell's record in `cells` (-1 if the cell is not covered), all -1 after a
// table too large to index. Throws ConfigError for
// non-finite or negative input and for spheres that do not fit (check_particles_fit), naming
// the particle and the value. The work per sphere is bounded by the lattice's cells whatever
// its radius: its box is clipped to the lattice on the axes that do not wrap. overlap_cap: the
// largest weight B of a cell covered by two or more spheres whose fractions sum above 1
// (LatticeConfig::overlap_weight_cap; 1 = no cap). z_origin: the z, in the spheres' coordinates,
// of the lattice's plane 0 (a slab of a larger lattice, lbm/slab.hpp; 0 for a lattice of its
// own, and on a z axis that wraps around): the cells' offsets from the centres are computed in
// the spheres' coordinates, so a slab's table holds the same values as the whole lattice's.
void build_coupled_cells(const std::array<int, 3>& shape, const std::array<bool, 3>& periodic,
                         const ParticleSet& particles, Weighting weighting, double tau,
                         std::vector<int>& slot, std::vector<CoupledCell>& cells,
                         std::vector<Share>& shares, CouplingWorkspace& work,
                         CouplingStats& stats, double overlap_cap = 1.0, long z_origin = 0);

}  // namespace lbm
