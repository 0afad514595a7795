// The lattice in slabs over MPI ranks (lbm/slab.hpp) against one lattice of the whole shape, run
// under mpirun with 1 to 4 ranks (ctest: mpi.slab_np1 .. np4). Every check is decided on rank 0
// and broadcast, so that all ranks pass or fail each test together (and no rank is left waiting
// in a collective call).
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "lbm/errors.hpp"
#include "lbm/lattice.hpp"
#include "lbm/slab.hpp"

namespace {

using lbm::Boundary;
using lbm::Collision;
using lbm::LatticeConfig;
using lbm::Precision;

int world_rank() {
    int r;
    MPI_Comm_rank(MPI_COMM_WORLD, &r);
    return r;
}
int world_size() {
    int n;
    MPI_Comm_size(MPI_COMM_WORLD, &n);
    return n;
}

// rank 0's verdict on every rank
bool on_all(bool ok_on_root, MPI_Comm comm = MPI_COMM_WORLD) {
    int v = ok_on_root ? 1 : 0;
    MPI_Bcast(&v, 1, MPI_INT, 0, comm);
    return v == 1;
}

struct Case {
    std::string name;
    LatticeConfig cfg;
    Precision precision;
    double solid_fraction;  // of cells flagged solid at random
};

// A random initial flow (small velocities, density within 1 %) and the solid mask, the same on
// every rank (one seed).
void fields(const LatticeConfig& cfg, double solid, std::vector<double>& rho, std::vector<double>& u,
            std::vector<std::uint8_t>& mask) {
    const long n = long(cfg.shape[0]) * cfg.shape[1] * cfg.shape[2];
    std::mt19937_64 rng(12345);
    std::uniform_real_distribution<double> U(-1.0, 1.0);
    rho.resize(size_t(n));
    u.resize(size_t(3 * n));
    mask.assign(size_t(n), 0);
    for (long c = 0; c < n; ++c) {
        rho[size_t(c)] = 1.0 + 0.01 * U(rng);
        for (int k = 0; k < 3; ++k) u[size_t(3 * c + k)] = 0.02 * U(rng);
        mask[size_t(c)] = 0.5 * (U(rng) + 1.0) < solid ? 1 : 0;
    }
}

std::vector<double> serial(const Case& cs, int steps) {
    auto lat = lbm::make_lattice(cs.cfg, cs.precision);
    std::vector<double> rho, u;
    std::vector<std::uint8_t> mask;
    fields(cs.cfg, cs.solid_fraction, rho, u, mask);
    if (cs.solid_fraction > 0) lat->set_solid(mask);
    lat->initialize(rho, u);
    lat->step(steps);
    return lat->state();
}

std::unique_ptr<lbm::SlabLattice> slabs(const Case& cs, MPI_Comm comm) {
    auto s = std::make_unique<lbm::SlabLattice>(cs.cfg, cs.precision, comm);
    std::vector<double> rho, u;
    std::vector<std::uint8_t> mask;
    fields(cs.cfg, cs.solid_fraction, rho, u, mask);
    if (cs.solid_fraction > 0) s->set_solid(mask);
    s->initialize(rho, u);
    return s;
}

// bit for bit, on rank 0; the first difference is printed
bool same(const std::vector<double>& a, const std::vector<double>& b, const std::string& what) {
    if (a.size() != b.size()) {
        std::printf("%s: %zu values against %zu\n", what.c_str(), a.size(), b.size());
        return false;
    }
    for (size_t k = 0; k < a.size(); ++k)
        if (std::memcmp(&a[k], &b[k], sizeof(double)) != 0) {
            std::printf("%s: first difference at value %zu: %.17g against %.17g\n", what.c_str(), k, a[k], b[k]);
            return false;
        }
    return true;
}

LatticeConfig base(std::array<int, 3> shape, Collision col, double tau) {
    LatticeConfig c;
    c.shape = shape;
    c.collision = col;
    c.tau = tau;
    return c;
}

std::vector<Case> cases() {
    std::vector<Case> v;
    {  // periodic everywhere, a body force, the split axis wrapping around
        LatticeConfig c = base({8, 6, 13}, Collision::BGK, 0.8);
        c.body_force = {1e-5, -2e-5, 3e-5};
        v.push_back({"periodic_bgk_double", c, Precision::Double, 0.0});
        v.push_back({"periodic_bgk_float", c, Precision::Float, 0.0});
    }
    {  // walls across the split axis and on x, solid cells crossing the slab planes
        LatticeConfig c = base({8, 6, 13}, Collision::TRT, 0.7);
        c.boundary = {Boundary::Wall, Boundary::Periodic, Boundary::Wall};
        c.body_force = {2e-5, 0.0, 1e-5};
        v.push_back({"walls_z_solids_trt_float", c, Precision::Float, 0.15});
        v.push_back({"walls_z_solids_trt_double", c, Precision::Double, 0.15});
    }
    {  // pressure faces across the split axis, walls on x and y, the subgrid model
        LatticeConfig c = base({8, 6, 13}, Collision::TRT, 0.51);
        c.boundary = {Boundary::Wall, Boundary::Wall, Boundary::Pressure};
        c.rho_low = 1.01;
        c.rho_high = 0.99;
        c.smagorinsky = 0.17;
        v.push_back({"pressure_z_les_trt_double", c, Precision::Double, 0.1});
        v.push_back({"pressure_z_les_trt_float", c, Precision::Float, 0.1});
    }
    {  // pressure faces on x, the split axis periodic, walls on y
        LatticeConfig c = base({8, 6, 13}, Collision::BGK, 0.9);
        c.boundary = {Boundary::Pressure, Boundary::Wall, Boundary::Periodic};
        c.rho_low = 1.005;
        c.rho_high = 0.995;
        v.push_back({"pressure_x_periodic_z_float", c, Precision::Float, 0.1});
        v.push_back({"pressure_x_periodic_z_double", c, Precision::Double, 0.1});
    }
    {  // planes of 40 cells: half a block of 16 floats left over, the slabs padded to keep the phase
        LatticeConfig c = base({8, 5, 12}, Collision::TRT, 0.6);
        c.boundary = {Boundary::Wall, Boundary::Periodic, Boundary::Pressure};
        c.rho_low = 1.01;
        c.body_force = {1e-5, 0.0, 0.0};
        v.push_back({"planes_of_40_pressure_z_float", c, Precision::Float, 0.2});
    }
    {  // planes of 35 cells: the slabs padded by up to 15 planes (float) to keep the blocks' phase
        LatticeConfig c = base({7, 5, 11}, Collision::TRT, 0.6);
        c.boundary = {Boundary::Wall, Boundary::Periodic, Boundary::Pressure};
        c.rho_low = 1.01;
        c.body_force = {1e-5, 0.0, 0.0};
        v.push_back({"odd_planes_pressure_z_float", c, Precision::Float, 0.2});
        v.push_back({"odd_planes_pressure_z_double", c, Precision::Double, 0.2});
        c.sweep.general_links_only = true;
        v.push_back({"odd_planes_general_links_double", c, Precision::Double, 0.2});
    }
    return v;
}

constexpr int kSteps = 25;

TEST(Slab, BitwiseEqualToOneLattice) {
    for (int threads : {1, 2}) {
        lbm::set_num_threads(threads);
        for (const Case& cs : cases()) {
            auto s = slabs(cs, MPI_COMM_WORLD);
            s->step(kSteps);
            const std::vector<double> got = s->state();
            bool ok = true;
            if (world_rank() == 0)
                ok = same(got, serial(cs, kSteps), cs.name + ", " + std::to_string(threads) + " threads");
            EXPECT_TRUE(on_all(ok)) << cs.name << " with " << world_size() << " ranks, " << threads << " threads";
        }
    }
}

// Without the padding planes (bitwise = false) a slab sweeps one halo plane on each side only;
// where a plane is not a whole number of blocks the state then agrees to round-off.
TEST(Slab, WithoutPaddingToRoundOff) {
    for (const Case& cs : cases()) {
        lbm::SlabLattice s(cs.cfg, cs.precision, MPI_COMM_WORLD, false);
        const lbm::SlabLayout me = lbm::slab_layout(cs.cfg, cs.precision, world_rank(), world_size(), false);
        std::vector<double> rho, u;
        std::vector<std::uint8_t> mask;
        fields(cs.cfg, cs.solid_fraction, rho, u, mask);
        if (cs.solid_fraction > 0) s.set_solid(mask);
        s.initialize(rho, u);
        s.step(kSteps);
        const std::vector<double> got = s.state();
        bool ok = me.lo <= 1 && me.hi <= 1;
        if (world_rank() == 0) {
            const std::vector<double> want = serial(cs, kSteps);
            const double tol = cs.precision == Precision::Float ? 1e-6 : 1e-14;
            double worst = 0.0;
            for (size_t k = 0; k < want.size(); ++k) worst = std::max(worst, std::abs(got[k] - want[k]));
            ok = ok && got.size() == want.size() && worst <= tol;
            std::printf("%s without padding: largest difference %.3g (allowed %g)\n", cs.name.c_str(), worst, tol);
        }
        EXPECT_TRUE(on_all(ok)) << cs.name;
    }
}

TEST(Slab, MassAndMomentumOfTheWhole) {
    for (const Case& cs : cases()) {
        auto s = slabs(cs, MPI_COMM_WORLD);
        s->step(kSteps);
        const lbm::Diagnostics d = s->diagnostics();
        const std::vector<double> st = s->state();
        bool ok = true;
        if (world_rank() == 0) {
            auto lat = lbm::make_lattice(cs.cfg, cs.precision);
            std::vector<double> rho, u;
            std::vector<std::uint8_t> mask;
            fields(cs.cfg, cs.solid_fraction, rho, u, mask);
            if (cs.solid_fraction > 0) lat->set_solid(mask);
            lat->set_state(st);
            const lbm::Diagnostics e = lat->diagnostics();
            ok = std::abs(d.mass - e.mass) <= 1e-12 * e.mass && d.fluid_cells == e.fluid_cells &&
                 std::abs(d.max_speed - e.max_speed) == 0.0;
            for (int k = 0; k < 3; ++k) ok = ok && std::abs(d.momentum[k] - e.momentum[k]) <= 1e-12 * (1.0 + std::abs(e.momentum[k]));
            if (!ok)
                std::printf("%s: mass %.17g against %.17g, fluid cells %ld against %ld\n", cs.name.c_str(), d.mass,
                            e.mass, d.fluid_cells, e.fluid_cells);
        }
        EXPECT_TRUE(on_all(ok)) << cs.name;
    }
}

// A state written with N ranks continues with M ranks bit for bit (N, M among 1 .. size).
TEST(Slab, CheckpointAcrossRankCounts) {
    const int n = world_size();
    for (int first : {n, std::max(1, n - 1)})
        for (int second : {std::max(1, n - 1), n}) {
            for (const Case& cs : {cases()[2], cases()[4]}) {
                std::vector<double> mid;
                {
                    MPI_Comm sub;
                    MPI_Comm_split(MPI_COMM_WORLD, world_rank() < first ? 0 : MPI_UNDEFINED, world_rank(), &sub);
                    if (sub != MPI_COMM_NULL) {
                        auto s = slabs(cs, sub);
                        s->step(10);
                        mid = s->state();
                        MPI_Comm_free(&sub);
                    }
                }
                MPI_Comm sub;
                MPI_Comm_split(MPI_COMM_WORLD, world_rank() < second ? 0 : MPI_UNDEFINED, world_rank(), &sub);
                std::vector<double> end;
                if (sub != MPI_COMM_NULL) {
                    lbm::SlabLattice s(cs.cfg, cs.precision, sub);
                    std::vector<double> rho, u;
                    std::vector<std::uint8_t> mask;
                    fields(cs.cfg, cs.solid_fraction, rho, u, mask);
                    if (cs.solid_fraction > 0) s.set_solid(mask);
                    s.set_state(mid);
                    s.step(kSteps - 10);
                    end = s.state();
                    MPI_Comm_free(&sub);
                }
                bool ok = true;
                if (world_rank() == 0)
                    ok = same(end, serial(cs, kSteps),
                              cs.name + ": " + std::to_string(first) + " then " + std::to_string(second) + " ranks");
                EXPECT_TRUE(on_all(ok)) << cs.name << ": " << first << " then " << second << " ranks";
            }
        }
}

// An error raised on every rank, with the message that names the rank it came from.
template <class E, class F>
std::string raised_everywhere(F&& f) {
    std::string what;
    try {
        f();
    } catch (const E& e) {
        what = e.what();
    }
    int mine = what.empty() ? 0 : 1, all = 0;
    MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    return all ? what : std::string();
}

// Spheres cut by the slab planes, one spanning three or more slabs, one under a cell in radius,
// all moving across the slab planes and spinning: the state, forces and torques bit for bit.
lbm::ParticleSet moving_spheres(int nz, int step) {
    lbm::ParticleSet p;
    const double z = double(nz);
    const double spheres[][7] = {
        // x, y, z, radius, vx, vy, vz (cells, cells per step)
        {5.3, 6.1, 0.48 * z, 0.22 * z, 0.01, 0.0, 0.03},  // spans three slabs of four
        {11.2, 3.4, 0.25 * z, 2.5, -0.02, 0.01, 0.04},    // at the first slab planes
        {2.7, 9.6, 0.5 * z, 1.3, 0.0, -0.01, -0.05},
        {12.4, 9.1, 0.75 * z - 0.2, 3.1, 0.01, 0.02, 0.03},
        {8.5, 2.2, 0.62 * z, 0.6, 0.03, 0.0, -0.04},      // under one cell
        {14.1, 6.6, 1.2, 2.0, 0.0, 0.0, 0.02},             // at the lower wall
    };
    for (const auto& q : spheres) {
        for (int k = 0; k < 3; ++k) {
            p.pos.push_back(q[k] + step * q[4 + k]);
            p.vel.push_back(q[4 + k]);
        }
        p.radius.push_back(q[3]);
        p.omega.push_back(0.002);
        p.omega.push_back(-0.003);
        p.omega.push_back(0.004);
    }
    return p;
}

TEST(Slab, SpheresBitwiseEqualToOneLattice) {
    std::vector<Case> cs;
    {
        LatticeConfig c = base({16, 12, 24}, Collision::TRT, 0.6);
        c.boundary = {Boundary::Periodic, Boundary::Periodic, Boundary::Wall};
        c.body_force = {2e-5, 0.0, -1e-5};
        cs.push_back({"spheres_walls_z_float", c, Precision::Float, 0.0});
        cs.push_back({"spheres_walls_z_double", c, Precision::Double, 0.0});
        c.boundary = {Boundary::Wall, Boundary::Periodic, Boundary::Pressure};
        c.body_force = {0.0, 0.0, 0.0};
        c.rho_low = 1.002;
        c.rho_high = 0.998;
        c.smagorinsky = 0.17;
        c.shape = {15, 12, 23};  // planes of 180 cells: padded slabs
        cs.push_back({"spheres_pressure_z_les_float", c, Precision::Float, 0.0});
        c.collision = Collision::BGK;
        c.relax_covered_cells = false;
        c.link_velocity = false;
        cs.push_back({"spheres_pressure_z_bgk_double", c, Precision::Double, 0.0});
    }
    for (int threads : {1, 2}) {
        lbm::set_num_threads(threads);
        for (const Case& k : cs) {
            const int nz = k.cfg.shape[2];
            lbm::SlabLattice s(k.cfg, k.precision, MPI_COMM_WORLD);
            std::unique_ptr<lbm::LatticeBase> one;
            if (world_rank() == 0) one = lbm::make_lattice(k.cfg, k.precision);
            bool ok = true;
            for (int step = 0; step < 20; ++step) {
                const lbm::ParticleSet p = moving_spheres(nz, step);
                s.set_particles(p);
                s.step(1);
                if (world_rank() == 0) {
                    one->set_particles(p);
                    one->step(1);
                    const std::string at = k.name + ", " + std::to_string(threads) + " threads, step " + std::to_string(step);
                    ok = ok && same(s.particle_forces(), one->particle_forces(), at + ", forces") &&
                         same(s.particle_torques(), one->particle_torques(), at + ", torques");
                }
            }
            const std::vector<double> st = s.state();
            if (world_rank() == 0) {
                ok = ok && same(st, one->state(), k.name + ", state");
                double f = 0.0;
                for (double v : one->particle_forces()) f += std::abs(v);
                ok = ok && f > 0.0;  // the spheres did feel the flow
            }
            EXPECT_TRUE(on_all(ok)) << k.name << " with " << world_size() << " ranks, " << threads << " threads";
        }
    }
}

TEST(Slab, SpheresRefusedWhereNotSupported) {
    if (world_size() < 2) return;
    LatticeConfig c = base({8, 6, 13}, Collision::BGK, 0.8);
    std::string m = raised_everywhere<lbm::ConfigError>([&] {
        lbm::SlabLattice s(c, Precision::Double, MPI_COMM_WORLD);  // z periodic
        s.set_particles(moving_spheres(13, 0));
    });
    EXPECT_NE(m.find("does not wrap"), std::string::npos) << m;
    m = raised_everywhere<lbm::ConfigError>([&] {
        LatticeConfig k = c;
        k.boundary[2] = Boundary::Wall;
        k.skip_interior_cells = true;
        lbm::SlabLattice s(k, Precision::Double, MPI_COMM_WORLD);
    });
    EXPECT_NE(m.find("skip_interior_cells"), std::string::npos) << m;
}

TEST(Slab, BadInputRefusedOnEveryRank) {
    const int n = world_size();
    LatticeConfig c = base({8, 6, 13}, Collision::BGK, 0.8);
    std::string m;
    if (n > 1) {  // a slab thinner than the halo
        m = raised_everywhere<lbm::ConfigError>([&] {
            LatticeConfig thin = c;
            thin.shape[2] = n - 1;
            lbm::SlabLattice s(thin, Precision::Double, MPI_COMM_WORLD);
        });
        EXPECT_NE(m.find("at least one plane"), std::string::npos) << m;
    }
    m = raised_everywhere<lbm::ConfigError>([&] {
        LatticeConfig aa = c;
        aa.sweep.in_place = true;
        lbm::SlabLattice s(aa, Precision::Double, MPI_COMM_WORLD);
    });
    EXPECT_NE(m.find("in_place"), std::string::npos) << m;
    if (n > 1) {
        m = raised_everywhere<lbm::ConfigError>([&] {
            LatticeConfig d = c;
            if (world_rank() == n - 1) d.tau = 0.9;
            lbm::SlabLattice s(d, Precision::Double, MPI_COMM_WORLD);
        });
        EXPECT_NE(m.find("tau = 0.9 here"), std::string::npos) << m;
        EXPECT_NE(m.find("rank " + std::to_string(n - 1)), std::string::npos) << m;
    }
    m = raised_everywhere<lbm::ConfigError>([&] {
        LatticeConfig bad = c;
        bad.tau = 0.4;
        lbm::SlabLattice s(bad, Precision::Double, MPI_COMM_WORLD);
    });
    EXPECT_NE(m.find("tau"), std::string::npos) << m;
}

// A density out of range in the top slab stops the step on every rank with that slab's message.
TEST(Slab, InstabilityOnOneRankStopsAll) {
    const int n = world_size();
    LatticeConfig c = base({8, 6, 13}, Collision::BGK, 0.8);
    c.boundary = {Boundary::Periodic, Boundary::Periodic, Boundary::Wall};
    c.rho_max = 1.3;
    const long plane = 48, cells = plane * 13;
    std::vector<double> rho(size_t(cells), 1.0);
    std::vector<double> u(size_t(3 * cells), 0.0);
    for (long q = 12 * plane; q < cells; ++q) {  // the top plane, dense and rushing at the wall
        rho[size_t(q)] = 1.29;
        u[size_t(3 * q + 2)] = 0.5;
    }
    const std::string m = raised_everywhere<lbm::InstabilityError>([&] {
        lbm::SlabLattice s(c, Precision::Double, MPI_COMM_WORLD);
        s.initialize(rho, u);
        s.step(3);
    });
    ASSERT_FALSE(m.empty());
    EXPECT_NE(m.find("rank " + std::to_string(n - 1) + " of " + std::to_string(n)), std::string::npos) << m;
    EXPECT_NE(m.find("density"), std::string::npos) << m;
}

TEST(Slab, HaloBytesPerStep) {
    LatticeConfig c = base({8, 6, 13}, Collision::BGK, 0.8);
    lbm::SlabLattice s(c, Precision::Float, MPI_COMM_WORLD);
    s.step(2);
    const lbm::SlabTiming t = s.timing();
    // five populations of one plane to each neighbouring rank (two, z wrapping around)
    const double want = world_size() > 1 ? 2.0 * 5 * 48 * 4 : 0.0;
    EXPECT_EQ(t.bytes_per_step, want);
    EXPECT_EQ(t.bytes_sent, 2 * want);
    EXPECT_EQ(t.steps, 2);
}

}  // namespace

int main(int argc, char** argv) {
    MPI_Init(&argc, &argv);
    ::testing::InitGoogleTest(&argc, argv);
    // one rank's report is enough
    if (world_rank() != 0) {
        auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
        delete listeners.Release(listeners.default_result_printer());
    }
    const int rc = RUN_ALL_TESTS();
    int worst = 0;
    MPI_Allreduce(&rc, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    MPI_Finalize();
    return worst;
}
