// Cost of the geometry update (set_particles after every sphere moved a little) next to one
// lattice step of the same lattice, in the same run, with the update's parts (CouplingStats::times).
// Each repetition times step(1), then moves every sphere by a random vector shorter than 0.01
// cell (a DEM move per lattice step) and times set_particles; the best of the repetitions is
// kept, for the total and for each part.
//
// Cases, on an N^3 periodic box (TRT tau = 0.8, body force 1e-6 in x), the dense binary packing of
// packing.hpp (coarse spheres on a BCC lattice filling 40% of the volume, fines at random in the
// pore space up to 30% fines by mass):
//   default  N = 120, double, fines of radius N/80, at most 25,000;
//   paper    N = 169, float, fines of radius 2 cells, at most 26,700 (coarse radius ~20 cells).
// Interior cells are updated (the default) unless `skip` is given; the spheres enter at their
// calibrated hydrodynamic radius (the default) unless `geometric` is given.
//
// Then the same update for the fines alone and for the coarse spheres alone (the other spheres
// left out of the lattice), against the whole packing's step: the fines' fractions change
// after any move (nearly every cell of a fine is covered in part), so their update is what any
// exact update that leaves the fully covered cells of the coarse grains untouched still pays.
//
// Usage: geometry_bench [paper | N [float|double]] [skip] [geometric] [reps]
// Writes a table to stdout and out/bench/geometry.json (relative to the working directory).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "lbm/lattice.hpp"
#include "lbm/psc.hpp"
#include "packing.hpp"

namespace {

bool g_geometric = false;  // the spheres at their own radius (`geometric`)


using namespace yadelbm_bench;

constexpr double kMove = 0.01;  // displacement bound per update, cells

double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Part {
    const char* name;
    double lbm::GeometryTimes::*field;
};
const Part kParts[] = {{"spheres", &lbm::GeometryTimes::spheres},   {"fill", &lbm::GeometryTimes::fill},
                       {"flags", &lbm::GeometryTimes::flags},       {"interior", &lbm::GeometryTimes::interior},
                       {"rank", &lbm::GeometryTimes::rank},         {"sums", &lbm::GeometryTimes::sums}};
constexpr int kNParts = int(sizeof(kParts) / sizeof(kParts[0]));

// Every sphere moved by a random vector shorter than kMove (wrapped into the box).
void move(lbm::ParticleSet& p, int N, std::mt19937_64& rng) {
    std::uniform_real_distribution<double> U(-kMove, kMove);
    for (long i = 0; i < p.size(); ++i) {
        double d[3], d2;
        do {
            for (double& v : d) v = U(rng);
            d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        } while (d2 >= kMove * kMove);
        for (int k = 0; k < 3; ++k) p.pos[3 * i + k] = wrap(p.pos[3 * i + k] + d[k], double(N));
    }
}

void usage(const char* prog) {
    std::fprintf(stderr,
                 "usage: %s [paper | N [float|double]] [skip] [geometric] [reps]\n"
                 "  paper  169^3, float, fines of radius 2 cells (at most 26,700)\n"
                 "  N      lattice size, N^3 periodic box (>= 40; default 120, double)\n"
                 "  skip   skip interior cells (default: every cell updated, as the YADE engine)\n"
                 "  geometric  the spheres at their own radius (default: the calibrated hydrodynamic radius)\n"
                 "  reps   repetitions, best kept (default 5)\n"
                 "threads: OMP_NUM_THREADS\n",
                 prog);
}

int run(int N, bool single, bool skip, double r_fine, long max_fines, int reps) {
    const double t_start = now();
    const Packing pk = make_packing(N, r_fine, max_fines);
    lbm::ParticleSet p = pk.set;
    std::mt19937_64 rng(kSeed + 7);
    std::uniform_real_distribution<double> V(-1e-3, 1e-3);
    for (double& v : p.vel) v = V(rng);
    for (double& w : p.omega) w = 0.1 * V(rng);

    lbm::LatticeConfig cfg;
    cfg.shape = {N, N, N};
    cfg.tau = 0.8;
    cfg.collision = lbm::Collision::TRT;
    cfg.body_force = {1e-6, 0.0, 0.0};
    cfg.skip_interior_cells = skip;
    cfg.solid_radius = g_geometric ? lbm::SolidRadius::Geometric : lbm::SolidRadius::Calibrated;
    auto lat = lbm::make_lattice(cfg, single ? lbm::Precision::Float : lbm::Precision::Double);
    const double tf0 = now();
    lat->set_particles(p);
    const double t_first = now() - tf0;
    lat->step(1);  // warm-up
    move(p, N, rng);
    lat->set_particles(p);
    lat->step(1);

    double t_step = 1e300, t_geo = 1e300, t_stat = 1e300, part[kNParts];
    std::fill(part, part + kNParts, 1e300);
    for (int rep = 0; rep < reps; ++rep) {
        const double ts0 = now();
        lat->step(1);
        t_step = std::min(t_step, now() - ts0);
        move(p, N, rng);
        const double tg0 = now();
        lat->set_particles(p);
        t_geo = std::min(t_geo, now() - tg0);
        const lbm::CouplingStats st = lat->coupling_stats();
        t_stat = std::min(t_stat, st.update_seconds);
        for (int k = 0; k < kNParts; ++k) part[k] = std::min(part[k], st.times.*kParts[k].field);
    }
    const lbm::CouplingStats st = lat->coupling_stats();
    const double ratio = t_geo / t_step;

    // the fines alone, then the coarse spheres alone (coarse first in the packing)
    const auto subset = [&](long lo, long hi) {
        lbm::ParticleSet s;
        for (long i = lo; i < hi; ++i) {
            for (int k = 0; k < 3; ++k) {
                s.pos.push_back(p.pos[3 * i + k]);
                s.vel.push_back(p.vel[3 * i + k]);
                s.omega.push_back(p.omega[3 * i + k]);
            }
            s.radius.push_back(p.radius[i]);
        }
        return s;
    };
    struct Alone {
        const char* name;
        long lo, hi, coupled = 0, covered = 0;
        double t = 1e300;
    } alone[2] = {{"fines", pk.n_coarse, p.size()}, {"coarse", 0, pk.n_coarse}};
    for (Alone& a : alone) {
        lbm::ParticleSet s = subset(a.lo, a.hi);
        lat->set_particles(s);
        lat->step(1);
        for (int rep = 0; rep < reps; ++rep) {
            move(s, N, rng);
            const double t0 = now();
            lat->set_particles(s);
            a.t = std::min(a.t, now() - t0);
        }
        a.coupled = lat->coupling_stats().coupled_cells;
        a.covered = lat->coupling_stats().covered_cells;
    }

    std::printf("geometry_bench: set_particles after moves < %.2f cell vs step(1), same run\n", kMove);
    std::printf("  lattice %d^3, %s, TRT, %s, %d OpenMP threads, best of %d interleaved repetitions\n", N,
                single ? "float" : "double", skip ? "interior cells skipped" : "every cell updated",
                lbm::num_threads(), reps);
    std::printf("  packing: %ld coarse (radius %.2f), %ld fines (radius %.2f); fines by mass %.3f\n", pk.n_coarse,
                pk.r_coarse, pk.n_fine, pk.r_fine, pk.fine_fraction / (pk.fine_fraction + pk.coarse_fraction));
    std::printf("  coupled cells %ld (%.3f of the lattice), fully covered %ld, interior %ld, most spheres in a cell %d\n\n",
                st.coupled_cells, double(st.coupled_cells) / (double(N) * N * N), st.covered_cells,
                st.interior_cells, st.max_share);
    std::printf("  step(1)                      %8.4f s   1.000\n", t_step);
    std::printf("  set_particles (wall clock)   %8.4f s   %6.3f   <- geometry / lattice step\n", t_geo, ratio);
    std::printf("    update_seconds             %8.4f s   %6.3f\n", t_stat, t_stat / t_step);
    double sum = 0.0;
    for (int k = 0; k < kNParts; ++k) {
        std::printf("      %-10s               %8.4f s   %6.3f\n", kParts[k].name, part[k], part[k] / t_step);
        sum += part[k];
    }
    std::printf("      (sum of the parts' bests  %8.4f s   %6.3f)\n", sum, sum / t_step);
    std::printf("  first call (from no spheres) %8.4f s   %6.3f\n", t_first, t_first / t_step);
    for (const Alone& a : alone)
        std::printf("  %-6s alone                 %8.4f s   %6.3f   (%ld coupled cells, %ld fully covered)\n", a.name, a.t,
                    a.t / t_step, a.coupled, a.covered);

    const std::string dir = "out/bench", path = dir + "/geometry.json";
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    std::FILE* f = ec ? nullptr : std::fopen(path.c_str(), "w");
    if (!f) {
        std::fprintf(stderr, "geometry_bench: cannot write %s\n", path.c_str());
        return 1;
    }
    std::fprintf(f, "{\n  \"N\": %d,\n  \"precision\": \"%s\",\n  \"skip_interior_cells\": %s,\n  \"solid_radius\": \"%s\",\n  \"threads\": %d,\n", N,
                 single ? "float" : "double", skip ? "true" : "false", g_geometric ? "geometric" : "calibrated",
                 lbm::num_threads());
    std::fprintf(f, "  \"repetitions\": %d,\n  \"move_cells\": %g,\n  \"n_coarse\": %ld,\n  \"n_fine\": %ld,\n", reps,
                 kMove, pk.n_coarse, pk.n_fine);
    std::fprintf(f, "  \"r_coarse\": %.6g,\n  \"r_fine\": %.6g,\n  \"coupled_cells\": %ld,\n  \"interior_cells\": %ld,\n",
                 pk.r_coarse, pk.r_fine, st.coupled_cells, st.interior_cells);
    std::fprintf(f, "  \"step_s\": %.6g,\n  \"geometry_s\": %.6g,\n  \"geometry_per_step\": %.6g,\n", t_step, t_geo,
                 ratio);
    std::fprintf(f, "  \"first_call_s\": %.6g,\n", t_first);
    for (const Alone& a : alone)
        std::fprintf(f, "  \"%s_alone\": {\"geometry_s\": %.6g, \"geometry_per_step\": %.6g, \"coupled_cells\": %ld, \"covered_cells\": %ld},\n",
                     a.name, a.t, a.t / t_step, a.coupled, a.covered);
    std::fprintf(f, "  \"parts_s\": {");
    for (int k = 0; k < kNParts; ++k) std::fprintf(f, "%s\"%s\": %.6g", k ? ", " : "", kParts[k].name, part[k]);
    std::fprintf(f, "}\n}\n");
    if (std::fclose(f) != 0) return 1;
    std::printf("\nwrote %s; total run time %.1f s\n", path.c_str(), now() - t_start);
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    int N = 120, reps = 5;
    bool single = false, skip = false;
    double r_fine = 0.0;
    long max_fines = kMaxFines;
    int a = 1;
    if (a < argc && (!std::strcmp(argv[a], "-h") || !std::strcmp(argv[a], "--help"))) {
        usage(argv[0]);
        return 0;
    }
    if (a < argc && !std::strcmp(argv[a], "paper")) {
        N = 169;
        single = true;
        r_fine = 2.0;
        max_fines = 26700;
        ++a;
    } else if (a < argc && std::isdigit(static_cast<unsigned char>(argv[a][0]))) {
        N = std::atoi(argv[a++]);
        if (a < argc && (!std::strcmp(argv[a], "float") || !std::strcmp(argv[a], "double")))
            single = !std::strcmp(argv[a++], "float");
    }
    if (a < argc && !std::strcmp(argv[a], "skip")) {
        skip = true;
        ++a;
    }
    if (a < argc && !std::strcmp(argv[a], "geometric")) {
        g_geometric = true;
        ++a;
    }
    if (a < argc) reps = std::atoi(argv[a++]);
    if (a < argc || N < 40 || reps < 1) {
        usage(argv[0]);
        return 2;
    }
    try {
        return run(N, single, skip, r_fine, max_fines, reps);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "geometry_bench: error: %s\n", e.what());
        return 1;
    }
}
