// Validation cases of the fluid core against analytic references (doc/validation.md). Each case
// runs in a quick mode (seconds, for ctest) or a full mode (make validate) and returns the
// measured value next to its reference and tolerance.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "lbm/lattice.hpp"

namespace lbm::validation {

struct CaseResult {
    std::string name;        // case identifier, also the JSON file name
    std::string quantity;    // what is compared
    double measured = 0.0;
    double reference = 0.0;
    double rel_error = 0.0;  // the compared error (relative unless the quantity says otherwise)
    double tolerance = 0.0;
    std::string resolution;  // lattice size / cells across
    double wall_s = 0.0;
    std::vector<std::pair<std::string, double>> details;  // per-resolution figures etc.

    bool passed() const { return rel_error <= tolerance; }
    std::string json() const;
    std::string line() const;  // one human-readable line: measured, reference, error, tolerance
};

// Force-driven plane Poiseuille flow with BGK at H = 8, 16, 32 (full: up to 64): observed order
// of convergence of the L2 error against 2.
CaseResult poiseuille_bgk_convergence(bool full, Precision p = Precision::Double);

// Force-driven plane Poiseuille flow with TRT, magic 3/16, at two relaxation times: max error
// relative to the centre velocity against the exact parabola (tolerance 1e-10).
std::vector<CaseResult> poiseuille_trt_exact(bool full);

// Pressure-driven plane channel (pressure faces by non-equilibrium extrapolation, bounce-back
// walls) with 32 cells across: mass flow rate against H^3 dp / (12 nu L); also inflow = outflow.
CaseResult pressure_channel(bool full, Collision collision);

// Taylor-Green vortex decay in a periodic 64^2 box: viscosity from the kinetic energy decay
// against (tau - 1/2)/3.
CaseResult taylor_green(bool full, Collision collision, Precision p);

// Closed box (walls on all faces), 10^4 steps: relative change of total mass.
CaseResult closed_box_mass(bool full);

// All cases of the given mode; `progress` (if set) is called after each case.
std::vector<CaseResult> all_cases(bool full, void (*progress)(const CaseResult&) = nullptr);

}  // namespace lbm::validation

namespace lbm::validation {

// Reference K(chi) for a simple cubic array, chi = D / L = (6 c / pi)^(1/3) at solid fraction
// c: Sangani & Acrivos (1982) to chi = 0.7, Zick & Homsy (1982) to chi = 0.95, interpolated by
// a cubic in log K through the tabulated points.
double stokes_array_reference(double chi);

// One periodic simple cubic array: lattice L^3, one sphere of diameter D cells (any real D),
// its centre at the lattice's centre plus `shift` cells along each axis.
struct ArraySpec {
    int L = 16;
    double D = 8.0;
    Collision collision = Collision::TRT;
    double tau = 1.0;
    Weighting weighting = Weighting::NobleTorczynski;
    Precision precision = Precision::Double;
    SolidRadius radius = SolidRadius::Calibrated;
    double radius_offset = 0.0;  // cells added to the radius the lattice is given
    double shift = 0.0;
    double tolerance = 0.0;      // 0: the default for the radius model and D
    bool relax_covered = LatticeConfig{}.relax_covered_cells;  // LatticeConfig::relax_covered_cells
    bool skip_interior = false;  // LatticeConfig::skip_interior_cells
};

// Stokes drag on a simple cubic periodic array of spheres (partially saturated cells): the
// dimensionless drag K = F / (6 pi mu a U) against the reference, with F the force of the mean
// pressure gradient on the whole cell, f L^3 (f the body force per fluid volume), U the
// superficial velocity.
CaseResult stokes_array(const ArraySpec& spec);
// The same at chi = D / L with L = round(D / chi).
CaseResult stokes_array(double chi, int D, Collision collision, double tau = 1.0,
                        Weighting weighting = Weighting::NobleTorczynski,
                        Precision precision = Precision::Double);

// The drag at 4, 6 and 8 cells per diameter: simple cubic arrays at solid fractions 0.014 to
// 0.343, tau from 0.5001 to 1.5 (TRT), double and float, BGK, with the calibrated radius, and
// the geometric radius beside it (quick: solid fraction 0.065, tau = 1 only).
std::vector<CaseResult> low_resolution_drag(bool full, void (*progress)(const CaseResult&) = nullptr);

// Momentum balance of the same flow: total force on the spheres against the body force put
// into the fluid, f * sum over cells of (1 - eps) (tolerance 0.5%).
CaseResult momentum_balance(Collision collision);

// Torque on a sphere rotating in a periodic box, extrapolated in (a/L)^3 from two box sizes,
// against 8 pi mu a^3 omega.
CaseResult rotating_sphere(int D, bool full);

// A sphere moving at U through fluid at rest against fluid at -U past a fixed sphere: mean
// drag difference (tolerance 2%), and in details the force fluctuation of the moving sphere
// as it crosses cells (std / mean, tolerance 2% at 16 cells per diameter).
std::vector<CaseResult> galilean_invariance(int D);

// All sphere cases of the given mode.
std::vector<CaseResult> sphere_cases(bool full, void (*progress)(const CaseResult&) = nullptr);

}  // namespace lbm::validation
