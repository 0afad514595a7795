// Two versions of the lattice timed side by side in one process (bench/side_by_side.sh): the
// lattice of a given commit (A) and of the working tree (B), built twice from this file under
// different namespaces, stepped in turn so that both see the same machine load.
//
// Built with -DSIDE_IMPL=implA or implB (and -Dlbm=lbmA ...): the timed steps of that version.
// Built with -DSIDE_MAIN: the driver, which alternates the two.
//
// For each precision: the plain-fluid and packing update rates (120^3 by default, TRT,
// tau = 0.8, body force on, interior cells updated, as lbm_bench), their ratio, and the
// geometry update (set_particles after moving every sphere by 0.003 cells), best of the
// repetitions. With SIDE_BOUNDARY=walls in the environment, the boxes have wall faces on every
// axis (the YADE engine's default) instead of periodic ones; with SIDE_PRECISION=float or double,
// only that precision is timed.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#if defined(SIDE_IMPL)
#include "lbm/lattice.hpp"
#include "packing.hpp"

#define SIDE_CAT2(a, b) a##b
#define SIDE_CAT(a, b) SIDE_CAT2(a, b)

namespace {
std::unique_ptr<lbm::LatticeBase> lattices[2][2];  // [float][packing]
yadelbm_bench::Packing& packing_of(int n) {
    static auto packing = yadelbm_bench::make_packing(n);
    return packing;
}
}  // namespace

// Seconds per step of `steps` steps (kind 0 plain, 1 packing; prec 0 double, 1 float).
extern "C" double SIDE_IMPL(int n, int prec, int kind, int steps, int threads) {
    lbm::set_num_threads(threads);
    auto& packing = packing_of(n);
    auto& lat = lattices[prec][kind];
    if (!lat) {
        lbm::LatticeConfig cfg;
        cfg.shape = {n, n, n};
        cfg.tau = 0.8;
        cfg.collision = lbm::Collision::TRT;
        cfg.body_force = {1e-6, 0, 0};
        cfg.skip_interior_cells = false;
        const char* b = std::getenv("SIDE_BOUNDARY");
        if (b && std::string(b) == "walls") cfg.boundary = {lbm::Boundary::Wall, lbm::Boundary::Wall, lbm::Boundary::Wall};
        lat = lbm::make_lattice(cfg, prec ? lbm::Precision::Float : lbm::Precision::Double);
        if (kind) lat->set_particles(packing.set);
        lat->step(1);
    }
    const auto t0 = std::chrono::steady_clock::now();
    lat->step(steps);
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / steps;
}

// Seconds of one geometry update of the packing lattice, every sphere moved by 0.003 cells.
extern "C" double SIDE_CAT(SIDE_IMPL, _geometry)(int n, int prec, int threads) {
    lbm::set_num_threads(threads);
    auto& packing = packing_of(n);
    for (auto& x : packing.set.pos) x += 0.003;
    const auto t0 = std::chrono::steady_clock::now();
    lattices[prec][1]->set_particles(packing.set);
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
#endif

#if defined(SIDE_MAIN)
extern "C" double implA(int, int, int, int, int);
extern "C" double implB(int, int, int, int, int);
extern "C" double implA_geometry(int, int, int);
extern "C" double implB_geometry(int, int, int);

int main(int argc, char** argv) {
    const int n = argc > 1 ? std::atoi(argv[1]) : 120;
    const int reps = argc > 2 ? std::atoi(argv[2]) : 10;
    const int threads = argc > 3 ? std::atoi(argv[3]) : 2;
    if (n < 40 || reps < 1 || threads < 1) {
        std::fprintf(stderr, "usage: %s [N >= 40] [repetitions >= 1] [threads >= 1]\n", argv[0]);
        return 2;
    }
    constexpr int steps = 8;
    double (*step[2])(int, int, int, int, int) = {implA, implB};
    double (*geometry[2])(int, int, int) = {implA_geometry, implB_geometry};
    double best[2][2][2], geo[2][2];
    for (auto& a : best)
        for (auto& b : a)
            for (auto& c : b) c = 1e30;
    for (auto& a : geo)
        for (auto& b : a) b = 1e30;
    const char* only = std::getenv("SIDE_PRECISION");
    const int p0 = only && std::string(only) == "float" ? 1 : 0;
    const int p1 = only && std::string(only) == "double" ? 1 : 2;
    const char* bnd = std::getenv("SIDE_BOUNDARY");
    const bool walls = bnd && std::string(bnd) == "walls";
    std::printf("side by side: A = the given commit, B = the working tree; %d^3 cells, %s, %d threads, best of %d\n",
                n, walls ? "wall faces on every axis" : "periodic", threads, reps);
    for (int r = 0; r < reps; ++r) {
        for (int p = p0; p < p1; ++p)
            for (int k = 0; k < 2; ++k)
                for (int j = 0; j < 2; ++j) {
                    const int v = (j + r) % 2;  // A first in even repetitions, B first in odd ones
                    best[v][p][k] = std::min(best[v][p][k], step[v](n, p, k, steps, threads));
                }
        for (int p = p0; p < p1; ++p)
            for (int j = 0; j < 2; ++j) {
                const int v = (j + r) % 2;
                geo[v][p] = std::min(geo[v][p], geometry[v](n, p, threads));
            }
        std::fprintf(stderr, "  repetition %d of %d done\n", r + 1, reps);
    }
    const double cells = double(n) * n * n;
    for (int p = p0; p < p1; ++p)
        for (int v = 0; v < 2; ++v)
            std::printf("%s %-6s plain %7.1f MLUPS  packing %7.1f MLUPS  packing/plain %.2f  geometry %6.1f ms\n",
                        v ? "B" : "A", p ? "float" : "double", cells / best[v][p][0] / 1e6,
                        cells / best[v][p][1] / 1e6, best[v][p][1] / best[v][p][0], geo[v][p] * 1e3);
    for (int p = p0; p < p1; ++p)
        std::printf("%-6s geometry B / A %.3f; geometry / packing step: A %.2f, B %.2f\n", p ? "float" : "double",
                    geo[1][p] / geo[0][p], geo[0][p] / best[0][p][1], geo[1][p] / best[1][p][1]);
    return 0;
}
#endif
