// yadelbm._core: the D3Q19 velocity set (weights, velocities, opposite directions, cs^2).
#include <cstdint>

#include "bindings.hpp"

namespace yadelbm::binding {

namespace {

py::array_t<double> d3q19_weights() {
    py::array_t<double> w(Q);
    auto r = w.mutable_unchecked<1>();
    for (Index i = 0; i < Q; ++i) r(i) = lbm::D3Q19::w[static_cast<std::size_t>(i)];
    return w;
}

py::array_t<std::int64_t> d3q19_velocities() {
    py::array_t<std::int64_t> c({Index{Q}, Index{3}});
    auto r = c.mutable_unchecked<2>();
    for (Index i = 0; i < Q; ++i)
        for (Index k = 0; k < 3; ++k)
            r(i, k) = lbm::D3Q19::c[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)];
    return c;
}

py::array_t<std::int64_t> d3q19_opposite() {
    py::array_t<std::int64_t> o(Q);
    auto r = o.mutable_unchecked<1>();
    for (Index i = 0; i < Q; ++i) r(i) = lbm::D3Q19::opp(static_cast<int>(i));
    return o;
}

}  // namespace

void bind_d3q19(py::module_& m) {
    m.def("weights", &d3q19_weights,
          "Returns the 19 lattice weights w_i of D3Q19 as a float64 array of shape (19,): 1/3 for "
          "the rest direction 0, 1/18 for the axis directions 1-6 and 1/36 for the face "
          "diagonals 7-18. They are dimensionless and sum to 1.");
    m.def("velocities", &d3q19_velocities,
          "Returns the 19 discrete velocities c_i of D3Q19 as an int64 array of shape (19, 3), in "
          "lattice units (cells per time step). Row i is (c_ix, c_iy, c_iz); row 0 is the rest "
          "velocity.");
    m.def("opposite", &d3q19_opposite,
          "Returns the index of the opposite direction of each of the 19 D3Q19 directions as an "
          "int64 array of shape (19,), so that velocities()[opposite()[i]] == -velocities()[i].");
    m.attr("cs2") = lbm::D3Q19::cs2;
    m.attr("Q") = Q;
}

}  // namespace yadelbm::binding
