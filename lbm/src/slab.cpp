// The lattice in slabs of z planes over MPI ranks (lbm/slab.hpp).
#include "lbm/slab.hpp"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <utility>

#include "lbm/d3q19.hpp"
#include "lbm/errors.hpp"
#include "lbm/format.hpp"

namespace lbm {

namespace {

using L = D3Q19;

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// The directions that cross a z plane upwards (c_z = +1) and downwards (c_z = -1).
unsigned crossing(int cz) {
    unsigned m = 0;
    for (int i = 0; i < L::Q; ++i)
        if (L::c[i][2] == cz) m |= 1u << i;
    return m;
}
int bits(unsigned m) { return __builtin_popcount(m); }

// Every field of a configuration that must be the same on all ranks, named.
std::vector<std::pair<const char*, double>> fields(const LatticeConfig& c, Precision p) {
    return {{"shape[0]", c.shape[0]},
            {"shape[1]", c.shape[1]},
            {"shape[2]", c.shape[2]},
            {"tau", c.tau},
            {"collision", double(int(c.collision))},
            {"magic", c.magic},
            {"boundary[0]", double(int(c.boundary[0]))},
            {"boundary[1]", double(int(c.boundary[1]))},
            {"boundary[2]", double(int(c.boundary[2]))},
            {"rho_low", c.rho_low},
            {"rho_high", c.rho_high},
            {"body_force[0]", c.body_force[0]},
            {"body_force[1]", c.body_force[1]},
            {"body_force[2]", c.body_force[2]},
            {"rho_min", c.rho_min},
            {"rho_max", c.rho_max},
            {"weighting", double(int(c.weighting))},
            {"solid_radius", double(int(c.solid_radius))},
            {"overlap_weight_cap", c.overlap_weight_cap},
            {"relax_covered_cells", double(c.relax_covered_cells)},
            {"link_velocity", double(c.link_velocity)},
            {"skip_interior_cells", double(c.skip_interior_cells)},
            {"smagorinsky", c.smagorinsky},
            {"sweep.general_links_only", double(c.sweep.general_links_only)},
            {"sweep.streaming_stores", double(c.sweep.streaming_stores)},
            {"sweep.in_place", double(c.sweep.in_place)},
            {"precision", double(int(p))}};
}

}  // namespace

// Rank r's planes: it owns [z0, z1) and holds lo planes below them and hi above: the halo planes
// next to the owned ones and, where a z plane is not a whole number of SIMD blocks, padding
// planes (never read by the owned cells) so that every owned cell takes the same path through
// the sweep, and rounds the same way, as in one lattice of the whole shape:
//  - below, lo = z0 modulo the period of the blocks' phase: the owned cells at the same place in
//    their blocks;
//  - at least two planes on each side: a block then never holds both an owned cell and a cell of
//    the local lattice's z faces (which takes its links lane by lane, and its coupled collision
//    with them).
SlabLayout slab_layout(const LatticeConfig& cfg, Precision precision, int r, int ranks, bool bitwise) {
    const int nz = cfg.shape[2];
    const bool wrap = cfg.boundary[2] == Boundary::Periodic;
    SlabLayout s;
    s.z0 = int(long(r) * nz / ranks);
    s.z1 = int(long(r + 1) * nz / ranks);
    if (ranks == 1) return s;
    const long lanes = 64 / (precision == Precision::Float ? 4 : 8);
    const long plane = long(cfg.shape[0]) * cfg.shape[1];
    long g = lanes, b = plane % lanes;  // gcd(plane, lanes)
    while (b) {
        const long t = g % b;
        g = b;
        b = t;
    }
    const int period = bitwise ? int(lanes / g) : 1, side = period > 1 && !wrap ? 2 : 1;
    if (r > 0 || wrap) {
        s.lo = side;
        while ((s.lo - s.z0) % period != 0) ++s.lo;
    }
    s.hi = (r < ranks - 1 || wrap) ? side : 0;
    return s;
}

void SlabLattice::agree(const std::string& error, bool instability) const {
    int mine = error.empty() ? ranks_ : rank_, first = ranks_;
    MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm_);
    if (first == ranks_) return;
    int n = first == rank_ ? int(error.size()) : 0;
    MPI_Bcast(&n, 1, MPI_INT, first, comm_);
    std::string msg(static_cast<size_t>(n), '\0');
    if (first == rank_) msg = error;
    MPI_Bcast(msg.data(), n, MPI_CHAR, first, comm_);
    if (instability) throw InstabilityError(msg);
    throw ConfigError(msg);
}

SlabLattice::SlabLattice(const LatticeConfig& global, Precision precision, MPI_Comm comm, bool bitwise)
    : global_(global), precision_(precision), bitwise_(bitwise) {
    MPI_Comm_dup(comm, &comm_);
    MPI_Comm_rank(comm_, &rank_);
    MPI_Comm_size(comm_, &ranks_);
    const std::string who = "rank " + std::to_string(rank_) + " of " + std::to_string(ranks_) + ": ";
    std::string error;
    try {
        validate(global_);
    } catch (const std::exception& e) {
        error = who + e.what();
    }
    agree(error, false);
    // the same configuration on every rank: rank 0's fields, compared by each rank
    auto mine = fields(global_, precision_);
    mine.push_back({"bitwise", double(bitwise_)});
    std::vector<double> first(mine.size());
    for (size_t k = 0; k < mine.size(); ++k) first[k] = mine[k].second;
    MPI_Bcast(first.data(), int(first.size()), MPI_DOUBLE, 0, comm_);
    for (size_t k = 0; k < mine.size() && error.empty(); ++k)
        if (!(first[k] == mine[k].second))
            error = who + "the configuration differs from rank 0's: " + mine[k].first + " = " + fmt(mine[k].second) +
                    " here, " + fmt(first[k]) + " on rank 0; every rank must be given the same configuration";
    const int nz = global_.shape[2];
    if (error.empty() && global_.sweep.in_place)
        error = who + "sweep.in_place = true: a lattice split into slabs needs two population arrays (the halo "
                      "planes are exchanged in the canonical form); set in_place = false";
    if (error.empty() && ranks_ > 1 && global_.skip_interior_cells)
        error = who + "skip_interior_cells = true: not yet with the lattice split over ranks (a sphere's "
                      "interior depends on the lattice's faces); set it to false";
    if (error.empty() && nz < ranks_)
        error = who + "shape[2] = " + std::to_string(nz) + " z planes over " + std::to_string(ranks_) +
                " ranks: each rank must own at least one plane (the halo's thickness), so at most " + std::to_string(nz) +
                " ranks for this lattice";
    // the state's parts (a rank's planes, padding included) are counted in int (MPI)
    double part = 0.0;
    if (error.empty())
        for (int r = 0; r < ranks_; ++r) {
            const SlabLayout sl = slab_layout(global_, precision_, r, ranks_, bitwise_);
            part = std::max(part, double(L::Q) * global_.shape[0] * global_.shape[1] * (sl.z1 - sl.z0 + sl.lo + sl.hi));
        }
    if (error.empty() && part > double(INT_MAX))
        error = who + "a slab of " + fmt(part) + " state values is more than the " + std::to_string(INT_MAX) +
                " one MPI message of state() and set_state() can hold: use more ranks";
    agree(error, false);

    const SlabLayout me = slab_layout(global_, precision_, rank_, ranks_, bitwise_);
    z0_ = me.z0;
    z1_ = me.z1;
    lo_ = me.lo;
    hi_ = me.hi;
    below_ = lo_ ? (rank_ + ranks_ - 1) % ranks_ : MPI_PROC_NULL;
    above_ = hi_ ? (rank_ + 1) % ranks_ : MPI_PROC_NULL;
    LatticeConfig cfg = global_;
    cfg.shape[2] = (z1_ - z0_) + lo_ + hi_;
    try {
        local_ = make_lattice(cfg, precision_);
    } catch (const std::exception& e) {
        error = who + e.what();
    }
    agree(error, false);
    // the spheres in the whole lattice's coordinates, and the forces of the owned planes only
    if (global_.boundary[2] != Boundary::Periodic) local_->set_sphere_z_origin(z0_ - lo_);
    local_->set_force_planes(lo_, lo_ + (z1_ - z0_));
    const long plane = long(global_.shape[0]) * global_.shape[1];
    const size_t bytes = size_t(plane) * size_t(bits(halo_directions(1))) * size_t(local_->value_bytes());
    send_up_.resize(bytes);
    send_down_.resize(bytes);
    recv_up_.resize(bytes);
    recv_down_.resize(bytes);
    timing_.bytes_per_step = double((above_ != MPI_PROC_NULL) + (below_ != MPI_PROC_NULL)) * double(bytes);
}

SlabLattice::~SlabLattice() {
    if (comm_ != MPI_COMM_NULL) MPI_Comm_free(&comm_);
}

int SlabLattice::global_plane(int l) const {
    const int nz = global_.shape[2];
    return ((z0_ - lo_ + l) % nz + nz) % nz;
}

// The directions a halo plane must hold: those that cross into the owned planes, or all of
// them where x or y has pressure faces (their rule reads every population of the boundary cell
// upstream of a link, which lies in the halo plane for links that cross the slab plane).
unsigned SlabLattice::halo_directions(int cz) const {
    const bool faces = global_.boundary[0] == Boundary::Pressure || global_.boundary[1] == Boundary::Pressure;
    return faces ? (1u << L::Q) - 1u : crossing(cz);
}

void SlabLattice::exchange() {
    if (ranks_ == 1) return;
    const int own = z1_ - z0_, top = lo_ + own - 1, bottom = lo_;
    const unsigned up = halo_directions(1), down = halo_directions(-1);
    if (above_ != MPI_PROC_NULL) local_->copy_planes(top, 1, up, send_up_.data());
    if (below_ != MPI_PROC_NULL) local_->copy_planes(bottom, 1, down, send_down_.data());
    const int n = int(send_up_.size());
    // upwards: my top plane into the halo below the rank above; downwards the other way
    MPI_Sendrecv(send_up_.data(), n, MPI_BYTE, above_, 1, recv_down_.data(), n, MPI_BYTE, below_, 1, comm_,
                 MPI_STATUS_IGNORE);
    MPI_Sendrecv(send_down_.data(), n, MPI_BYTE, below_, 2, recv_up_.data(), n, MPI_BYTE, above_, 2, comm_,
                 MPI_STATUS_IGNORE);
    if (below_ != MPI_PROC_NULL) local_->paste_planes(lo_ - 1, 1, up, recv_down_.data());
    if (above_ != MPI_PROC_NULL) local_->paste_planes(lo_ + own, 1, down, recv_up_.data());
    timing_.bytes_sent += timing_.bytes_per_step;
}

void SlabLattice::step(int n) {
    if (n < 0) throw ConfigError("step count n = " + std::to_string(n) + " must be >= 0");
    for (int s = 0; s < n; ++s) {
        const double t0 = now();
        std::string error;
        try {
            local_->step(1);
        } catch (const std::exception& e) {
            error = "rank " + std::to_string(rank_) + " of " + std::to_string(ranks_) + " (global z planes " +
                    std::to_string(z0_) + ".." + std::to_string(z1_ - 1) + "; its cells' z is the global z " +
                    (z0_ - lo_ >= 0 ? "- " : "+ ") + std::to_string(std::abs(z0_ - lo_)) + "): " + e.what();
        }
        const double t1 = now();
        agree(error, true);
        exchange();
        if (spheres_ > 0) reduce_forces();
        timing_.sweep_seconds += t1 - t0;
        timing_.exchange_seconds += now() - t1;
        ++timing_.steps;
    }
}

void SlabLattice::set_particles(const ParticleSet& given) {
    std::string error;
    long n = rank_ == 0 ? given.size() : 0;
    if (rank_ == 0 && (given.pos.size() != size_t(3 * n) || given.vel.size() != size_t(3 * n) ||
                       given.omega.size() != size_t(3 * n)))
        error = "set_particles: pos, vel and omega must have 3 values per radius (" + std::to_string(n) + " radii)";
    if (error.empty() && ranks_ > 1 && n > 0 && global_.boundary[2] == Boundary::Periodic)
        error = "set_particles: spheres in a lattice split over " + std::to_string(ranks_) +
                " ranks need a z axis that does not wrap around (boundary[2] is periodic)";
    agree(error, false);
    MPI_Bcast(&n, 1, MPI_LONG, 0, comm_);
    ParticleSet p;
    if (rank_ == 0) p = given;
    p.radius.resize(size_t(n));
    p.pos.resize(size_t(3 * n));
    p.vel.resize(size_t(3 * n));
    p.omega.resize(size_t(3 * n));
    MPI_Bcast(p.radius.data(), int(n), MPI_DOUBLE, 0, comm_);
    for (std::vector<double>* v : {&p.pos, &p.vel, &p.omega}) MPI_Bcast(v->data(), int(3 * n), MPI_DOUBLE, 0, comm_);
    try {
        local_->set_particles(p);
    } catch (const std::exception& e) {
        error = e.what();
    }
    agree(error, false);
    spheres_ = n;
    forces_.assign(rank_ == 0 ? size_t(3 * n) : 0, 0.0);
    torques_ = forces_;
}

void SlabLattice::reduce_forces() {
    std::vector<int> count, sphere;
    std::vector<double> values;
    local_->force_partials(count, sphere, values);
    // every rank's owned planes, in rank order: the planes in order
    const int mine[2] = {int(sphere.size()), int(values.size())};
    std::vector<int> sizes(rank_ == 0 ? size_t(2 * ranks_) : 0);
    MPI_Gather(mine, 2, MPI_INT, sizes.data(), 2, MPI_INT, 0, comm_);
    const size_t nr = static_cast<size_t>(ranks_);
    std::vector<int> n_s(nr), at_s(nr), n_v(nr), at_v(nr);
    if (rank_ == 0)
        for (int r = 0; r < ranks_; ++r) {
            n_s[size_t(r)] = sizes[size_t(2 * r)];
            n_v[size_t(r)] = sizes[size_t(2 * r + 1)];
            at_s[size_t(r)] = r ? at_s[size_t(r) - 1] + n_s[size_t(r) - 1] : 0;
            at_v[size_t(r)] = r ? at_v[size_t(r) - 1] + n_v[size_t(r) - 1] : 0;
        }
    std::vector<int> all_s(rank_ == 0 ? size_t(at_s.back() + n_s.back()) : 0);
    std::vector<double> all_v(rank_ == 0 ? size_t(at_v.back() + n_v.back()) : 0);
    MPI_Gatherv(sphere.data(), mine[0], MPI_INT, all_s.data(), n_s.data(), at_s.data(), MPI_INT, 0, comm_);
    MPI_Gatherv(values.data(), mine[1], MPI_DOUBLE, all_v.data(), n_v.data(), at_v.data(), MPI_DOUBLE, 0, comm_);
    if (rank_ != 0) return;
    std::vector<double> totals(size_t(6 * spheres_), 0.0);
    for (size_t m = 0; m < all_s.size(); ++m)
        for (int i = 0; i < 6; ++i) totals[6 * size_t(all_s[m]) + size_t(i)] += all_v[6 * m + size_t(i)];
    for (long q = 0; q < spheres_; ++q)
        for (int i = 0; i < 3; ++i) {
            forces_[size_t(3 * q + i)] = totals[size_t(6 * q + i)];
            torques_[size_t(3 * q + i)] = totals[size_t(6 * q + 3 + i)];
        }
}

void SlabLattice::set_solid(const std::vector<std::uint8_t>& mask) {
    const long plane = long(global_.shape[0]) * global_.shape[1], n = plane * global_.shape[2];
    std::string error;
    if (static_cast<long>(mask.size()) != n)
        error = "set_solid: mask has " + std::to_string(mask.size()) + " values; expected one per cell (" +
                std::to_string(n) + ")";
    agree(error, false);
    const int nl = local_->config().shape[2];
    std::vector<std::uint8_t> m(static_cast<size_t>(plane) * nl);
    for (int l = 0; l < nl; ++l)
        std::copy_n(mask.begin() + long(global_plane(l)) * plane, plane, m.begin() + long(l) * plane);
    try {
        local_->set_solid(m);
    } catch (const std::exception& e) {
        error = e.what();
    }
    agree(error, false);
}

void SlabLattice::initialize(const std::vector<double>& rho, const std::vector<double>& u) {
    const long plane = long(global_.shape[0]) * global_.shape[1], n = plane * global_.shape[2];
    std::string error;
    if (!rho.empty() && static_cast<long>(rho.size()) != n)
        error = "initialize: rho has " + std::to_string(rho.size()) + " values; expected " + std::to_string(n) +
                " (one per cell) or none";
    if (!u.empty() && static_cast<long>(u.size()) != 3 * n)
        error = "initialize: u has " + std::to_string(u.size()) + " values; expected " + std::to_string(3 * n) +
                " (three per cell) or none";
    agree(error, false);
    const int nl = local_->config().shape[2];
    std::vector<double> r, v;
    if (!rho.empty()) r.resize(static_cast<size_t>(plane) * nl);
    if (!u.empty()) v.resize(static_cast<size_t>(3 * plane) * nl);
    for (int l = 0; l < nl; ++l) {
        const long g = long(global_plane(l)) * plane;
        if (!rho.empty()) std::copy_n(rho.begin() + g, plane, r.begin() + long(l) * plane);
        if (!u.empty()) std::copy_n(u.begin() + 3 * g, 3 * plane, v.begin() + 3 * long(l) * plane);
    }
    try {
        local_->initialize(r, v);
    } catch (const std::exception& e) {
        error = e.what();
    }
    agree(error, false);
}

std::vector<double> SlabLattice::state() const {
    const long plane = long(global_.shape[0]) * global_.shape[1], n = plane * global_.shape[2];
    const long nl = local_->cells(), own = plane * (z1_ - z0_);
    const std::vector<double> s = local_->state();
    std::vector<double> mine(static_cast<size_t>(L::Q * own));
    for (int i = 0; i < L::Q; ++i)
        std::copy_n(s.begin() + i * nl + lo_ * plane, own, mine.begin() + i * own);
    // rank r's part: its planes, direction by direction (counts in doubles)
    std::vector<int> counts(static_cast<size_t>(ranks_)), starts(counts.size());
    for (int r = 0; r < ranks_; ++r) {
        const SlabLayout sl = slab_layout(global_, precision_, r, ranks_, bitwise_);
        counts[size_t(r)] = int(L::Q * plane * (sl.z1 - sl.z0));
        starts[size_t(r)] = r ? starts[size_t(r) - 1] + counts[size_t(r) - 1] : 0;
    }
    std::vector<double> all(rank_ == 0 ? static_cast<size_t>(L::Q * n) : 0);
    MPI_Gatherv(mine.data(), int(mine.size()), MPI_DOUBLE, all.data(), counts.data(), starts.data(), MPI_DOUBLE, 0,
                comm_);
    if (rank_ != 0) return {};
    std::vector<double> out(static_cast<size_t>(L::Q * n));
    for (int r = 0; r < ranks_; ++r) {
        const SlabLayout sl = slab_layout(global_, precision_, r, ranks_, bitwise_);
        const long cells = plane * (sl.z1 - sl.z0);
        for (int i = 0; i < L::Q; ++i)
            std::copy_n(all.begin() + starts[size_t(r)] + i * cells, cells, out.begin() + i * n + sl.z0 * plane);
    }
    return out;
}

void SlabLattice::set_state(const std::vector<double>& s) {
    const long plane = long(global_.shape[0]) * global_.shape[1], n = plane * global_.shape[2];
    std::string error;
    if (rank_ == 0 && static_cast<long>(s.size()) != L::Q * n)
        error = "set_state: state has " + std::to_string(s.size()) + " values; expected 19 per cell (" +
                std::to_string(L::Q * n) + ")";
    agree(error, false);
    // each rank gets its local planes (halo planes included), direction by direction
    const int nz = global_.shape[2];
    std::vector<int> counts(static_cast<size_t>(ranks_)), starts(counts.size());
    std::vector<int> first(counts.size()), local_planes(counts.size());
    for (int r = 0; r < ranks_; ++r) {
        const SlabLayout sl = slab_layout(global_, precision_, r, ranks_, bitwise_);
        first[size_t(r)] = sl.z0 - sl.lo;
        local_planes[size_t(r)] = sl.z1 - sl.z0 + sl.lo + sl.hi;
        counts[size_t(r)] = int(L::Q * plane * local_planes[size_t(r)]);
        starts[size_t(r)] = r ? starts[size_t(r) - 1] + counts[size_t(r) - 1] : 0;
    }
    std::vector<double> all;
    if (rank_ == 0) {
        all.resize(static_cast<size_t>(starts.back() + counts.back()));
        for (int r = 0; r < ranks_; ++r) {
            const long cells = plane * local_planes[size_t(r)];
            for (int i = 0; i < L::Q; ++i)
                for (int l = 0; l < local_planes[size_t(r)]; ++l) {
                    const long g = ((first[size_t(r)] + l) % nz + nz) % nz;
                    std::copy_n(s.begin() + i * n + g * plane, plane,
                                all.begin() + starts[size_t(r)] + i * cells + l * plane);
                }
        }
    }
    std::vector<double> mine(static_cast<size_t>(counts[size_t(rank_)]));
    MPI_Scatterv(all.data(), counts.data(), starts.data(), MPI_DOUBLE, mine.data(), int(mine.size()), MPI_DOUBLE, 0,
                 comm_);
    try {
        local_->set_state(mine);
    } catch (const std::exception& e) {
        error = "rank " + std::to_string(rank_) + ": " + e.what();
    }
    agree(error, false);
}

Diagnostics SlabLattice::diagnostics() const {
    const Diagnostics d = local_->diagnostics_of_planes(lo_, lo_ + (z1_ - z0_));
    double sums[4] = {d.mass, d.momentum[0], d.momentum[1], d.momentum[2]}, total[4];
    MPI_Allreduce(sums, total, 4, MPI_DOUBLE, MPI_SUM, comm_);
    double vmax = d.max_speed, gmax = 0.0;
    MPI_Allreduce(&vmax, &gmax, 1, MPI_DOUBLE, MPI_MAX, comm_);
    long fluid = d.fluid_cells, gfluid = 0;
    MPI_Allreduce(&fluid, &gfluid, 1, MPI_LONG, MPI_SUM, comm_);
    Diagnostics out;
    out.mass = total[0];
    out.momentum = {total[1], total[2], total[3]};
    out.max_speed = gmax;
    out.max_mach = gmax / std::sqrt(L::cs2);
    out.fluid_cells = gfluid;
    return out;
}

}  // namespace lbm
