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

// The UnitConverter class (bind_units.cpp).
void bind_units(py::module_& m);

}  // namespace yadelbm::binding
