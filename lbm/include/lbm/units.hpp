// Conversion between SI units and lattice units for the D3Q19 lattice Boltzmann core.
//
// The lattice unit system is fixed by three SI scales: the lattice spacing dx (m), the time step
// dt (s) and the fluid density rho (kg/m^3). In lattice units dx = dt = 1 and the reference
// density is 1. The BGK/TRT relaxation time follows from the kinematic viscosity nu (m^2/s):
//
//     nu_lat = nu dt / dx^2,    tau = 1/2 + 3 nu_lat,
//
// so that nu_lat = cs^2 (tau - 1/2) with cs^2 = 1/3.
#pragma once

#include <string>
#include <vector>

namespace lbm {

// Collision operator used by the lattice; it only matters here for the stability advice.
enum class Collision { BGK, TRT };

class UnitConverter {
public:
    // Builds the converter from the SI time step. Every argument must be finite and > 0, and the
    // resulting relaxation time must exceed 1/2; otherwise ConfigError is thrown.
    static UnitConverter from_dt(double dx, double nu, double rho, double dt);

    // Builds the converter from the relaxation time; the time step is dt = (tau - 1/2) dx^2 / (3 nu).
    // Every argument must be finite and > 0 and tau must exceed 1/2; otherwise ConfigError is thrown.
    static UnitConverter from_tau(double dx, double nu, double rho, double tau);

    // SI scales (m, s, m^2/s, kg/m^3) and the derived lattice quantities.
    double dx() const { return dx_; }
    double dt() const { return dt_; }
    double nu() const { return nu_; }
    double rho() const { return rho_; }
    double tau() const { return 0.5 + excess_; }
    double nu_lattice() const { return excess_ / 3.0; }
    // tau - 1/2, kept separately because it can be far smaller than tau (e.g. 1.5e-5) and
    // would lose digits if recomputed as tau - 0.5.
    double tau_excess() const { return excess_; }

    // Length in m.
    double length_to_lattice(double x) const;
    double length_to_si(double x_lat) const;
    // Time in s.
    double time_to_lattice(double t) const;
    double time_to_si(double t_lat) const;
    // Velocity in m/s.
    double velocity_to_lattice(double u) const;
    double velocity_to_si(double u_lat) const;
    // Acceleration in m/s^2.
    double acceleration_to_lattice(double a) const;
    double acceleration_to_si(double a_lat) const;
    // Force in N.
    double force_to_lattice(double f) const;
    double force_to_si(double f_lat) const;
    // Torque in N m.
    double torque_to_lattice(double t) const;
    double torque_to_si(double t_lat) const;
    // Pressure difference in Pa; in lattice units p = cs^2 rho_lat, so only differences are
    // meaningful (the reference pressure is not represented).
    double pressure_to_lattice(double p) const;
    double pressure_to_si(double p_lat) const;
    // Force density (body force per volume) in N/m^3.
    double force_density_to_lattice(double f) const;
    double force_density_to_si(double f_lat) const;
    // Density in kg/m^3; the fluid density maps to 1.
    double density_to_lattice(double r) const;
    double density_to_si(double r_lat) const;
    // Kinematic viscosity in m^2/s.
    double viscosity_to_lattice(double v) const;
    double viscosity_to_si(double v_lat) const;
    // Mass in kg.
    double mass_to_lattice(double m) const;
    double mass_to_si(double m_lat) const;

    // Lattice Mach number |u_lat| / cs of an SI velocity, with cs = sqrt(1/3).
    double mach(double u_si) const;

    // Advice about the relaxation time for the given collision operator; empty when fine.
    std::vector<std::string> stability_warnings(Collision c) const;

    // Advice about a characteristic SI velocity (m/s): compressibility above Mach 0.1 and
    // invalidity above Mach 0.3; empty when fine.
    std::vector<std::string> velocity_warnings(double u_si) const;

    // One line with dx, dt, nu, rho, tau and tau - 1/2.
    std::string describe() const;

    // The smallest relaxation time this project calls comfortably stable for BGK.
    static constexpr double comfortable_tau = 0.51;

private:
    UnitConverter(double dx, double nu, double rho, double dt, double excess);

    // The time step that gives the relaxation time tau for this dx and nu.
    double dt_for_tau(double tau) const;

    double dx_;
    double nu_;
    double rho_;
    double dt_;
    double excess_;  // tau - 1/2 = 3 nu_lat.
};

}  // namespace lbm
