// Validation cases of the fluid core against analytic references (see ../shared/VALIDATION.md
// in the project history and doc/validation.md). Each case runs in a quick mode (seconds, for
// ctest) or a full mode (make validate) and returns the measured value next to its reference
// and tolerance.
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

// Pressure-driven plane channel (anti-bounce-back pressure faces, bounce-back walls) with 32
// cells across: mass flow rate against H^3 dp / (12 nu L); also inflow = outflow.
CaseResult pressure_channel(bool full, Collision collision);

// Taylor-Green vortex decay in a periodic 64^2 box: viscosity from the kinetic energy decay
// against (tau - 1/2)/3.
CaseResult taylor_green(bool full, Collision collision, Precision p);

// Closed box (walls on all faces), 10^4 steps: relative change of total mass.
CaseResult closed_box_mass(bool full);

// All cases of the given mode; `progress` (if set) is called after each case.
std::vector<CaseResult> all_cases(bool full, void (*progress)(const CaseResult&) = nullptr);

}  // namespace lbm::validation
