// The D3Q19 lattice (see lattice.hpp for the scheme and its boundary rules): the object that
// owns the pieces (configuration, grid, populations, cell links, coupling tables) and steps
// them. The pieces and what they own:
//   storage.hpp           the populations (layout, equilibrium state of a cell, moments)
//   boundary/links.*      cell kinds and bounced-back link masks (classification)
//   boundary/rules.hpp    the general link rules, pressure faces
//   kernels/*.hpp         equilibrium, fluid collision, partially saturated collision
//   psc/*.hpp             coupling tables, records of the solid sums, force reduction, interior cells
//   sweep.hpp             one step over SIMD blocks
//   detail/*.hpp          SIMD platform layer, aligned memory and cache size, threads
#include "lbm/lattice.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <cmath>
#include <iterator>
#include <new>
#include <sstream>
#include <thread>

#include "boundary/links.hpp"
#include "detail/memory.hpp"
#include "detail/simd.hpp"
#include "grid.hpp"
#include "lbm/errors.hpp"
#include "lbm/format.hpp"
#include "lbm/psc.hpp"
#include "lbm/vtk.hpp"
#include "psc/coupling.hpp"
#include "psc/geometry.hpp"
#include "storage.hpp"
#include "sweep.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace lbm {

namespace {

using L = D3Q19;
constexpr int Q = L::Q;

template <class T>
class LatticeImpl final : public LatticeBase {
    static constexpr int kLanes = simd::lanes<T>;

public:
    explicit LatticeImpl(const LatticeConfig& cfg) : cfg_(cfg) {
        validate(cfg_);
        g_ = Grid(cfg_.shape);
        // The two population arrays, the cell flags and the link masks, checked against the
        // memory the system has before any of them is allocated: filling the first array of
        // a lattice that fits only once would otherwise leave the second to the out-of-memory
        // killer.
        const double arrays = cfg_.sweep.in_place ? 1.0 : 2.0;
        const double need = arrays * Q * double(Populations<T>::padded_stride(g_.n)) * sizeof(T) +
                            double(g_.n) + 2.0 * sizeof(std::uint32_t) * double(g_.n + kLanes);
        const double avail = detail::available_memory_bytes();
        if (avail >= 0.0 && need > avail)
            throw ConfigError(lattice_memory_message(need) + "; this machine has " +
                              detail::bytes_text(avail) + " available (" +
                              detail::available_memory_source() + "): " + memory_remedy());
        try {
            pop_.allocate(g_.n, cfg_.sweep.streaming_stores, cfg_.sweep.in_place);
            lk_.flags.assign(static_cast<size_t>(g_.n), 0);
            // wall faces bounce their links back by the link masks (classify_cell)
            for (int k = 0; k < 3; ++k)
                if (cfg_.boundary[k] == Boundary::Wall) lk_.link_masks(g_.n, kLanes);
        } catch (const std::bad_alloc&) {
            throw ConfigError(lattice_memory_message(need) + ", more than this machine could allocate (" +
                              (avail >= 0.0 ? detail::bytes_text(avail) + " available, " +
                                                  detail::available_memory_source()
                                            : std::string(detail::available_memory_source()) +
                                                  " could not be read") +
                              "): " + memory_remedy());
        }
        update_rates();
        lk_.classify(g_, cfg_);
        initialize({}, {});
    }

    const LatticeConfig& config() const override { return cfg_; }
    Precision precision() const override {
        return sizeof(T) == sizeof(double) ? Precision::Double : Precision::Float;
    }

    void set_solid(const std::vector<std::uint8_t>& mask) override {
        if (static_cast<long>(mask.size()) != g_.n)
            throw ConfigError("solid mask has " + std::to_string(mask.size()) +
                              " entries; the lattice has " + std::to_string(g_.n) + " cells");
        if (!cp_.coupled.empty() || !cp_.interior_cells.empty())
            throw ConfigError("set_solid: the solid mask must be set before particles are added "
                              "(call set_particles with no particles first)");
        canonical();
        std::vector<long> opened;  // solid cells that become fluid
        for (long c = 0; c < g_.n; ++c) {
            if ((lk_.flags[c] & kSolid) && !mask[c]) opened.push_back(c);
            lk_.flags[c] = mask[c] ? kSolid : 0;
        }
        if (std::any_of(mask.begin(), mask.end(), [](std::uint8_t m) { return m != 0; })) lk_.link_masks(g_.n, kLanes);
        lk_.classify(g_, cfg_);
        sync_closed();
        for (long c : opened) {
            double m[4];
            pop_.stored_moments(c, cfg_.body_force, m);
            const double u[3] = {0.0, 0.0, 0.0};
            pop_.set_equilibrium(c, 1.0 + m[0], u);
        }
    }
    std::vector<std::uint8_t> solid() const override {
        std::vector<std::uint8_t> m(static_cast<size_t>(g_.n));
        for (long c = 0; c < g_.n; ++c) m[c] = (lk_.flags[c] & kSolid) ? 1 : 0;
        return m;
    }
    void set_body_force(const std::array<double, 3>& force) override {
        LatticeConfig c = cfg_;
        c.body_force = force;
        validate(c);
        cfg_ = c;
    }
    void set_pressure(double rho_low, double rho_high) override {
        LatticeConfig c = cfg_;
        c.rho_low = rho_low;
        c.rho_high = rho_high;
        validate(c);
        cfg_ = c;
    }

    void initialize(const std::vector<double>& rho, const std::vector<double>& u) override {
        if (!rho.empty() && static_cast<long>(rho.size()) != g_.n)
            throw ConfigError("initial density has " + std::to_string(rho.size()) +
                              " values; expected one per cell (" + std::to_string(g_.n) + ")");
        if (!u.empty() && static_cast<long>(u.size()) != 3 * g_.n)
            throw ConfigError("initial velocity has " + std::to_string(u.size()) +
                              " values; expected three per cell (" + std::to_string(3 * g_.n) + ")");
        // Validate everything before writing anything, so a refused call changes nothing.
        for (long c = 0; c < g_.n; ++c) {
            const double r = rho.empty() ? 1.0 : rho[c];
            const double vx = u.empty() ? 0.0 : u[3 * c];
            const double vy = u.empty() ? 0.0 : u[3 * c + 1];
            const double vz = u.empty() ? 0.0 : u[3 * c + 2];
            if (!std::isfinite(r) || r <= cfg_.rho_min || r >= cfg_.rho_max ||
                !std::isfinite(vx) || !std::isfinite(vy) || !std::isfinite(vz))
                throw ConfigError("initial state at cell " + g_.cell_name(c) + ": rho = " + fmt(r) +
                                  ", u = (" + fmt(vx) + ", " + fmt(vy) + ", " + fmt(vz) +
                                  "); rho must be finite in (" + fmt(cfg_.rho_min) + ", " +
                                  fmt(cfg_.rho_max) + ") and u finite");
        }
        pop_.shifted = false;  // every cell is set below, in the canonical form
        for (long c = 0; c < g_.n; ++c) {
            const double r = rho.empty() ? 1.0 : rho[c];
            const double vx = u.empty() ? 0.0 : u[3 * c];
            const double vy = u.empty() ? 0.0 : u[3 * c + 1];
            const double vz = u.empty() ? 0.0 : u[3 * c + 2];
            const double uc[3] = {vx, vy, vz};
            pop_.set_equilibrium(c, r, uc);
        }
        sync_closed();
        steps_ = 0;
    }

    // A closed cell is not updated; all it keeps is its density, for when it opens again (see
    // set_particles), as the state f~_0 = rho - 1, f~_i = 0 for i > 0, in both population
    // arrays: the sweep can then write a SIMD block with closed lanes whole (keep_closed)
    // or leave the cell alone. These put a closed cell's state in that form (its density
    // unchanged; a second call changes nothing): all closed cells, after the state is set,
    // and the cells that have just closed.
    void sync_closed() {
#pragma omp parallel for schedule(static)
        for (long c = 0; c < g_.n; ++c)
            if (lk_.flags[c] & kClosed) pop_.sync_cell(c);
    }

    void step(int n) override {
        if (n < 0) throw ConfigError("step count n = " + std::to_string(n) + " must be >= 0");
        const bool forced =
            cfg_.body_force[0] != 0.0 || cfg_.body_force[1] != 0.0 || cfg_.body_force[2] != 0.0;
        Sweep<T> sweep(cfg_, g_, pop_, lk_, cp_, om_p_, om_m_, &faces_);
        const bool les = cfg_.smagorinsky > 0.0;
        for (int s = 0; s < n; ++s) {
            long bad;
            if (pop_.in_place) {
                const bool push = !pop_.shifted;
                face_inflow();
                bad = push ? (forced ? (les ? sweep.template run<true, true, Pass::Push>()
                                            : sweep.template run<true, false, Pass::Push>())
                                     : (les ? sweep.template run<false, true, Pass::Push>()
                                            : sweep.template run<false, false, Pass::Push>()))
                           : (forced ? (les ? sweep.template run<true, true, Pass::Local>()
                                            : sweep.template run<true, false, Pass::Local>())
                                     : (les ? sweep.template run<false, true, Pass::Local>()
                                            : sweep.template run<false, false, Pass::Local>()));
                pop_.shifted = push;
            } else {
                bad = forced ? (les ? sweep.template run<true, true>() : sweep.template run<true, false>())
                             : (les ? sweep.template run<false, true>() : sweep.template run<false, false>());
            }
            if (bad) {
                if (pop_.in_place) ++steps_;  // the failing step's state is the lattice's now
                report_instability(first_bad_cell(), bad);
            }
            if (!pop_.in_place) pop_.a.swap(pop_.b);
            ++steps_;
            if (!cp_.coupled.empty()) cp_.reduce_forces(g_);
        }
    }
    long steps_done() const override { return steps_; }

    // Moments of the state after the last step: the stored post-collision populations have the
    // density and momentum of the cell's last collision input, rho = 1 + sum f~*, and
    // rho u = sum c f~* - F/2 (Guo forcing adds F to the momentum in the collision). A skipped
    // interior cell has the density it keeps (f~_0 = rho - 1) and its sphere's velocity; a
    // flagged solid cell rho = 1 and u = 0.
    void macroscopic(std::vector<double>& rho, std::vector<double>& u) const override {
        rho.assign(static_cast<size_t>(g_.n), 1.0);
        u.assign(static_cast<size_t>(3 * g_.n), 0.0);
#pragma omp parallel for schedule(static)
        for (long c = 0; c < g_.n; ++c) {
            if (lk_.flags[c] & kSolid) continue;
            if (lk_.flags[c] & kInterior) {
                rho[c] = 1.0 + pop_.closed_drho(c);
                if (cp_.slot[c] >= 0)
                    for (int k = 0; k < 3; ++k) u[3 * c + k] = cp_.shares[cp_.coupled[cp_.slot[c]].first].us[k];
                continue;
            }
            double m[4];
            post_moments(c, m);
            rho[c] = 1.0 + m[0];
            for (int k = 0; k < 3; ++k) u[3 * c + k] = m[1 + k];
        }
    }

    Diagnostics diagnostics() const override { return diagnostics_of_planes(0, g_.nz); }
    Diagnostics diagnostics_of_planes(int z0, int z1) const override {
        if (z0 < 0 || z1 > g_.nz || z0 > z1)
            throw ConfigError("diagnostics_of_planes: planes [" + std::to_string(z0) + ", " + std::to_string(z1) +
                              ") are not within the lattice's 0.." + std::to_string(g_.nz) + " planes");
        Diagnostics d;
        double dmass = 0, px = 0, py = 0, pz = 0, umax2 = 0;
        long fluid = 0, kept = 0;
        const long plane = long(g_.nx) * g_.ny, c0 = z0 * plane, c1 = z1 * plane;
#pragma omp parallel for schedule(static) reduction(+ : dmass, px, py, pz, fluid, kept) \
    reduction(max : umax2)
        for (long c = c0; c < c1; ++c) {
            if (lk_.flags[c] & kSolid) continue;
            if (lk_.flags[c] & kInterior) {  // the mass a skipped interior cell keeps
                dmass += pop_.closed_drho(c);
                ++kept;
                continue;
            }
            double m[4];
            post_moments(c, m);
            const double rho = 1.0 + m[0];
            dmass += m[0];
            px += rho * m[1];
            py += rho * m[2];
            pz += rho * m[3];
            umax2 = std::max(umax2, m[1] * m[1] + m[2] * m[2] + m[3] * m[3]);
            ++fluid;
        }
        d.mass = double(fluid + kept) + dmass;
        d.momentum = {px, py, pz};
        d.max_speed = std::sqrt(umax2);
        d.max_mach = d.max_speed / std::sqrt(L::cs2);
        d.fluid_cells = fluid;
        return d;
    }

    // (plane_range: the checks of copy_planes and paste_planes)
    long plane_range(const char* what, int z0, int count, unsigned dir_mask) const {
        if (pop_.in_place)
            throw ConfigError(std::string(what) + ": the lattice streams in place (in_place), whose stored form "
                              "alternates from step to step; slabs need two population arrays");
        if (z0 < 0 || count < 0 || z0 + count > g_.nz)
            throw ConfigError(std::string(what) + ": planes [" + std::to_string(z0) + ", " + std::to_string(z0 + count) +
                              ") are not within the lattice's 0.." + std::to_string(g_.nz) + " planes");
        if (dir_mask >> Q)
            throw ConfigError(std::string(what) + ": dir_mask = " + std::to_string(dir_mask) + " has bits beyond the " +
                              std::to_string(Q) + " directions");
        return long(g_.nx) * g_.ny;
    }
    void copy_planes(int z0, int count, unsigned dir_mask, void* out) const override {
        const long plane = plane_range("copy_planes", z0, count, dir_mask), n = plane * count;
        T* dst = static_cast<T*>(out);
        for (int i = 0; i < Q; ++i)
            if ((dir_mask >> i) & 1u) {
                const T* src = pop_.a.data() + pop_.at(i, z0 * plane);
                std::copy(src, src + n, dst);
                dst += n;
            }
    }
    void paste_planes(int z0, int count, unsigned dir_mask, const void* in) override {
        const long plane = plane_range("paste_planes", z0, count, dir_mask), n = plane * count;
        const T* src = static_cast<const T*>(in);
        for (int i = 0; i < Q; ++i)
            if ((dir_mask >> i) & 1u) {
                std::copy(src, src + n, pop_.a.data() + pop_.at(i, z0 * plane));
                src += n;
            }
    }

    std::vector<double> populations() const override {
        std::vector<double> f(static_cast<size_t>(Q) * g_.n);
#pragma omp parallel for schedule(static)
        for (long c = 0; c < g_.n; ++c) {
            T p[Q];
            cell_post(c, p);
            for (int i = 0; i < Q; ++i) f[i * g_.n + c] = double(p[i]) + L::w[i];
        }
        return f;
    }
    void set_populations(const std::vector<double>& f) override {
        if (f.size() != static_cast<size_t>(Q) * g_.n)
            throw ConfigError("populations have " + std::to_string(f.size()) +
                              " values; expected 19 per cell (" + std::to_string(Q * g_.n) + ")");
        for (size_t k = 0; k < f.size(); ++k)
            if (!std::isfinite(f[k]))
                throw ConfigError("populations contain a non-finite value at index " +
                                  std::to_string(k));
        pop_.shifted = false;  // every value is set below, in the canonical form
        for (int i = 0; i < Q; ++i)
            for (long c = 0; c < g_.n; ++c) pop_.a[pop_.at(i, c)] = static_cast<T>(f[i * g_.n + c] - L::w[i]);
        sync_closed();
    }

    std::vector<double> state() const override {
        std::vector<double> s(static_cast<size_t>(Q) * g_.n);
#pragma omp parallel for schedule(static)
        for (long c = 0; c < g_.n; ++c) {
            T p[Q];
            cell_post(c, p);
            for (int i = 0; i < Q; ++i) s[i * g_.n + c] = double(p[i]);
        }
        return s;
    }
    bool pushed_form() const override { return pop_.shifted; }
    void set_state(const std::vector<double>& s, bool pushed = false) override {
        if (pushed && !pop_.in_place)
            throw ConfigError("set_state: pushed = true needs a lattice streamed in place (in_place); this one has two "
                              "population arrays, whose state has one form");
        if (s.size() != static_cast<size_t>(Q) * g_.n)
            throw ConfigError("state has " + std::to_string(s.size()) + " values; expected 19 per cell (" +
                              std::to_string(Q * g_.n) + ")");
        for (size_t k = 0; k < s.size(); ++k)
            if (!std::isfinite(s[k]) || double(static_cast<T>(s[k])) != s[k])
                throw ConfigError("state value at index " + std::to_string(k) +
                                  " is not finite or not representable in the lattice's precision");
        pop_.shifted = false;  // every value is set below, in the canonical form
        for (int i = 0; i < Q; ++i)
            for (long c = 0; c < g_.n; ++c) pop_.a[pop_.at(i, c)] = static_cast<T>(s[i * g_.n + c]);
        sync_closed();
        if (pushed) swap_form();
    }

    double bytes_per_cell_update() const override { return 2.0 * Q * sizeof(T) + 1.0; }
    double population_bytes() const override { return pop_.bytes(); }
    double memory_bytes() const override {
        const auto cap = [](const auto& v) { return double(v.capacity() * sizeof(v[0])); };
        double m = pop_.bytes() + cap(lk_.flags) + cap(lk_.bounce_mask) + cap(lk_.interior_mask);
        m += cap(faces_.slot) + cap(faces_.cells) + cap(faces_.f) + cap(faces_.inner);
        m += cap(cp_.coupled) + cap(cp_.shares) + cap(cp_.slot) + cap(cp_.interior_cells) + cap(cp_.full);
        m += cap(cp_.block_slot) + cap(cp_.block_cc) + cap(cp_.block_ids) + cap(cp_.block_shares) +
             cap(cp_.block_walls) + cap(cp_.solid) + cap(cp_.moments) + cap(cp_.wall_slot) + cap(cp_.wall_us) +
             cap(cp_.wall) + cap(cp_.force_shares) + cap(cp_.wall_shares) + cap(cp_.forces) + cap(cp_.torques);
        for (const auto& v : cp_.work.local) m += cap(v);
        m += cap(cp_.work.plane_first) + cap(cp_.work.plane_spheres) + cap(cp_.work.scale);
        return m;
    }

    // The spheres at their hydrodynamic radius (hydrodynamic_radius_offset), in hydro_; at most
    // half the lattice along a periodic axis (a sphere may not overlap its own image), which
    // only a sphere nearly as large as a periodic lattice reaches.
    const ParticleSet& hydrodynamic(const ParticleSet& p) {
        hydro_.pos = p.pos;
        hydro_.vel = p.vel;
        hydro_.omega = p.omega;
        hydro_.radius.resize(p.radius.size());
        double limit = std::numeric_limits<double>::infinity();
        for (int k = 0; k < 3; ++k)
            if (cfg_.boundary[k] == Boundary::Periodic) limit = std::min(limit, 0.5 * double(cfg_.shape[k]));
        for (size_t q = 0; q < p.radius.size(); ++q) {
            const double R = p.radius[q];
            const double h = R + hydrodynamic_radius_offset(R, cfg_.tau, cfg_.collision, cfg_.weighting,
                                                                cfg_.relax_covered_cells);
            hydro_.radius[q] = h > limit ? std::max(R, limit) : h;
        }
        return hydro_;
    }

    // Places the spheres (lattice units) and rebuilds the coupled-cell table (paper Eqs. 8-10).
    void set_particles(const ParticleSet& given) override {
        if (given.size() > 0 && (given.radius.size() != given.pos.size() / 3))
            throw ConfigError("particles: pos must have 3 values per radius");
        check_particles(given);  // refused input leaves the lattice as it was
        const std::array<bool, 3> periodic{cfg_.boundary[0] == Boundary::Periodic,
                                           cfg_.boundary[1] == Boundary::Periodic,
                                           cfg_.boundary[2] == Boundary::Periodic};
        check_particles_fit(cfg_.shape, periodic, given);
        // The spheres as the solid fractions see them: at their hydrodynamic radius unless
        // the configuration asks for their own.
        const ParticleSet& p = cfg_.solid_radius == SolidRadius::Geometric ? given : hydrodynamic(given);
        if (&p != &given) check_particles_fit(cfg_.shape, periodic, p);
        check_coupling_memory(p);
        if (cp_.slot.empty()) cp_.slot.assign(static_cast<size_t>(g_.n), -1);
        using Clock = std::chrono::steady_clock;
        auto t_lap = Clock::now();
        const auto lap = [&t_lap] {
            const auto t = Clock::now();
            const double s = std::chrono::duration<double>(t - t_lap).count();
            t_lap = t;
            return s;
        };
        // Remember which cells were skipped interior cells; the build sets the whole slot map
        // and the flags of the previous table are replaced below.
        std::vector<long> was_interior;
        was_interior.swap(cp_.interior_cells);
        // cells that open or close change where the pushed form keeps their neighbours' populations
        if (cfg_.skip_interior_cells || !was_interior.empty()) canonical();

        CouplingStats st;
        try {
            build_coupled_cells(cfg_.shape, periodic, p, cfg_.weighting, cfg_.tau, cp_.slot,
                                cp_.coupled, cp_.shares, cp_.work, st, cfg_.overlap_weight_cap, z_origin_);
        } catch (...) {  // a table too large to index: leave the lattice without spheres, consistently
            std::fill(cp_.slot.begin(), cp_.slot.end(), -1);
            for (long c = 0; c < g_.n; ++c) lk_.flags[c] &= std::uint8_t(~(kCoupled | kInterior));
            cp_.coupled.clear();
            cp_.np = 0;
            cp_.forces.clear();
            cp_.torques.clear();
            cp_.stats = CouplingStats{};
            throw;
        }
        const auto t0 = Clock::now();
        t_lap = t0;
        // The flags of the new table, in one pass over the cells: coupled where a sphere covers
        // the cell, unless it is a flagged solid cell (which stays solid, out of the slot map).
#pragma omp parallel for schedule(dynamic, 1 << 16)
        for (long c = 0; c < g_.n; ++c) {
            std::uint8_t f = std::uint8_t(lk_.flags[c] & ~(kCoupled | kInterior));
            if (cp_.slot[c] >= 0) {
                if (f & kSolid)
                    cp_.slot[c] = -1;
                else
                    f = std::uint8_t(f | kCoupled);
            }
            lk_.flags[c] = f;
        }
        st.times.flags = lap();
        if (cfg_.skip_interior_cells) {
            cp_.interior_cells = interior_cells(p, cfg_, g_, lk_, cp_);
            for (long c : cp_.interior_cells) lk_.flags[c] |= kInterior;
        }
        // A cell that stops being an interior cell restarts from equilibrium at its stored
        // density and the solid velocity (or rest, if no sphere covers it any more).
        // (no team started for no cells: on a loaded machine each start can wait for a time slice)
#pragma omp parallel for schedule(static) if (!was_interior.empty())
        for (long w = 0; w < static_cast<long>(was_interior.size()); ++w) {
            const long c = was_interior[w];
            if (lk_.flags[c] & kInterior) continue;
            double m[4];
            pop_.stored_moments(c, cfg_.body_force, m);
            double u[3] = {0.0, 0.0, 0.0};
            if (cp_.slot[c] >= 0)
                for (int k = 0; k < 3; ++k) u[k] = cp_.shares[cp_.coupled[cp_.slot[c]].first].us[k];
            pop_.set_equilibrium(c, 1.0 + m[0], u);
        }
        // Only a cell whose interior status changed, and its neighbours, can change their link
        // rules (kSlow depends on closed neighbours only).
        // (Both lists are sorted.) Where that is many cells, all cells are classified again,
        // in parallel.
        std::vector<long> changed;
        std::set_symmetric_difference(was_interior.begin(), was_interior.end(), cp_.interior_cells.begin(),
                                      cp_.interior_cells.end(), std::back_inserter(changed));
#pragma omp parallel for schedule(static) if (!changed.empty())
        for (long w = 0; w < static_cast<long>(changed.size()); ++w)
            if (lk_.flags[changed[w]] & kInterior) pop_.sync_cell(changed[w]);  // it has just closed
        if (!cp_.interior_cells.empty()) lk_.link_masks(g_.n, kLanes);
        if (long(changed.size()) * (Q + 1) > g_.n / 4) {
            changed.clear();
            lk_.classify(g_, cfg_);
        }
        const unsigned closed_axes = non_periodic_axes(cfg_);
        for (long c : changed) {
            lk_.classify_cell(g_, cfg_, c);
            int pos[3], q[3];
            g_.decode(c, pos);
            for (int i = 1; i < Q; ++i)
                if (!(g_.neighbour(pos, i, 1, q) & closed_axes)) lk_.classify_cell(g_, cfg_, g_.idx(q[0], q[1], q[2]));
        }
        st.times.interior = lap();
        cp_.np = p.size();
        cp_.rank_spheres(p, periodic, g_);
        st.times.rank = lap();
        cp_.solid_sums(p, cfg_, g_, lk_, pop_.stream);
        cp_.forces.assign(static_cast<size_t>(3 * p.size()), 0.0);
        cp_.torques.assign(static_cast<size_t>(3 * p.size()), 0.0);
        for (auto& v : cp_.partial_sphere) v.clear();
        for (auto& v : cp_.partial) v.clear();
        st.times.sums = lap();
        st.interior_cells = static_cast<long>(cp_.interior_cells.size());
        st.update_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
        cp_.stats = st;
    }

    void set_sphere_z_origin(int z) override {
        if (z != 0 && cfg_.boundary[2] == Boundary::Periodic)
            throw ConfigError("set_sphere_z_origin: z = " + std::to_string(z) +
                              " on a lattice whose z axis wraps around; only 0 is allowed there");
        z_origin_ = z;
    }
    void set_force_planes(int z0, int z1) override {
        if (z0 < 0 || z1 > g_.nz || z0 >= z1)
            throw ConfigError("set_force_planes: planes [" + std::to_string(z0) + ", " + std::to_string(z1) +
                              ") must be a non-empty range within the lattice's 0.." + std::to_string(g_.nz) + " planes");
        cp_.force_z0 = z0;
        cp_.force_z1 = z1;
    }
    void force_partials(std::vector<int>& count, std::vector<int>& sphere, std::vector<double>& values) const override {
        const int z1 = cp_.force_z1 < 0 ? g_.nz : cp_.force_z1;
        count.assign(static_cast<size_t>(z1 - cp_.force_z0), 0);
        sphere.clear();
        values.clear();
        for (int u = cp_.force_z0; u < z1; ++u) {
            if (size_t(u) >= cp_.partial_sphere.size()) continue;
            const auto& who = cp_.partial_sphere[size_t(u)];
            count[size_t(u - cp_.force_z0)] = int(who.size());
            for (const int r : who) sphere.push_back(cp_.rank_sphere[size_t(r)]);
            values.insert(values.end(), cp_.partial[size_t(u)].begin(), cp_.partial[size_t(u)].end());
        }
    }
    const std::vector<double>& particle_forces() const override { return cp_.forces; }
    const std::vector<double>& particle_torques() const override { return cp_.torques; }
    CouplingStats coupling_stats() const override { return cp_.stats; }

    std::vector<double> solid_fraction() const override {
        std::vector<double> e(static_cast<size_t>(g_.n), 0.0);
        for (long c = 0; c < g_.n; ++c)
            if (lk_.flags[c] & kSolid) e[c] = 1.0;
        for (const auto& cc : cp_.coupled)
            if (!(lk_.flags[cc.cell] & kSolid)) e[cc.cell] = cc.eps;
        return e;
    }

private:
    // "shape = (nx, ny, nz) (n cells, double precision) needs B bytes (X GB) ...", the start of
    // the message that refuses a lattice too large for the memory.
    std::string lattice_memory_message(double need) const {
        return "shape = (" + std::to_string(g_.nx) + ", " + std::to_string(g_.ny) + ", " +
               std::to_string(g_.nz) + ") (" + std::to_string(g_.n) + " cells, " +
               (sizeof(T) == sizeof(double) ? "double" : "float") + " precision) needs " +
               detail::bytes_text(need) +
               " for its two population arrays (2 x 19 values per cell), cell flags and link masks";
    }
    // The coupling tables of the spheres p, estimated from the radii before anything is built:
    // at most (2R + 3)^3 cells per sphere (its box with the margin of the build), and at most
    // the lattice's cells, each with a sphere's workspace entry, share and force entry, and per
    // covered cell its record, solid sums and moments. Refused where that exceeds the memory
    // available plus what the current tables hold (they are reused).
    void check_coupling_memory(const ParticleSet& p) const {
        const double ncells = double(g_.n);
        double pairs = 0.0, rmax = 0.0;
        for (long q = 0; q < p.size(); ++q) {
            const double b = 2.0 * p.radius[q] + 3.0;
            pairs += std::min(b * b * b, ncells);
            rmax = std::max(rmax, p.radius[q]);
        }
        using Cp = Coupling<T>;
        const double per_pair = double(sizeof(CouplingWorkspace::Entry) + sizeof(Share) +
                                       sizeof(typename Cp::ForceShare));
        const double per_cell = double(sizeof(CoupledCell) + Cp::kSolidFields * sizeof(float) +
                                       Cp::kMomentFields * sizeof(T));
        const double need = pairs * per_pair + std::min(pairs, ncells) * per_cell +
                            (cp_.slot.empty() ? sizeof(int) * ncells : 0.0);
        if (need < double(std::size_t(256) << 20)) return;  // no need to ask the system
        const double avail = detail::available_memory_bytes();
        if (avail < 0.0) return;  // left to the allocation
        double held = 0.0;
        for (const auto& v : cp_.work.local) held += double(v.capacity() * sizeof(CouplingWorkspace::Entry));
        held += double(cp_.coupled.capacity() * sizeof(CoupledCell) + cp_.shares.capacity() * sizeof(Share) +
                       cp_.force_shares.capacity() * sizeof(typename Cp::ForceShare) +
                       cp_.solid.capacity() * sizeof(float) + cp_.moments.capacity() * sizeof(T));
        if (need <= avail + held) return;
        throw ConfigError("set_particles: " + std::to_string(p.size()) + " particles (largest radius " +
                          fmt(rmax) + " cells) would need up to " + detail::bytes_text(need) +
                          " for the coupling tables (estimated from the radii: the sum over the "
                          "spheres of (2R + 3)^3 cells, each capped by the lattice's " +
                          std::to_string(g_.n) + " cells, is " + fmt(pairs) +
                          " sphere-cell entries); this machine has " + detail::bytes_text(avail) +
                          " available (" + detail::available_memory_source() + ")" +
                          (held > 0.0 ? " and the current tables hold " + detail::bytes_text(held) : std::string()) +
                          ": use fewer or smaller spheres, or a smaller lattice");
    }

    static std::string memory_remedy() {
        return sizeof(T) == sizeof(double)
                   ? "use fewer cells, or float precision (half the population bytes)"
                   : "use fewer cells";
    }

    void update_rates() {
        om_p_ = T(1.0 / cfg_.tau);
        if (cfg_.collision == Collision::TRT) {
            const double tau_m = 0.5 + cfg_.magic / (cfg_.tau - 0.5);
            om_m_ = T(1.0 / tau_m);
        } else {
            om_m_ = om_p_;
        }
    }

    // First fluid cell of the new state pop_.b whose density is out of range (collision conserves
    // the density, so the post-collision sum equals the value checked in the sweep).
    long first_bad_cell() const {
        for (long c = 0; c < g_.n; ++c) {
            if (lk_.flags[c] & kClosed) continue;
            const T rho = T(1) + new_drho(c);
            if (!(rho > T(cfg_.rho_min) && rho < T(cfg_.rho_max))) return c;
        }
        return 0;
    }

    [[noreturn]] void report_instability(long c, long count) const {
        // The failing step's density of the cell (collision conserves it, so pop_.b holds it).
        const double rho_new = 1.0 + double(new_drho(c));
        const Diagnostics d = diagnostics();
        std::ostringstream s;
        s << "lattice step " << (pop_.in_place ? steps_ : steps_ + 1) << ": density " << fmt(rho_new) << " at cell "
          << g_.cell_name(c) << " is " << (std::isfinite(rho_new) ? "outside" : "not finite, outside")
          << " the allowed range (" << fmt(cfg_.rho_min) << ", " << fmt(cfg_.rho_max) << ") ("
          << count << " cell" << (count > 1 ? "s" : "") << " in all); the run is stopped and "
          << (pop_.in_place ? "the lattice holds the failing step's state (in-place streaming keeps one copy). "
                            : "the state of step " + std::to_string(steps_) + " is kept. ");
        s << "Likely cause: ";
        if (d.max_mach > 0.3)
            s << "the lattice Mach number reached " << fmt(d.max_mach)
              << " (> 0.3), beyond what lattice Boltzmann models; lower the velocity, the forcing "
                 "or the time step.";
        else if (cfg_.collision == Collision::BGK && cfg_.tau - 0.5 < 0.01)
            s << "tau - 1/2 = " << fmt(cfg_.tau - 0.5)
              << " is below 0.01, where BGK is unstable; use TRT or a larger tau.";
        else if (cfg_.boundary[0] == Boundary::Pressure || cfg_.boundary[1] == Boundary::Pressure ||
                 cfg_.boundary[2] == Boundary::Pressure)
            s << "the pressure drop (rho_low = " << fmt(cfg_.rho_low) << ", rho_high = "
              << fmt(cfg_.rho_high) << ") or the forcing drives the flow too hard (max Mach "
              << fmt(d.max_mach) << ").";
        else
            s << "the forcing or the initial state drives the flow too hard (max Mach "
              << fmt(d.max_mach) << ", tau = " << fmt(cfg_.tau) << ").";
        throw InstabilityError(s.str());
    }

    // rho - 1 of cell c after the step just swept (pop_.b, or in place the array in its form now)
    T new_drho(long c) const {
        T p[Q];
        if (pop_.in_place)
            cell_post(c, p);
        else
            for (int i = 0; i < Q; ++i) p[i] = pop_.b[pop_.at(i, c)];
        T drho = 0;
        for (int i = 0; i < Q; ++i) drho += p[i];
        return drho;
    }

    // The post-collision populations f~*_i of cell c after the last step, in either form of the
    // in-place array (storage.hpp).
    void cell_post(long c, T (&p)[Q]) const {
        if (!pop_.shifted) {
            for (int i = 0; i < Q; ++i) p[i] = pop_.a[pop_.at(i, c)];
            return;
        }
        const LinkRules<T> rules{cfg_, g_, pop_, lk_};
        int x[3];
        g_.decode(c, x);
        for (int i = 0; i < Q; ++i) p[i] = pushed_post(rules, i, c, x);
    }
    // f~*_i of cell c (coordinates x) in the pushed form: where the push left it.
    T pushed_post(const LinkRules<T>& rules, int i, long c, const int (&x)[3]) const {
        const long d = rules.out_dest(c, i, x[0], x[1], x[2]);
        return d >= 0 ? pop_.a[pop_.at(L::opp(i), d)] : pop_.a[pop_.at(i, c)];
    }
    // Populations::stored_moments of cell c, in either form.
    void post_moments(long c, double (&m)[4]) const {
        T p[Q];
        cell_post(c, p);
        double drho = 0, j[3] = {0, 0, 0};
        for (int i = 0; i < Q; ++i) {
            const double v = double(p[i]);
            drho += v;
            for (int k = 0; k < 3; ++k) j[k] += L::c[i][k] * v;
        }
        m[0] = drho;
        for (int k = 0; k < 3; ++k) m[1 + k] = (j[k] - 0.5 * cfg_.body_force[k]) / (1.0 + drho);
    }

    // In place: the array put back in the canonical form (a no-op in it), for what reads or
    // writes cells directly.
    void canonical() {
        if (pop_.shifted) swap_form();
    }
    // In place: the array from one form into the other (storage.hpp). The two are exchanged by
    // the same permutation, direction pair by pair with one array of scratch: a[i][x] takes
    // a[opp(i)][x + c_i] (or keeps its value where that link reaches no open cell), then
    // a[opp(i)][x] likewise from the scratch copy of the old a[i].
    void swap_form() {
        const LinkRules<T> rules{cfg_, g_, pop_, lk_};
        std::vector<T> old(static_cast<size_t>(g_.n));
        T* const a = pop_.a.data();
        for (int i = 1; i < Q; ++i) {
            const int o = L::opp(i);
            if (o < i) continue;
#pragma omp parallel for schedule(static)
            for (long c = 0; c < g_.n; ++c) old[c] = a[pop_.at(i, c)];
#pragma omp parallel for schedule(static)
            for (long c = 0; c < g_.n; ++c) {
                int x[3];
                g_.decode(c, x);
                const long d = rules.out_dest(c, i, x[0], x[1], x[2]);
                if (d >= 0) a[pop_.at(i, c)] = a[pop_.at(o, d)];
            }
#pragma omp parallel for schedule(static)
            for (long c = 0; c < g_.n; ++c) {
                int x[3];
                g_.decode(c, x);
                const long d = rules.out_dest(c, o, x[0], x[1], x[2]);
                if (d >= 0) a[pop_.at(o, c)] = old[d];
            }
        }
        pop_.shifted = !pop_.shifted;
    }

    // In place with pressure faces: the incoming populations of the cells with a pressure-face
    // link by the general rules, from the array in its form now (FaceInflow). The list of such
    // cells is fixed by the lattice's faces (kFace), made at the first call.
    void face_inflow() {
        if (faces_.slot.empty()) {
            faces_.slot.assign(static_cast<size_t>(g_.n), -1);
            faces_.cells.clear();
            for (long c = 0; c < g_.n; ++c)
                if (lk_.flags[c] & kFace) {
                    faces_.slot[c] = int(faces_.cells.size());
                    faces_.cells.push_back(c);
                }
            faces_.f.assign(faces_.cells.size() * Q, T(0));
            faces_.inner.assign(faces_.cells.size(), 0u);
        }
        if (faces_.cells.empty()) return;
        const LinkRules<T> rules{cfg_, g_, pop_, lk_};
        const long nf = static_cast<long>(faces_.cells.size());
#pragma omp parallel for schedule(static)
        for (long k = 0; k < nf; ++k) {
            const long c = faces_.cells[k];
            int x[3];
            g_.decode(c, x);
            T f[Q][1];
            std::uint32_t inner = 0;
            const auto post = [&](int q, long cell) {
                if (!pop_.shifted) return pop_.a[pop_.at(q, cell)];
                int y[3];
                g_.decode(cell, y);
                return pushed_post(rules, q, cell, y);
            };
            rules.face_gather(post, x[0], x[1], x[2], c, f, &inner);
            for (int i = 0; i < Q; ++i) faces_.f[k * Q + i] = f[i][0];
            faces_.inner[k] = inner;
        }
    }

    LatticeConfig cfg_;
    Grid g_;
    Populations<T> pop_;
    CellLinks lk_;
    Coupling<T> cp_;
    FaceInflow<T> faces_;  // in place with pressure faces (face_inflow)
    ParticleSet hydro_;  // the spheres at their hydrodynamic radius (set_particles)
    T om_p_ = 1, om_m_ = 1;  // relaxation rates 1 / tau+ and 1 / tau-
    long steps_ = 0;
    int z_origin_ = 0;  // set_sphere_z_origin
};

}  // namespace

long LatticeBase::cells() const {
    const auto& s = config().shape;
    return static_cast<long>(s[0]) * s[1] * s[2];
}

long LatticeBase::index(int x, int y, int z) const {
    const auto& s = config().shape;
    return x + static_cast<long>(s[0]) * (y + static_cast<long>(s[1]) * z);
}

void LatticeBase::write_vti(const std::string& path, double spacing,
                            std::array<double, 3> origin) const {
    std::vector<double> rho, u;
    macroscopic(rho, u);
    const auto solid_mask = solid();
    VtiField frho{"density", 1, rho};
    VtiField fp{"pressure_deviation", 1, std::vector<double>(rho.size())};
    VtiField fs{"solid", 1, std::vector<double>(rho.size())};
    for (size_t c = 0; c < rho.size(); ++c) {
        fp.data[c] = L::cs2 * (rho[c] - 1.0);
        fs.data[c] = solid_mask[c];
    }
    VtiField fu{"velocity", 3, std::move(u)};
    const auto& s = config().shape;
    lbm::write_vti(path, s[0], s[1], s[2], spacing, origin, {frho, fp, fu, fs},
                   precision() == Precision::Float);
}

std::unique_ptr<LatticeBase> make_lattice(const LatticeConfig& config, Precision precision) {
    if (precision == Precision::Float) return std::make_unique<LatticeImpl<float>>(config);
    return std::make_unique<LatticeImpl<double>>(config);
}

int hardware_threads() {
#ifdef _OPENMP
    const int n = omp_get_num_procs();
#else
    const int n = static_cast<int>(std::thread::hardware_concurrency());
#endif
    return std::max(1, n);
}

int max_num_threads() { return 4 * hardware_threads(); }

void set_num_threads(int n) {
    const int limit = max_num_threads();
    if (n < 1 || n > limit)
        throw ConfigError("threads = " + std::to_string(n) +
                          " is not allowed: the number of OpenMP threads must be in [1, " +
                          std::to_string(limit) + "] (at most 4 x the " +
                          std::to_string(hardware_threads()) + " hardware threads of this machine)");
#ifdef _OPENMP
    omp_set_num_threads(n);
#endif
}

int num_threads() {
#ifdef _OPENMP
    return omp_get_max_threads();
#else
    return 1;
#endif
}

}  // namespace lbm
