// The areas of the yadelbm._core binding, one function (and one file) each; module.cpp calls them
// in this order.
#pragma once

#include <pybind11/pybind11.h>

#include "convert.hpp"

namespace yadelbm::binding {

// ConfigError and InstabilityError (bind_errors.cpp).
void bind_errors(py::module_& m);

// set_num_threads and num_threads (bind_threads.cpp).
void bind_threads(py::module_& m);

// The D3Q19 descriptor: weights, velocities, opposite, cs2, Q (bind_d3q19.cpp).
void bind_d3q19(py::module_& m);

// The Lattice class: construction, configuration, stepping and repr (bind_lattice.cpp).
py::class_<Lattice> bind_lattice(py::module_& m);

// The fields of a lattice: solid mask, initial state, macroscopic fields, populations,
// checkpoint state and VTK output (bind_fields.cpp).
void bind_fields(py::class_<Lattice>& lattice);

// Spheres in the lattice, partially saturated cells (bind_particles.cpp).
void bind_particles(py::class_<Lattice>& lattice);

// The Lattice's arguments as a configuration and a precision (bind_lattice.cpp; ConfigError
// naming the parameter), and spheres from (n, 3) and (n,) arrays (bind_particles.cpp): also for
// the slabs over MPI ranks (slab_module.cpp).
lbm::LatticeConfig parse_config(const py::object& shape, const py::object& tau, const py::object& collision,
                                const py::object& magic, const py::object& precision, const py::object& boundary,
                                const py::object& rho_low, const py::object& rho_high, const py::object& body_force,
                                const py::object& rho_min, const py::object& rho_max, const py::object& weighting,
                                const py::object& link_velocity, const py::object& skip_interior,
                                const py::object& solid_radius, const py::object& overlap_weight_cap,
                                const py::object& relax_covered_cells, const py::object& smagorinsky,
                                const py::object& in_place, lbm::Precision& precision_out);
lbm::ParticleSet parse_particles(const py::object& pos, const py::object& radius, const py::object& vel,
                                 const py::object& omega);
// A lattice's diagnostics as a dict (bind_fields.cpp); 3 values per sphere as an (n, 3) array
// (bind_particles.cpp).
py::dict diagnostics_dict(const lbm::Diagnostics& d);
py::array_t<double> rows_of_three(std::vector<double>&& v);

// The UnitConverter class (bind_units.cpp).
void bind_units(py::module_& m);

}  // namespace yadelbm::binding
