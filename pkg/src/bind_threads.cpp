// yadelbm._core: the number of OpenMP threads of the lattice sweeps.
#include <string>

#include "bindings.hpp"

namespace yadelbm::binding {

void bind_threads(py::module_& m) {
    m.def(
        "set_num_threads",
        [](int n) {
            if (n < 1)
                throw ConfigError("n = " + std::to_string(n) +
                                  " is not allowed: the number of OpenMP threads must be >= 1");
            lbm::set_num_threads(n);
        },
        py::arg("n"),
        "Sets the number of OpenMP threads the lattice sweeps use, n >= 1. It has no effect in a "
        "build without OpenMP. OpenMP keeps this setting per calling thread, so call it from the "
        "thread that steps the lattice.");
    m.def("num_threads", &lbm::num_threads,
          "Returns the number of OpenMP threads the lattice sweeps of the calling thread use (1 in "
          "a build without OpenMP).");
}

}  // namespace yadelbm::binding
