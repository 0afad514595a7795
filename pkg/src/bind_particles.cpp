// yadelbm._core: spheres in a Lattice (partially saturated cells). Placing them, the forces and
// torques the fluid exerts on them, the coupled cells and the solid fraction.
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "bindings.hpp"
#include "lbm/format.hpp"

namespace yadelbm::binding {

namespace {

// Shape check of a per-sphere argument: exactly `expected`, where n (the number of spheres) comes
// from the rows of pos. With n = 0 an empty 1-D array (e.g. []) is accepted as well.
void require_per_sphere(const py::array& a, const std::string& param,
                        const std::vector<Index>& expected, const std::string& meaning) {
    const std::vector<Index> got = shape_of(a);
    if (got == expected || (expected[0] == 0 && got == std::vector<Index>{0})) return;
    throw ConfigError(param + " has shape " + tuple_str(got) + " and is not allowed: expected " +
                      tuple_str(expected) + ", " + meaning + " (n = " +
                      std::to_string(expected[0]) + " spheres, the rows of pos)");
}

// An (n, 3) array of finite numbers, copied row by row into 3n values (x, y, z per sphere).
std::vector<double> parse_rows3(const py::object& obj, const std::string& param, Index n,
                                const std::string& meaning) {
    const DArray a = as_double_array(obj, param, "an array of shape (n, 3)");
    require_per_sphere(a, param, {n, 3}, meaning);
    std::vector<double> v(static_cast<size_t>(3 * n));
    if (n == 0) return v;
    const auto r = a.unchecked<2>();
    for (Index i = 0; i < n; ++i)
        for (Index k = 0; k < 3; ++k) {
            const double x = r(i, k);
            if (!std::isfinite(x))
                throw ConfigError(param + index_str({i, k}) + " = " + lbm::fmt(x) +
                                  " is not allowed: every component must be finite");
            v[static_cast<size_t>(3 * i + k)] = x;
        }
    return v;
}

}  // namespace

lbm::ParticleSet parse_particles(const py::object& pos_obj, const py::object& radius_obj, const py::object& vel_obj,
                                 const py::object& omega_obj) {
    // The number of spheres n comes from pos; every other argument must match it. Shapes and
    // values are checked here, before the C++ call, so that a bad one leaves the lattice
    // untouched. The speed limit (less than one cell per step) is checked by the core, which
    // leaves the lattice without spheres when it refuses them.
    const DArray pos = as_double_array(pos_obj, "pos", "an array of shape (n, 3)");
    Index n = 0;
    if (pos.ndim() == 2 && pos.shape(1) == 3) {
        n = pos.shape(0);
    } else if (!(pos.ndim() == 1 && pos.shape(0) == 0)) {  // an empty list means no spheres
        throw ConfigError("pos has shape " + tuple_str(shape_of(pos)) +
                          " and is not allowed: expected (n, 3), one row (x, y, z) of lattice "
                          "coordinates per sphere");
    }
    lbm::ParticleSet p;
    p.pos = parse_rows3(pos, "pos", n, "one centre (x, y, z) per sphere");

    const DArray radius = as_double_array(radius_obj, "radius", "an array of shape (n,)");
    require_per_sphere(radius, "radius", {n}, "one radius per sphere");
    p.radius.resize(static_cast<size_t>(n));
    {
        const auto r = radius.unchecked<1>();
        for (Index i = 0; i < n; ++i) {
            const double v = r(i);
            if (!std::isfinite(v) || !(v > 0.0))
                throw ConfigError("radius" + index_str({i}) + " = " + lbm::fmt(v) +
                                  " is not allowed: a sphere radius (lattice units, cells) must "
                                  "be finite and > 0");
            p.radius[static_cast<size_t>(i)] = v;
        }
    }

    if (vel_obj.is_none())
        p.vel.assign(static_cast<size_t>(3 * n), 0.0);
    else
        p.vel = parse_rows3(vel_obj, "vel", n, "one velocity (x, y, z) per sphere");
    if (omega_obj.is_none())
        p.omega.assign(static_cast<size_t>(3 * n), 0.0);
    else
        p.omega = parse_rows3(omega_obj, "omega", n, "one angular velocity (x, y, z) per sphere");
    return p;
}

namespace {

void set_particles(Lattice& L, const py::object& pos_obj, const py::object& radius_obj,
                   const py::object& vel_obj, const py::object& omega_obj) {
    const lbm::ParticleSet p = parse_particles(pos_obj, radius_obj, vel_obj, omega_obj);
    auto lk = L.lock();
    py::gil_scoped_release release;
    L.impl().set_particles(p);  // its ConfigError (e.g. a speed >= 1) reaches Python as ConfigError
}

// A copy of 3 values per sphere as an (n, 3) float64 array.
py::array_t<double> per_particle(Lattice& L, bool torques) {
    std::vector<double> v;
    {
        auto lk = L.lock();
        v = torques ? L.impl().particle_torques() : L.impl().particle_forces();
    }
    return rows_of_three(std::move(v));
}

py::dict coupling_stats(Lattice& L) {
    lbm::CouplingStats s;
    {
        auto lk = L.lock();
        s = L.impl().coupling_stats();
    }
    py::dict out;
    out["particles"] = s.particles;
    out["coupled_cells"] = s.coupled_cells;
    out["covered_cells"] = s.covered_cells;
    out["interior_cells"] = s.interior_cells;
    out["overflow_cells"] = s.overflow_cells;
    out["max_share"] = s.max_share;
    out["solid_volume"] = s.solid_volume;
    out["update_seconds"] = s.update_seconds;
    py::dict parts;
    parts["spheres"] = s.times.spheres;
    parts["fill"] = s.times.fill;
    parts["flags"] = s.times.flags;
    parts["interior"] = s.times.interior;
    parts["rank"] = s.times.rank;
    parts["sums"] = s.times.sums;
    out["update_parts_seconds"] = parts;
    return out;
}

py::array_t<double> solid_fraction(Lattice& L) {
    std::vector<double> e;
    {
        auto lk = L.lock();
        py::gil_scoped_release release;
        e = L.impl().solid_fraction();
    }
    return owning_array(std::move(e), L.grid(), L.grid_strides(sizeof(double)));
}

}  // namespace

// A read-only property of the lattice's configuration, read under the lattice's lock.
template <class Get>
void config_property(py::class_<Lattice>& lattice, const char* name, Get get, const char* doc) {
    lattice.def_property_readonly(
        name,
        [get](Lattice& L) {
            auto lk = L.lock();
            return get(L.impl().config());
        },
        doc);
}

void bind_particles(py::class_<Lattice>& lattice) {
    lattice.def("set_particles", &set_particles, py::arg("pos"), py::arg("radius"),
                py::arg("vel") = py::none(), py::arg("omega") = py::none(),
                "Places n spheres in the lattice, replacing any placed before; every quantity is "
                "in lattice units. pos is an array of shape (n, 3) of centres in lattice "
                "coordinates (cell (i, j, k) is the cube [i, i+1) x [j, j+1) x [k, k+1), so its "
                "centre is at (i + 1/2, j + 1/2, k + 1/2)); radius has shape (n,) with radii in "
                "cells, each > 0; vel (default zeros) has shape (n, 3) with velocities in cells "
                "per time step, each of speed below 1; omega (default zeros) has shape (n, 3) "
                "with angular velocities in radians per time step. Spheres wrap around periodic "
                "axes. n = 0 (e.g. pos of shape (0, 3) and an empty radius) removes all spheres. "
                "Any dtype and memory layout are accepted. The forces and torques are reset to "
                "zero until the next step. A wrong shape, a non-finite value, a radius <= 0, a "
                "speed >= 1, a radius larger than half the lattice along a periodic axis (the "
                "sphere would overlap its own image) or spheres whose coupling tables, estimated "
                "from the radii, need more memory than the machine has available raise "
                "ConfigError naming the argument or the particle and leave the lattice "
                "unchanged. The GIL is released while the coupled cells are computed.");
    lattice.def(
        "particle_forces", [](Lattice& L) { return per_particle(L, false); },
        "Returns the hydrodynamic force that the fluid exerted ON each sphere during the last "
        "step (lattice units: mass * cells / step^2, i.e. momentum per step, with reference "
        "density 1), as a new float64 array of shape (n, 3) in the order of set_particles. The "
        "sign convention is the force on the particle: in a flow along +x a fixed sphere feels "
        "a positive x force (drag). It is zero before the first step after set_particles.");
    lattice.def(
        "particle_torques", [](Lattice& L) { return per_particle(L, true); },
        "Returns the hydrodynamic torque that the fluid exerted ON each sphere during the last "
        "step, about the sphere centre (lattice units: force * cells), as a new float64 array "
        "of shape (n, 3) in the order of set_particles. The sign convention is the torque on "
        "the particle: a sphere spinning with omega_z > 0 in fluid at rest feels a negative z "
        "torque. It is zero before the first step after set_particles.");
    lattice.def("coupling_stats", &coupling_stats,
                "Returns a dict describing the cells coupled to the spheres by the last "
                "set_particles: 'particles' (number of spheres), 'coupled_cells' (cells with "
                "solid fraction > 0, updated with the solid term), 'covered_cells' (of which "
                "fully covered), 'interior_cells' (fully covered cells whose neighbours are all "
                "fully covered, skipped when skip_interior is True), 'overflow_cells' (cells "
                "covered by more spheres than the core keeps, 4; the smallest shares are "
                "dropped), 'max_share' (most spheres seen in one cell), 'solid_volume' (sum of "
                "the solid fractions, in cells, i.e. lattice units of volume) and "
                "'update_seconds' (wall time of that update, in seconds), with its parts in "
                "'update_parts_seconds' ('spheres': cells and fractions, 'fill': records and "
                "shares, 'flags', 'interior', 'rank', 'sums': the sweep's records and force "
                "entries).");
    lattice.def("solid_fraction", &solid_fraction,
                "Returns the solid fraction eps (dimensionless, 0 = fluid, 1 = fully solid) of "
                "every cell as a new float64 array of shape (nx, ny, nz): the volume fraction of "
                "the cell covered by the spheres, and 1 in cells marked solid by set_solid. Its "
                "sum is the solid volume in cells (lattice units).");
    config_property(
        lattice, "weighting",
        [](const lbm::LatticeConfig& c) { return std::string(choice_name(c.weighting, kWeightings)); },
        "The weighting function of the solid term in partially covered cells, 'nt' "
        "(Noble-Torczynski) or 'linear' (B = eps).");
    config_property(
        lattice, "solid_radius",
        [](const lbm::LatticeConfig& c) { return std::string(choice_name(c.solid_radius, kSolidRadii)); },
        "The radius at which spheres enter the solid fractions, 'calibrated' (hydrodynamic) or "
        "'geometric'.");
    config_property(
        lattice, "relax_covered_cells", [](const lbm::LatticeConfig& c) { return c.relax_covered_cells; },
        "True when fully covered cells also relax their even non-equilibrium part.");
    config_property(
        lattice, "overlap_weight_cap", [](const lbm::LatticeConfig& c) { return c.overlap_weight_cap; },
        "The largest weight B of a cell that spheres overlap in (1: no cap).");
    lattice.def(
        "hydrodynamic_radius_offset",
        [](Lattice& L, const py::object& radius) -> py::object {
            const auto offset = [&L](double R) {
                const auto& c = L.impl().config();
                return c.solid_radius == lbm::SolidRadius::Geometric
                           ? 0.0
                           : lbm::hydrodynamic_radius_offset(R, c.tau, c.collision, c.weighting,
                                                                             c.relax_covered_cells);
            };
            const auto bad = [&radius](const std::string& what) {
                return ConfigError("radius = " + repr_of(radius) + " is not allowed: " + what);
            };
            if (py::isinstance<py::str>(radius) || py::isinstance<py::bytes>(radius))
                throw bad("sphere radii in cells, > 0 (a number or an array of numbers)");
            py::array_t<double, py::array::c_style | py::array::forcecast> a;
            try {
                a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(radius);
            } catch (const py::error_already_set&) {
            }
            if (!a) throw bad("sphere radii in cells, > 0 (a number or an array of numbers)");
            const double* r = a.data();
            for (py::ssize_t k = 0; k < a.size(); ++k)
                if (!(r[k] > 0.0) || !std::isfinite(r[k]))
                    throw bad("every radius must be finite and > 0 cells (entry " + std::to_string(k) + " is " +
                              lbm::fmt(r[k]) + ")");
            auto lk = L.lock();
            if (a.ndim() == 0) return py::float_(offset(r[0]));
            py::array_t<double> out(a.request().shape);
            double* o = out.mutable_data();
            for (py::ssize_t k = 0; k < a.size(); ++k) o[k] = offset(r[k]);
            return std::move(out);
        },
        py::arg("radius"),
        "The cells this lattice adds to spheres of the given radius (cells; a number or an array) "
        "in the solid fractions: the calibrated offset at its tau, collision and weighting (0 "
        "when solid_radius is 'geometric'); a float for a number, an array of the same shape for "
        "an array.");
    config_property(
        lattice, "link_velocity", [](const lbm::LatticeConfig& c) { return c.link_velocity; },
        "True when the solid velocity of a sphere is evaluated at the link midpoints, False when "
        "it is evaluated at the cell centres.");
    config_property(
        lattice, "skip_interior", [](const lbm::LatticeConfig& c) { return c.skip_interior_cells; },
        "True when cells deep inside a sphere (fully covered, with all neighbours fully "
        "covered) are skipped by the sweep.");
}

py::array_t<double> rows_of_three(std::vector<double>&& v) {
    const Index d = sizeof(double);
    const Index n = static_cast<Index>(v.size() / 3);
    return owning_array(std::move(v), {n, 3}, {3 * d, d});
}

}  // namespace yadelbm::binding
