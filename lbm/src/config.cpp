// Validation of a lattice configuration: every parameter checked with a message that names
// it, its value and the allowed range.
#include <cmath>
#include <string>
#include <utility>

#include "lbm/config.hpp"
#include "lbm/errors.hpp"
#include "lbm/format.hpp"

namespace lbm {

namespace {

void check_finite_positive(const char* name, double v, const char* what) {
    if (!std::isfinite(v) || v <= 0.0)
        throw ConfigError(std::string(name) + " = " + fmt(v) + " is not allowed: " + what +
                          " must be a finite number > 0");
}

}  // namespace

void validate(const LatticeConfig& c) {
    for (int k = 0; k < 3; ++k)
        if (c.shape[k] < 1)
            throw ConfigError(std::string("shape[") + std::to_string(k) + "] (" + axis_name(k) +
                              ") = " + std::to_string(c.shape[k]) +
                              " is not allowed: each dimension must be >= 1 cell");
    const double cells = double(c.shape[0]) * c.shape[1] * c.shape[2];
    if (cells > 4e9)
        throw ConfigError("shape has " + fmt(cells) + " cells; at most 4e9 are supported");
    if (!std::isfinite(c.tau) || c.tau <= 0.5)
        throw ConfigError("tau = " + fmt(c.tau) +
                          " is not allowed: the relaxation time must be > 1/2 (lattice viscosity "
                          "(tau - 1/2)/3 must be positive); tau >= 0.51 is comfortably stable");
    if (c.collision == Collision::TRT)
        check_finite_positive("magic", c.magic, "the TRT magic parameter (default 3/16)");
    if (!(c.smagorinsky >= 0.0 && c.smagorinsky <= 0.5))
        throw ConfigError("smagorinsky = " + fmt(c.smagorinsky) +
                          " is not allowed: the Smagorinsky constant must lie in [0, 0.5] (0: no subgrid model; "
                          "0.1-0.2 is usual)");
    if (c.sweep.streaming_stores < -1 || c.sweep.streaming_stores > 1)
        throw ConfigError("streaming_stores = " + std::to_string(c.sweep.streaming_stores) +
                          " is not allowed: use -1 (automatic), 0 (never) or 1 (always)");
    int pressure_axes = 0;
    for (int k = 0; k < 3; ++k) {
        const auto b = static_cast<int>(c.boundary[k]);
        if (b < 0 || b > 2)
            throw ConfigError(std::string("boundary[") + axis_name(k) + "] = " + std::to_string(b) +
                              " is not allowed: use periodic, wall or pressure");
        if (c.boundary[k] == Boundary::Pressure) ++pressure_axes;
    }
    if (pressure_axes > 1)
        throw ConfigError("boundary: " + std::to_string(pressure_axes) +
                          " axes have pressure faces; only one flow axis may carry them");
    if (!(c.overlap_weight_cap > 0.0 && c.overlap_weight_cap <= 1.0))
        throw ConfigError("overlap_weight_cap = " + fmt(c.overlap_weight_cap) +
                          " is not allowed: the largest weight B in cells where spheres overlap, in (0, 1] (1: no cap)");
    if (!std::isfinite(c.rho_min) || !std::isfinite(c.rho_max) || c.rho_min < 0.0 ||
        !(c.rho_min < 1.0) || !(c.rho_max > 1.0))
        throw ConfigError("rho_min = " + fmt(c.rho_min) + ", rho_max = " + fmt(c.rho_max) +
                          " are not allowed: they must be finite with 0 <= rho_min < 1 < rho_max");
    for (const auto& [name, v] : {std::pair<const char*, double>{"rho_low", c.rho_low},
                                  std::pair<const char*, double>{"rho_high", c.rho_high}})
        if (!std::isfinite(v) || v <= c.rho_min || v >= c.rho_max)
            throw ConfigError(std::string(name) + " = " + fmt(v) +
                              " is not allowed: the boundary density must lie in (rho_min, "
                              "rho_max) = (" + fmt(c.rho_min) + ", " + fmt(c.rho_max) +
                              "); a pressure drop dp (lattice) needs rho_low - rho_high = 3 dp");
    for (int k = 0; k < 3; ++k)
        if (!std::isfinite(c.body_force[k]) || std::abs(c.body_force[k]) > 0.1)
            throw ConfigError(std::string("body_force[") + axis_name(k) + "] = " +
                              fmt(c.body_force[k]) +
                              " is not allowed: the force per volume (lattice units) must be "
                              "finite with |F| <= 0.1 (larger forcing breaks low-Mach flow)");
}


}  // namespace lbm
