// The D3Q19 lattice: storage, streaming, collision, boundaries and diagnostics.
//
// One step is a fused pull-stream-collide sweep over two population arrays (two-lattice
// "AB" pattern, structure of arrays). The arrays hold post-collision populations; a cell pulls
// f_i from its upstream neighbour x - c_i, collides (paper Eq. 1, or TRT) and writes its new
// post-collision populations into the other array. With SweepOptions::in_place one array is
// streamed in place instead (the AA pattern, storage.hpp): the same flow in half the memory. Populations are stored shifted by their
// rest-state weight, f~_i = f_i - w_i, so that float storage keeps its digits for the small
// deviations that carry the flow (the density is rho = 1 + sum f~_i).
//
// Bytes moved per cell update: 19 reads + 19 writes of sizeof(T) plus one flag byte, i.e.
// 305 B in double and 153 B in float (the D3Q19 minimum is 2 x 19 values).
//
// Links whose upstream cell lies outside the domain or in a solid cell are closed by a rule:
//  - periodic axis: the upstream cell wraps around;
//  - wall face or solid cell: half-way bounce-back, f_i(x) = f*_opp(i)(x) (no slip at the
//    half-way position between the cells);
//  - pressure face: the upstream cell is a ghost cell extrapolated from the boundary cell m next
//    to it (non-equilibrium extrapolation, Guo, Zheng & Shi 2002, Chin. Phys. 11, 366):
//    f_i(x) = f*_i(m) + feq_i(rho_g, u_m) - feq_i(rho_m, u_m) with rho_g = 2 rho_w - rho_m, so that
//    the density rho_w holds at the half-way face (second order, like the bounce-back walls,
//    which also sit half-way). It is applied link by link, so edges and corners need no special
//    case; a domain of n cells along the flow axis has length n between its pressure faces.
//  A link that leaves through a wall face and a pressure face at once is bounced back.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "lbm/config.hpp"
#include "lbm/d3q19.hpp"
#include "lbm/psc.hpp"

namespace lbm {

struct Diagnostics {
    double mass = 0.0;  // sum of rho over fluid cells and the skipped interior cells' kept density
    std::array<double, 3> momentum{0, 0, 0};  // sum of rho u over the updated fluid cells
    double max_speed = 0.0;                // max |u| over the updated fluid cells
    double max_mach = 0.0;                 // max_speed / cs
    long fluid_cells = 0;                  // the updated fluid cells
};

// Precision-independent interface. Virtual calls happen once per sweep or per query, never
// per cell.
class LatticeBase {
public:
    virtual ~LatticeBase() = default;

    virtual const LatticeConfig& config() const = 0;
    virtual Precision precision() const = 0;
    long cells() const;
    long index(int x, int y, int z) const;

    // Solid mask: one byte per cell (non-zero = solid), x fastest. Solid cells are not updated;
    // like the skipped cells inside spheres, they keep only their density (f_0 - w_0 = rho - 1,
    // f_i = w_i for i > 0, whatever state is set), and a cell that stops being solid restarts
    // from rest equilibrium at that density.
    virtual void set_solid(const std::vector<std::uint8_t>& mask) = 0;
    virtual std::vector<std::uint8_t> solid() const = 0;
    virtual void set_body_force(const std::array<double, 3>& force) = 0;
    virtual void set_pressure(double rho_low, double rho_high) = 0;

    // Equilibrium initialisation. rho: empty (uniform 1) or one value per cell; u: empty (rest)
    // or three values per cell.
    virtual void initialize(const std::vector<double>& rho, const std::vector<double>& u) = 0;

    // Advances n steps. Throws InstabilityError (keeping the last good state) if a density
    // leaves [rho_min, rho_max] or becomes non-finite.
    virtual void step(int n = 1) = 0;
    virtual long steps_done() const = 0;

    // Density and velocity (u = (sum c f + F/2)/rho, Guo forcing) of every cell after the last
    // step (right after initialize: the initial fields); solid cells report rho = 1, u = 0.
    virtual void macroscopic(std::vector<double>& rho, std::vector<double>& u) const = 0;
    virtual Diagnostics diagnostics() const = 0;

    // Raw populations f_i (unshifted), index i * cells() + cell, as stored after the last step.
    virtual std::vector<double> populations() const = 0;
    virtual void set_populations(const std::vector<double>& f) = 0;
    // The stored state exactly (shifted populations f_i - w_i, in the storage precision, widened
    // to double), index i * cells() + cell: set_state(state()) restores the lattice bit for bit,
    // which populations() cannot promise in double (f - w + w is not always f). For checkpoints.
    // In place, state() is the canonical form whatever form the array is in; pushed_form() says
    // which it is, and set_state(s, true) puts the array back in the pushed form, so that the
    // steps that follow take the same passes (and round the same way) as they would have.
    virtual std::vector<double> state() const = 0;
    virtual void set_state(const std::vector<double>& s, bool pushed = false) = 0;
    virtual bool pushed_form() const = 0;

    // A lattice that is a slab of a larger one (lbm/slab.hpp). set_sphere_z_origin: the spheres'
    // positions are in the coordinates of the larger lattice, whose z plane `z` is this
    // lattice's plane 0 (0 by default; a z axis that wraps around takes only 0); it applies from
    // the next set_particles. set_force_planes: particle_forces() sums the coupled cells of the z
    // planes [z0, z1) only (all of them by default). force_partials: for each of those planes,
    // in plane order, the spheres whose cells in it gave a force (`count` of them per plane, in
    // `sphere`) and the plane's force and torque on each (6 values per sphere, in `values`):
    // particle_forces() and particle_torques() are their sums over the planes in plane order.
    virtual void set_sphere_z_origin(int z) = 0;
    virtual void set_force_planes(int z0, int z1) = 0;
    virtual void force_partials(std::vector<int>& count, std::vector<int>& sphere, std::vector<double>& values) const = 0;

    // Halo planes of a lattice split into slabs of z planes (lbm/slab.hpp): the stored state
    // (f_i - w_i in the storage precision: value_bytes() each) of the directions whose bit is
    // set in dir_mask (bit i: direction i), of the z planes [z0, z0 + count), direction by
    // direction, each plane's cells in index order. paste_planes writes the same layout back.
    // Two population arrays only: in place the stored form alternates (ConfigError).
    virtual void copy_planes(int z0, int count, unsigned dir_mask, void* out) const = 0;
    virtual void paste_planes(int z0, int count, unsigned dir_mask, const void* in) = 0;
    int value_bytes() const { return precision() == Precision::Float ? 4 : 8; }
    // The diagnostics of the z planes [z0, z1) alone (diagnostics() is all of them).
    virtual Diagnostics diagnostics_of_planes(int z0, int z1) const = 0;

    // Writes rho, p - p0 = cs^2 (rho - 1), u and the solid flag as VTK ImageData.
    void write_vti(const std::string& path, double spacing = 1.0,
                   std::array<double, 3> origin = {0.0, 0.0, 0.0}) const;

    // Spheres in the lattice (partially saturated cells), lattice units: see psc.hpp. The
    // hydrodynamic force and torque on each sphere from the last step are in particle_forces()
    // and particle_torques() (3 values per sphere, acting on the particle).
    virtual void set_particles(const ParticleSet& particles) = 0;
    virtual const std::vector<double>& particle_forces() const = 0;
    virtual const std::vector<double>& particle_torques() const = 0;
    virtual CouplingStats coupling_stats() const = 0;
    // Solid fraction of every cell (1 in flagged solid cells).
    virtual std::vector<double> solid_fraction() const = 0;

    // Bytes of population traffic per cell update (19 loads + 19 stores + flag byte).
    virtual double bytes_per_cell_update() const = 0;
    // Bytes of the population arrays (two, or one in place), and of everything the lattice
    // holds: populations, cell flags, link masks, coupling tables (their capacities).
    virtual double population_bytes() const = 0;
    virtual double memory_bytes() const = 0;
};

std::unique_ptr<LatticeBase> make_lattice(const LatticeConfig& config,
                                          Precision precision = Precision::Double);

// Sets the number of OpenMP threads used by the sweeps (no-op without OpenMP). Throws
// ConfigError naming the value and the range unless 1 <= n <= max_num_threads().
void set_num_threads(int n);
int num_threads();
// The processors this process may run on (OpenMP's count; at least 1), and the most threads
// set_num_threads takes: 4 per hardware thread.
int hardware_threads();
int max_num_threads();

}  // namespace lbm
