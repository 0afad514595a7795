// Detachment indicators (pkg/src/analysis.hpp, paper Eqs. 13-16): the sliding index P against a
// finite difference of the friction mobilisation, its signs, its |Ft| -> 0 limit and degenerate
// contacts; Delta / CN / CR of single particles and of the OpenMP batch; TMSD and its log-log
// slope on exact synthetic trajectories; and a battery of bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "analysis.hpp"

namespace {

namespace an = yadelbm::analysis;
using an::Contact;
using an::Vec3;

void report(const char* what, double measured, double tol) {
    std::printf("  %-60s measured %.3e  tolerance %.1e\n", what, measured, tol);
}

double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
Vec3 add(const Vec3& a, double s, const Vec3& b) {  // a + s b
    return {a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]};
}
Vec3 mul(double s, const Vec3& a) { return {s * a[0], s * a[1], s * a[2]}; }
Vec3 unit(const Vec3& a) { return mul(1.0 / norm(a), a); }

struct Rng {
    std::mt19937_64 gen;
    explicit Rng(unsigned seed) : gen(seed) {}
    double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(gen); }
    Vec3 direction() {
        std::normal_distribution<double> g;
        Vec3 v{g(gen), g(gen), g(gen)};
        return unit(v);
    }
    // A unit vector orthogonal to the unit vector n.
    Vec3 tangent(const Vec3& n) {
        const Vec3 v = direction();
        return unit(add(v, -dot(v, n), n));
    }
};

// A random loaded contact: forces spanning six decades, stiffnesses five, mobilisation in
// [xi_lo, xi_hi]; fn_on_p is exactly normal (repulsive) and ft_on_p exactly tangential.
Contact random_contact(Rng& rng, double xi_lo = 0.01, double xi_hi = 0.95) {
    Contact c;
    const Vec3 n = rng.direction();
    const double f0 = std::pow(10.0, rng.uniform(-4.0, 2.0));
    const double k0 = std::pow(10.0, rng.uniform(2.0, 7.0));
    const double fn = f0 * rng.uniform(0.1, 10.0);
    c.tanphi = rng.uniform(0.2, 1.0);
    c.kn = k0 * rng.uniform(0.2, 5.0);
    c.kt = k0 * rng.uniform(0.2, 5.0);
    c.normal_p_to_q = n;
    c.fn_on_p = mul(-fn, n);
    c.ft_on_p = mul(c.tanphi * fn * rng.uniform(xi_lo, xi_hi), rng.tangent(n));
    return c;
}

// xi = |Ft| / (tanphi |Fn|) after a virtual displacement delta m of p, from explicitly updated
// force vectors: moving p towards q (m.n > 0) compresses the contact, so the repulsive normal force
// on p (along -n) grows by kn (m.n) delta; the tangential spring opposes the tangential part of the
// displacement, Ft -> Ft - kt delta (m - (m.n) n).
double xi_displaced(const Contact& c, const Vec3& m, double delta) {
    const Vec3& n = c.normal_p_to_q;
    const double mn = dot(m, n);
    const Vec3 fn = add(c.fn_on_p, -c.kn * delta * mn, n);
    const Vec3 ft = add(c.ft_on_p, -c.kt * delta, add(m, -mn, n));
    return norm(ft) / (c.tanphi * norm(fn));
}

// The natural size of P for this contact: both terms of Eq. 16 with unit direction cosines.
double p_scale(const Contact& c) {
    const double fn = norm(c.fn_on_p), ft = norm(c.ft_on_p);
    return (c.kn * ft / (fn * fn) + c.kt / fn) / c.tanphi;
}

// ---- sliding index ---------------------------------------------------------------------------------

TEST(SlidingIndex, EqualsMinusDerivativeOfMobilisation) {
    Rng rng(2024);
    double worst_rel = 0.0, worst_scaled = 0.0;
    for (int trial = 0; trial < 1000; ++trial) {
        const Contact c = random_contact(rng);
        const Vec3 m = rng.direction();
        const double p = an::sliding_index(c, m);
        // Step small against both |Ft|/kt and N/kn (|Ft| = |x| is smooth only away from 0).
        const double h = 1e-5 * std::min(norm(c.ft_on_p) / c.kt, norm(c.fn_on_p) / c.kn);
        const double p_fd = -(xi_displaced(c, m, h) - xi_displaced(c, m, -h)) / (2.0 * h);
        const double err = std::abs(p - p_fd);
        worst_scaled = std::max(worst_scaled, err / p_scale(c));
        worst_rel = std::max(worst_rel, err / std::abs(p_fd));
    }
    report("1000 random contacts: worst |P - P_fd| / |P_fd|", worst_rel, 1e-6);
    report("1000 random contacts: worst |P - P_fd| / P_scale", worst_scaled, 1e-6);
    EXPECT_LE(worst_rel, 1e-6);
    EXPECT_LE(worst_scaled, 1e-6);
}

TEST(SlidingIndex, MobilisationIsRatioToCoulombLimit) {
    Rng rng(7);
    const Contact c = random_contact(rng);
    const double xi = an::mobilisation(c);
    const double ref = norm(c.ft_on_p) / (c.tanphi * norm(c.fn_on_p));
    report("mobilisation vs |Ft| / (tanphi |Fn|), relative", std::abs(xi - ref) / ref, 1e-14);
    EXPECT_NEAR(xi, ref, 1e-14 * ref);
}

TEST(SlidingIndex, SignConventions) {
    Rng rng(11);
    int wrong[4] = {0, 0, 0, 0};
    for (int trial = 0; trial < 1000; ++trial) {
        // Small tangential force for the push test (kn (m.n) |Ft| / N^2 > 0 is the only term).
        const Contact c = random_contact(rng, 0.001, 0.9);
        const Vec3& n = c.normal_p_to_q;
        const Vec3 along_ft = unit(c.ft_on_p);  // direction of the tangential force acting on p
        // 1. Pulling p away from its neighbour: towards opening, P < 0.
        if (!(an::sliding_index(c, mul(-1.0, n)) < 0.0)) ++wrong[0];
        // 2. Pushing p into its neighbour: the contact is reinforced, P > 0.
        if (!(an::sliding_index(c, n) > 0.0)) ++wrong[1];
        // 3. Moving p along the tangential force on it relaxes the spring: P > 0.
        if (!(an::sliding_index(c, along_ft) > 0.0)) ++wrong[2];
        // 4. Moving it the other way loads the spring towards sliding: P < 0.
        if (!(an::sliding_index(c, mul(-1.0, along_ft)) < 0.0)) ++wrong[3];
    }
    std::printf("  wrong signs out of 1000: pull %d, push %d, with Ft %d, against Ft %d\n",
                wrong[0], wrong[1], wrong[2], wrong[3]);
    for (int k : wrong) EXPECT_EQ(k, 0);

    // One contact by hand: N = 2, |Ft| = 0.5, kn = 4, kt = 3, tanphi = 0.5, n = x, Ft on p = +y.
    Contact c;
    c.normal_p_to_q = {1, 0, 0};
    c.fn_on_p = {-2, 0, 0};
    c.ft_on_p = {0, 0.5, 0};
    c.kn = 4;
    c.kt = 3;
    c.tanphi = 0.5;
    // m = -x: (1/0.5)(0.5/2)[4 (-1)/2 - 0] = -1;  m = +y: t_i = -y, t_i.m = -1: 2 (0.25)(3/0.5) = 3.
    EXPECT_DOUBLE_EQ(an::sliding_index(c, {-1, 0, 0}), -1.0);
    EXPECT_DOUBLE_EQ(an::sliding_index(c, {1, 0, 0}), 1.0);
    EXPECT_DOUBLE_EQ(an::sliding_index(c, {0, 1, 0}), 3.0);
    EXPECT_DOUBLE_EQ(an::sliding_index(c, {0, -1, 0}), -3.0);
    EXPECT_DOUBLE_EQ(an::sliding_index(c, {0, 0, 1}), 0.0);
}

TEST(SlidingIndex, DirectionsAreNormalised) {
    Rng rng(5);
    const Contact c = random_contact(rng);
    const Vec3 m = rng.direction();
    Contact scaled = c;
    scaled.normal_p_to_q = mul(3.7, c.normal_p_to_q);
    const double p = an::sliding_index(c, m);
    const double q = an::sliding_index(scaled, mul(0.02, m));
    report("P with normal x 3.7 and m x 0.02, relative change", std::abs(p - q) / std::abs(p), 1e-13);
    EXPECT_NEAR(p, q, 1e-13 * std::abs(p));
}

TEST(SlidingIndex, UnshearedLimitIsContinuous) {
    Contact c;
    c.normal_p_to_q = unit({1.0, 0.3, -0.2});
    c.fn_on_p = mul(-2.0, c.normal_p_to_q);
    c.kn = 3.0;
    c.kt = 1.5;
    c.tanphi = 0.5;
    const Vec3 m = unit({0.4, -1.0, 0.7});
    const double mn = dot(m, c.normal_p_to_q);
    const Vec3 mt = add(m, -mn, c.normal_p_to_q);

    an::ContactState state = 0;
    const double p0 = an::sliding_index(c, m, &state);  // ft_on_p = 0
    const double limit = -c.kt * norm(mt) / (c.tanphi * 2.0);
    EXPECT_EQ(state, an::kUnsheared);
    report("P(|Ft| = 0) vs -kt |m_t| / (tanphi N), relative", std::abs(p0 - limit) / std::abs(limit), 1e-14);
    EXPECT_NEAR(p0, limit, 1e-14 * std::abs(limit));

    // Approach along the direction the displacement loads the spring: Ft on p = -eps m_t / |m_t|.
    for (double eps : {1e-3, 1e-6, 1e-9}) {
        Contact ce = c;
        ce.ft_on_p = mul(-eps, unit(mt));
        const double pe = an::sliding_index(ce, m, &state);
        EXPECT_EQ(state, an::kLoaded);
        char what[96];
        std::snprintf(what, sizeof what, "|P(|Ft| = %.0e) - P(0)| / |P(0)|", eps);
        const double rel = std::abs(pe - p0) / std::abs(p0);
        report(what, rel, eps <= 1e-9 ? 1e-6 : 1.0);
        if (eps <= 1e-9) {
            EXPECT_LE(rel, 1e-6);
        }
    }
    // Pure normal motion of an unsheared contact changes no friction mobilisation: P = 0.
    EXPECT_EQ(an::sliding_index(c, mul(-1.0, c.normal_p_to_q)), 0.0);
}

TEST(SlidingIndex, DegenerateContacts) {
    Contact c;
    c.normal_p_to_q = {0, 0, 1};
    c.ft_on_p = {0.1, 0, 0};
    c.kn = 10;
    c.kt = 5;
    c.tanphi = 0.5;
    an::ContactState state = 0;
    // No normal force: unloaded, P = 0 (a sentinel, never NaN).
    c.fn_on_p = {0, 0, 0};
    EXPECT_EQ(an::sliding_index(c, {1, 0, 0}, &state), 0.0);
    EXPECT_EQ(state, an::kUnloaded);
    EXPECT_EQ(an::mobilisation(c), 0.0);
    // Tensile normal force (fn_on_p points towards the neighbour): unloaded as well.
    c.fn_on_p = {0, 0, 0.3};
    EXPECT_EQ(an::sliding_index(c, {1, 0, 0}, &state), 0.0);
    EXPECT_EQ(state, an::kUnloaded);
    // Below the threshold fn_min: unloaded; above it: loaded.
    c.fn_on_p = {0, 0, -0.3};
    an::IndexOptions opt;
    opt.fn_min = 0.3;
    an::sliding_index(c, {1, 0, 0}, &state, opt);
    EXPECT_EQ(state, an::kUnloaded);
    opt.fn_min = 0.2999;
    an::sliding_index(c, {1, 0, 0}, &state, opt);
    EXPECT_EQ(state, an::kLoaded);
    // At the Coulomb limit |Ft| = tanphi N (and within 1e-9 below it): sliding, P as usual.
    c.ft_on_p = {0.15, 0, 0};
    const double p = an::sliding_index(c, {1, 0, 0}, &state);
    EXPECT_EQ(state, an::kSliding);
    EXPECT_TRUE(std::isfinite(p));
    EXPECT_DOUBLE_EQ(p, c.kt / 0.3 / 0.5);  // m = +x along Ft on p: t_i.m = -1, P = kt/(tanphi N)
    c.ft_on_p = {0.15 * (1 - 1e-10), 0, 0};
    an::sliding_index(c, {1, 0, 0}, &state);
    EXPECT_EQ(state, an::kSliding);
    c.ft_on_p = {0.15 * (1 - 1e-6), 0, 0};
    an::sliding_index(c, {1, 0, 0}, &state);
    EXPECT_EQ(state, an::kLoaded);
    // A tangential force with a round-off normal component: only its tangential part is used.
    c.ft_on_p = {0.1, 0, 1e-12};
    const double q = an::sliding_index(c, {0.3, 0.4, 0.5});
    c.ft_on_p = {0.1, 0, 0};
    EXPECT_NEAR(q, an::sliding_index(c, {0.3, 0.4, 0.5}), 1e-15);
}

// ---- particle indices ------------------------------------------------------------------------------

// A random particle: up to 15 contacts, about 10% unloaded (zero or tensile normal force).
std::vector<Contact> random_particle(Rng& rng) {
    const int k = static_cast<int>(rng.uniform(0.0, 16.0));
    std::vector<Contact> cs;
    for (int j = 0; j < k; ++j) {
        Contact c = random_contact(rng, 0.0, 1.0);
        const double u = rng.uniform(0.0, 1.0);
        if (u < 0.05) c.fn_on_p = {0, 0, 0};
        else if (u < 0.1) c.fn_on_p = mul(-1.0, c.fn_on_p);
        cs.push_back(c);
    }
    return cs;
}

TEST(ParticleIndex, DeltaBoundsAndParity) {
    Rng rng(99);
    int checked = 0, parity_checked = 0, violations = 0;
    for (int trial = 0; trial < 3000; ++trial) {
        const auto cs = random_particle(rng);
        const Vec3 f = mul(rng.uniform(0.1, 10.0), rng.direction());
        std::vector<double> p(cs.size());
        std::vector<an::ContactState> st(cs.size());
        const an::ParticleIndex r = an::particle_index(cs, f, {}, p.data(), st.data());
        int pos = 0, neg = 0, zero = 0, unloaded = 0, sliding = 0;
        for (size_t j = 0; j < cs.size(); ++j) {
            an::ContactState s1 = 0;
            const double pj = an::sliding_index(cs[j], f, &s1);
            if (pj != p[j] || s1 != st[j]) ++violations;
            if (st[j] & an::kUnloaded) {
                ++unloaded;
                continue;
            }
            if (st[j] & an::kSliding) ++sliding;
            pos += p[j] > 0;
            neg += p[j] < 0;
            zero += p[j] == 0;
        }
        if (r.delta != pos - neg || r.cn != pos + neg + zero || r.unloaded != unloaded ||
            r.sliding != sliding || r.cn + r.unloaded != static_cast<int>(cs.size()))
            ++violations;
        if (std::abs(r.delta) > r.cn) ++violations;
        if (zero == 0) {
            ++parity_checked;
            if ((r.delta - r.cn) % 2 != 0) ++violations;
        }
        ++checked;
    }
    std::printf("  %d particles (%d with no P = 0 for the parity check): %d violations\n", checked,
                parity_checked, violations);
    EXPECT_EQ(violations, 0);
    EXPECT_GT(parity_checked, 2000);
}

TEST(ParticleIndex, ContactRatio) {
    // No contact at all, or only unloaded ones: CR = 0 (and Delta = CN = 0).
    const auto none = an::particle_index({}, {1, 0, 0});
    EXPECT_EQ(none.cr, 0.0);
    EXPECT_EQ(none.cn, 0);
    EXPECT_EQ(none.delta, 0);
    Contact loose;
    loose.normal_p_to_q = {1, 0, 0};
    loose.kn = loose.kt = 1;
    loose.tanphi = 0.5;
    const auto only_loose = an::particle_index({loose}, {1, 0, 0});
    EXPECT_EQ(only_loose.cr, 0.0);
    EXPECT_EQ(only_loose.cn, 0);
    EXPECT_EQ(only_loose.unloaded, 1);

    // Two loaded contacts with |F| = 5 and 13, fluid force 3: CR = (5 + 13) / 2 / 3 = 3.
    Contact a = loose, b = loose;
    a.fn_on_p = {-3, 0, 0};
    a.ft_on_p = {0, 4, 0};
    b.normal_p_to_q = {0, 0, -1};
    b.fn_on_p = {0, 0, 12};
    b.ft_on_p = {5, 0, 0};
    b.tanphi = 1.0;
    const auto r = an::particle_index({a, b, loose}, {0, 3, 0});
    report("CR of two contacts |F| = 5, 13 and |F_fluid| = 3 vs 3", std::abs(r.cr - 3.0), 1e-15);
    EXPECT_NEAR(r.cr, 3.0, 1e-15);
    EXPECT_EQ(r.cn, 2);
    EXPECT_EQ(r.unloaded, 1);
    EXPECT_EQ(r.sliding, 1);  // a: |Ft| = 4 > 0.5 * 3

    // Zero fluid force: no direction. CR = +inf, P = 0 on every loaded contact, flagged.
    std::vector<double> p(3, -7.0);
    std::vector<an::ContactState> st(3, 0);
    const auto z = an::particle_index({a, b, loose}, {0, 0, 0}, {}, p.data(), st.data());
    EXPECT_TRUE(std::isinf(z.cr) && z.cr > 0);
    EXPECT_EQ(z.delta, 0);
    EXPECT_EQ(z.cn, 2);
    EXPECT_EQ(p[0], 0.0);
    EXPECT_EQ(p[1], 0.0);
    EXPECT_EQ(st[0], an::kSliding | an::kNoDirection);
    EXPECT_EQ(st[1], an::kNoDirection);
    EXPECT_EQ(st[2], an::kUnloaded);
}

TEST(ParticleIndex, BatchMatchesSingleAndThreadCounts) {
    Rng rng(3);
    std::vector<std::int64_t> offsets{0};
    std::vector<Contact> contacts;
    std::vector<Vec3> forces;
    std::vector<std::vector<Contact>> per_particle;
    for (int i = 0; i < 4000; ++i) {
        per_particle.push_back(random_particle(rng));
        contacts.insert(contacts.end(), per_particle.back().begin(), per_particle.back().end());
        offsets.push_back(static_cast<std::int64_t>(contacts.size()));
        forces.push_back(i % 50 == 0 ? Vec3{0, 0, 0} : mul(rng.uniform(0.1, 10.0), rng.direction()));
    }
    ASSERT_GT(contacts.size(), 4096u);  // large enough for the parallel path
    an::BatchResult a, b;
#ifdef _OPENMP
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
#endif
    an::particle_indices(offsets, contacts, forces, a);
#ifdef _OPENMP
    omp_set_num_threads(std::max(2, threads));
#endif
    an::particle_indices(offsets, contacts, forces, b);
    const int* p_before = b.delta.data();
    an::particle_indices(offsets, contacts, forces, b);  // reuse: no reallocation
    EXPECT_EQ(p_before, b.delta.data());
#ifdef _OPENMP
    omp_set_num_threads(threads);
#endif
    EXPECT_EQ(a.delta, b.delta);
    EXPECT_EQ(a.cn, b.cn);
    EXPECT_EQ(a.cr, b.cr);
    EXPECT_EQ(a.p, b.p);
    EXPECT_EQ(a.state, b.state);
    int mismatches = 0;
    for (size_t i = 0; i < per_particle.size(); ++i) {
        const auto r = an::particle_index(per_particle[i], forces[i]);
        if (r.delta != a.delta[i] || r.cn != a.cn[i] || r.unloaded != a.unloaded[i] ||
            r.sliding != a.sliding[i] || !(r.cr == a.cr[i]))
            ++mismatches;
    }
    std::printf("  %zu particles, %zu contacts: %d mismatches between batch and single\n",
                per_particle.size(), contacts.size(), mismatches);
    EXPECT_EQ(mismatches, 0);
    for (double v : a.p) EXPECT_FALSE(std::isnan(v));
    for (double v : a.cr) EXPECT_FALSE(std::isnan(v));
}

// ---- TMSD --------------------------------------------------------------------------------------------

// n_times records at t_k = k dt of n particles with r = r0 + v t + a t^2 / 2.
std::vector<double> trajectories(Rng& rng, size_t n_times, size_t n, double dt, bool accelerate,
                                 double& mean_sq) {
    std::vector<Vec3> r0(n), v(n);
    mean_sq = 0.0;
    for (size_t j = 0; j < n; ++j) {
        r0[j] = {rng.uniform(0, 1), rng.uniform(0, 1), rng.uniform(0, 1)};
        v[j] = mul(rng.uniform(0.1, 2.0), rng.direction());
        mean_sq += dot(v[j], v[j]) / static_cast<double>(n);
    }
    std::vector<double> pos(n_times * n * 3);
    for (size_t k = 0; k < n_times; ++k) {
        const double t = static_cast<double>(k) * dt;
        const double s = accelerate ? 0.5 * t * t : t;  // from rest under a constant force
        for (size_t j = 0; j < n; ++j)
            for (int c = 0; c < 3; ++c) pos[(k * n + j) * 3 + static_cast<size_t>(c)] = r0[j][static_cast<size_t>(c)] + s * v[j][static_cast<size_t>(c)];
    }
    return pos;
}

TEST(TMSD, ConstantVelocityGivesSlopeTwo) {
    Rng rng(1);
    const size_t nt = 200, n = 64;
    const double dt = 1e-3;
    double v2 = 0.0;
    const auto pos = trajectories(rng, nt, n, dt, false, v2);
    const auto y = an::tmsd(pos, nt, n);
    std::vector<double> t(nt);
    double worst = 0.0;
    for (size_t k = 0; k < nt; ++k) {
        t[k] = static_cast<double>(k) * dt;
        if (k > 0) worst = std::max(worst, std::abs(y[k] / (v2 * t[k] * t[k]) - 1.0));
    }
    EXPECT_EQ(y[0], 0.0);
    report("TMSD vs <|v|^2> t^2, worst relative error", worst, 1e-9);
    EXPECT_LE(worst, 1e-9);
    const double slope = an::loglog_slope(t, y, 0.0, std::numeric_limits<double>::infinity());
    std::printf("  constant velocity: slope %.12f, reference 2\n", slope);
    report("|slope - 2|", std::abs(slope - 2.0), 1e-6);
    EXPECT_NEAR(slope, 2.0, 1e-6);
}

TEST(TMSD, ConstantForceFromRestGivesSlopeFour) {
    Rng rng(2);
    const size_t nt = 200, n = 64;
    const double dt = 1e-2;
    double a2 = 0.0;
    const auto pos = trajectories(rng, nt, n, dt, true, a2);
    const auto y = an::tmsd(pos, nt, n);
    std::vector<double> t(nt);
    for (size_t k = 0; k < nt; ++k) t[k] = static_cast<double>(k) * dt;
    const double slope = an::loglog_slope(t, y, 0.05, 1.5);
    std::printf("  constant force from rest: slope %.12f, reference 4 (window [0.05, 1.5])\n", slope);
    report("|slope - 4|", std::abs(slope - 4.0), 1e-6);
    EXPECT_NEAR(slope, 4.0, 1e-6);
}

TEST(TMSD, LogLogFitWindow) {
    // y = t^2 for t <= 1 and y = t for t > 1: each window sees its own exponent.
    std::vector<double> t, y;
    for (int k = 0; k <= 100; ++k) {
        const double tk = 0.05 * k;
        t.push_back(tk);
        y.push_back(tk <= 1.0 ? tk * tk : tk);
    }
    const double s_low = an::loglog_slope(t, y, 0.0, 1.0);
    const double s_high = an::loglog_slope(t, y, 1.0, 5.0);
    report("window [0, 1]: |slope - 2|", std::abs(s_low - 2.0), 1e-12);
    report("window [1, 5]: |slope - 1|", std::abs(s_high - 1.0), 1e-12);
    EXPECT_NEAR(s_low, 2.0, 1e-12);
    EXPECT_NEAR(s_high, 1.0, 1e-12);
    const auto fit = an::loglog_fit(t.data(), y.data(), t.size(), 1.0, 5.0);
    EXPECT_EQ(fit.points, 81u);
    EXPECT_NEAR(fit.intercept, 0.0, 1e-12);
}

// ---- bad input -----------------------------------------------------------------------------------------

std::vector<Contact> with_index(std::vector<Contact> cs, size_t k,
                                const std::function<void(Contact&)>& edit) {
    edit(cs[k]);
    return cs;
}

void expect_input_error(const std::function<void()>& f, const std::string& needle) {
    try {
        f();
        ADD_FAILURE() << "no InputError; expected one naming '" << needle << "'";
    } catch (const an::InputError& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find(needle), std::string::npos) << "message: " << msg;
        EXPECT_NE(msg.find("expected"), std::string::npos) << "message: " << msg;
    }
}

TEST(BadInput, Battery) {
    Rng rng(4);
    const Contact good = random_contact(rng);
    const Vec3 m{1, 0, 0};
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();
    auto with = [&](const std::function<void(Contact&)>& edit) {
        Contact c = good;
        edit(c);
        return c;
    };
    int cases = 0;
    auto single = [&](const std::function<void(Contact&)>& edit, const std::string& needle) {
        const Contact c = with(edit);
        expect_input_error([&] { an::sliding_index(c, m); }, needle);
        ++cases;
    };
    single([](Contact& c) { c.tanphi = 0; }, "tanphi = 0");
    single([](Contact& c) { c.tanphi = -0.5; }, "tanphi = -0.5");
    single([&](Contact& c) { c.tanphi = nan; }, "tanphi = nan");
    single([&](Contact& c) { c.tanphi = inf; }, "tanphi = inf");
    single([](Contact& c) { c.kn = -1; }, "kn = -1");
    single([](Contact& c) { c.kt = -1e-3; }, "kt = -0.001");
    single([&](Contact& c) { c.kn = inf; }, "kn = inf");
    single([&](Contact& c) { c.fn_on_p[1] = nan; }, "fn_on_p = ");
    single([&](Contact& c) { c.ft_on_p[2] = inf; }, "ft_on_p = ");
    single([](Contact& c) { c.normal_p_to_q = {0, 0, 0}; }, "normal_p_to_q = (0, 0, 0)");
    expect_input_error([&] { an::sliding_index(good, {0, 0, 0}); }, "m = (0, 0, 0)");
    expect_input_error([&] { an::sliding_index(good, {nan, 0, 0}); }, "m = (nan");
    an::IndexOptions opt;
    opt.fn_min = -1;
    expect_input_error([&] { an::sliding_index(good, m, nullptr, opt); }, "fn_min = -1");
    opt = {};
    opt.sliding_tol = 1.0;
    expect_input_error([&] { an::sliding_index(good, m, nullptr, opt); }, "sliding_tol = 1");
    cases += 4;

    // Batch: the message names the first bad entry with its index.
    std::vector<Contact> cs(5, good);
    std::vector<Vec3> ff(2, m);
    an::BatchResult out;
    expect_input_error([&] { an::particle_indices({0, 2, 5}, with_index(cs, 3, [](Contact& c) { c.kn = -2; }), ff, out); }, "kn[3] = -2");
    expect_input_error([&] { an::particle_indices({0, 2, 5}, with_index(cs, 4, [](Contact& c) { c.tanphi = 0; }), ff, out); }, "tanphi[4] = 0");
    expect_input_error([&] { an::particle_indices({1, 2, 5}, cs, ff, out); }, "offsets[0] = 1");
    expect_input_error([&] { an::particle_indices({0, 3, 2}, cs, ff, out); }, "offsets[2] = 2");
    expect_input_error([&] { an::particle_indices({0, 2, 4}, cs, ff, out); }, "offsets[2] = 4");
    expect_input_error([&] { an::particle_indices({0, 2, 5}, cs, {m}, out); }, "fluid_force has 1");
    expect_input_error([&] { an::particle_indices({0, 2, 5}, cs, {m, {0, inf, 0}}, out); }, "fluid_force[1] = ");
    expect_input_error([&] { an::particle_indices({}, cs, {}, out); }, "offsets is empty");
    expect_input_error([&] { an::particle_index({good, with([](Contact& c) { c.kt = -1; })}, m); }, "kt[1] = -1");
    cases += 9;

    // TMSD and the log-log fit.
    expect_input_error([] { an::tmsd(std::vector<double>{}, 0, 1); }, "number of record times");
    expect_input_error([] { an::tmsd(std::vector<double>{}, 3, 0); }, "number of particles");
    expect_input_error([] { an::tmsd(std::vector<double>(5), 1, 2); }, "positions has 5 numbers");
    expect_input_error([&] {
        std::vector<double> p(12, 0.0);
        p[10] = nan;
        an::tmsd(p, 2, 2);
    }, "positions[1, 1, 1] = nan");
    const std::vector<double> t{0, 1, 2, 3}, y{0, 1, 4, 9};
    expect_input_error([&] { an::loglog_slope(t, {1, 2}, 0, 10); }, "y has 2 entries");
    expect_input_error([&] { an::loglog_slope(t, y, 2.5, 10); }, "holds 1 time(s)");
    expect_input_error([&] { an::loglog_slope(t, y, 3, 1); }, "t_min = 3");
    expect_input_error([&] { an::loglog_slope(t, y, nan, 1); }, "t_min = nan");
    expect_input_error([&] { an::loglog_slope(t, {1, 0, 4, 9}, 0, 10); }, "y[1] = 0");
    expect_input_error([&] { an::loglog_slope({0, 1, nan, 3}, y, 0, 10); }, "t[2] = nan");
    expect_input_error([&] { an::loglog_slope({1, 1, 1}, {1, 2, 3}, 0, 10); }, "single time");
    cases += 11;
    std::printf("  %d bad inputs, each rejected with a message naming the argument\n", cases);
}

}  // namespace
