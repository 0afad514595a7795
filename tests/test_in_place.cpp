// In-place streaming (SweepOptions::in_place, storage.hpp) against the two-array pull: the same
// state, forces and torques after odd and even numbers of steps, for every kind of link (periodic
// wrap, wall faces, pressure faces, flagged solid cells, spheres with skipped interiors), both
// collisions and precisions, the SIMD blocks and the general rules; checkpoints taken in the
// pushed form; and half the population memory.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "lbm/errors.hpp"
#include "lbm/lattice.hpp"
#include "lbm/psc.hpp"
#include "psc_test_support.hpp"

using lbm::Boundary;
using lbm::Collision;
using lbm::LatticeConfig;
using lbm::Precision;
using psc_test::report;

namespace {

// A smooth, non-trivial initial flow (the same on both lattices).
std::vector<double> initial_velocity(const lbm::LatticeBase& l) {
    const auto& s = l.config().shape;
    std::vector<double> u(3 * static_cast<size_t>(l.cells()));
    for (int z = 0; z < s[2]; ++z)
        for (int y = 0; y < s[1]; ++y)
            for (int x = 0; x < s[0]; ++x) {
                const long c = l.index(x, y, z);
                u[3 * c] = 0.03 * std::sin(2 * M_PI * (y + 0.3 * z) / s[1]);
                u[3 * c + 1] = 0.02 * std::cos(2 * M_PI * x / s[0]);
                u[3 * c + 2] = 0.01 * std::sin(2 * M_PI * (x + y) / s[0]);
            }
    return u;
}

double max_abs_difference(const std::vector<double>& a, const std::vector<double>& b) {
    double e = a.size() == b.size() ? 0.0 : 1e300;
    for (size_t k = 0; k < std::min(a.size(), b.size()); ++k) e = std::max(e, std::abs(a[k] - b[k]));
    return e;
}

// Spheres moving across the lattice (and, with periodic axes, across its faces), two of them
// overlapping, one large enough for skipped interior cells.
lbm::ParticleSet moving_spheres(const std::array<int, 3>& shape, int round) {
    const double t = 0.7 * round;
    lbm::ParticleSet p = psc_test::spheres({{0.3 * shape[0] + t, 0.5 * shape[1], 0.5 * shape[2], 4.6},
                                            {0.7 * shape[0] - t, 0.3 * shape[1] + 0.5 * t, 0.4 * shape[2], 2.2},
                                            {0.7 * shape[0] - t + 2.5, 0.3 * shape[1] + 0.5 * t, 0.4 * shape[2] + 1.0, 1.6},
                                            {1.2, 0.8 * shape[1], 0.6 * shape[2], 1.4}});
    p.vel = {0.01, 0.0, 0.002, -0.01, 0.005, 0.0, -0.01, 0.005, 0.0, 0.0, -0.004, 0.003};
    p.omega = {0.0, 0.0, 0.02, 0.01, 0.0, 0.0, 0.0, 0.03, 0.0, 0.0, 0.0, -0.02};
    return p;
}

struct Case {
    std::string name;
    std::array<int, 3> shape;
    std::array<Boundary, 3> boundary;
    bool solids = false, spheres = false, skip = false, general = false, les = false;
};

// The two lattices run side by side for `rounds` rounds of `steps` steps (spheres moved between
// rounds); after each round the states (state(): the canonical form whatever the in-place form
// is), forces and torques are compared. Returns the largest difference of each.
void compare(const Case& k, Precision prec, Collision col, int rounds, int steps, double& d_state, double& d_force) {
    LatticeConfig c;
    c.shape = k.shape;
    c.tau = 0.7;
    c.collision = col;
    c.boundary = k.boundary;
    c.body_force = {2e-5, 1e-5, 0.0};
    c.skip_interior_cells = k.skip;
    c.sweep.general_links_only = k.general;
    if (k.les) c.smagorinsky = 0.17;
    for (int ax = 0; ax < 3; ++ax)
        if (k.boundary[ax] == Boundary::Pressure) {
            c.rho_low = 0.999;
            c.rho_high = 1.001;
        }
    LatticeConfig ci = c;
    ci.sweep.in_place = true;
    auto a = lbm::make_lattice(c, prec), b = lbm::make_lattice(ci, prec);
    if (k.solids) {
        std::vector<std::uint8_t> m(static_cast<size_t>(a->cells()), 0);
        for (int z = 0; z < k.shape[2]; ++z)
            for (int y = 0; y < k.shape[1]; ++y) {
                if ((y + z) % 3 == 0) m[static_cast<size_t>(a->index(1, y, z))] = 1;
                if ((y + 2 * z) % 4 == 1) m[static_cast<size_t>(a->index(k.shape[0] - 2, y, z))] = 1;
                if ((y * z) % 5 == 2) m[static_cast<size_t>(a->index(k.shape[0] / 2, y, z))] = 1;
            }
        a->set_solid(m);
        b->set_solid(m);
    }
    const auto u = initial_velocity(*a);
    a->initialize({}, u);
    b->initialize({}, u);
    d_state = d_force = 0.0;
    for (int r = 0; r < rounds; ++r) {
        if (k.spheres) {
            const auto p = moving_spheres(k.shape, r);
            a->set_particles(p);
            b->set_particles(p);
        }
        a->step(steps);
        b->step(steps);
        d_state = std::max(d_state, max_abs_difference(a->state(), b->state()));
        if (k.spheres) {
            d_force = std::max(d_force, max_abs_difference(a->particle_forces(), b->particle_forces()));
            d_force = std::max(d_force, max_abs_difference(a->particle_torques(), b->particle_torques()));
        }
    }
}

const std::vector<Case>& cases() {
    const Boundary P = Boundary::Periodic, W = Boundary::Wall, R = Boundary::Pressure;
    static const std::vector<Case> all = {
        {"periodic, rows of 20", {20, 17, 15}, {P, P, P}},
        {"periodic, rows of 37", {37, 9, 7}, {P, P, P}},
        {"periodic, rows of 5", {5, 17, 15}, {P, P, P}},
        {"periodic, rows of 64", {64, 6, 5}, {P, P, P}},
        {"walls on every axis, rows of 29", {29, 11, 9}, {W, W, W}},
        {"pressure x, walls y z", {24, 11, 10}, {R, W, W}},
        {"pressure y, periodic x z", {21, 12, 9}, {P, R, P}},
        {"flagged solids at the x wrap", {29, 8, 6}, {P, P, P}, true},
        {"flagged solids, walls", {32, 10, 7}, {W, W, P}, true},
        {"spheres, periodic", {30, 24, 22}, {P, P, P}, false, true},
        {"spheres, skipped interiors, walls", {30, 24, 22}, {W, W, W}, false, true, true},
        {"spheres, skipped interiors, pressure x", {30, 24, 22}, {R, W, P}, false, true, true},
        {"spheres, solids, walls", {30, 24, 22}, {P, W, W}, true, true},
        {"general rules only, pressure x, solids", {23, 9, 8}, {R, P, W}, true, false, false, true},
        {"general rules only, spheres, skipped interiors", {30, 24, 22}, {W, P, P}, false, true, true, true},
        {"Smagorinsky model, spheres", {30, 24, 22}, {P, W, P}, false, true, false, false, true},
    };
    return all;
}

// The same arithmetic in both schemes: the results agree to the last bit in double, or within
// round-off where the order of the operations differs.
TEST(InPlace, MatchesTwoArrays) {
    for (const Case& k : cases())
        for (Precision prec : {Precision::Double, Precision::Float})
            for (Collision col : {Collision::BGK, Collision::TRT}) {
                double ds, df;
                // odd steps per round: the rounds' ends fall in both in-place forms
                compare(k, prec, col, 3, 7, ds, df);
                const double tol = prec == Precision::Double ? 1e-14 : 1e-6;
                const std::string what = "in place vs two arrays: " + k.name +
                                         (prec == Precision::Double ? ", double" : ", float") +
                                         (col == Collision::TRT ? ", TRT" : ", BGK");
                report((what + ": state").c_str(), ds, tol);
                EXPECT_LE(ds, tol) << what;
                if (k.spheres) {
                    report((what + ": forces").c_str(), df, tol);
                    EXPECT_LE(df, tol) << what;
                }
            }
}

// A checkpoint of an in-place lattice in its pushed form (after an odd number of steps),
// restored into a new lattice, continues as the lattice that saved it does.
TEST(InPlace, CheckpointInThePushedForm) {
    for (Precision prec : {Precision::Double, Precision::Float}) {
        LatticeConfig c;
        c.shape = {24, 11, 10};
        c.tau = 0.8;
        c.collision = Collision::TRT;
        c.boundary = {Boundary::Pressure, Boundary::Wall, Boundary::Periodic};
        c.rho_low = 0.999;
        c.rho_high = 1.001;
        c.sweep.in_place = true;
        auto a = lbm::make_lattice(c, prec);
        a->initialize({}, initial_velocity(*a));
        a->step(5);
        const auto saved = a->state();
        auto b = lbm::make_lattice(c, prec);
        EXPECT_TRUE(a->pushed_form());
        b->set_state(saved, a->pushed_form());
        a->step(6);
        b->step(6);
        const double d = max_abs_difference(a->state(), b->state());
        report(prec == Precision::Double ? "in place, restored from the pushed form, double"
                                         : "in place, restored from the pushed form, float",
               d, 0.0);
        EXPECT_EQ(d, 0.0);
    }
}

// The macroscopic fields, the diagnostics and the populations read in the pushed form are those
// of the two-array lattice.
TEST(InPlace, ReadersInThePushedForm) {
    LatticeConfig c;
    c.shape = {29, 11, 9};
    c.tau = 0.7;
    c.boundary = {Boundary::Wall, Boundary::Periodic, Boundary::Wall};
    c.body_force = {1e-5, 0, 0};
    LatticeConfig ci = c;
    ci.sweep.in_place = true;
    auto a = lbm::make_lattice(c), b = lbm::make_lattice(ci);
    const auto u = initial_velocity(*a);
    a->initialize({}, u);
    b->initialize({}, u);
    a->step(3);
    b->step(3);
    std::vector<double> ra, ua, rb, ub;
    a->macroscopic(ra, ua);
    b->macroscopic(rb, ub);
    const double d = std::max({max_abs_difference(ra, rb), max_abs_difference(ua, ub),
                               max_abs_difference(a->populations(), b->populations()),
                               std::abs(a->diagnostics().mass - b->diagnostics().mass),
                               std::abs(a->diagnostics().momentum[0] - b->diagnostics().momentum[0])});
    report("in place, pushed form: fields, populations, diagnostics", d, 1e-14);
    EXPECT_LE(d, 1e-14);
}

// One population array instead of two.
TEST(InPlace, HalfThePopulationMemory) {
    LatticeConfig c;
    c.shape = {40, 30, 20};
    LatticeConfig ci = c;
    ci.sweep.in_place = true;
    auto a = lbm::make_lattice(c, Precision::Float), b = lbm::make_lattice(ci, Precision::Float);
    const double ratio = b->population_bytes() / a->population_bytes();
    report("in place / two arrays: population bytes", ratio, 0.5);
    EXPECT_EQ(ratio, 0.5);
    EXPECT_GE(b->population_bytes(), 19.0 * 4.0 * double(b->cells()));
}

// A step that leaves the density range is reported as in the two-array scheme, naming the
// cell; the in-place lattice then holds the failing step's state.
TEST(InPlace, InstabilityIsReported) {
    LatticeConfig c;
    c.shape = {16, 8, 8};
    c.sweep.in_place = true;
    c.tau = 0.5005;  // BGK this close to 1/2 does not hold a fast shear flow
    auto l = lbm::make_lattice(c);
    std::vector<double> u(3 * static_cast<size_t>(l->cells()), 0.0);
    for (long q = 0; q < l->cells(); ++q) u[3 * q] = 0.35 * std::sin(2.1 * double(q));
    l->initialize({}, u);
    bool thrown = false;
    try {
        l->step(200);
    } catch (const lbm::InstabilityError& e) {
        thrown = true;
        const std::string m = e.what();
        std::printf("  %s\n", m.c_str());
        EXPECT_NE(m.find("failing step's state"), std::string::npos);
    }
    EXPECT_TRUE(thrown);
}

}  // namespace
