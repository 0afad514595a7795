// Two versions of the lattice run on the same cases in one process (bench/same_state.sh): the
// lattice of a given commit (A) and of the working tree (B), built twice from this file under
// different namespaces. For each case the populations (state()), the forces and torques on the
// spheres and the coupling statistics after the run are compared bit for bit: a change that
// only moves code must leave them identical.
//
// Built with -DSIDE_IMPL=implA or implB (and -Dlbm=lbmA ...): the cases of that version.
// Built with -DSIDE_MAIN: the driver, which runs both and compares.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

// What one case leaves behind: state, forces, torques and counts, all as doubles.
struct SideResult {
    std::vector<double> state, forces, torques, counts;
    std::string error;  // the exception's text if the case threw
};

constexpr int kCases = 9;
static const char* const kCaseNames[kCases] = {
    "periodic, TRT, body force, random initial flow",
    "walls on every axis, BGK",
    "pressure faces along x, walls on y and z, TRT",
    "pressure faces along z, solid cells, periodic x and y",
    "packing, periodic, interior cells updated, moving and spinning spheres",
    "packing, walls, interior cells skipped, spheres moved every 3 steps",
    "packing, pressure faces along x, linear weighting, centre velocity",
    "overlapping moving spheres, periodic, interior skipped",
    "instability report: density out of range",
};

#if defined(SIDE_IMPL)
#include <exception>

#include "lbm/lattice.hpp"
#include "packing.hpp"

namespace {

lbm::ParticleSet packing_set(int n, double speed, std::mt19937_64& rng) {
    auto pk = yadelbm_bench::make_packing(n);
    std::uniform_real_distribution<double> U(-1.0, 1.0);
    for (auto& v : pk.set.vel) v = speed * U(rng);
    for (auto& w : pk.set.omega) w = 0.2 * speed * U(rng);
    return pk.set;
}

void move(lbm::ParticleSet& p, double dt) {
    for (size_t k = 0; k < p.pos.size(); ++k) p.pos[k] += dt * p.vel[k];
}

void run_case(int kase, bool single, SideResult& out) {
    using lbm::Boundary;
    lbm::LatticeConfig cfg;
    cfg.shape = {37, 23, 19};  // odd sizes: partial SIMD blocks and junction blocks
    cfg.tau = 0.8;
    cfg.collision = lbm::Collision::TRT;
    std::mt19937_64 rng(12345 + kase);
    std::vector<double> rho0, u0;
    lbm::ParticleSet p;
    bool particles = false;
    int steps = 40, move_every = 0;
    switch (kase) {
    case 0: {
        cfg.body_force = {2e-6, -1e-6, 5e-7};
        const long n = long(cfg.shape[0]) * cfg.shape[1] * cfg.shape[2];
        std::uniform_real_distribution<double> U(-0.02, 0.02);
        rho0.resize(size_t(n));
        u0.resize(size_t(3 * n));
        for (auto& r : rho0) r = 1.0 + 0.5 * U(rng);
        for (auto& v : u0) v = U(rng);
        break;
    }
    case 1:
        cfg.boundary = {Boundary::Wall, Boundary::Wall, Boundary::Wall};
        cfg.collision = lbm::Collision::BGK;
        cfg.body_force = {1e-5, 0, 0};
        break;
    case 2:
        cfg.boundary = {Boundary::Pressure, Boundary::Wall, Boundary::Wall};
        cfg.rho_low = 1.003;
        cfg.rho_high = 0.997;
        break;
    case 3:
        cfg.boundary = {Boundary::Periodic, Boundary::Periodic, Boundary::Pressure};
        cfg.rho_low = 1.002;
        cfg.rho_high = 0.998;
        break;
    case 4:
        cfg.shape = {40, 40, 40};
        cfg.body_force = {1e-6, 0, 0};
        cfg.skip_interior_cells = false;
        p = packing_set(40, 0.01, rng);
        particles = true;
        steps = 20;
        break;
    case 5:
        cfg.shape = {40, 40, 40};
        cfg.boundary = {Boundary::Wall, Boundary::Wall, Boundary::Wall};
        cfg.body_force = {0, 0, -2e-6};
        cfg.skip_interior_cells = true;
        p = packing_set(40, 0.005, rng);
        particles = true;
        steps = 18;
        move_every = 3;
        break;
    case 6:
        cfg.shape = {40, 40, 40};
        cfg.boundary = {Boundary::Pressure, Boundary::Periodic, Boundary::Wall};
        cfg.rho_low = 1.002;
        cfg.rho_high = 0.998;
        cfg.weighting = lbm::Weighting::Linear;
        cfg.link_velocity = false;
        cfg.skip_interior_cells = false;
        p = packing_set(40, 0.003, rng);
        particles = true;
        steps = 15;
        break;
    case 7: {
        cfg.shape = {32, 24, 20};
        cfg.skip_interior_cells = true;
        std::uniform_real_distribution<double> X(0.0, 1.0), V(-0.04, 0.04);
        for (int s = 0; s < 24; ++s) {
            for (int k = 0; k < 3; ++k) {
                p.pos.push_back(X(rng) * cfg.shape[k]);
                p.vel.push_back(V(rng));
                p.omega.push_back(0.5 * V(rng));
            }
            p.radius.push_back(2.0 + 3.0 * X(rng));
        }
        particles = true;
        steps = 30;
        move_every = 1;
        break;
    }
    case 8:
        cfg.boundary = {Boundary::Pressure, Boundary::Wall, Boundary::Wall};
        cfg.rho_low = 1.6;
        cfg.rho_high = 0.6;
        cfg.tau = 0.51;
        cfg.collision = lbm::Collision::BGK;
        steps = 400;
        break;
    }
    auto lat = lbm::make_lattice(cfg, single ? lbm::Precision::Float : lbm::Precision::Double);
    if (kase == 3) {
        std::vector<std::uint8_t> mask(size_t(lat->cells()), 0);
        std::uniform_real_distribution<double> X(0.0, 1.0);
        for (auto& m : mask) m = X(rng) < 0.15 ? 1 : 0;
        lat->set_solid(mask);
    }
    if (!rho0.empty()) lat->initialize(rho0, u0);
    try {
        if (particles) lat->set_particles(p);
        for (int s = 0; s < steps; ++s) {
            lat->step(1);
            if (move_every && (s + 1) % move_every == 0) {
                move(p, double(move_every));
                lat->set_particles(p);
            }
        }
    } catch (const std::exception& e) {
        out.error = e.what();
    }
    out.state = lat->state();
    out.forces = lat->particle_forces();
    out.torques = lat->particle_torques();
    const auto st = lat->coupling_stats();
    out.counts = {double(st.coupled_cells), double(st.covered_cells), double(st.interior_cells),
                  double(st.overflow_cells), double(st.max_share), st.solid_volume,
                  double(lat->steps_done())};
}

}  // namespace

extern "C" void SIDE_IMPL(int kase, int single, int threads, SideResult* out) {
    lbm::set_num_threads(threads);
    run_case(kase, single != 0, *out);
}
#endif

#if defined(SIDE_MAIN)
extern "C" void implA(int, int, int, SideResult*);
extern "C" void implB(int, int, int, SideResult*);

namespace {
// Number of differing values and the largest difference of two arrays (sizes must agree).
bool same(const char* what, const std::vector<double>& a, const std::vector<double>& b) {
    if (a.size() != b.size()) {
        std::printf("      %s: %zu values against %zu\n", what, a.size(), b.size());
        return false;
    }
    long differ = 0;
    double worst = 0.0;
    for (size_t k = 0; k < a.size(); ++k)
        if (std::memcmp(&a[k], &b[k], sizeof(double)) != 0) {
            ++differ;
            const double d = a[k] > b[k] ? a[k] - b[k] : b[k] - a[k];
            if (d > worst || d != d) worst = d;
        }
    if (differ) std::printf("      %s: %ld of %zu values differ, largest |A - B| = %.3g\n", what, differ, a.size(), worst);
    return differ == 0;
}
}  // namespace

int main(int argc, char** argv) {
    const int threads = argc > 1 ? std::atoi(argv[1]) : 2;
    if (threads < 1) {
        std::fprintf(stderr, "usage: %s [threads >= 1]\n", argv[0]);
        return 2;
    }
    int failed = 0, total = 0;
    std::printf("same state: A = the given commit, B = the working tree; %d threads; every value compared bit for bit\n",
                threads);
    for (int kase = 0; kase < kCases; ++kase)
        for (int single = 0; single < 2; ++single) {
            SideResult a, b;
            implA(kase, single, threads, &a);
            implB(kase, single, threads, &b);
            bool ok = a.error == b.error;
            if (!ok) std::printf("      errors differ:\n        A: %s\n        B: %s\n", a.error.c_str(), b.error.c_str());
            ok = same("populations", a.state, b.state) && ok;
            ok = same("forces", a.forces, b.forces) && ok;
            ok = same("torques", a.torques, b.torques) && ok;
            ok = same("coupling counts", a.counts, b.counts) && ok;
            ++total;
            failed += ok ? 0 : 1;
            std::printf("%-9s %-6s %s (%zu values%s)\n", ok ? "identical" : "DIFFERENT", single ? "float" : "double",
                        kCaseNames[kase], a.state.size() + a.forces.size() + a.torques.size(),
                        a.error.empty() ? "" : ", ends in the same error");
        }
    std::printf("%d of %d cases identical\n", total - failed, total);
    return failed ? 1 : 0;
}
#endif
