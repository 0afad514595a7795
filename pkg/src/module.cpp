// Python binding of the D3Q19 lattice Boltzmann core: the extension module yadelbm._core.
//
// One file per area (bindings.hpp lists them); the argument parsing they share and the
// conventions of the binding are in convert.hpp.
#include <pybind11/pybind11.h>

#include "bindings.hpp"

PYBIND11_MODULE(_core, m) {
    namespace binding = yadelbm::binding;
    m.doc() =
        "Compiled core of yadelbm: a D3Q19 lattice Boltzmann solver (BGK or TRT collision, "
        "periodic, wall and pressure boundaries, Guo body forcing, spheres as partially saturated "
        "cells) in single or double precision, and the conversion between SI units and lattice "
        "units. Import it through the package, `import yadelbm`.";

    binding::bind_errors(m);
    binding::bind_threads(m);
    binding::bind_d3q19(m);
    pybind11::class_<binding::Lattice> lattice = binding::bind_lattice(m);
    binding::bind_fields(lattice);
    binding::bind_particles(lattice);
    binding::bind_units(m);
}
