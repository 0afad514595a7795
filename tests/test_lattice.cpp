// Unit tests of the lattice core: invariants, conservation of each collision operator, forcing,
// float/double equivalence, equivalence of the interior (fast) and general link paths,
// solid-cell bounce-back against wall faces, instability detection and bad input.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <string>

#include "lbm/errors.hpp"
#include "lbm/lattice.hpp"
#include "memory_limits.hpp"

namespace {

using lbm::Boundary;
using lbm::Collision;
using lbm::D3Q19;
using lbm::LatticeConfig;
using lbm::Precision;

void report(const char* what, double measured, double tol) {
    std::printf("  %-58s measured %.3e  tolerance %.1e\n", what, measured, tol);
}

TEST(Descriptor, Invariants) {
    double s = 0, m1[3] = {0, 0, 0}, m2[3][3] = {};
    for (int i = 0; i < D3Q19::Q; ++i) {
        s += D3Q19::w[i];
        for (int a = 0; a < 3; ++a) {
            m1[a] += D3Q19::w[i] * D3Q19::c[i][a];
            for (int b = 0; b < 3; ++b) m2[a][b] += D3Q19::w[i] * D3Q19::c[i][a] * D3Q19::c[i][b];
        }
        const int o = D3Q19::opp(i);
        EXPECT_EQ(D3Q19::opp(o), i);
        for (int a = 0; a < 3; ++a) EXPECT_EQ(D3Q19::c[o][a], -D3Q19::c[i][a]);
    }
    double err = std::abs(s - 1.0);
    for (int a = 0; a < 3; ++a) {
        err = std::max(err, std::abs(m1[a]));
        for (int b = 0; b < 3; ++b) err = std::max(err, std::abs(m2[a][b] - (a == b ? D3Q19::cs2 : 0.0)));
    }
    report("max |sum w - 1|, |sum w c|, |sum w cc - cs2 I|", err, 1e-15);
    EXPECT_LE(err, 1e-15);
    EXPECT_DOUBLE_EQ(D3Q19::w[0], 1.0 / 3.0);
    EXPECT_DOUBLE_EQ(D3Q19::w[1], 1.0 / 18.0);
    EXPECT_DOUBLE_EQ(D3Q19::w[18], 1.0 / 36.0);
}

// Random, strongly non-equilibrium populations in a periodic box.
std::unique_ptr<lbm::LatticeBase> random_box(Collision col, Precision p, std::array<double, 3> force) {
    LatticeConfig cfg;
    cfg.shape = {6, 5, 7};
    cfg.tau = 0.7;
    cfg.collision = col;
    cfg.body_force = force;
    auto lat = lbm::make_lattice(cfg, p);
    std::mt19937 rng(42);
    std::uniform_real_distribution<double> d(0.5, 1.5);
    std::vector<double> f(static_cast<size_t>(D3Q19::Q) * lat->cells());
    for (int i = 0; i < D3Q19::Q; ++i)
        for (long c = 0; c < lat->cells(); ++c) f[i * lat->cells() + c] = D3Q19::w[i] * d(rng);
    lat->set_populations(f);
    return lat;
}

TEST(Collision, ConservesMassAndMomentum) {
    for (Collision col : {Collision::BGK, Collision::TRT}) {
        auto lat = random_box(col, Precision::Double, {0, 0, 0});
        const auto d0 = lat->diagnostics();
        lat->step(20);
        const auto d1 = lat->diagnostics();
        const double dm = std::abs(d1.mass - d0.mass) / d0.mass;
        double dj = 0;
        for (int k = 0; k < 3; ++k) dj = std::max(dj, std::abs(d1.momentum[k] - d0.momentum[k]) / d0.mass);
        report(col == Collision::BGK ? "BGK: relative mass change over 20 steps" : "TRT: relative mass change over 20 steps", dm, 1e-14);
        report(col == Collision::BGK ? "BGK: momentum change / mass" : "TRT: momentum change / mass", dj, 1e-14);
        EXPECT_LE(dm, 1e-14);
        EXPECT_LE(dj, 1e-14);
    }
}

TEST(Collision, GuoForcingAddsExactMomentum) {
    const std::array<double, 3> F{1e-4, -2e-5, 3e-5};
    for (Collision col : {Collision::BGK, Collision::TRT}) {
        auto lat = random_box(col, Precision::Double, F);
        const auto d0 = lat->diagnostics();
        const int n = 10;
        lat->step(n);
        const auto d1 = lat->diagnostics();
        double err = 0;
        for (int k = 0; k < 3; ++k) {
            const double expected = F[k] * double(lat->cells()) * n;
            err = std::max(err, std::abs((d1.momentum[k] - d0.momentum[k]) - expected) / (std::abs(F[0]) * double(lat->cells()) * n));
        }
        report("momentum gained vs N F t (relative)", err, 1e-10);
        EXPECT_LE(err, 1e-10);
    }
}

// A smooth decaying shear wave in double and float must agree to float accuracy.
TEST(Precision, FloatMatchesDouble) {
    for (Collision col : {Collision::BGK, Collision::TRT}) {
        LatticeConfig cfg;
        cfg.shape = {32, 32, 4};
        cfg.tau = 0.8;
        cfg.collision = col;
        auto ld = lbm::make_lattice(cfg, Precision::Double);
        auto lf = lbm::make_lattice(cfg, Precision::Float);
        std::vector<double> u(3 * static_cast<size_t>(ld->cells()), 0.0);
        const double U = 0.02;
        for (int z = 0; z < 4; ++z)
            for (int y = 0; y < 32; ++y)
                for (int x = 0; x < 32; ++x) {
                    const long c = ld->index(x, y, z);
                    u[3 * c] = U * std::sin(2 * M_PI * y / 32.0);
                    u[3 * c + 1] = 0.5 * U * std::cos(2 * M_PI * x / 32.0);
                }
        ld->initialize({}, u);
        lf->initialize({}, u);
        ld->step(200);
        lf->step(200);
        std::vector<double> rd, ud, rf, uf;
        ld->macroscopic(rd, ud);
        lf->macroscopic(rf, uf);
        double err = 0, umax = 0;
        for (size_t k = 0; k < ud.size(); ++k) {
            err = std::max(err, std::abs(ud[k] - uf[k]));
            umax = std::max(umax, std::abs(ud[k]));
        }
        double errr = 0;
        for (size_t k = 0; k < rd.size(); ++k) errr = std::max(errr, std::abs(rd[k] - rf[k]));
        report("float vs double: max |du| / max |u| after 200 steps", err / umax, 1e-4);
        report("float vs double: max |drho|", errr, 1e-6);
        EXPECT_LE(err / umax, 1e-4);
        EXPECT_LE(errr, 1e-6);
        EXPECT_DOUBLE_EQ(lf->bytes_per_cell_update(), 2 * 19 * 4 + 1);
        EXPECT_DOUBLE_EQ(ld->bytes_per_cell_update(), 2 * 19 * 8 + 1);
    }
}

// The interior (branch-free) path and the general link path must give the same flow: shifting
// a periodic initial state by half a box moves every cell between the two paths.
TEST(Streaming, InteriorAndGeneralPathsAgree) {
    const int N = 12;
    LatticeConfig cfg;
    cfg.shape = {N, N, N};
    cfg.tau = 0.9;
    cfg.collision = Collision::TRT;
    cfg.body_force = {1e-5, 0, 0};
    auto a = lbm::make_lattice(cfg), b = lbm::make_lattice(cfg);
    std::vector<double> ua(3 * static_cast<size_t>(a->cells())), ub(ua.size());
    const int s = N / 2;
    for (int z = 0; z < N; ++z)
        for (int y = 0; y < N; ++y)
            for (int x = 0; x < N; ++x) {
                const long c = a->index(x, y, z);
                const long cs = a->index((x + s) % N, (y + s) % N, (z + s) % N);
                const double v[3] = {0.03 * std::sin(2 * M_PI * (y + 0.3 * z) / N),
                                     0.02 * std::cos(2 * M_PI * x / N), 0.01 * std::sin(2 * M_PI * (x + y) / N)};
                for (int k = 0; k < 3; ++k) {
                    ua[3 * c + k] = v[k];
                    ub[3 * cs + k] = v[k];
                }
            }
    a->initialize({}, ua);
    b->initialize({}, ub);
    a->step(50);
    b->step(50);
    std::vector<double> ra, va, rb, vb;
    a->macroscopic(ra, va);
    b->macroscopic(rb, vb);
    double err = 0;
    for (int z = 0; z < N; ++z)
        for (int y = 0; y < N; ++y)
            for (int x = 0; x < N; ++x) {
                const long c = a->index(x, y, z);
                const long cs = a->index((x + s) % N, (y + s) % N, (z + s) % N);
                for (int k = 0; k < 3; ++k) err = std::max(err, std::abs(va[3 * c + k] - vb[3 * cs + k]));
            }
    report("max |u_interior - u_general| after 50 steps", err, 1e-14);
    EXPECT_LE(err, 1e-14);
}

// Both lattices started from the velocity field u (rest density), `steps` steps on: the largest
// difference of their velocities.
double max_velocity_difference(lbm::LatticeBase& a, lbm::LatticeBase& b, const std::vector<double>& u, int steps) {
    a.initialize({}, u);
    b.initialize({}, u);
    a.step(steps);
    b.step(steps);
    std::vector<double> ra, va, rb, vb;
    a.macroscopic(ra, va);
    b.macroscopic(rb, vb);
    double err = 0;
    for (size_t k = 0; k < va.size(); ++k) err = std::max(err, std::abs(va[k] - vb[k]));
    return err;
}

// The general link rules and the SIMD interior sweep (with its periodic shortcuts) give the
// same flow, for both collisions and precisions.
// Row lengths: 20 (partial first and last blocks), 37 (odd), 5 (shorter than one block) and 64
// (whole blocks only); streaming stores off (these lattices fit in the cache) and on.
TEST(Streaming, GeneralRulesMatchInteriorSweep) {
    for (int N : {20, 37, 5, 64})
    for (int streaming : {-1, 1})
    for (Precision p : {Precision::Double, Precision::Float})
        for (Collision col : {Collision::BGK, Collision::TRT}) {
            const int ny = N == 64 ? 6 : 17, nz = 15;
            LatticeConfig cfg;
            cfg.shape = {N, ny, nz};
            cfg.tau = 0.7;
            cfg.collision = col;
            cfg.body_force = {2e-5, 1e-5, 0};
            cfg.sweep.streaming_stores = streaming;
            LatticeConfig cg = cfg;
            cg.sweep.general_links_only = true;
            cg.sweep.streaming_stores = 0;
            auto a = lbm::make_lattice(cfg, p), b = lbm::make_lattice(cg, p);
            std::vector<double> u(3 * static_cast<size_t>(a->cells()));
            for (int z = 0; z < nz; ++z)
                for (int y = 0; y < ny; ++y)
                    for (int x = 0; x < N; ++x) {
                        const long c = a->index(x, y, z);
                        u[3 * c] = 0.03 * std::sin(2 * M_PI * (y + 0.3 * z) / ny);
                        u[3 * c + 1] = 0.02 * std::cos(2 * M_PI * x / N);
                        u[3 * c + 2] = 0.01 * std::sin(2 * M_PI * (x + y) / N);
                    }
            const double err = max_velocity_difference(*a, *b, u, 40);
            const double tol = p == Precision::Double ? 1e-15 : 1e-7;
            report(("general rules vs interior sweep, nx = " + std::to_string(N) +
                    (streaming == 1 ? ", streaming stores" : "") + ": max |du|").c_str(),
                   err, tol);
            EXPECT_LE(err, tol);
        }
}

// Flagged solid cells next to both ends of a periodic x axis: the cells between them and the
// wrap have closed neighbours and links that wrap around x at once. The SIMD sweep gives the
// same flow as the general rules (a gather that reads the neighbouring row instead of wrapping
// shows as |du| ~ 1e-3), with rows that start on a SIMD block (32, 16) and rows that do not (29),
// in both precisions.
TEST(Boundary, SolidCellsNextToThePeriodicWrap) {
    for (int nx : {32, 29, 16})
        for (Precision prec : {Precision::Double, Precision::Float}) {
            LatticeConfig c;
            c.shape = {nx, 8, 6};
            c.tau = 0.7;
            c.collision = Collision::TRT;
            c.body_force = {2e-5, 1e-5, 0};
            LatticeConfig g = c;
            g.sweep.general_links_only = true;
            auto a = lbm::make_lattice(c, prec), b = lbm::make_lattice(g, prec);
            std::vector<std::uint8_t> m(static_cast<size_t>(a->cells()), 0);
            for (int z = 0; z < 6; ++z)
                for (int y = 0; y < 8; ++y) {
                    if ((y + z) % 3 == 0) m[static_cast<size_t>(a->index(1, y, z))] = 1;
                    if ((y + z) % 3 == 1) m[static_cast<size_t>(a->index(nx - 2, y, z))] = 1;
                }
            a->set_solid(m);
            b->set_solid(m);
            std::vector<double> u(3 * static_cast<size_t>(a->cells()));
            for (size_t q = 0; q < u.size() / 3; ++q) {
                u[3 * q] = 0.02 * std::sin(0.37 * double(q));
                u[3 * q + 1] = 0.01 * std::cos(0.11 * double(q));
            }
            const double err = max_velocity_difference(*a, *b, u, 20);
            const double tol = prec == Precision::Double ? 1e-15 : 1e-7;
            report(("solid cells at the x wrap, nx = " + std::to_string(nx) +
                    (prec == Precision::Double ? ", double" : ", float") + ": max |du| SIMD vs general").c_str(),
                   err, tol);
            EXPECT_LE(err, tol);
        }
}

// Walls made of flagged solid cells give the same flow as wall faces of the domain.
TEST(Boundary, SolidCellsMatchWallFaces) {
    const int H = 10;
    LatticeConfig cw;
    cw.shape = {4, H, 3};
    cw.tau = 0.75;
    cw.boundary = {Boundary::Periodic, Boundary::Wall, Boundary::Periodic};
    cw.body_force = {1e-5, 0, 0};
    LatticeConfig cs = cw;
    cs.shape = {4, H + 2, 3};
    cs.boundary = {Boundary::Periodic, Boundary::Periodic, Boundary::Periodic};
    auto w = lbm::make_lattice(cw), s = lbm::make_lattice(cs);
    std::vector<std::uint8_t> mask(static_cast<size_t>(s->cells()), 0);
    for (int z = 0; z < 3; ++z)
        for (int x = 0; x < 4; ++x) {
            mask[s->index(x, 0, z)] = 1;
            mask[s->index(x, H + 1, z)] = 1;
        }
    s->set_solid(mask);
    w->step(500);
    s->step(500);
    std::vector<double> rw, uw, rs, us;
    w->macroscopic(rw, uw);
    s->macroscopic(rs, us);
    double err = 0, umax = 0;
    for (int z = 0; z < 3; ++z)
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < 4; ++x) {
                const long a = w->index(x, y, z), b = s->index(x, y + 1, z);
                for (int k = 0; k < 3; ++k) err = std::max(err, std::abs(uw[3 * a + k] - us[3 * b + k]));
                umax = std::max(umax, std::abs(uw[3 * a]));
            }
    report("solid-cell walls vs wall faces: max |du| / u_max", err / umax, 1e-12);
    EXPECT_LE(err / umax, 1e-12);
    EXPECT_GT(umax, 0.0);
}

// A solid cell keeps only its density (rho - 1 in f~_0, whatever state was set), in both
// population arrays, through steps on the per-cell path and in the SIMD blocks (a solid slab
// that fills whole blocks and part of others); a cell that stops being solid restarts from
// rest equilibrium at that density.
TEST(Boundary, SolidCellsKeepTheirDensity) {
    for (lbm::Precision prec : {lbm::Precision::Double, lbm::Precision::Float}) {
        LatticeConfig c;
        c.shape = {40, 6, 5};
        c.tau = 0.8;
        auto lat = lbm::make_lattice(c, prec);
        std::vector<double> rho(static_cast<size_t>(lat->cells()), 1.0), u(3 * rho.size(), 0.0);
        for (size_t k = 0; k < rho.size(); ++k) {
            rho[k] = 1.0 + 0.001 * double(k % 7);
            u[3 * k] = 0.002 * double(k % 5);
        }
        lat->initialize(rho, u);
        std::vector<std::uint8_t> mask(rho.size(), 0);
        for (int z = 0; z < 5; ++z)
            for (int y = 0; y < 6; ++y)
                for (int x = 3; x < 37; ++x) mask[lat->index(x, y, z)] = (y == 2 || y == 3) ? 1 : 0;
        lat->set_solid(mask);
        lat->step(7);  // an odd count: the arrays' roles are swapped
        const auto f = lat->populations();
        const long n = lat->cells();
        double err_f = 0.0;
        for (long cell = 0; cell < n; ++cell) {
            if (!mask[cell]) continue;
            err_f = std::max(err_f, std::abs(f[cell] - (lbm::D3Q19::w[0] + rho[cell] - 1.0)));
            for (int i = 1; i < 19; ++i) err_f = std::max(err_f, std::abs(f[i * n + cell] - lbm::D3Q19::w[i]));
        }
        lat->set_solid(std::vector<std::uint8_t>(rho.size(), 0));
        std::vector<double> r, v;
        lat->macroscopic(r, v);
        double err_r = 0.0, vmax = 0.0;
        for (long cell = 0; cell < n; ++cell) {
            if (!mask[cell]) continue;
            err_r = std::max(err_r, std::abs(r[cell] - rho[cell]));
            for (int k = 0; k < 3; ++k) vmax = std::max(vmax, std::abs(v[3 * cell + k]));
        }
        const double tol = prec == lbm::Precision::Double ? 1e-15 : 1e-6;
        report("solid cells: max |f - (w + (rho - 1) in f_0)| after 7 steps", err_f, tol);
        report("  and once fluid again: max |rho - rho_0|", err_r, tol);
        report("  and max |u|", vmax, tol);
        EXPECT_LE(err_f, tol);
        EXPECT_LE(err_r, tol);
        EXPECT_LE(vmax, tol);
    }
}

TEST(Instability, StopsWithStepAndCell) {
    LatticeConfig cfg;
    cfg.shape = {16, 16, 1};
    cfg.tau = 0.5001;
    auto lat = lbm::make_lattice(cfg);
    std::vector<double> u(3 * static_cast<size_t>(lat->cells()), 0.0);
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) {
            const long c = lat->index(x, y, 0);
            u[3 * c] = 0.3 * std::sin(2 * M_PI * y / 16.0);
            u[3 * c + 1] = 0.2 * std::cos(2 * M_PI * x / 16.0);
        }
    lat->initialize({}, u);
    bool thrown = false;
    try {
        lat->step(5000);
    } catch (const lbm::InstabilityError& e) {
        thrown = true;
        const std::string m = e.what();
        std::printf("  message: %s\n", m.c_str());
        EXPECT_NE(m.find("lattice step"), std::string::npos);
        EXPECT_NE(m.find("cell ("), std::string::npos);
        EXPECT_NE(m.find("Likely cause"), std::string::npos);
        const auto d = lat->diagnostics();
        EXPECT_TRUE(std::isfinite(d.mass)) << "the last good state must be kept";
    }
    EXPECT_TRUE(thrown);
}

template <class F>
void expect_config_error(F f, const std::string& word) {
    try {
        f();
        ADD_FAILURE() << "no ConfigError for " << word;
    } catch (const lbm::ConfigError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find(word), std::string::npos) << m;
    }
}

TEST(BadInput, ConfigErrorsNameTheParameter) {
    auto with = [](auto mod) {
        LatticeConfig c;
        c.shape = {4, 4, 4};
        mod(c);
        return [c]() { lbm::make_lattice(c); };
    };
    expect_config_error(with([](LatticeConfig& c) { c.shape[1] = 0; }), "shape");
    expect_config_error(with([](LatticeConfig& c) { c.tau = 0.5; }), "tau");
    expect_config_error(with([](LatticeConfig& c) { c.tau = 0.2; }), "tau");
    expect_config_error(with([](LatticeConfig& c) { c.tau = std::nan(""); }), "tau");
    expect_config_error(with([](LatticeConfig& c) { c.collision = Collision::TRT; c.magic = -1; }), "magic");
    expect_config_error(with([](LatticeConfig& c) { c.boundary = {Boundary::Pressure, Boundary::Pressure, Boundary::Wall}; }), "pressure");
    expect_config_error(with([](LatticeConfig& c) { c.rho_low = std::nan(""); }), "rho_low");
    expect_config_error(with([](LatticeConfig& c) { c.rho_high = 5.0; }), "rho_high");
    expect_config_error(with([](LatticeConfig& c) { c.body_force[2] = std::nan(""); }), "body_force");
    expect_config_error(with([](LatticeConfig& c) { c.rho_min = 2.0; }), "rho_min");
    LatticeConfig c;
    c.shape = {4, 4, 4};
    auto lat = lbm::make_lattice(c);
    expect_config_error([&]() { lat->set_solid(std::vector<std::uint8_t>(10)); }, "mask");
    expect_config_error([&]() { lat->initialize(std::vector<double>(3), {}); }, "density");
    expect_config_error([&]() { lat->initialize({}, std::vector<double>(64, std::nan(""))); }, "velocity");
    std::vector<double> u(3 * 64, 0.0);
    u[5] = std::nan("");
    expect_config_error([&]() { lat->initialize({}, u); }, "u = ");
    expect_config_error([&]() { lat->step(-1); }, "step");
    expect_config_error([&]() { lat->set_body_force({0.5, 0, 0}); }, "body_force");
}

using yadelbm_test::AddressSpaceCap;
using yadelbm_test::proc_bytes;

// Two population arrays that fit the memory one at a time but not together are refused before
// anything is allocated, with a message naming the shape, the bytes needed and the bytes
// available; before, the first was allocated and filled and the second met the OOM killer.
TEST(BadInput, LatticeLargerThanMemoryIsRefused) {
    const double avail = proc_bytes("/proc/meminfo", "MemAvailable:");
    if (avail <= 0) GTEST_SKIP() << "MemAvailable cannot be read";
    // 1.5 x the available memory in two arrays of 19 doubles per cell: each array is 0.75 x
    const double cells = 1.5 * avail / (2.0 * 19 * 8);
    const int nz = int(std::ceil(cells / 1e6));
    LatticeConfig c;
    c.shape = {1000, 1000, nz};
    std::printf("  MemAvailable %.3g GB; shape (1000, 1000, %d), %.3g GB of double populations\n",
                avail / 1e9, nz, 2.0 * 19 * 8 * 1e6 * nz / 1e9);
    AddressSpaceCap cap(2e9);
    const auto t0 = std::chrono::steady_clock::now();
    try {
        lbm::make_lattice(c);
        ADD_FAILURE() << "a lattice larger than the memory must be refused";
    } catch (const lbm::ConfigError& e) {
        const std::string m = e.what();
        std::printf("  message: %s\n", m.c_str());
        EXPECT_NE(m.find("shape = (1000, 1000, " + std::to_string(nz) + ")"), std::string::npos) << m;
        EXPECT_NE(m.find(" bytes"), std::string::npos) << m;
        EXPECT_NE(m.find("; this machine has "), std::string::npos) << "refused before allocating: " << m;
        EXPECT_NE(m.find("available (MemAvailable in /proc/meminfo)"), std::string::npos) << m;
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("  refused in %.3f s\n", s);
    EXPECT_LT(s, 1.0);
    // a lattice that fits is still made
    c.shape = {8, 8, 8};
    EXPECT_NO_THROW(lbm::make_lattice(c));
}

// set_num_threads takes 1 to 4 x the hardware threads; an absurd count used to be accepted and
// the next step crashed.
TEST(BadInput, ThreadCountIsLimited) {
    const int before = lbm::num_threads();
    const int limit = lbm::max_num_threads();
    std::printf("  hardware threads %d, limit %d\n", lbm::hardware_threads(), limit);
    EXPECT_EQ(limit, 4 * lbm::hardware_threads());
    for (int n : {0, -1, limit + 1, 1 << 30}) {
        try {
            lbm::set_num_threads(n);
            ADD_FAILURE() << "set_num_threads(" << n << ") must be refused";
        } catch (const lbm::ConfigError& e) {
            const std::string m = e.what();
            std::printf("  set_num_threads(%d): %s\n", n, m.c_str());
            EXPECT_NE(m.find("threads = " + std::to_string(n)), std::string::npos) << m;
            EXPECT_NE(m.find("[1, " + std::to_string(limit) + "]"), std::string::npos) << m;
        }
    }
    EXPECT_EQ(lbm::num_threads(), before);  // a refused call changes nothing
    EXPECT_NO_THROW(lbm::set_num_threads(limit));
    lbm::set_num_threads(before);
}

// A file name is taken whole or refused: the system would stop at a NUL and write elsewhere.
TEST(BadInput, VtiPathWithNulIsRefused) {
    LatticeConfig c;
    c.shape = {3, 3, 3};
    auto lat = lbm::make_lattice(c);
    const std::string dir = ::testing::TempDir();
    const std::string cut = dir + "yadelbm_nul";
    std::remove(cut.c_str());
    std::string path = cut + std::string(1, '\0') + "tail.vti";
    expect_config_error([&]() { lat->write_vti(path); }, "NUL");
    expect_config_error([&]() { lat->write_vti(""); }, "empty");
    std::ifstream in(cut);
    EXPECT_FALSE(in.good()) << "nothing may be written under the cut name " << cut;
    std::printf("  a path with a NUL and an empty path are refused; nothing written at %s\n", cut.c_str());
}

TEST(Output, WritesVti) {
    LatticeConfig c;
    c.shape = {5, 4, 3};
    auto lat = lbm::make_lattice(c);
    const std::string path = ::testing::TempDir() + "yadelbm_lattice_test.vti";
    lat->write_vti(path, 0.5, {1.0, 2.0, 3.0});
    std::ifstream in(path, std::ios::binary);
    std::string head(400, '\0');
    in.read(&head[0], 400);
    EXPECT_NE(head.find("ImageData"), std::string::npos);
    EXPECT_NE(head.find("WholeExtent=\"0 4 0 3 0 2\""), std::string::npos);
    EXPECT_NE(head.find("velocity"), std::string::npos);
}

}  // namespace
