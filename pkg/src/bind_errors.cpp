// yadelbm._core: the exceptions that the core's errors become in Python.
#include "bindings.hpp"

namespace yadelbm::binding {

void bind_errors(py::module_& m) {
    auto config_error =
        py::register_exception<lbm::ConfigError>(m, "ConfigError", PyExc_ValueError);
    config_error.attr("__doc__") =
        "Raised for a parameter or an input outside its allowed range. The message names the "
        "parameter, the value given and what is allowed. It is a subclass of ValueError.";
    auto instability_error =
        py::register_exception<lbm::InstabilityError>(m, "InstabilityError", PyExc_RuntimeError);
    instability_error.attr("__doc__") =
        "Raised by Lattice.step when a density leaves the range (rho_min, rho_max) or becomes "
        "non-finite. The message names the step and the cell and suggests a likely cause; the "
        "lattice keeps the last good state (the one before the failing step). It is a subclass "
        "of RuntimeError.";
}

}  // namespace yadelbm::binding
