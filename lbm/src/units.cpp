// Implementation of the SI <-> lattice unit converter (see units.hpp for the conventions).
#include "lbm/units.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "lbm/errors.hpp"

namespace lbm {

namespace {

// Lattice speed of sound, cs = sqrt(1/3).
const double kCs = std::sqrt(1.0 / 3.0);

// Formats a number with enough digits to be recognisable in a message.
std::string fmt(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

// Throws ConfigError unless v is finite and strictly positive.
void require_positive(const char* name, double v, const char* unit, const char* meaning) {
    if (!std::isfinite(v) || !(v > 0.0)) {
        std::string msg = std::string(name) + " = " + fmt(v);
        if (unit[0] != '\0') msg += std::string(" ") + unit;
        msg += std::string(" is not allowed: ") + meaning + " must be a finite number > 0";
        throw ConfigError(msg);
    }
}

}  // namespace

UnitConverter::UnitConverter(double dx, double nu, double rho, double dt, double excess)
    : dx_(dx), nu_(nu), rho_(rho), dt_(dt), excess_(excess) {}

double UnitConverter::dt_for_tau(double tau) const { return (tau - 0.5) * dx_ * dx_ / (3.0 * nu_); }

namespace {

// The time step that gives tau = 0.51 for this dx and nu, for error messages.
double comfortable_dt(double dx, double nu) {
    return (UnitConverter::comfortable_tau - 0.5) * dx * dx / (3.0 * nu);
}

// Why a relaxation time at or below 1/2 is refused, and what would be stable.
std::string tau_explanation(double dx, double nu) {
    return "tau - 1/2 = 3 nu_lat (nu_lat = nu dt / dx^2) must be a finite number > 0; a relaxation "
           "time at or below 1/2 means zero or negative viscosity, which is unconditionally "
           "unstable. Use tau >= 0.51, which for dx = " +
           fmt(dx) + " m and nu = " + fmt(nu) + " m^2/s means dt >= " + fmt(comfortable_dt(dx, nu)) +
           " s";
}

}  // namespace

UnitConverter UnitConverter::from_dt(double dx, double nu, double rho, double dt) {
    require_positive("dx", dx, "m", "the lattice spacing");
    require_positive("nu", nu, "m^2/s", "the kinematic viscosity");
    require_positive("rho", rho, "kg/m^3", "the fluid density");
    require_positive("dt", dt, "s", "the time step");
    const double excess = 3.0 * nu * dt / (dx * dx);
    // With finite positive inputs this only fails when 3 nu dt / dx^2 underflows to zero or
    // overflows to infinity.
    if (!std::isfinite(excess) || !(excess > 0.0)) {
        throw ConfigError("tau = " + fmt(0.5 + excess) + " (from dx = " + fmt(dx) + " m, nu = " +
                          fmt(nu) + " m^2/s, dt = " + fmt(dt) + " s) is not allowed: " +
                          tau_explanation(dx, nu));
    }
    return UnitConverter(dx, nu, rho, dt, excess);
}

UnitConverter UnitConverter::from_tau(double dx, double nu, double rho, double tau) {
    require_positive("dx", dx, "m", "the lattice spacing");
    require_positive("nu", nu, "m^2/s", "the kinematic viscosity");
    require_positive("rho", rho, "kg/m^3", "the fluid density");
    if (!std::isfinite(tau) || !(tau > 0.5)) {
        throw ConfigError("tau = " + fmt(tau) + " is not allowed: " + tau_explanation(dx, nu));
    }
    const double excess = tau - 0.5;
    const double dt = excess * dx * dx / (3.0 * nu);
    if (!std::isfinite(dt) || !(dt > 0.0)) {
        throw ConfigError("dt = " + fmt(dt) + " s (from tau = " + fmt(tau) + ", dx = " + fmt(dx) +
                          " m, nu = " + fmt(nu) +
                          " m^2/s) is not allowed: the time step must be a finite number > 0");
    }
    return UnitConverter(dx, nu, rho, dt, excess);
}

double UnitConverter::length_to_lattice(double x) const { return x / dx_; }
double UnitConverter::length_to_si(double x_lat) const { return x_lat * dx_; }

double UnitConverter::time_to_lattice(double t) const { return t / dt_; }
double UnitConverter::time_to_si(double t_lat) const { return t_lat * dt_; }

double UnitConverter::velocity_to_lattice(double u) const { return u * dt_ / dx_; }
double UnitConverter::velocity_to_si(double u_lat) const { return u_lat * dx_ / dt_; }

double UnitConverter::acceleration_to_lattice(double a) const { return a * dt_ * dt_ / dx_; }
double UnitConverter::acceleration_to_si(double a_lat) const { return a_lat * dx_ / (dt_ * dt_); }

// Force scale: rho dx^4 / dt^2 (mass scale rho dx^3 times acceleration scale dx / dt^2).
double UnitConverter::force_to_lattice(double f) const {
    return f * dt_ * dt_ / (rho_ * dx_ * dx_ * dx_ * dx_);
}
double UnitConverter::force_to_si(double f_lat) const {
    return f_lat * rho_ * dx_ * dx_ * dx_ * dx_ / (dt_ * dt_);
}

// Torque scale: force scale times dx.
double UnitConverter::torque_to_lattice(double t) const {
    return t * dt_ * dt_ / (rho_ * dx_ * dx_ * dx_ * dx_ * dx_);
}
double UnitConverter::torque_to_si(double t_lat) const {
    return t_lat * rho_ * dx_ * dx_ * dx_ * dx_ * dx_ / (dt_ * dt_);
}

// Pressure scale: rho dx^2 / dt^2.
double UnitConverter::pressure_to_lattice(double p) const { return p * dt_ * dt_ / (rho_ * dx_ * dx_); }
double UnitConverter::pressure_to_si(double p_lat) const { return p_lat * rho_ * dx_ * dx_ / (dt_ * dt_); }

// Force density scale: rho dx / dt^2.
double UnitConverter::force_density_to_lattice(double f) const { return f * dt_ * dt_ / (rho_ * dx_); }
double UnitConverter::force_density_to_si(double f_lat) const { return f_lat * rho_ * dx_ / (dt_ * dt_); }

double UnitConverter::density_to_lattice(double r) const { return r / rho_; }
double UnitConverter::density_to_si(double r_lat) const { return r_lat * rho_; }

double UnitConverter::viscosity_to_lattice(double v) const { return v * dt_ / (dx_ * dx_); }
double UnitConverter::viscosity_to_si(double v_lat) const { return v_lat * dx_ * dx_ / dt_; }

double UnitConverter::mass_to_lattice(double m) const { return m / (rho_ * dx_ * dx_ * dx_); }
double UnitConverter::mass_to_si(double m_lat) const { return m_lat * rho_ * dx_ * dx_ * dx_; }

double UnitConverter::mach(double u_si) const { return std::fabs(velocity_to_lattice(u_si)) / kCs; }

std::vector<std::string> UnitConverter::stability_warnings(Collision c) const {
    std::vector<std::string> out;
    const double excess = excess_;
    const double dt_ok = dt_for_tau(comfortable_tau);
    const std::string factor = fmt(dt_ok / dt_);
    const std::string alternatives =
        "use a larger dt: dt = " + fmt(dt_ok) + " s (for dx = " + fmt(dx_) + " m, nu = " +
        fmt(nu_) + " m^2/s) reaches tau = 0.51, the smallest value this project calls "
        "comfortably stable for BGK. The consequence is a lattice step " + factor +
        " times longer than now, i.e. more DEM sub-steps per lattice step (and a lattice Mach "
        "number larger by the same factor)";
    if (c == Collision::BGK) {
        if (excess < 0.01) {
            out.push_back("tau = " + fmt(tau()) + " (tau - 1/2 = " + fmt(excess) +
                          "): BGK is known to become unstable as tau approaches 1/2 unless the "
                          "velocity is very small. Switch to TRT (collision 'trt') or " + alternatives);
        }
    } else {
        if (excess < 1e-3) {
            out.push_back("tau = " + fmt(tau()) + " (tau - 1/2 = " + fmt(excess) +
                          "): TRT stays stable this close to 1/2 at low Mach number, but the "
                          "accuracy of the wall location then depends on the magic parameter, "
                          "and shear the lattice does not resolve can grow until it stops (the "
                          "lattice's Smagorinsky subgrid model, smagorinsky = 0.17, damps it). "
                          "Keep TRT (collision 'trt') with a suitable magic parameter or " +
                          alternatives);
        }
    }
    return out;
}

std::vector<std::string> UnitConverter::velocity_warnings(double u_si) const {
    std::vector<std::string> out;
    const double ma = mach(u_si);
    if (!(ma > 0.1)) return out;
    // Mach scales linearly with dt, so the dt that brings Mach to 0.1 is dt * 0.1 / Ma.
    const double dt_ok = dt_ * 0.1 / ma;
    const std::string numbers = "velocity " + fmt(u_si) + " m/s = " + fmt(velocity_to_lattice(u_si)) +
                                " lattice units, Mach number " + fmt(ma);
    const std::string remedy = "dt = " + fmt(dt_ok) + " s (now " + fmt(dt_) +
                               " s) would bring the Mach number to 0.1";
    if (ma > 0.3) {
        out.push_back(numbers +
                      " > 0.3: lattice Boltzmann is not valid at this Mach number; reduce dt or "
                      "increase dx. " + remedy);
    } else {
        out.push_back(numbers +
                      " > 0.1: the compressibility error grows like Ma^2; consider reducing dt. " +
                      remedy);
    }
    return out;
}

std::string UnitConverter::describe() const {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "dx = %.6g m, dt = %.6g s, nu = %.6g m^2/s, rho = %.6g kg/m^3, tau = %.10g, "
                  "tau - 1/2 = %.6g",
                  dx_, dt_, nu_, rho_, tau(), excess_);
    return buf;
}

}  // namespace lbm
