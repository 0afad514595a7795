// The lattice in slabs over MPI ranks (lbm/slab.hpp): per rank, the time of the sweep and of the
// halo exchange per step and the bytes it sends, against one lattice of the whole shape run by
// rank 0 alone in the same job (before the slabs, with the same thread count).
//
// Usage: mpirun -np P build/bench/slab_bench [N [float|double] [steps]]
//   an N^3 lattice (default 120, float, 20 steps), pressure faces on z, walls on x and y.
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <vector>

#include "lbm/lattice.hpp"
#include "lbm/slab.hpp"

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

int run(int N, bool single, int steps) {
    int rank, ranks;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &ranks);
    lbm::LatticeConfig cfg;
    cfg.shape = {N, N, N};
    cfg.collision = lbm::Collision::TRT;
    cfg.tau = 0.8;
    cfg.boundary = {lbm::Boundary::Wall, lbm::Boundary::Wall, lbm::Boundary::Pressure};
    cfg.rho_low = 1.001;
    cfg.rho_high = 0.999;
    const lbm::Precision prec = single ? lbm::Precision::Float : lbm::Precision::Double;
    double t_one = 0.0;
    if (rank == 0) {
        auto lat = lbm::make_lattice(cfg, prec);
        lat->step(2);
        const double t0 = now();
        lat->step(steps);
        t_one = (now() - t0) / steps;
    }
    MPI_Barrier(MPI_COMM_WORLD);
    lbm::SlabLattice s(cfg, prec, MPI_COMM_WORLD);
    s.step(2);
    const lbm::SlabTiming t0 = s.timing();
    MPI_Barrier(MPI_COMM_WORLD);
    const double w0 = now();
    s.step(steps);
    const double wall = (now() - w0) / steps;
    const lbm::SlabTiming t1 = s.timing();
    const double mine[3] = {(t1.sweep_seconds - t0.sweep_seconds) / steps,
                            (t1.exchange_seconds - t0.exchange_seconds) / steps, t1.bytes_per_step};
    std::vector<double> all(static_cast<size_t>(3 * ranks));
    MPI_Gather(mine, 3, MPI_DOUBLE, all.data(), 3, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    if (rank == 0) {
        std::printf("slab_bench: %d^3 %s, TRT, walls on x and y, pressure faces on z; %d ranks, %d threads each, %d steps\n",
                    N, single ? "float" : "double", ranks, lbm::num_threads(), steps);
        std::printf("  one lattice on rank 0 alone: %.4f s per step\n", t_one);
        std::printf("  slabs: %.4f s per step (wall clock), %.3f of the one lattice's\n", wall, wall / t_one);
        std::printf("  rank  planes  sweep (s)  exchange (s)  exchange share  halo bytes per step\n");
        for (int r = 0; r < ranks; ++r) {
            const double* a = &all[size_t(3 * r)];
            const int planes = int(long(r + 1) * N / ranks - long(r) * N / ranks);
            std::printf("  %4d  %6d  %9.4f  %12.5f  %14.3f  %19.0f\n", r, planes, a[0], a[1], a[1] / (a[0] + a[1]), a[2]);
        }
        std::printf("  a plane's population bytes: %.0f (19 values of %d bytes per cell)\n",
                    19.0 * N * N * (single ? 4 : 8), single ? 4 : 8);
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    MPI_Init(&argc, &argv);
    int N = 120, steps = 20;
    bool single = true;
    int a = 1;
    if (a < argc) N = std::atoi(argv[a++]);
    if (a < argc && (!std::strcmp(argv[a], "float") || !std::strcmp(argv[a], "double"))) single = !std::strcmp(argv[a++], "float");
    if (a < argc) steps = std::atoi(argv[a++]);
    int rc = 0;
    if (N < 4 || steps < 1 || a < argc) {
        std::fprintf(stderr, "usage: mpirun -np P %s [N >= 4 [float|double] [steps >= 1]]\n", argv[0]);
        rc = 2;
    } else {
        try {
            rc = run(N, single, steps);
        } catch (const std::exception& e) {
            std::fprintf(stderr, "slab_bench: error: %s\n", e.what());
            rc = 1;
        }
    }
    MPI_Finalize();
    return rc;
}
