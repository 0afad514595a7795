// Quick throughput probe: MLUPS of the plain-fluid sweep next to a STREAM-like triad measured in
// the same run, so that the ratio (fraction of the bandwidth roofline) is meaningful.
// Usage: lbm_bench [N] [steps]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "lbm/lattice.hpp"

namespace {

double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Triad a = b + s c over arrays much larger than the caches; best of several repetitions.
double triad_gb_per_s() {
    const size_t n = size_t(1) << 25;  // 3 x 256 MiB
    std::vector<double> a(n, 0.0), b(n, 1.0), c(n, 2.0);
    double best = 0;
    for (int rep = 0; rep < 5; ++rep) {
        const double t0 = now();
#pragma omp parallel for schedule(static)
        for (long i = 0; i < long(n); ++i) a[i] = b[i] + 3.0 * c[i];
        const double t = now() - t0;
        best = std::max(best, 3.0 * 8.0 * double(n) / t / 1e9);
    }
    if (a[n / 2] != 7.0) std::abort();
    return best;
}

}  // namespace

int main(int argc, char** argv) {
    const int N = argc > 1 ? std::atoi(argv[1]) : 96;
    const int steps = argc > 2 ? std::atoi(argv[2]) : 40;
    const double bw = triad_gb_per_s();
    std::printf("triad bandwidth: %.1f GB/s (%d threads)\n", bw, lbm::num_threads());
    for (auto p : {lbm::Precision::Double, lbm::Precision::Float})
        for (auto col : {lbm::Collision::BGK, lbm::Collision::TRT}) {
            lbm::LatticeConfig cfg;
            cfg.shape = {N, N, N};
            cfg.tau = 0.8;
            cfg.collision = col;
            auto lat = lbm::make_lattice(cfg, p);
            lat->step(3);
            const double t0 = now();
            lat->step(steps);
            const double t = now() - t0;
            const double mlups = double(lat->cells()) * steps / t / 1e6;
            const double gbs = mlups * 1e6 * lat->bytes_per_cell_update() / 1e9;
            std::printf("%-6s %-3s  %7.1f MLUPS  %6.1f GB/s  roofline fraction %.2f\n",
                        p == lbm::Precision::Double ? "double" : "float",
                        col == lbm::Collision::BGK ? "BGK" : "TRT", mlups, gbs, gbs / bw);
        }
    return 0;
}
