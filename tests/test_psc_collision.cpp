// Partially saturated cells: the collision of coupled cells (mass with spinning spheres, the
// SIMD and face blocks against the general path, forces whatever the spheres' order, and paper
// Eq. 8 written out per direction).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "lbm/lattice.hpp"
#include "lbm/psc.hpp"
#include "psc_test_support.hpp"

using lbm::ParticleSet;
using psc_test::report;
using psc_test::spheres;

namespace {

// Spinning, moving spheres in a closed box: the per-link solid velocity (Eq. 10) must not
// create or destroy mass.
TEST(SolidCollision, ConservesMassWithSpinningSpheres) {
    lbm::LatticeConfig c;
    c.shape = {24, 24, 24};
    c.tau = 0.6;
    c.collision = lbm::Collision::TRT;
    c.boundary = {lbm::Boundary::Wall, lbm::Boundary::Wall, lbm::Boundary::Wall};
    auto l = lbm::make_lattice(c);
    auto p = spheres({{12, 12, 12, 4.5}, {6.3, 6.1, 6.7, 1.5}});
    p.vel = {0.01, 0, 0, 0, 0.02, 0};
    p.omega = {0, 0, 0.02, 0.05, 0.03, 0.06};
    l->set_particles(p);
    const double m0 = l->diagnostics().mass;
    l->step(200);
    const double dm = std::abs(l->diagnostics().mass - m0) / m0;
    report("relative mass change, spinning spheres, 200 steps", dm, 1e-12);
    EXPECT_LE(dm, 1e-12);
}


// The SIMD collision of blocks holding coupled cells and the per-cell collision of the general
// path give the same flow and the same forces and torques: moving, spinning spheres, some
// overlapping (cells shared by two spheres), with a body force, in both precisions and with
// both collisions, rows of 29 cells (partial blocks) and a skipped interior.
// The SIMD blocks of the sweep against the per-cell path (general_links_only) on the same
// spheres: densities, velocities, forces and torques after 3 x 10 steps, the spheres moved
// between the rounds (the table rebuilt; the second move, of up to 3 cells, turns most of the
// interior over).
void expect_simd_matches_general(const std::array<int, 3>& shape, lbm::ParticleSet p, const char* what,
                                 const std::array<lbm::Boundary, 3>& boundary = {}, bool skip = true,
                                 double smagorinsky = 0.0, double tau = 0.7) {
    for (lbm::Precision prec : {lbm::Precision::Double, lbm::Precision::Float})
        for (lbm::Collision col : {lbm::Collision::BGK, lbm::Collision::TRT}) {
            lbm::LatticeConfig c;
            c.shape = shape;
            c.tau = tau;
            c.collision = col;
            c.smagorinsky = smagorinsky;
            c.body_force = {2e-5, 0, 1e-5};
            c.skip_interior_cells = skip;  // the links from a skipped interior are covered too
            c.boundary = boundary;
            c.rho_low = 1.002;  // on the pressure axis, if any
            c.rho_high = 0.998;
            lbm::LatticeConfig cg = c;
            cg.sweep.general_links_only = true;
            auto a = lbm::make_lattice(c, prec), b = lbm::make_lattice(cg, prec);
            const lbm::ParticleSet p0 = p;
            a->set_particles(p);
            b->set_particles(p);
            if (skip) {
                EXPECT_GT(a->coupling_stats().interior_cells, 0);
            }
            double du = 0, dF = 0, Fmax = 0;
            for (int round = 0; round < 3; ++round) {
                a->step(10);
                b->step(10);
                std::vector<double> ra, va, rb, vb;
                a->macroscopic(ra, va);
                b->macroscopic(rb, vb);
                for (size_t k = 0; k < va.size(); ++k) du = std::max(du, std::abs(va[k] - vb[k]));
                for (size_t k = 0; k < ra.size(); ++k) du = std::max(du, std::abs(ra[k] - rb[k]));
                const auto &Fa = a->particle_forces(), &Fb = b->particle_forces();
                const auto &Ta = a->particle_torques(), &Tb = b->particle_torques();
                for (size_t k = 0; k < Fa.size(); ++k) {
                    dF = std::max({dF, std::abs(Fa[k] - Fb[k]), std::abs(Ta[k] - Tb[k])});
                    Fmax = std::max(Fmax, std::abs(Fa[k]));
                }
                // The spheres move: the table is rebuilt. The second move, of up to 3 cells, turns
                // most of the interior over, so the lattice classifies all cells again instead of
                // the changed ones and their neighbours.
                const double jump = round == 1 ? 300.0 : 20.0;
                for (size_t q = 0; q < p.pos.size(); ++q) p.pos[q] += jump * p.vel[q];
                a->set_particles(p);
                b->set_particles(p);
            }
            p = p0;
            const bool dbl = prec == lbm::Precision::Double;
            const double tol_u = dbl ? 1e-14 : 2e-6, tol_F = (dbl ? 1e-11 : 1e-4) * Fmax;
            report((std::string("SIMD vs per-cell PSC, ") + what + ", " + (dbl ? "double " : "float ") +
                    (col == lbm::Collision::BGK ? "BGK" : "TRT") + ": max |d rho|, |du|").c_str(),
                   du, tol_u);
            report("  and max |dF|, |dT| (tolerance relative to max |F|)", dF, tol_F);
            EXPECT_LE(du, tol_u);
            EXPECT_LE(dF, tol_F);
            EXPECT_GT(Fmax, 0.0);
        }
}

TEST(SolidCollision, SimdBlocksMatchGeneralPath) {
    auto p = spheres({{8.3, 9.7, 9.1, 5.2},   // with a skipped interior
                      {15.0, 9.9, 8.6, 2.6},  // overlaps the first
                      {24.6, 4.2, 15.3, 3.1}, // wraps around x, y and z
                      {3.4, 16.2, 3.3, 1.2},
                      {20.2, 14.8, 6.1, 0.7}});
    p.vel = {0.01, -0.004, 0.002, -0.006, 0.0, 0.003, 0.0, 0.005, -0.002,
             0.004, 0.004, 0.0, -0.003, 0.0, 0.001};
    p.omega = {0.002, 0.0, -0.001, 0.0, 0.004, 0.0, 0.003, -0.002, 0.001,
               0.0, 0.0, 0.006, 0.005, 0.002, 0.0};
    expect_simd_matches_general({29, 20, 18}, p, "29 x 20 x 18");
    // Rows of 20 cells: SIMD blocks of float lattices span two rows, both next to the interior
    // of the sphere (the two rows' parts of one block are updated apart and must not overwrite
    // each other's moments or wall momenta).
    auto q = spheres({{10.0, 10.2, 9.8, 5.0}});
    q.vel = {0.003, -0.002, 0.001};
    q.omega = {0.001, 0.002, -0.003};
    expect_simd_matches_general({20, 20, 20}, q, "20^3");
}

// The same on lattices with wall and pressure faces, whose SIMD blocks with face cells take the
// general link rules lane by lane and then the SIMD collision (face_block), spheres touching
// the faces; with interior cells updated (the engine's default: face blocks on the SIMD
// collision) and skipped (coupled face blocks with moving-wall links: per cell).
TEST(SolidCollision, FaceBlocksMatchGeneralPath) {
    using B = lbm::Boundary;
    auto p = spheres({{8.3, 9.7, 9.1, 5.2},    // with an interior
                      {1.2, 9.9, 8.6, 2.6},    // cut by the x = 0 wall
                      {24.6, 1.4, 15.3, 3.1},  // cut by the low pressure face (y), near x = 29
                      {3.4, 16.2, 3.3, 1.2},
                      {20.2, 14.8, 16.9, 1.7}});  // next to the z = 18 wall
    p.vel = {0.01, -0.004, 0.002, -0.006, 0.0, 0.003, 0.0, 0.005, -0.002,
             0.004, 0.004, 0.0, -0.003, 0.0, 0.001};
    p.omega = {0.002, 0.0, -0.001, 0.0, 0.004, 0.0, 0.003, -0.002, 0.001,
               0.0, 0.0, 0.006, 0.005, 0.002, 0.0};
    // pressure faces alone (no walls: no link masks unless interior cells are skipped)
    expect_simd_matches_general({29, 20, 18}, p, "pressure x", {B::Pressure, B::Periodic, B::Periodic}, false);
    for (bool skip : {false, true}) {
        expect_simd_matches_general({29, 20, 18}, p, skip ? "walls x z, pressure y, skipped interior" : "walls x z, pressure y",
                                    {B::Wall, B::Pressure, B::Wall}, skip);
        expect_simd_matches_general({20, 20, 20}, p, skip ? "walls, 20^3, skipped interior" : "walls, 20^3",
                                    {B::Wall, B::Wall, B::Wall}, skip);
    }
}

// The same with the Smagorinsky model, near tau = 1/2 where its eddy viscosity is a large part
// of the viscosity: every lane of a SIMD block at its own rates, as in the per-cell path.
TEST(SolidCollision, SubgridModelSimdBlocksMatchGeneralPath) {
    using B = lbm::Boundary;
    auto p = spheres({{8.3, 9.7, 9.1, 5.2}, {1.2, 9.9, 8.6, 2.6}, {24.6, 1.4, 15.3, 3.1}, {20.2, 14.8, 16.9, 1.7}});
    p.vel = {0.03, -0.012, 0.006, -0.018, 0.0, 0.009, 0.0, 0.015, -0.006, -0.009, 0.0, 0.003};
    p.omega = {0.006, 0.0, -0.003, 0.0, 0.012, 0.0, 0.009, -0.006, 0.003, 0.015, 0.006, 0.0};
    expect_simd_matches_general({29, 20, 18}, p, "Smagorinsky 0.3, periodic", {}, false, 0.3, 0.52);
    expect_simd_matches_general({29, 20, 18}, p, "Smagorinsky 0.3, walls x z, pressure y", {B::Wall, B::Pressure, B::Wall},
                                false, 0.3, 0.52);
}

// Each sphere gets its own force and torque whatever the order in which the spheres are
// given (the force reduction keeps its sums in an order of its own, by place): the same
// moving, spinning, partly overlapping spheres given in reverse order get the same forces
// and torques, sphere by sphere, in both precisions.
TEST(SolidCollision, ForcesFollowTheSpheresWhateverTheirOrder) {
    const std::vector<std::array<double, 4>> s = {{8.3, 15.7, 14.1, 5.2}, {15.0, 9.9, 8.6, 2.6},
                                                  {4.6, 4.2, 15.3, 3.1},  {3.4, 16.2, 3.3, 1.2},
                                                  {20.2, 4.8, 6.1, 1.7},  {12.5, 17.0, 4.0, 2.2}};
    const size_t n = s.size();
    auto p = spheres(s);
    for (size_t i = 0; i < n; ++i)
        for (int k = 0; k < 3; ++k) {
            p.vel[3 * i + k] = 0.002 * double((int(i) * 3 + k) % 7 - 3);
            p.omega[3 * i + k] = 0.001 * double((int(i) * 5 + k) % 5 - 2);
        }
    ParticleSet r;  // the same spheres, last first
    for (size_t j = n; j-- > 0;) {
        r.radius.push_back(p.radius[j]);
        for (int k = 0; k < 3; ++k) {
            r.pos.push_back(p.pos[3 * j + k]);
            r.vel.push_back(p.vel[3 * j + k]);
            r.omega.push_back(p.omega[3 * j + k]);
        }
    }
    for (lbm::Precision prec : {lbm::Precision::Double, lbm::Precision::Float}) {
        lbm::LatticeConfig c;
        c.shape = {24, 21, 19};
        c.tau = 0.7;
        c.body_force = {2e-5, 0, 1e-5};
        auto a = lbm::make_lattice(c, prec), b = lbm::make_lattice(c, prec);
        a->set_particles(p);
        b->set_particles(r);
        a->step(15);
        b->step(15);
        double diff = 0.0, fmax = 0.0, fmin = 1e300;
        for (size_t i = 0; i < n; ++i) {
            const size_t j = n - 1 - i;
            double f = 0.0;
            for (int k = 0; k < 3; ++k) {
                diff = std::max({diff, std::abs(a->particle_forces()[3 * i + k] - b->particle_forces()[3 * j + k]),
                                 std::abs(a->particle_torques()[3 * i + k] - b->particle_torques()[3 * j + k])});
                f += a->particle_forces()[3 * i + k] * a->particle_forces()[3 * i + k];
            }
            fmax = std::max(fmax, std::sqrt(f));
            fmin = std::min(fmin, std::sqrt(f));
        }
        const double tol = 1e-12 * fmax;
        report(prec == lbm::Precision::Double ? "renumbered spheres, double: max |dF|, |dT|"
                                              : "renumbered spheres, float: max |dF|, |dT|",
               diff, tol);
        EXPECT_LE(diff, tol);
        EXPECT_GT(fmin, 0.0);  // every sphere has a force of its own to compare
    }
}

// The force reduction sums each z plane in cell order and adds the planes in order: the forces
// and torques are the same bit for bit whatever the number of threads (the slabs over MPI ranks
// rely on it, lbm/slab.hpp).
TEST(SolidCollision, ForcesTheSameWhateverTheThreadCount) {
    auto p = spheres({{8.3, 15.7, 14.1, 5.2}, {15.0, 9.9, 8.6, 2.6}, {4.6, 4.2, 15.3, 3.1}, {3.4, 16.2, 3.3, 0.7}});
    for (size_t i = 0; i < p.radius.size(); ++i)
        for (int k = 0; k < 3; ++k) {
            p.vel[3 * i + k] = 0.002 * double((int(i) * 3 + k) % 7 - 3);
            p.omega[3 * i + k] = 0.001 * double((int(i) * 5 + k) % 5 - 2);
        }
    const int before = lbm::num_threads();
    for (lbm::Precision prec : {lbm::Precision::Double, lbm::Precision::Float}) {
        lbm::LatticeConfig c;
        c.shape = {24, 21, 19};
        c.tau = 0.7;
        c.collision = lbm::Collision::TRT;
        c.boundary = {lbm::Boundary::Periodic, lbm::Boundary::Wall, lbm::Boundary::Pressure};
        c.rho_low = 1.002;
        std::vector<double> f[3], t[3];
        for (int threads : {1, 2, 3}) {
            lbm::set_num_threads(threads);
            auto a = lbm::make_lattice(c, prec);
            a->set_particles(p);
            a->step(12);
            f[threads - 1] = a->particle_forces();
            t[threads - 1] = a->particle_torques();
        }
        for (int k = 1; k < 3; ++k) {
            EXPECT_EQ(std::memcmp(f[0].data(), f[k].data(), f[0].size() * sizeof(double)), 0) << k + 1 << " threads";
            EXPECT_EQ(std::memcmp(t[0].data(), t[k].data(), t[0].size() * sizeof(double)), 0) << k + 1 << " threads";
        }
        EXPECT_NE(f[0][0], 0.0);
    }
    lbm::set_num_threads(before);
}

}  // namespace

// The collision of coupled cells against paper Eq. 8 written out per direction, without the
// closed forms and the expanded per-pair algebra of the lattice: f*_i = f_i + (1 - B) Omega^f_i
// + B Omega^s_i, Omega^f the TRT (or BGK) collision with Guo's forcing (the force on the fluid
// part, F (1 - eps) / (1 - B), at its limit in fully covered cells), Omega^s_i = f_opp(i) - f^eq_opp(i)(rho, u) + f^eq_i(rho, v_i) - f_i
// with v_i = u_p + omega x (x + c_i / 2 - x_p) the sphere's velocity at the link midpoint (Eq. 10),
// plus the isotropic mass correction w_i (rho - sum_k f^eq_k(rho, v_k)) (and, with
// relax_covered_cells, - om_p B eps^256 (f+_i - f^eq+_i)). Every cell starts from
// the same non-equilibrium populations, so streaming leaves them in place and each cell's state
// after one step is its own collision: cells covered partly, fully and not at all, by a moving,
// spinning sphere, with a body force.
void expect_collision_matches_eq8(lbm::Collision col, bool relax_covered = false) {
    using L = lbm::D3Q19;
    lbm::LatticeConfig c;
    c.relax_covered_cells = relax_covered;
    const int n = 16;
    c.shape = {n, n, n};
    c.tau = 0.7;
    c.collision = col;
    c.body_force = {2e-5, -1e-5, 3e-5};
    c.skip_interior_cells = false;
    auto l = lbm::make_lattice(c);
    auto p = spheres({{8.3, 7.6, 8.9, 3.7}});
    p.vel = {0.01, -0.005, 0.003};
    p.omega = {0.004, -0.006, 0.008};
    l->set_particles(p);
    const long nc = l->cells();
    std::mt19937 gen(7);
    std::uniform_real_distribution<double> jitter(-0.05, 0.05);
    double f0[L::Q];
    for (int i = 0; i < L::Q; ++i) f0[i] = L::w[i] * (1.0 + jitter(gen));
    std::vector<double> f(static_cast<size_t>(L::Q * nc));
    for (int i = 0; i < L::Q; ++i)
        for (long q = 0; q < nc; ++q) f[static_cast<size_t>(i * nc + q)] = f0[i];
    l->set_populations(f);
    const std::vector<double> eps = l->solid_fraction();
    l->step(1);
    const std::vector<double> out = l->populations();

    const double om_p = 1.0 / c.tau;
    const double om_m = col == lbm::Collision::BGK ? om_p : 1.0 / (c.magic / (c.tau - 0.5) + 0.5);
    const auto dot = [](const std::array<int, 3>& a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; };
    const auto feq = [&](int i, double rho, const double* u) {
        const double cu = dot(L::c[i], u);
        return L::w[i] * rho * (1.0 + 3.0 * cu + 4.5 * cu * cu - 1.5 * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]));
    };
    double rho = 0, j[3] = {0, 0, 0};
    for (int i = 0; i < L::Q; ++i) {
        rho += f0[i];
        for (int k = 0; k < 3; ++k) j[k] += L::c[i][k] * f0[i];
    }
    double err = 0, change = 0;
    long partly = 0, fully = 0;
    for (int z = 0; z < n; ++z)
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                const long cell = l->index(x, y, z);
                // B and the force scale as the lattice stores them (in float)
                const double e = eps[static_cast<size_t>(cell)];
                const double B = double(float(lbm::weighting(c.weighting, e, c.tau)));
                // (1 - eps) / (1 - B) in its closed form for NT, ((1 - eps) + t) / (1 + t): its
                // limit where eps = 1
                const double t = c.tau - 0.5;
                const double scale = double(float(((1.0 - e) + t) / (1.0 + t)));
                partly += e > 0.0 && e < 1.0;
                fully += e >= 1.0;
                double F[3], u[3];
                for (int k = 0; k < 3; ++k) {
                    F[k] = c.body_force[k] * scale;
                    u[k] = (j[k] + 0.5 * F[k]) / rho;
                }
                // the sphere's velocity at each link midpoint, and its equilibria
                const double r[3] = {x + 0.5 - p.pos[0], y + 0.5 - p.pos[1], z + 0.5 - p.pos[2]};
                double fs[L::Q], msum = 0;
                for (int i = 0; i < L::Q; ++i) {
                    double a[3], v[3];
                    for (int k = 0; k < 3; ++k) a[k] = r[k] + 0.5 * L::c[i][k];
                    const double* w = p.omega.data();
                    v[0] = p.vel[0] + w[1] * a[2] - w[2] * a[1];
                    v[1] = p.vel[1] + w[2] * a[0] - w[0] * a[2];
                    v[2] = p.vel[2] + w[0] * a[1] - w[1] * a[0];
                    fs[i] = feq(i, rho, v);
                    msum += fs[i];
                }
                const double uF = u[0] * F[0] + u[1] * F[1] + u[2] * F[2];
                for (int i = 0; i < L::Q; ++i) {
                    const int o = L::opp(i);
                    const double S_i = L::w[i] * (3.0 * (dot(L::c[i], F) - uF) + 9.0 * dot(L::c[i], u) * dot(L::c[i], F));
                    const double S_o = L::w[o] * (3.0 * (dot(L::c[o], F) - uF) + 9.0 * dot(L::c[o], u) * dot(L::c[o], F));
                    const double fp = 0.5 * (f0[i] + f0[o]), fm = 0.5 * (f0[i] - f0[o]);
                    const double ep = 0.5 * (feq(i, rho, u) + feq(o, rho, u)), em = 0.5 * (feq(i, rho, u) - feq(o, rho, u));
                    const double omega_f = -om_p * (fp - ep) - om_m * (fm - em) + (1.0 - 0.5 * om_p) * 0.5 * (S_i + S_o) +
                                           (1.0 - 0.5 * om_m) * 0.5 * (S_i - S_o);
                    double omega_s = f0[o] - feq(o, rho, u) + fs[i] + L::w[i] * (rho - msum) - f0[i];
                    // relax_covered_cells: the solid term also relaxes the even non-equilibrium
                    // part with the weight eps^256, eps recovered from the stored B as the lattice
                    // does (NT: eps = B (1 + t) / (B + t)): - om_p eps^256 (fp - ep)
                    if (relax_covered && B > 0.0) {
                        const double tr = 1.0 / om_p - 0.5, er = B * (1.0 + tr) / (B + tr);
                        omega_s -= om_p * std::pow(er, 256) * (fp - ep);
                    }
                    const double want = f0[i] + (1.0 - B) * omega_f + (B > 0.0 ? B * omega_s : 0.0);
                    const double got = out[static_cast<size_t>(i * nc + cell)];
                    err = std::max(err, std::abs(got - want));
                    change = std::max(change, std::abs(want - f0[i]));
                }
            }
    const double tol = 1e-9;
    report((std::string("coupled collision vs Eq. 8 per direction, ") + (col == lbm::Collision::BGK ? "BGK" : "TRT") +
            (relax_covered ? ", covered cells relaxed" : "") + ": max |df|").c_str(), err, tol);
    EXPECT_LE(err, tol);
    EXPECT_GT(change, 1e-3);  // the collision changes the populations, by far more than tol
    EXPECT_GT(partly, 100);
    EXPECT_GT(fully, 50);
}

TEST(SolidCollision, MatchesEquation8PerDirection) {
    expect_collision_matches_eq8(lbm::Collision::BGK);
    expect_collision_matches_eq8(lbm::Collision::TRT);
    expect_collision_matches_eq8(lbm::Collision::TRT, true);
}

