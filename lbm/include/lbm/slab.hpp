// A lattice split into slabs of whole z planes over the ranks of an MPI communicator (built with
// -DYADELBM_MPI=ON). Each rank holds its planes in a lattice of its own, with one halo plane on
// each side that has a neighbouring rank (both sides where z wraps around), and, where a z plane
// is not a whole number of SIMD blocks, padding planes that keep every owned cell on the path
// through the sweep it takes in one lattice (slab_layout). After every step
// the halo planes receive the five populations that cross into the rank's planes (those with
// c_z = +1 from the rank below, c_z = -1 from the rank above; all 19 where x or y has pressure
// faces, whose rule reads the whole boundary cell upstream of a link), so that every owned cell pulls
// the same values as in the undivided lattice: the owned planes' state is bit for bit that of
// one lattice of the whole shape (tests/test_slab.cpp). A halo plane is updated by the rank's
// own sweep like any other plane (the wall, pressure or periodic rule of the lattice's z faces
// falls on it where it lies at a face) and then overwritten; nothing of it is read except the
// directions the exchange gives it.
//
// Every call is collective (all ranks, the same arguments where a global field is given).
// An error on any rank is raised on every rank, with that rank's message: a configuration that
// differs between ranks, a slab thinner than the halo or in-place streaming is refused when the
// slab lattice is made, and an instability in any slab stops the step on all ranks.
// Spheres: every rank is given all of them and builds the coupled cells of its own planes; the
// per-plane force sums are added on rank 0 in plane order (set_particles, particle_forces).
#pragma once

#include <mpi.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "lbm/config.hpp"
#include "lbm/lattice.hpp"
#include "lbm/psc.hpp"

namespace lbm {

// Per rank: the time in the local sweep and in the halo exchange (with the ranks' agreement on
// the step's outcome), and what the exchange sent.
struct SlabTiming {
    long steps = 0;
    double sweep_seconds = 0.0;
    double exchange_seconds = 0.0;
    double bytes_sent = 0.0;    // halo bytes this rank sent, all steps
    double bytes_per_step = 0.0;  // halo bytes this rank sends per step
};

// Rank r's planes of a lattice split over `ranks`: it owns the global z planes [z0, z1) and
// its lattice holds lo planes below them (the halo plane, next to the owned ones, and padding
// planes that keep the SIMD blocks' phase) and hi above (the halo plane).
struct SlabLayout {
    int z0 = 0, z1 = 0, lo = 0, hi = 0;
};
SlabLayout slab_layout(const LatticeConfig& cfg, Precision precision, int r, int ranks, bool bitwise = true);

class SlabLattice {
public:
    // Splits `global` over the ranks of comm (duplicated): rank r owns the z planes
    // [r nz / P, (r + 1) nz / P). Throws ConfigError on every rank if the configuration or the
    // precision differs between ranks, if a rank would own no plane (nz < P), or with in_place.
    // bitwise = false: one halo plane on each side and no padding planes, so that a slab sweeps
    // at most two planes it does not own; where a z plane is not a whole number of SIMD blocks
    // the results then agree with one lattice's to round-off only.
    SlabLattice(const LatticeConfig& global, Precision precision, MPI_Comm comm, bool bitwise = true);
    ~SlabLattice();
    SlabLattice(const SlabLattice&) = delete;
    SlabLattice& operator=(const SlabLattice&) = delete;

    int rank() const { return rank_; }
    int ranks() const { return ranks_; }
    int z_begin() const { return z0_; }  // the global planes this rank owns: [z_begin, z_end)
    int z_end() const { return z1_; }
    int planes_below() const { return lo_; }  // local planes below and above the owned ones
    int planes_above() const { return hi_; }
    const LatticeConfig& config() const { return global_; }
    LatticeBase& local() { return *local_; }
    const LatticeBase& local() const { return *local_; }

    // Global fields, the same on every rank: the solid mask (one byte per cell of the whole
    // shape) and the initial density and velocity (as LatticeBase::initialize).
    void set_solid(const std::vector<std::uint8_t>& mask);
    void initialize(const std::vector<double>& rho, const std::vector<double>& u);

    // Spheres in lattice units and the whole lattice's coordinates (as LatticeBase::set_particles),
    // given on rank 0 (the others' argument is not read): broadcast, and each rank builds the
    // coupled cells of its own planes (a sphere may span any number of slabs). Split over two or
    // more ranks, the z axis must not wrap around and interior cells are not skipped.
    void set_particles(const ParticleSet& p);
    // The force and torque on each sphere from the last step (3 values per sphere) on rank 0, empty
    // on the others: each plane's sums added in plane order, as one lattice of the whole shape adds
    // them, so that they are bit for bit the same.
    const std::vector<double>& particle_forces() const { return forces_; }
    const std::vector<double>& particle_torques() const { return torques_; }

    // n steps, each followed by the halo exchange. Throws InstabilityError on every rank,
    // naming the rank, if a density leaves the range in any slab; the failing slab keeps its
    // last good state and the others have taken the step, so go on from a saved state().
    void step(int n = 1);
    long steps_done() const { return local_->steps_done(); }

    // The whole lattice's state (as LatticeBase::state, index i * cells + cell) gathered on
    // rank 0 (empty on the others); set_state takes it on rank 0 (the others' argument is not
    // read), whatever the number of ranks that wrote it.
    std::vector<double> state() const;
    void set_state(const std::vector<double>& s);

    // The whole lattice's diagnostics on every rank (sums over the ranks: round-off apart from
    // one lattice's).
    Diagnostics diagnostics() const;
    SlabTiming timing() const { return timing_; }

private:
    // the local planes [first, first + count) as global planes: global plane of local plane l
    int global_plane(int l) const;
    unsigned halo_directions(int cz) const;
    void exchange();
    void reduce_forces();
    // throws on every rank, with the message of the lowest rank whose message is not empty
    void agree(const std::string& error, bool instability) const;

    LatticeConfig global_;
    Precision precision_;
    bool bitwise_ = true;
    MPI_Comm comm_ = MPI_COMM_NULL;
    int rank_ = 0, ranks_ = 1;
    int z0_ = 0, z1_ = 0, lo_ = 0, hi_ = 0;
    int below_ = -1, above_ = -1;  // neighbouring ranks (MPI_PROC_NULL where none)
    std::unique_ptr<LatticeBase> local_;
    std::vector<unsigned char> send_up_, send_down_, recv_up_, recv_down_;
    SlabTiming timing_;
    long spheres_ = 0;
    std::vector<double> forces_, torques_;
};

}  // namespace lbm
