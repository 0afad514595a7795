// yadelbm._core: the number of OpenMP threads of the lattice sweeps.
#include <string>

#include "bindings.hpp"

namespace yadelbm::binding {

void bind_threads(py::module_& m) {
    m.def(
        "set_num_threads",
        [](const py::object& n) {
            const int limit = lbm::max_num_threads();
            const long long v = parse_integer(
                n, "n", 1, limit, "the number of OpenMP threads",
                " (at most 4 x the " + std::to_string(lbm::hardware_threads()) +
                    " hardware threads of this machine)");
            lbm::set_num_threads(static_cast<int>(v));
        },
        py::arg("n"),
        "Sets the number of OpenMP threads the lattice sweeps use, an integer from 1 to 4 times "
        "the hardware threads of the machine (ConfigError otherwise). It has no effect in a "
        "build without OpenMP. OpenMP keeps this setting per calling thread, so call it from the "
        "thread that steps the lattice.");
    m.def("num_threads", &lbm::num_threads,
          "Returns the number of OpenMP threads the lattice sweeps of the calling thread use (1 in "
          "a build without OpenMP).");
}

}  // namespace yadelbm::binding
