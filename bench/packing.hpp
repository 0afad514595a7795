// The dense binary packing of the benchmarks (psc_bench, lbm_bench), on an N^3 periodic box:
// coarse spheres on a body-centred-cubic lattice of 3 x 3 x 3 cubic cells (54 spheres, nominal
// diameter Dc = N/4, radius scaled so that they fill 40% of the volume) and fine spheres of
// diameter Dc/10 added at random (fixed seed) in the pore space, without overlaps, until they
// fill 0.3/0.7 of the coarse volume (30% fines by mass) or number 25,000 (another fine radius
// and cap can be given).
#pragma once

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "lbm/psc.hpp"

namespace yadelbm_bench {

constexpr double kPi = 3.14159265358979323846;
constexpr double kCoarseTarget = 0.40;           // coarse volume fraction
constexpr double kFineToCoarse = 0.3 / 0.7;      // Vf / Vc: 30% fines by mass, equal density
constexpr long kMaxFines = 25000;
constexpr long kMaxAttempts = 20000000;          // random insertion tries for the fines
constexpr int kBccCells = 3;                     // cubic BCC cells per axis: 2 * 27 = 54 spheres
constexpr unsigned long long kSeed = 20240611ULL;

inline double sphere_volume(double r) { return 4.0 / 3.0 * kPi * r * r * r; }

inline double wrap(double x, double n) {
    double y = std::fmod(x, n);
    if (y < 0.0) y += n;
    if (y >= n) y -= n;
    return y;
}

// Minimum-image squared distance on the periodic N^3 box.
inline double dist2(const double* p, const double* q, double n) {
    double s = 0.0;
    for (int k = 0; k < 3; ++k) {
        double d = p[k] - q[k];
        d -= n * std::round(d / n);
        s += d * d;
    }
    return s;
}

struct Packing {
    lbm::ParticleSet set;   // coarse spheres first, then the fines
    long n_coarse = 0, n_fine = 0;
    double r_coarse = 0.0, r_fine = 0.0;
    double coarse_fraction = 0.0, fine_fraction = 0.0;  // analytic sphere volumes / N^3
    double fine_target = 0.0;                           // wanted fine volume fraction
    long attempts = 0;
    bool capped = false;                                // stopped at kMaxFines
};

inline void add_sphere(lbm::ParticleSet& s, const double* x, double r) {
    for (int k = 0; k < 3; ++k) {
        s.pos.push_back(x[k]);
        s.vel.push_back(0.0);
        s.omega.push_back(0.0);
    }
    s.radius.push_back(r);
}

// r_fine <= 0: diameter Dc / 10 with the nominal Dc = N / 4.
inline Packing make_packing(int N, double r_fine = 0.0, long max_fines = kMaxFines) {
    Packing pk;
    const double n = static_cast<double>(N);
    const double box = n * n * n;
    const double a = n / kBccCells;  // BCC cube edge; 3 a = N keeps the arrangement periodic
    const int nc = 2 * kBccCells * kBccCells * kBccCells;
    pk.r_coarse = std::cbrt(kCoarseTarget * box / (nc * sphere_volume(1.0)));
    const double off = 0.25 * a;
    for (int k = 0; k < kBccCells; ++k)
        for (int j = 0; j < kBccCells; ++j)
            for (int i = 0; i < kBccCells; ++i)
                for (int b = 0; b < 2; ++b) {
                    const double h = b ? 0.5 * a : 0.0;
                    const double x[3] = {off + i * a + h, off + j * a + h, off + k * a + h};
                    add_sphere(pk.set, x, pk.r_coarse);
                }
    pk.n_coarse = nc;
    pk.coarse_fraction = nc * sphere_volume(pk.r_coarse) / box;

    pk.r_fine = r_fine > 0.0 ? r_fine : 0.5 * (n / 4.0) / 10.0;
    const double rf = pk.r_fine;
    pk.fine_target = kFineToCoarse * pk.coarse_fraction;
    const double vf = sphere_volume(rf);
    const long want = std::min(max_fines, static_cast<long>(std::ceil(pk.fine_target * box / vf)));

    // Cell list for fine-fine checks: cells at least one fine diameter wide (G >= 3 for N >= 40).
    const int G = std::max(3, static_cast<int>(std::floor(n / (2.0 * rf))));
    const double cs = n / G;
    std::vector<std::vector<int>> grid(static_cast<size_t>(G) * G * G);
    auto gcell = [&](double x) { return std::min(G - 1, static_cast<int>(x / cs)); };
    const double cc2 = (pk.r_coarse + rf) * (pk.r_coarse + rf);
    const double ff2 = 4.0 * rf * rf;

    std::mt19937_64 rng(kSeed);
    std::uniform_real_distribution<double> U(0.0, n);
    std::vector<double> fines;  // 3 per fine
    long placed = 0;
    while (placed < want && pk.attempts < kMaxAttempts) {
        ++pk.attempts;
        const double x[3] = {U(rng), U(rng), U(rng)};
        bool ok = true;
        for (long c = 0; c < nc && ok; ++c) ok = dist2(x, &pk.set.pos[3 * c], n) >= cc2;
        if (!ok) continue;
        const int g[3] = {gcell(x[0]), gcell(x[1]), gcell(x[2])};
        for (int dz = -1; dz <= 1 && ok; ++dz)
            for (int dy = -1; dy <= 1 && ok; ++dy)
                for (int dx = -1; dx <= 1 && ok; ++dx) {
                    const int q[3] = {(g[0] + dx + G) % G, (g[1] + dy + G) % G,
                                      (g[2] + dz + G) % G};
                    for (int f : grid[static_cast<size_t>(q[0] + G * (q[1] + G * q[2]))])
                        if (dist2(x, &fines[3 * static_cast<size_t>(f)], n) < ff2) {
                            ok = false;
                            break;
                        }
                }
        if (!ok) continue;
        grid[static_cast<size_t>(g[0] + G * (g[1] + G * g[2]))].push_back(static_cast<int>(placed));
        fines.insert(fines.end(), x, x + 3);
        add_sphere(pk.set, x, rf);
        ++placed;
    }
    pk.n_fine = placed;
    pk.capped = placed == max_fines && double(max_fines) * vf < pk.fine_target * box;
    pk.fine_fraction = static_cast<double>(placed) * vf / box;
    return pk;
}

}  // namespace yadelbm_bench
