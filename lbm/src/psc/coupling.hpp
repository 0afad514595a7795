// The coupling tables of the partially saturated cells (paper Eqs. 8-12) on a lattice: the
// coupled cells and their spheres' shares (built by build_coupled_cells, psc.hpp), the skipped
// interior cells, the per-block records that the sweep reads (solid sums) and writes (moments,
// moving-wall momenta), and what the force reduction needs. One owner for all of it; the sweep
// reads and writes the records through the offsets below.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "boundary/links.hpp"
#include "detail/memory.hpp"
#include "detail/simd.hpp"
#include "grid.hpp"
#include "lbm/config.hpp"
#include "lbm/psc.hpp"

namespace lbm {

template <class T>
struct Coupling {
    static constexpr int kLanes = simd::lanes<T>;

    long np = 0;  // spheres
    std::vector<CoupledCell> coupled;
    std::vector<Share> shares;
    CouplingWorkspace work;
    std::vector<int> slot;        // per cell: index into coupled, -1 if not coupled
    std::vector<long> interior_cells;   // skipped cells inside spheres
    std::vector<std::uint8_t> full;     // per cell: fully covered (scratch of interior_cells)
    bool wall_links = false;       // interior_cells is not empty: cells with interior links get wall records
    std::vector<double> forces, torques;
    std::vector<int> sphere_rank, rank_sphere;  // see rank_spheres
    std::vector<std::vector<double>> thread_sums;  // per thread, see Coupling::reduce_forces
    // One record per coupled cell (index = slot), in cell order like the sweep: the solid sums
    // (B, force scale, L, T, R in float, as the shares' velocities are; solid_sums) and what
    // the spheres' momentum needs of the last sweep (F/2 - j, rho; collide_coupled).
    static constexpr int kSolidFields = 12;
    static constexpr int kMomentFields = 4;
    std::vector<int> block_slot;  // per SIMD block of cells: its records' index, -1 if none
    // per block with records: its first coupled cell, its block, its force and wall entries
    // (solid_sums; kept from one update to the next, not to allocate them again)
    std::vector<long> block_cc, block_ids, block_shares, block_walls;
    std::vector<float, detail::LineAligned<float>> solid;
    std::vector<T, detail::LineAligned<T>> moments;
    // Per block holding a coupled cell with links from skipped interior cells: its wall record's index
    // (-1 if none); per such cell, in block layout like solid: the first sphere's u_s and the
    // moving-wall momentum dP_wall of its links from skipped interior cells.
    std::vector<int> wall_slot;
    std::vector<float, detail::LineAligned<float>> wall_us;
    std::vector<T> wall;
    // What the force reduction needs of one sphere of one updated coupled cell: where the
    // cell's moments are, the sphere's rank (rank_spheres), B_s, the cell centre relative to
    // the sphere r and u_s - (u_s x omega_s) / 2 (u_s at the cell centre; u_s without
    // link_velocity); and of the first sphere of a cell with a closed neighbour: its entry in
    // wall, the sphere's rank and r.
    struct ForceShare {
        int mom, rank;
        float Bs, r[3], v[3];
    };
    struct WallShare {
        int wall, rank;
        float r[3];
    };
    std::vector<ForceShare, detail::LineAligned<ForceShare>> force_shares;
    std::vector<WallShare> wall_shares;
    // The force reduction by z plane (psc/forces.hpp): each plane's entries (plane_shares[u] ..
    // plane_shares[u + 1] in force_shares, the same in wall_shares), the planes it sums
    // ([force_z0, force_z1), all by default), and per plane the spheres that gave a force in it
    // with the plane's six sums (force, torque) for each: the sphere's rank (rank_spheres)
    // partial_sphere[u][m], its sums partial[u][6 m ..].
    std::vector<long> plane_shares, plane_walls;
    int force_z0 = 0, force_z1 = -1;  // -1: the lattice's last plane
    std::vector<std::vector<int>> partial_sphere;
    std::vector<std::vector<double>> partial;
    std::vector<std::vector<int>> thread_marks;  // per thread, per sphere rank: the plane last summed
    std::vector<double> totals;                  // per rank: force and torque, summed over the planes
    CouplingStats stats;
    bool stream_moments = false;  // full blocks of moments are written with streaming stores

    // Offset of cell c's first field in a per-block record array of `fields` fields (solid,
    // moments; see solid_sums); its field q is kLanes further per q. c must be in a block that
    // holds a coupled cell.
    long record_offset(long c, int fields) const {
        return (long(block_slot[c / kLanes]) * fields) * kLanes + c % kLanes;
    }
    float* solid_record(long c) { return solid.data() + record_offset(c, kSolidFields); }
    // Offset of cell c's first field in wall and wall_us (3 fields, kLanes apart), for a
    // coupled cell with links from skipped interior cells (CellLinks::has_interior_links).
    long wall_offset(long c) const { return (long(wall_slot[c / kLanes]) * 3) * kLanes + c % kLanes; }

    // The records of the solid sums and the force reduction's entries for the spheres p of the
    // current table (psc/records.hpp); stream: the lattice writes with streaming stores.
    void solid_sums(const ParticleSet& p, const LatticeConfig& cfg, const Grid& g, const CellLinks& links, bool stream);
    // The spheres' order in the force reduction's sums (psc/forces.hpp).
    void rank_spheres(const ParticleSet& p, const std::array<bool, 3>& periodic, const Grid& g);
    // Each plane's entries in force_shares and wall_shares, after solid_sums (psc/forces.hpp).
    void plane_entries(const Grid& g, const CellLinks& links, bool dense);
    // Force and torque on each sphere from the moments of the last sweep (psc/forces.hpp).
    void reduce_forces(const Grid& g);
};

}  // namespace lbm

#include "psc/forces.hpp"
#include "psc/records.hpp"
