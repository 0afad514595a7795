// yadelbm._core: the Lattice class, its construction from Python arguments, its configuration
// (relaxation, boundaries, body force, instability range), stepping and repr. Its fields are
// bound in bind_fields.cpp and its spheres in bind_particles.cpp.
#include <chrono>
#include <climits>
#include <memory>
#include <sstream>
#include <string>

#include "bindings.hpp"
#include "lbm/format.hpp"

namespace yadelbm::binding {

namespace {

// Every argument is taken as a Python object and parsed here (convert.hpp), so that a value of
// the wrong kind is a ConfigError naming the parameter, not pybind11's bare TypeError.
}  // namespace

lbm::LatticeConfig parse_config(const py::object& shape, const py::object& tau,
                                      const py::object& collision, const py::object& magic,
                                      const py::object& precision, const py::object& boundary,
                                      const py::object& rho_low, const py::object& rho_high,
                                      const py::object& body_force, const py::object& rho_min,
                                      const py::object& rho_max, const py::object& weighting,
                                      const py::object& link_velocity,
                                      const py::object& skip_interior,
                                      const py::object& solid_radius,
                                      const py::object& overlap_weight_cap,
                                      const py::object& relax_covered_cells,
                                      const py::object& smagorinsky, const py::object& in_place,
                                      lbm::Precision& prec) {
    lbm::LatticeConfig cfg;
    cfg.shape = parse_shape(shape);
    cfg.tau = parse_number(tau, "tau", "the relaxation time, > 1/2");
    cfg.collision = parse_choice(collision, "collision", kCollisions);
    cfg.magic = parse_number(magic, "magic", "the TRT magic parameter, > 0");
    prec = parse_choice(precision, "precision", kPrecisions);
    if (py::isinstance<py::str>(boundary)) {
        // One string applies to all three axes.
        const lbm::Boundary b = parse_choice(boundary, "boundary", kBoundaries);
        cfg.boundary = {b, b, b};
    } else {
        const std::string expected =
            "a string or a sequence of three strings (x, y, z), each 'periodic', 'wall' or "
            "'pressure'";
        if (!py::isinstance<py::sequence>(boundary) || py::isinstance<py::bytes>(boundary))
            throw ConfigError("boundary = " + repr_of(boundary) + " is not allowed: expected " +
                              expected);
        const auto seq = py::reinterpret_borrow<py::sequence>(boundary);
        if (seq.size() != 3)
            throw ConfigError("boundary = " + repr_of(boundary) + " has " +
                              std::to_string(seq.size()) +
                              " entries and is not allowed: expected " + expected);
        for (std::size_t k = 0; k < 3; ++k)
            cfg.boundary[k] =
                parse_choice(seq[k],
                             "boundary[" + std::to_string(k) + "] (" +
                                 lbm::axis_name(static_cast<int>(k)) + ")",
                             kBoundaries);
    }
    cfg.rho_low = parse_number(rho_low, "rho_low", "a density in (rho_min, rho_max)");
    cfg.rho_high = parse_number(rho_high, "rho_high", "a density in (rho_min, rho_max)");
    cfg.body_force = parse_vec3(body_force, "body_force");
    cfg.rho_min = parse_number(rho_min, "rho_min", "0 <= rho_min < 1");
    cfg.rho_max = parse_number(rho_max, "rho_max", "rho_max > 1");
    cfg.weighting = parse_choice(weighting, "weighting", kWeightings);
    cfg.link_velocity = parse_flag(link_velocity, "link_velocity",
                                   "solid velocity at the link midpoints or at the cell centres");
    cfg.skip_interior_cells =
        parse_flag(skip_interior, "skip_interior", "skip the cells deep inside spheres or not");
    cfg.solid_radius = parse_choice(solid_radius, "solid_radius", kSolidRadii);
    cfg.overlap_weight_cap = parse_number(overlap_weight_cap, "overlap_weight_cap",
                                          "the largest weight B in cells where spheres overlap, in (0, 1]");
    cfg.relax_covered_cells = parse_flag(relax_covered_cells, "relax_covered_cells",
                                         "fully covered cells also relax their even non-equilibrium part or not");
    cfg.smagorinsky = parse_number(smagorinsky, "smagorinsky", "the Smagorinsky constant, in [0, 0.5]");
    cfg.sweep.in_place = parse_flag(in_place, "in_place",
                                    "one population array streamed in place, or two (the default)");
    lbm::validate(cfg);  // ConfigError naming the parameter, before anything is allocated
    return cfg;
}

namespace {

std::unique_ptr<Lattice> make_lattice(const py::object& shape, const py::object& tau,
                                      const py::object& collision, const py::object& magic,
                                      const py::object& precision, const py::object& boundary,
                                      const py::object& rho_low, const py::object& rho_high,
                                      const py::object& body_force, const py::object& rho_min,
                                      const py::object& rho_max, const py::object& weighting,
                                      const py::object& link_velocity,
                                      const py::object& skip_interior,
                                      const py::object& solid_radius,
                                      const py::object& overlap_weight_cap,
                                      const py::object& relax_covered_cells,
                                      const py::object& smagorinsky, const py::object& in_place) {
    lbm::Precision prec;
    const lbm::LatticeConfig cfg =
        parse_config(shape, tau, collision, magic, precision, boundary, rho_low, rho_high, body_force, rho_min,
                     rho_max, weighting, link_velocity, skip_interior, solid_radius, overlap_weight_cap,
                     relax_covered_cells, smagorinsky, in_place, prec);
    return std::make_unique<Lattice>(cfg, prec);
}

// At most INT_MAX steps per call (the core's step count per call; call step again for more).
void step(Lattice& L, const py::object& n_obj) {
    const long n = static_cast<long>(
        parse_integer(n_obj, "n", 0, INT_MAX, "the number of steps", " (call step again for more)"));
    auto lk = L.lock();
    // Steps run without the GIL, in slices of about 0.1 s so that Ctrl-C (KeyboardInterrupt) and
    // other signals are served during long runs; an interrupted run keeps the steps it completed.
    using Clock = std::chrono::steady_clock;
    long done = 0;
    while (done < n) {
        {
            py::gil_scoped_release release;
            const auto start = Clock::now();
            do {
                L.impl().step(1);
                ++done;
            } while (done < n && Clock::now() - start < std::chrono::milliseconds(100));
        }
        if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    }
}

py::tuple boundary_tuple(Lattice& L) {
    auto lk = L.lock();
    const auto& b = L.impl().config().boundary;
    return py::make_tuple(choice_name(b[0], kBoundaries), choice_name(b[1], kBoundaries),
                          choice_name(b[2], kBoundaries));
}

std::string lattice_repr(Lattice& L) {
    auto lk = L.lock();
    const lbm::LatticeConfig& c = L.impl().config();
    // Floats as Python writes them: the shortest text that reads back to the same value.
    const auto num = [](double v) { return repr_of(py::float_(v)); };
    std::ostringstream s;
    s << "Lattice(shape=(" << c.shape[0] << ", " << c.shape[1] << ", " << c.shape[2]
      << "), tau=" << num(c.tau) << ", collision='" << choice_name(c.collision, kCollisions) << "'";
    if (c.collision == lbm::Collision::TRT) s << ", magic=" << num(c.magic);
    if (c.smagorinsky > 0.0) s << ", smagorinsky=" << num(c.smagorinsky);
    if (c.sweep.in_place) s << ", in_place=True";
    s << ", precision='" << choice_name(L.impl().precision(), kPrecisions) << "', boundary=('"
      << choice_name(c.boundary[0], kBoundaries) << "', '"
      << choice_name(c.boundary[1], kBoundaries) << "', '"
      << choice_name(c.boundary[2], kBoundaries) << "'), steps=" << L.impl().steps_done() << ")";
    return s.str();
}

}  // namespace

py::class_<Lattice> bind_lattice(py::module_& m) {
    py::class_<Lattice> lattice(m, "Lattice", R"doc(
A D3Q19 lattice Boltzmann fluid on a box of nx * ny * nz cells, in lattice units.

Lattice units are dx = dt = 1 with reference density 1; use UnitConverter to go to and from SI
units. Arrays are indexed [x, y, z]. Fields returned by the lattice are new NumPy arrays that own
their data, laid out x fastest (Fortran-like strides), exactly as the C++ core stores them.

Parameters
----------
shape : sequence of 3 int
    (nx, ny, nz), the number of cells along each axis, each >= 1.
tau : float
    Relaxation time (lattice units), > 1/2; the lattice kinematic viscosity is (tau - 1/2)/3.
    For TRT it is the symmetric relaxation time tau+.
collision : str
    'bgk' (single relaxation time) or 'trt' (two relaxation times), case-insensitive.
magic : float
    TRT magic parameter (tau+ - 1/2)(tau- - 1/2), > 0 (default 3/16); ignored by BGK.
precision : str
    'double' or 'float': the storage and arithmetic precision of the populations.
boundary : sequence of 3 str, or one str for all axes
    Per axis (x, y, z): 'periodic', 'wall' (half-way bounce-back, no slip) or 'pressure'
    (non-equilibrium extrapolation, Guo, Zheng & Shi 2002, imposing rho_low on the low face and
    rho_high on the high face). The densities hold at the half-way faces, half a cell beyond the
    outermost cell centres, where the walls also sit, so n cells along that axis span a length
    n. At most one axis may be 'pressure'.
rho_low, rho_high : float
    Densities (lattice units) imposed on the low and high face of the pressure axis; a lattice
    pressure drop dp needs rho_low - rho_high = 3 dp.
body_force : sequence of 3 float
    Force per volume (lattice units) on every fluid cell, |F| <= 0.1 per component.
rho_min, rho_max : float
    Instability detector: step() raises InstabilityError when a density leaves (rho_min,
    rho_max). They must satisfy 0 <= rho_min < 1 < rho_max.
weighting : str
    Weighting function B(eps, tau) of the solid term in cells partially covered by spheres (eps
    is the solid fraction of the cell): 'nt' (Noble & Torczynski, B = eps (tau - 1/2) /
    ((1 - eps) + (tau - 1/2)), the default) or 'linear' (B = eps), case-insensitive.
link_velocity : bool
    If True (the default), the solid velocity of a sphere is evaluated at the midpoint of each
    link; if False, at the cell centre.
skip_interior : bool
    If True, cells deep inside a sphere (fully covered, with all 18 neighbours fully covered)
    are not updated. It saves work and keeps the force balance, but the flow around the sphere
    is not the same as with every cell updated (the default, False): the skipped cells no
    longer pass pressure through the sphere, and the drag jumps where a growing sphere first
    gets an interior (measured: 17% on a simple cubic array, 5 cells per diameter, tau 1.5).
solid_radius : str
    The radius at which spheres enter the solid fractions: 'calibrated' (the default: the
    radius plus the offset of lbm::hydrodynamic_radius_offset, calibrated so that the drag of
    the Noble-Torczynski coupling matches Stokes flow from 2 cells per diameter on; see
    hydrodynamic_radius_offset()) or 'geometric' (the sphere's own radius).
overlap_weight_cap : float
    The largest weight B of a cell that two or more spheres overlap in (their fractions summing
    above 1), in (0, 1]; the default 1 caps nothing. Experimental: below 1 the fluid there
    answers to pressure, which keeps overlapping spheres that move apart within the density
    range longer (scripts/psc_hard_cases.py); its effect on drag is not validated.
relax_covered_cells : bool
    If True (the default), the solid term also relaxes the even non-equilibrium part of a
    coupled cell's fluid, at the fluid's rate times B eps^256 (all of it in a fully covered
    cell): it keeps the fluid inside spinning and overlapping moving spheres within the density
    range. The calibrated radius has a table for each choice (doc/coupling.md).
smagorinsky : float
    The constant C of the Smagorinsky subgrid model, in [0, 0.5]; 0 (the default) is no model.
    Each cell then relaxes with tau+ = tau + 3 C^2 |S|, |S| its strain rate from the cell's
    non-equilibrium stress (TRT keeps its magic parameter): the fluid stays stable near
    tau = 1/2 where the lattice does not resolve the shear, at the price of a larger viscosity
    there. The weighting B of the spheres uses tau.
in_place : bool
    If True, one population array is streamed in place (the AA pattern) instead of two: half
    the population memory, the same flow (to round-off). A step that leaves the density range
    then leaves the failing step's state in the lattice. Default False.

Spheres (partially saturated cells) are placed with set_particles; the hydrodynamic force and
torque on each of them after every step are in particle_forces() and particle_torques().

Raises
------
ConfigError
    For any parameter of the wrong kind or outside its allowed range, and for a lattice whose
    arrays need more memory than the machine has available; the message names the parameter,
    the value and what is allowed.

The lattice starts at rest with density 1 everywhere and no solid cells.
)doc");

    lattice.def(py::init(&make_lattice), py::arg("shape"), py::arg("tau"),
                py::arg("collision") = "bgk", py::arg("magic") = 3.0 / 16.0,
                py::arg("precision") = "double",
                py::arg("boundary") = py::make_tuple("periodic", "periodic", "periodic"),
                py::arg("rho_low") = 1.0, py::arg("rho_high") = 1.0,
                py::arg("body_force") = py::make_tuple(0.0, 0.0, 0.0), py::arg("rho_min") = 0.5,
                py::arg("rho_max") = 2.0, py::arg("weighting") = "nt",
                py::arg("link_velocity") = true, py::arg("skip_interior") = false,
                py::arg("solid_radius") = "calibrated", py::arg("overlap_weight_cap") = 1.0,
                py::arg("relax_covered_cells") = true, py::arg("smagorinsky") = 0.0,
                py::arg("in_place") = false,
                "Creates the lattice; see the class documentation for the parameters (all in "
                "lattice units).");
    lattice.def_property(
        "body_force",
        [](Lattice& L) {
            auto lk = L.lock();
            const auto& f = L.impl().config().body_force;
            return py::make_tuple(f[0], f[1], f[2]);
        },
        [](Lattice& L, const py::object& force) {
            const auto f = parse_vec3(force, "body_force");
            auto lk = L.lock();
            L.impl().set_body_force(f);
        },
        "The force per volume (lattice units) applied to every fluid cell, a tuple (Fx, Fy, Fz). "
        "Setting it takes three finite numbers with |F| <= 0.1 each (ConfigError otherwise) and "
        "takes effect from the next step.");
    lattice.def(
        "set_pressure",
        [](Lattice& L, const py::object& rho_low, const py::object& rho_high) {
            const double lo = parse_number(rho_low, "rho_low", "a density in (rho_min, rho_max)");
            const double hi = parse_number(rho_high, "rho_high", "a density in (rho_min, rho_max)");
            auto lk = L.lock();
            L.impl().set_pressure(lo, hi);
        },
        py::arg("rho_low"), py::arg("rho_high"),
        "Sets the densities (lattice units) imposed on the low and the high face of the pressure "
        "axis, each finite and inside (rho_min, rho_max). In lattice units p = cs^2 rho, so a "
        "pressure drop dp needs rho_low - rho_high = 3 dp. It takes effect from the next step.");
    lattice.def_property_readonly(
        "rho_low",
        [](Lattice& L) {
            auto lk = L.lock();
            return L.impl().config().rho_low;
        },
        "The density (lattice units) imposed on the low face of the pressure axis.");
    lattice.def_property_readonly(
        "rho_high",
        [](Lattice& L) {
            auto lk = L.lock();
            return L.impl().config().rho_high;
        },
        "The density (lattice units) imposed on the high face of the pressure axis.");
    lattice.def_property_readonly(
        "rho_min",
        [](Lattice& L) {
            auto lk = L.lock();
            return L.impl().config().rho_min;
        },
        "The lower end of the density range (lattice units) that the instability detector "
        "allows.");
    lattice.def_property_readonly(
        "rho_max",
        [](Lattice& L) {
            auto lk = L.lock();
            return L.impl().config().rho_max;
        },
        "The upper end of the density range (lattice units) that the instability detector "
        "allows.");
    lattice.def("step", &step, py::arg("n") = 1,
                "Advances the lattice by n time steps, an integer in [0, 2147483647] (one step is "
                "one lattice time unit). "
                "The GIL is released while the C++ core runs, and signals such as Ctrl-C are "
                "served about every 0.1 s (an interrupted run keeps the steps it completed). "
                "Other threads that use this lattice meanwhile wait until the run ends. "
                "Raises InstabilityError, keeping the state of the last good step, when a density "
                "leaves (rho_min, rho_max) or becomes non-finite.");
    lattice.def_property_readonly(
        "shape", [](Lattice& L) { return py::make_tuple(L.nx(), L.ny(), L.nz()); },
        "The number of cells along x, y and z, a tuple (nx, ny, nz).");
    lattice.def_property_readonly(
        "tau",
        [](Lattice& L) {
            auto lk = L.lock();
            return L.impl().config().tau;
        },
        "The relaxation time (lattice units; tau+ for TRT).");
    lattice.def_property_readonly(
        "collision",
        [](Lattice& L) {
            auto lk = L.lock();
            return std::string(choice_name(L.impl().config().collision, kCollisions));
        },
        "The collision operator, 'bgk' or 'trt'.");
    lattice.def_property_readonly(
        "magic",
        [](Lattice& L) {
            auto lk = L.lock();
            return L.impl().config().magic;
        },
        "The TRT magic parameter (tau+ - 1/2)(tau- - 1/2), dimensionless; unused by BGK.");
    lattice.def_property_readonly(
        "smagorinsky",
        [](Lattice& L) {
            auto lk = L.lock();
            return L.impl().config().smagorinsky;
        },
        "The Smagorinsky constant C of the subgrid model (0: no model).");
    lattice.def_property_readonly(
        "precision",
        [](Lattice& L) {
            auto lk = L.lock();
            return std::string(choice_name(L.impl().precision(), kPrecisions));
        },
        "The floating-point precision of the populations, 'double' or 'float'.");
    lattice.def_property_readonly("boundary", &boundary_tuple,
                                  "The boundary kind of the x, y and z axes, a tuple of "
                                  "'periodic', 'wall' or 'pressure'.");
    lattice.def_property_readonly(
        "steps",
        [](Lattice& L) {
            auto lk = L.lock();
            return L.impl().steps_done();
        },
        "The number of time steps done since construction or the last initialize().");
    lattice.def_property_readonly(
        "cells", [](Lattice& L) { return L.cells(); },
        "The number of cells, nx * ny * nz (solid cells included).");
    lattice.def_property_readonly(
        "bytes_per_cell_update",
        [](Lattice& L) {
            auto lk = L.lock();
            return L.impl().bytes_per_cell_update();
        },
        "The bytes of memory traffic per cell update (19 population loads and 19 stores plus "
        "the flag byte): 305 in double and 153 in float precision. Multiply by cell updates per "
        "second to get the memory bandwidth a run achieves.");
    lattice.def("__repr__", &lattice_repr);
    return lattice;
}

}  // namespace yadelbm::binding
