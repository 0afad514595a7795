// Cost of partially saturated cells (Noble-Torczynski spheres) next to the plain-fluid sweep and
// a STREAM-like triad, all measured in the same run so that their ratios are meaningful on a
// shared, noisy machine. Every timing is repeated 3 times, the repetitions of the different cases
// interleaved, and the best one is kept.
//
// Cases, on an N^3 periodic box (double, TRT tau = 0.8, body force 1e-6 in x):
//   plain   no particles;
//   skip    dense binary packing, skip_interior_cells = true;
//   noskip  the same packing, skip_interior_cells = false.
// The packing: coarse spheres on a body-centred-cubic lattice of 3 x 3 x 3 cubic cells (54
// spheres, nominal diameter Dc = N/4, radius scaled so that they fill 40% of the volume) and fine
// spheres of diameter Dc/10 added at random (fixed seed) in the pore space, without overlaps,
// until they fill 0.3/0.7 of the coarse volume (30% fines by mass) or number 25,000.
// Also timed: set_particles for the whole packing after moving every sphere by < 0.1 cell.
//
// Usage: psc_bench [N] [steps]   (defaults 120 and 15; N >= 40, steps >= 1)
// Writes a table to stdout and out/bench/psc.json (relative to the working directory).
#include <algorithm>
#include <array>
#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "lbm/lattice.hpp"
#include "lbm/psc.hpp"
#include "packing.hpp"

namespace {

using namespace yadelbm_bench;

constexpr int kReps = 3;
constexpr double kMaxMove = 0.1;                 // displacement bound for the geometry update

double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}


// Parses a whole decimal integer argument; false if it is not one or does not fit an int.
bool parse_int(const char* s, int& out) {
    if (s == nullptr || *s == '\0') return false;
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(s, &end, 10);
    if (errno != 0 || end == s || *end != '\0') return false;
    if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) return false;
    out = static_cast<int>(v);
    return true;
}

void usage(const char* prog) {
    std::fprintf(stderr,
                 "usage: %s [N] [steps]\n"
                 "  N      lattice size, N^3 periodic box (integer >= 40, default 120)\n"
                 "  steps  timed lattice steps per repetition (integer >= 1, default 15)\n"
                 "threads: OMP_NUM_THREADS\n",
                 prog);
}

// STREAM-like triad a = b + s c over arrays much larger than the caches (3 x 256 MiB), as in
// lbm_bench; counts 3 x 8 bytes per element (no write-allocate traffic).
class Triad {
public:
    Triad() : a_(n_, 0.0), b_(n_, 1.0), c_(n_, 2.0) {}
    double run_gb_per_s() {
        const long n = static_cast<long>(n_);
        const double t0 = now();
#pragma omp parallel for schedule(static)
        for (long i = 0; i < n; ++i) a_[i] = b_[i] + 3.0 * c_[i];
        const double t = now() - t0;
        if (a_[n_ / 2] != 7.0) std::abort();
        return 3.0 * 8.0 * static_cast<double>(n_) / t / 1e9;
    }

private:
    size_t n_ = size_t(1) << 25;
    std::vector<double> a_, b_, c_;
};

// Copy of the packing with every sphere moved by a random vector shorter than kMaxMove.
lbm::ParticleSet displaced(const lbm::ParticleSet& base, int N, std::mt19937_64& rng) {
    lbm::ParticleSet p = base;
    std::uniform_real_distribution<double> U(-kMaxMove, kMaxMove);
    const double n = static_cast<double>(N);
    for (long i = 0; i < p.size(); ++i) {
        double d[3], d2;
        do {
            for (double& v : d) v = U(rng);
            d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        } while (d2 >= kMaxMove * kMaxMove);
        for (int k = 0; k < 3; ++k) p.pos[3 * i + k] = wrap(p.pos[3 * i + k] + d[k], n);
    }
    return p;
}

// Lattice-discretised solid volume of a subset of spheres, as a fraction of the box.
double lattice_fraction(int N, const lbm::ParticleSet& all, long first, long count, double tau) {
    lbm::ParticleSet s;
    for (long i = first; i < first + count; ++i) add_sphere(s, &all.pos[3 * i], all.radius[i]);
    std::vector<lbm::CoupledCell> cells;
    std::vector<lbm::Share> shares;
    lbm::CouplingWorkspace work;
    lbm::CouplingStats st;
    std::vector<int> slot(static_cast<size_t>(N) * N * N, -1);
    lbm::build_coupled_cells({N, N, N}, {true, true, true}, s, lbm::Weighting::NobleTorczynski,
                             tau, slot, cells, shares, work, st);
    const double n = static_cast<double>(N);
    return st.solid_volume / (n * n * n);
}

// Timed set_particles: own wall clock and the lattice's update_seconds.
std::pair<double, double> timed_set(lbm::LatticeBase& lat, const lbm::ParticleSet& p) {
    const double t0 = now();
    lat.set_particles(p);
    const double t = now() - t0;
    return {t, lat.coupling_stats().update_seconds};
}

// Minimal JSON writer for a flat object of numbers.
struct Json {
    std::vector<std::pair<std::string, std::string>> kv;
    void num(const char* k, double v) {
        char b[64];
        if (std::isfinite(v))
            std::snprintf(b, sizeof b, "%.6g", v);
        else
            std::snprintf(b, sizeof b, "null");
        kv.emplace_back(k, b);
    }
    void integer(const char* k, long v) { kv.emplace_back(k, std::to_string(v)); }
    void boolean(const char* k, bool v) { kv.emplace_back(k, v ? "true" : "false"); }
    bool write(const std::string& path) const {
        std::FILE* f = std::fopen(path.c_str(), "w");
        if (!f) return false;
        std::fprintf(f, "{\n");
        for (size_t i = 0; i < kv.size(); ++i)
            std::fprintf(f, "  \"%s\": %s%s\n", kv[i].first.c_str(), kv[i].second.c_str(),
                         i + 1 < kv.size() ? "," : "");
        std::fprintf(f, "}\n");
        return std::fclose(f) == 0;
    }
};

int run(int N, int steps) {
    const double t_start = now();
    const double cells = static_cast<double>(N) * N * N;
    const double tau = 0.8;
    std::printf("psc_bench: partially saturated cells vs plain fluid, same run\n");
    std::printf("  lattice %d^3 = %.0f cells, double, TRT tau = %.2f, body force 1e-6 in x, "
                "periodic\n",
                N, cells, tau);
    std::printf("  %d timed steps per repetition, best of %d interleaved repetitions, "
                "%d OpenMP threads\n\n",
                steps, kReps, lbm::num_threads());

    // ---- packing ----
    const double tp0 = now();
    const Packing pk = make_packing(N);
    const double t_pack = now() - tp0;
    const double dc_nominal = N / 4.0;
    const double f_coarse_lat = lattice_fraction(N, pk.set, 0, pk.n_coarse, tau);
    const double f_fine_lat = lattice_fraction(N, pk.set, pk.n_coarse, pk.n_fine, tau);
    const double nn_gap = (N / static_cast<double>(kBccCells)) * std::sqrt(3.0) / 2.0 -
                          2.0 * pk.r_coarse;
    std::printf("Packing (built in %.2f s, seed %llu)\n", t_pack, kSeed);
    std::printf("  coarse: %ld spheres on a periodic BCC lattice (%d^3 cubic cells of %.2f), "
                "nominal Dc = N/4 = %.2f,\n",
                pk.n_coarse, kBccCells, N / static_cast<double>(kBccCells), dc_nominal);
    std::printf("          radius scaled to %.3f (diameter %.3f) for %.0f%% volume; "
                "nearest-neighbour gap %.2f cells\n",
                pk.r_coarse, 2.0 * pk.r_coarse, 100.0 * kCoarseTarget, nn_gap);
    std::printf("  fine:   %ld spheres of diameter Dc/10 = %.3f at random in the pore space "
                "(%ld tries%s)\n",
                pk.n_fine, 2.0 * pk.r_fine, pk.attempts,
                pk.capped ? ", stopped at the 25,000 cap"
                          : (pk.attempts >= kMaxAttempts ? ", stopped at the try limit" : ""));
    std::printf("  volume fractions        sphere volumes   lattice (sum of eps)\n");
    std::printf("    coarse                %8.4f          %8.4f\n", pk.coarse_fraction,
                f_coarse_lat);
    std::printf("    fine (target %.4f)  %8.4f          %8.4f\n", pk.fine_target,
                pk.fine_fraction, f_fine_lat);
    std::printf("    fines by mass         %8.4f\n",
                pk.fine_fraction / (pk.fine_fraction + pk.coarse_fraction));
    std::printf("    total solid           %8.4f          %8.4f\n\n",
                pk.coarse_fraction + pk.fine_fraction, f_coarse_lat + f_fine_lat);

    // ---- lattices ----
    lbm::LatticeConfig cfg;
    cfg.shape = {N, N, N};
    cfg.tau = tau;
    cfg.collision = lbm::Collision::TRT;
    cfg.body_force = {1e-6, 0.0, 0.0};
    auto plain = lbm::make_lattice(cfg, lbm::Precision::Double);
    cfg.skip_interior_cells = true;
    auto skip = lbm::make_lattice(cfg, lbm::Precision::Double);
    cfg.skip_interior_cells = false;
    auto noskip = lbm::make_lattice(cfg, lbm::Precision::Double);
    const auto first_skip = timed_set(*skip, pk.set);
    const auto first_noskip = timed_set(*noskip, pk.set);
    const lbm::CouplingStats st = skip->coupling_stats();
    const lbm::CouplingStats st_ns = noskip->coupling_stats();
    for (auto* l : {plain.get(), skip.get(), noskip.get()}) l->step(1);  // warm-up

    // ---- interleaved timings: triad, plain, skip, noskip ----
    double bw = 0.0;
    double t_plain = 1e300, t_skip = 1e300, t_noskip = 1e300;
    {
        Triad triad;
        triad.run_gb_per_s();  // first touch
        auto timed_steps = [steps](lbm::LatticeBase& l) {
            const double t0 = now();
            l.step(steps);
            return now() - t0;
        };
        for (int rep = 0; rep < kReps; ++rep) {
            bw = std::max(bw, triad.run_gb_per_s());
            t_plain = std::min(t_plain, timed_steps(*plain));
            t_skip = std::min(t_skip, timed_steps(*skip));
            t_noskip = std::min(t_noskip, timed_steps(*noskip));
        }
    }
    double drag = 0.0;
    for (size_t i = 0; i < skip->particle_forces().size(); i += 3) drag += skip->particle_forces()[i];
    t_plain /= steps;
    t_skip /= steps;
    t_noskip /= steps;
    const double mlups_plain = cells / t_plain / 1e6;
    const double mlups_skip = cells / t_skip / 1e6;
    const double mlups_noskip = cells / t_noskip / 1e6;
    const double bytes = plain->bytes_per_cell_update();
    const double roofline = mlups_plain * 1e6 * bytes / (bw * 1e9);

    // ---- geometry update after small moves ----
    std::mt19937_64 rng(kSeed + 1);
    // (on the skip lattice, the default configuration; the noskip lattice is freed first)
    noskip.reset();
    plain.reset();
    double g_wall = 1e300, g_stat = 1e300, g_build = 1e300;
    for (int rep = 0; rep < kReps; ++rep) {
        const lbm::ParticleSet moved = displaced(pk.set, N, rng);
        const auto a = timed_set(*skip, moved);
        g_wall = std::min(g_wall, a.first);
        g_stat = std::min(g_stat, a.second);
        std::vector<lbm::CoupledCell> table;
        std::vector<lbm::Share> shares;
        lbm::CouplingWorkspace work;
        lbm::CouplingStats bst;
        std::vector<int> slot(static_cast<size_t>(N) * N * N, -1);
        const double tb0 = now();
        lbm::build_coupled_cells({N, N, N}, {true, true, true}, moved,
                                 lbm::Weighting::NobleTorczynski, tau, slot, table, shares, work,
                                 bst);
        g_build = std::min(g_build, now() - tb0);
    }
    const lbm::CouplingStats st_moved = skip->coupling_stats();
    skip->step(1);  // the moved geometry still runs (untimed)

    // ---- derived ----
    const double f_c = static_cast<double>(st.coupled_cells) / cells;   // all cells with eps > 0
    const double f_cov = static_cast<double>(st.covered_cells) / cells; // eps = 1 (subset)
    const double f_int = static_cast<double>(st.interior_cells) / cells;  // skipped (subset)
    const double f_cu = f_c - f_int;                                     // coupled and updated
    const double ratio_skip = (t_skip - t_plain * (1.0 - f_cu - f_int)) / (t_plain * f_cu);
    const double ratio_noskip = (t_noskip - t_plain * (1.0 - f_c)) / (t_plain * f_c);
    const double speedup = t_noskip / t_skip;
    const double g_frac = g_wall / t_skip;

    std::printf("Coupled cells (fractions of the %.0f lattice cells)\n", cells);
    std::printf("  coupled (0 < eps)          %9ld  %.4f\n", st.coupled_cells, f_c);
    std::printf("    of which fully covered   %9ld  %.4f\n", st.covered_cells, f_cov);
    std::printf("    of which interior        %9ld  %.4f   (skipped with skip_interior_cells)\n",
                st.interior_cells, f_int);
    std::printf("  coupled and updated        %9ld  %.4f   (skip case)\n",
                st.coupled_cells - st.interior_cells, f_cu);
    std::printf("  plain fluid cells          %9ld  %.4f\n",
                static_cast<long>(cells) - st.coupled_cells, 1.0 - f_c);
    std::printf("  cells shared by > %d spheres %7ld; most spheres in one cell %d; "
                "interior without skipping %ld\n\n",
                lbm::CoupledCell::kMaxShare, st.overflow_cells, st.max_share, st_ns.interior_cells);

    std::printf("Throughput (best of %d x %d steps; MLUPS = lattice cells per second / 1e6)\n",
                kReps, steps);
    std::printf("  triad bandwidth            %8.2f GB/s  (a = b + 3c, 3 x 8 B per element)\n", bw);
    std::printf("  case                         MLUPS   s/step   vs plain\n");
    std::printf("  plain fluid               %8.2f  %7.4f   %6.3f\n", mlups_plain, t_plain, 1.0);
    std::printf("  packed, skip interior     %8.2f  %7.4f   %6.3f\n", mlups_skip, t_skip,
                t_skip / t_plain);
    std::printf("  packed, no skipping       %8.2f  %7.4f   %6.3f\n", mlups_noskip, t_noskip,
                t_noskip / t_plain);
    std::printf("  plain: %.0f B per cell update -> %.2f GB/s = %.3f of the triad roofline\n",
                bytes, mlups_plain * bytes / 1e3, roofline);
    std::printf("  sum of x forces on the spheres after the timed steps: %.4g (finite check)\n\n",
                drag);

    std::printf("Geometry update: set_particles for all %ld spheres\n", pk.set.size());
    std::printf("                                wall clock   update_seconds   steps' worth\n");
    std::printf("  first call, skip lattice      %8.4f s     %8.4f s        %6.3f\n",
                first_skip.first, first_skip.second, first_skip.first / t_skip);
    std::printf("  first call, noskip lattice    %8.4f s     %8.4f s        %6.3f\n",
                first_noskip.first, first_noskip.second, first_noskip.first / t_noskip);
    std::printf("  moved < %.1f cell, skip lat.  %8.4f s     %8.4f s        %6.3f  (best of %d)\n",
                kMaxMove, g_wall, g_stat, g_frac, kReps);
    std::printf("  of which the coupled-cell table alone (build_coupled_cells, timed\n"
                "  separately on the same moved packings)  %8.4f s        %6.3f\n",
                g_build, g_build / t_skip);
    std::printf("  (steps' worth = update time / one packed step of the same lattice;\n"
                "   after the last move: %ld coupled, %ld interior cells)\n\n",
                st_moved.coupled_cells, st_moved.interior_cells);

    std::printf("Derived ratios\n");
    std::printf("  coupled-cell cost (relative to a plain fluid cell), skip case:   %7.3f\n",
                ratio_skip);
    std::printf("  coupled-cell cost (relative to a plain fluid cell), no skipping: %7.3f\n",
                ratio_noskip);
    std::printf("    = (t_packed - t_plain (1 - f_coupled - f_skipped)) / (t_plain f_coupled),\n"
                "    t = time per step, f = fractions of lattice cells: the packed step minus\n"
                "    what its plain fluid cells would cost at the plain rate, per coupled cell\n"
                "    updated, in units of one plain cell update. Skipped cells are taken as free.\n"
                "    f_coupled = coupled cells that are updated (%.4f skip, %.4f no skip),\n"
                "    f_skipped = interior cells (%.4f skip, 0 no skip); coupling_stats counts the\n"
                "    interior cells among its coupled cells, so they are subtracted once.\n",
                f_cu, f_c, f_int);
    std::printf("  speed-up from skipping interior cells, t_noskip / t_skip:        %7.3f\n",
                speedup);
    std::printf("  plain fluid, fraction of the triad roofline:                     %7.3f\n",
                roofline);
    std::printf("  geometry update after small moves / one packed step (skip):      %7.3f\n",
                g_frac);

    Json js;
    js.num("triad_gb_per_s", bw);
    js.num("plain_mlups", mlups_plain);
    js.num("packed_mlups_skip", mlups_skip);
    js.num("packed_mlups_noskip", mlups_noskip);
    js.num("coupled_fraction", f_c);
    js.num("coupled_updated_fraction", f_cu);
    js.num("covered_fraction", f_cov);
    js.num("interior_fraction", f_int);
    js.num("coarse_fraction", pk.coarse_fraction);
    js.num("fine_fraction", pk.fine_fraction);
    js.num("coarse_fraction_lattice", f_coarse_lat);
    js.num("fine_fraction_lattice", f_fine_lat);
    js.integer("n_coarse", pk.n_coarse);
    js.integer("n_fine", pk.n_fine);
    js.num("coarse_diameter", 2.0 * pk.r_coarse);
    js.num("fine_diameter", 2.0 * pk.r_fine);
    js.num("geometry_update_s", g_wall);
    js.num("geometry_update_stats_s", g_stat);
    js.num("geometry_first_call_s", first_skip.first);
    js.num("geometry_table_build_s", g_build);
    js.num("geometry_update_per_step_fraction", g_frac);
    js.num("coupled_cell_cost_ratio", ratio_skip);
    js.num("coupled_cell_cost_ratio_noskip", ratio_noskip);
    js.num("skip_speedup", speedup);
    js.num("plain_roofline_fraction", roofline);
    js.num("bytes_per_cell_update", bytes);
    js.integer("overflow_cells", st.overflow_cells);
    js.integer("threads", lbm::num_threads());
    js.integer("N", N);
    js.integer("steps", steps);
    const std::string dir = "out/bench";
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    const std::string path = dir + "/psc.json";
    if (ec || !js.write(path)) {
        std::fprintf(stderr, "psc_bench: cannot write %s%s%s\n", path.c_str(),
                     ec ? ": " : "", ec ? ec.message().c_str() : "");
        return 1;
    }
    std::printf("\nwrote %s; total run time %.1f s\n", path.c_str(), now() - t_start);
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    int N = 120, steps = 15;
    if (argc > 1 && (!std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "--help"))) {
        usage(argv[0]);
        return 0;
    }
    if (argc > 3) {
        std::fprintf(stderr, "psc_bench: error: too many arguments (%d given, at most 2)\n",
                     argc - 1);
        usage(argv[0]);
        return 2;
    }
    if (argc > 1 && (!parse_int(argv[1], N) || N < 40)) {
        std::fprintf(stderr, "psc_bench: error: N = '%s' must be an integer >= 40\n", argv[1]);
        usage(argv[0]);
        return 2;
    }
    if (argc > 2 && (!parse_int(argv[2], steps) || steps < 1)) {
        std::fprintf(stderr, "psc_bench: error: steps = '%s' must be an integer >= 1\n", argv[2]);
        usage(argv[0]);
        return 2;
    }
    try {
        return run(N, steps);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "psc_bench: error: %s\n", e.what());
        return 1;
    }
}
