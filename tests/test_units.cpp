// Tests for the SI <-> lattice unit converter.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "lbm/errors.hpp"
#include "lbm/units.hpp"

namespace {

double rel_err(double measured, double expected) {
    return std::fabs(measured - expected) / std::fabs(expected);
}

bool contains(const std::string& s, const std::string& part) {
    return s.find(part) != std::string::npos;
}

// The paper's case: water-like fluid on a 0.3 mm lattice with a DEM-sized time step.
const double kDx = 3e-4;
const double kNu = 1.01e-6;
const double kRho = 1000.0;
const double kDt = 4.45e-7;

struct Conversion {
    const char* name;
    std::function<double(const lbm::UnitConverter&, double)> to_lattice;
    std::function<double(const lbm::UnitConverter&, double)> to_si;
    // The SI value of one lattice unit, computed by hand from dx, dt and rho.
    std::function<double(double dx, double dt, double rho)> scale;
};

std::vector<Conversion> conversions() {
    using U = lbm::UnitConverter;
    return {
        {"length", &U::length_to_lattice, &U::length_to_si,
         [](double dx, double, double) { return dx; }},
        {"time", &U::time_to_lattice, &U::time_to_si, [](double, double dt, double) { return dt; }},
        {"velocity", &U::velocity_to_lattice, &U::velocity_to_si,
         [](double dx, double dt, double) { return dx / dt; }},
        {"acceleration", &U::acceleration_to_lattice, &U::acceleration_to_si,
         [](double dx, double dt, double) { return dx / (dt * dt); }},
        {"force", &U::force_to_lattice, &U::force_to_si,
         [](double dx, double dt, double rho) { return rho * std::pow(dx, 4) / (dt * dt); }},
        {"torque", &U::torque_to_lattice, &U::torque_to_si,
         [](double dx, double dt, double rho) { return rho * std::pow(dx, 5) / (dt * dt); }},
        {"pressure", &U::pressure_to_lattice, &U::pressure_to_si,
         [](double dx, double dt, double rho) { return rho * dx * dx / (dt * dt); }},
        {"force_density", &U::force_density_to_lattice, &U::force_density_to_si,
         [](double dx, double dt, double rho) { return rho * dx / (dt * dt); }},
        {"density", &U::density_to_lattice, &U::density_to_si,
         [](double, double, double rho) { return rho; }},
        {"viscosity", &U::viscosity_to_lattice, &U::viscosity_to_si,
         [](double dx, double dt, double) { return dx * dx / dt; }},
        {"mass", &U::mass_to_lattice, &U::mass_to_si,
         [](double dx, double, double rho) { return rho * dx * dx * dx; }},
    };
}

}  // namespace

TEST(Units, RoundTripsAndScales) {
    const auto u = lbm::UnitConverter::from_dt(kDx, kNu, kRho, kDt);
    const std::vector<double> samples{1.0, -2.5, 3.7e-9, 4.2e7, 0.123456789};
    for (const Conversion& c : conversions()) {
        double worst_trip = 0.0;
        for (const double v : samples) {
            worst_trip = std::max(worst_trip, rel_err(c.to_si(u, c.to_lattice(u, v)), v));
            worst_trip = std::max(worst_trip, rel_err(c.to_lattice(u, c.to_si(u, v)), v));
        }
        const double scale_err = rel_err(c.to_si(u, 1.0), c.scale(kDx, kDt, kRho));
        std::printf("%-14s round-trip rel error %.3e (tolerance 1e-14), scale rel error %.3e "
                    "(tolerance 1e-14)\n",
                    c.name, worst_trip, scale_err);
        EXPECT_LE(worst_trip, 1e-14) << c.name;
        EXPECT_LE(scale_err, 1e-14) << c.name;
    }
    // Zero maps to zero in every conversion.
    for (const Conversion& c : conversions()) {
        EXPECT_EQ(c.to_lattice(u, 0.0), 0.0) << c.name;
        EXPECT_EQ(c.to_si(u, 0.0), 0.0) << c.name;
    }
}

TEST(Units, LatticeViscosityMatchesTau) {
    const auto u = lbm::UnitConverter::from_dt(kDx, kNu, kRho, kDt);
    const double err = rel_err(u.viscosity_to_lattice(kNu), u.nu_lattice());
    std::printf("viscosity_to_lattice(nu) vs nu_lattice() rel error %.3e (tolerance 1e-14)\n", err);
    EXPECT_LE(err, 1e-14);
    EXPECT_NEAR(u.density_to_lattice(kRho), 1.0, 1e-15);
}

TEST(Units, PaperCaseTauFromDt) {
    const auto u = lbm::UnitConverter::from_dt(kDx, kNu, kRho, kDt);
    const double hand = 3.0 * kNu * kDt / (kDx * kDx);  // tau - 1/2 by hand.
    const double err = rel_err(u.tau_excess(), hand);
    std::printf("paper case: tau - 1/2 = %.6e (hand %.6e, approx 1.498e-5), rel error %.3e "
                "(tolerance 1e-14)\n",
                u.tau_excess(), hand, err);
    EXPECT_LE(err, 1e-14);
    EXPECT_NEAR(u.tau_excess(), 1.498e-5, 0.001e-5);
    EXPECT_NEAR(u.tau() - 0.5, hand, 1e-15);
    const double nu_err = rel_err(u.nu_lattice(), hand / 3.0);
    std::printf("paper case: nu_lattice = %.6e, rel error %.3e (tolerance 1e-14)\n",
                u.nu_lattice(), nu_err);
    EXPECT_LE(nu_err, 1e-14);
    EXPECT_EQ(u.dx(), kDx);
    EXPECT_EQ(u.dt(), kDt);
    EXPECT_EQ(u.nu(), kNu);
    EXPECT_EQ(u.rho(), kRho);

    const auto bgk = u.stability_warnings(lbm::Collision::BGK);
    ASSERT_FALSE(bgk.empty());
    std::printf("BGK warning: %s\n", bgk.front().c_str());
    EXPECT_TRUE(contains(bgk.front(), "tau"));
    EXPECT_TRUE(contains(bgk.front(), "trt"));
    EXPECT_TRUE(contains(bgk.front(), "0.51"));
    // The dt that reaches tau = 0.51 must appear in the message.
    char dt_ok[64];
    std::snprintf(dt_ok, sizeof dt_ok, "%.6g", 0.01 * kDx * kDx / (3.0 * kNu));
    EXPECT_TRUE(contains(bgk.front(), dt_ok)) << dt_ok;

    // TRT is still warned at tau - 1/2 = 1.5e-5 < 1e-3.
    const auto trt = u.stability_warnings(lbm::Collision::TRT);
    ASSERT_FALSE(trt.empty());
    std::printf("TRT warning: %s\n", trt.front().c_str());
    EXPECT_TRUE(contains(trt.front(), "magic"));

    std::printf("describe: %s\n", u.describe().c_str());
    EXPECT_TRUE(contains(u.describe(), "tau - 1/2"));
}

TEST(Units, FromTauMatchesFromDt) {
    const auto a = lbm::UnitConverter::from_tau(kDx, kNu, kRho, 0.8);
    const double dt_hand = 0.3 * kDx * kDx / (3.0 * kNu);
    const double err = rel_err(a.dt(), dt_hand);
    std::printf("from_tau(0.8): dt = %.6e s (hand %.6e), rel error %.3e (tolerance 1e-14)\n",
                a.dt(), dt_hand, err);
    EXPECT_LE(err, 1e-14);
    const auto b = lbm::UnitConverter::from_dt(kDx, kNu, kRho, a.dt());
    const double tau_err = rel_err(b.tau(), 0.8);
    std::printf("from_dt(dt(tau=0.8)): tau rel error %.3e (tolerance 1e-14)\n", tau_err);
    EXPECT_LE(tau_err, 1e-14);
    EXPECT_TRUE(a.stability_warnings(lbm::Collision::BGK).empty());
    EXPECT_TRUE(a.stability_warnings(lbm::Collision::TRT).empty());
}

TEST(Units, StabilityThresholds) {
    // BGK: warned below tau - 1/2 = 0.01, TRT only below 1e-3.
    const auto mid = lbm::UnitConverter::from_tau(kDx, kNu, kRho, 0.505);
    EXPECT_FALSE(mid.stability_warnings(lbm::Collision::BGK).empty());
    EXPECT_TRUE(mid.stability_warnings(lbm::Collision::TRT).empty());
    const auto ok = lbm::UnitConverter::from_tau(kDx, kNu, kRho, 0.52);
    EXPECT_TRUE(ok.stability_warnings(lbm::Collision::BGK).empty());
    const auto low = lbm::UnitConverter::from_tau(kDx, kNu, kRho, 0.5005);
    EXPECT_FALSE(low.stability_warnings(lbm::Collision::TRT).empty());
}

TEST(Units, BadInputThrowsNamingParameter) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();
    const std::vector<double> bad{0.0, -1e-3, nan, inf, -inf};
    int checked = 0;
    auto expect_config_error = [&](const std::function<void()>& make, const std::string& name,
                                   double v) {
        try {
            make();
            ADD_FAILURE() << name << " = " << v << " was accepted";
        } catch (const lbm::ConfigError& e) {
            EXPECT_TRUE(contains(e.what(), name)) << e.what();
            EXPECT_TRUE(contains(e.what(), "not allowed")) << e.what();
            ++checked;
        }
    };
    for (const double v : bad) {
        expect_config_error([&] { lbm::UnitConverter::from_dt(v, kNu, kRho, kDt); }, "dx", v);
        expect_config_error([&] { lbm::UnitConverter::from_dt(kDx, v, kRho, kDt); }, "nu", v);
        expect_config_error([&] { lbm::UnitConverter::from_dt(kDx, kNu, v, kDt); }, "rho", v);
        expect_config_error([&] { lbm::UnitConverter::from_dt(kDx, kNu, kRho, v); }, "dt", v);
        expect_config_error([&] { lbm::UnitConverter::from_tau(v, kNu, kRho, 0.8); }, "dx", v);
        expect_config_error([&] { lbm::UnitConverter::from_tau(kDx, v, kRho, 0.8); }, "nu", v);
        expect_config_error([&] { lbm::UnitConverter::from_tau(kDx, kNu, v, 0.8); }, "rho", v);
        expect_config_error([&] { lbm::UnitConverter::from_tau(kDx, kNu, kRho, v); }, "tau", v);
    }
    for (const double v : {0.5, 0.3}) {
        expect_config_error([&] { lbm::UnitConverter::from_tau(kDx, kNu, kRho, v); }, "tau", v);
    }
    std::printf("%d bad inputs raised ConfigError naming the parameter (expected 42)\n", checked);
    EXPECT_EQ(checked, 42);

    // The tau message explains why and what would be stable.
    try {
        lbm::UnitConverter::from_tau(kDx, kNu, kRho, 0.5);
        ADD_FAILURE() << "tau = 0.5 was accepted";
    } catch (const lbm::ConfigError& e) {
        std::printf("tau = 0.5 message: %s\n", e.what());
        EXPECT_TRUE(contains(e.what(), "unstable"));
        EXPECT_TRUE(contains(e.what(), "tau >= 0.51"));
    }
    try {
        lbm::UnitConverter::from_dt(-0.001, kNu, kRho, kDt);
        ADD_FAILURE() << "dx = -0.001 was accepted";
    } catch (const lbm::ConfigError& e) {
        std::printf("dx = -0.001 message: %s\n", e.what());
        EXPECT_TRUE(contains(e.what(), "dx = -0.001 m"));
        EXPECT_TRUE(contains(e.what(), "> 0"));
    }
}

TEST(Units, MachOfKnownVelocity) {
    const auto u = lbm::UnitConverter::from_dt(kDx, kNu, kRho, kDt);
    const double v = 0.05;  // m/s.
    const double hand = v * kDt / kDx / std::sqrt(1.0 / 3.0);
    const double err = rel_err(u.mach(v), hand);
    std::printf("mach(0.05 m/s) = %.6e (hand %.6e), rel error %.3e (tolerance 1e-14)\n", u.mach(v),
                hand, err);
    EXPECT_LE(err, 1e-14);
    EXPECT_EQ(u.mach(-v), u.mach(v));
}

TEST(Units, VelocityWarningThresholds) {
    // With dt = dx the lattice velocity equals the SI velocity in m/s.
    const auto u = lbm::UnitConverter::from_dt(1e-3, 1e-4, 1000.0, 1e-3);
    const double cs = std::sqrt(1.0 / 3.0);
    EXPECT_TRUE(u.velocity_warnings(0.0).empty());
    EXPECT_TRUE(u.velocity_warnings(0.09 * cs).empty());
    EXPECT_TRUE(u.velocity_warnings(0.0999 * cs).empty());

    const auto mild = u.velocity_warnings(0.2 * cs);
    ASSERT_EQ(mild.size(), 1u);
    std::printf("Mach 0.2 warning: %s\n", mild.front().c_str());
    EXPECT_TRUE(contains(mild.front(), "m/s"));
    EXPECT_TRUE(contains(mild.front(), "Ma^2"));
    EXPECT_FALSE(contains(mild.front(), "not valid"));
    char dt_ok[64];
    std::snprintf(dt_ok, sizeof dt_ok, "%.6g", 1e-3 * 0.1 / 0.2);
    EXPECT_TRUE(contains(mild.front(), dt_ok)) << dt_ok;

    const auto strong = u.velocity_warnings(-0.5 * cs);
    ASSERT_EQ(strong.size(), 1u);
    std::printf("Mach 0.5 warning: %s\n", strong.front().c_str());
    EXPECT_TRUE(contains(strong.front(), "not valid"));
    EXPECT_TRUE(contains(strong.front(), "reduce dt or increase dx"));
}
