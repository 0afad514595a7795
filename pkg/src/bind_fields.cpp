// yadelbm._core: the fields of a Lattice. The solid mask, the initial state, the macroscopic
// fields (density, velocity, pressure, diagnostics), the populations, the exact state for
// checkpoints and the VTK output.
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "bindings.hpp"
#include "lbm/format.hpp"

namespace yadelbm::binding {

namespace {

void set_solid(Lattice& L, const py::object& mask) {
    const std::string meaning = "(nx, ny, nz)";
    std::vector<std::uint8_t> m(static_cast<size_t>(L.cells()));
    if (py::isinstance<py::array_t<bool>>(mask)) {  // fast path: no float64 copy of a bool mask
        const auto b = py::reinterpret_borrow<py::array_t<bool>>(mask);
        require_shape(b, "mask", L.grid(), meaning);
        const auto r = b.unchecked<3>();
        for (Index z = 0; z < L.nz(); ++z)
            for (Index y = 0; y < L.ny(); ++y)
                for (Index x = 0; x < L.nx(); ++x) m[L.cell(x, y, z)] = r(x, y, z) ? 1 : 0;
    } else {
        const DArray a =
            as_double_array(mask, "mask", "an array of shape (nx, ny, nz) of bools or numbers");
        require_shape(a, "mask", L.grid(), meaning);
        const auto r = a.unchecked<3>();
        for (Index z = 0; z < L.nz(); ++z)
            for (Index y = 0; y < L.ny(); ++y)
                for (Index x = 0; x < L.nx(); ++x) {
                    const double v = r(x, y, z);
                    if (std::isnan(v))
                        throw ConfigError("mask" + index_str({x, y, z}) +
                                          " = nan is not allowed: a solid mask entry must be 0 "
                                          "(fluid) or non-zero (solid)");
                    m[L.cell(x, y, z)] = v != 0.0 ? 1 : 0;
                }
    }
    auto lk = L.lock();
    L.impl().set_solid(m);
}

py::array_t<bool> solid(Lattice& L) {
    std::vector<std::uint8_t> m;
    {
        auto lk = L.lock();
        m = L.impl().solid();
    }
    py::array_t<bool> out(L.grid(), L.grid_strides(static_cast<Index>(sizeof(bool))));
    bool* p = out.mutable_data();
    for (size_t c = 0; c < m.size(); ++c) p[c] = m[c] != 0;
    return out;
}

void initialize(Lattice& L, const py::object& rho_obj, const py::object& u_obj) {
    const Index n = L.cells();
    double rho_min = 0, rho_max = 0;
    {
        auto lk = L.lock();
        rho_min = L.impl().config().rho_min;
        rho_max = L.impl().config().rho_max;
    }
    // Everything is checked before the C++ call so that a bad value leaves the lattice untouched.
    std::vector<double> rho, u;
    if (!rho_obj.is_none()) {
        const DArray a = as_double_array(rho_obj, "rho", "an array of shape (nx, ny, nz)");
        require_shape(a, "rho", L.grid(), "(nx, ny, nz)");
        const auto r = a.unchecked<3>();
        rho.resize(static_cast<size_t>(n));
        for (Index z = 0; z < L.nz(); ++z)
            for (Index y = 0; y < L.ny(); ++y)
                for (Index x = 0; x < L.nx(); ++x) {
                    const double v = r(x, y, z);
                    if (!std::isfinite(v) || !(v > rho_min) || !(v < rho_max))
                        throw ConfigError("rho" + index_str({x, y, z}) + " = " + lbm::fmt(v) +
                                          " is not allowed: the initial density (lattice units) "
                                          "must be finite and lie in (rho_min, rho_max) = (" +
                                          lbm::fmt(rho_min) + ", " + lbm::fmt(rho_max) + ")");
                    rho[L.cell(x, y, z)] = v;
                }
    }
    if (!u_obj.is_none()) {
        const DArray a = as_double_array(u_obj, "u", "an array of shape (nx, ny, nz, 3)");
        std::vector<Index> expected = L.grid();
        expected.push_back(3);
        require_shape(a, "u", expected, "(nx, ny, nz, 3)");
        const auto r = a.unchecked<4>();
        u.resize(static_cast<size_t>(3 * n));
        for (Index z = 0; z < L.nz(); ++z)
            for (Index y = 0; y < L.ny(); ++y)
                for (Index x = 0; x < L.nx(); ++x) {
                    const Index c = L.cell(x, y, z);
                    for (Index k = 0; k < 3; ++k) {
                        const double v = r(x, y, z, k);
                        if (!std::isfinite(v))
                            throw ConfigError("u" + index_str({x, y, z, k}) + " = " + lbm::fmt(v) +
                                              " is not allowed: the initial velocity (lattice "
                                              "units) must be finite");
                        u[3 * c + k] = v;
                    }
                }
    }
    auto lk = L.lock();
    py::gil_scoped_release release;
    L.impl().initialize(rho, u);
}

std::pair<std::vector<double>, std::vector<double>> macroscopic(Lattice& L) {
    std::vector<double> rho, u;
    auto lk = L.lock();
    py::gil_scoped_release release;
    L.impl().macroscopic(rho, u);
    return {std::move(rho), std::move(u)};
}

py::array_t<double> density(Lattice& L) {
    auto fields = macroscopic(L);
    return owning_array(std::move(fields.first), L.grid(), L.grid_strides(sizeof(double)));
}

py::array_t<double> pressure(Lattice& L) {
    auto fields = macroscopic(L);
    for (double& r : fields.first) r = lbm::D3Q19::cs2 * (r - 1.0);
    return owning_array(std::move(fields.first), L.grid(), L.grid_strides(sizeof(double)));
}

py::array_t<double> velocity(Lattice& L) {
    auto fields = macroscopic(L);
    const Index d = sizeof(double);
    std::vector<Index> shape = L.grid();
    shape.push_back(3);
    const std::vector<Index> strides{3 * d, 3 * d * L.nx(), 3 * d * L.nx() * L.ny(), d};
    return owning_array(std::move(fields.second), std::move(shape), strides);
}

py::dict diagnostics(Lattice& L) {
    lbm::Diagnostics d;
    {
        auto lk = L.lock();
        py::gil_scoped_release release;
        d = L.impl().diagnostics();
    }
    return diagnostics_dict(d);
}

py::array_t<double> populations(Lattice& L) {
    std::vector<double> f;
    {
        auto lk = L.lock();
        py::gil_scoped_release release;
        f = L.impl().populations();
    }
    const Index d = sizeof(double);
    std::vector<Index> shape{Q};
    std::vector<Index> strides{d * L.cells()};
    for (Index k = 0; k < 3; ++k) {
        shape.push_back(L.grid()[static_cast<size_t>(k)]);
        strides.push_back(L.grid_strides(d)[static_cast<size_t>(k)]);
    }
    return owning_array(std::move(f), std::move(shape), std::move(strides));
}

void set_populations(Lattice& L, const py::object& f_obj) {
    const DArray a = as_double_array(f_obj, "f", "an array of shape (19, nx, ny, nz)");
    std::vector<Index> expected{Q};
    for (Index s : L.grid()) expected.push_back(s);
    require_shape(a, "f", expected, "(19, nx, ny, nz)");
    const auto r = a.unchecked<4>();
    const Index n = L.cells();
    std::vector<double> f(static_cast<size_t>(Q * n));
    for (Index i = 0; i < Q; ++i)
        for (Index z = 0; z < L.nz(); ++z)
            for (Index y = 0; y < L.ny(); ++y)
                for (Index x = 0; x < L.nx(); ++x) {
                    const double v = r(i, x, y, z);
                    if (!std::isfinite(v))
                        throw ConfigError("f" + index_str({i, x, y, z}) + " = " + lbm::fmt(v) +
                                          " is not allowed: populations must be finite");
                    f[i * n + L.cell(x, y, z)] = v;
                }
    auto lk = L.lock();
    py::gil_scoped_release release;
    L.impl().set_populations(f);
}

py::array_t<double> lattice_state(Lattice& L) {
    std::vector<double> s;
    {
        auto lk = L.lock();
        py::gil_scoped_release release;
        s = L.impl().state();
    }
    const Index n = static_cast<Index>(s.size());
    return owning_array(std::move(s), std::vector<Index>{n}, std::vector<Index>{Index(sizeof(double))});
}

void set_lattice_state(Lattice& L, const py::object& s_obj, const py::object& pushed_obj) {
    const bool pushed = parse_flag(pushed_obj, "pushed", "the form the in-place array was in (Lattice.pushed)");
    const DArray a = as_double_array(s_obj, "state", "a flat array from Lattice.state()");
    if (a.ndim() != 1 || a.shape(0) != static_cast<Index>(Q * L.cells()))
        throw ConfigError("state has shape " + std::to_string(a.ndim() == 1 ? a.shape(0) : -1) +
                          " is not allowed: give the flat array of 19 x cells values that state() returned");
    const auto r = a.unchecked<1>();
    std::vector<double> s(static_cast<size_t>(a.shape(0)));
    for (Index k = 0; k < a.shape(0); ++k) s[static_cast<size_t>(k)] = r(k);
    auto lk = L.lock();
    py::gil_scoped_release release;
    L.impl().set_state(s, pushed);
}

void write_vti(Lattice& L, const py::object& path, const py::object& spacing_obj,
               const py::object& origin) {
    const std::string p = parse_path(path, "path");
    const double spacing =
        parse_number(spacing_obj, "spacing", "the distance between cell centres, > 0");
    const std::array<double, 3> o = parse_vec3(origin, "origin");
    auto lk = L.lock();
    try {
        py::gil_scoped_release release;
        L.impl().write_vti(p, spacing, o);
    } catch (const std::runtime_error& e) {
        // The file could not be written (ConfigError derives from std::invalid_argument instead).
        PyErr_SetString(PyExc_OSError, e.what());
        throw py::error_already_set();
    }
}

}  // namespace

void bind_fields(py::class_<Lattice>& lattice) {
    lattice.def("set_solid", &set_solid, py::arg("mask"),
                "Marks solid cells. mask is an array of shape (nx, ny, nz) of bools or numbers; a "
                "non-zero entry makes the cell solid, zero makes it fluid, and NaN is refused. "
                "Solid cells are not updated and links into them bounce back (no slip half-way "
                "between the cells). Raises ConfigError for a wrong shape.");
    lattice.def_property_readonly("solid", &solid,
                                  "The solid mask as a new bool array of shape (nx, ny, nz); True "
                                  "marks a solid cell.");
    lattice.def("initialize", &initialize, py::arg("rho") = py::none(), py::arg("u") = py::none(),
                "Sets every cell to the equilibrium of the given density and velocity (lattice "
                "units) and resets the step counter to 0. rho is None (uniform density 1) or an "
                "array of shape (nx, ny, nz) with values in (rho_min, rho_max); u is None (at "
                "rest) or an array of shape (nx, ny, nz, 3). Any dtype and memory layout are "
                "accepted. A wrong shape or a non-finite or out-of-range value raises ConfigError "
                "and leaves the lattice unchanged.");
    lattice.def("density", &density,
                "Returns the density rho (lattice units, reference 1) of every cell as a float64 "
                "array of shape (nx, ny, nz); solid cells report 1.");
    lattice.def("velocity", &velocity,
                "Returns the fluid velocity u (lattice units, cells per time step) of every cell "
                "as a float64 array of shape (nx, ny, nz, 3), including the half-force correction "
                "u = (sum c f + F/2)/rho of Guo forcing; solid cells report 0.");
    lattice.def("pressure", &pressure,
                "Returns the pressure deviation p - p0 = cs^2 (rho - 1) (lattice units, cs^2 = "
                "1/3) of every cell as a float64 array of shape (nx, ny, nz); solid cells report "
                "0.");
    lattice.def("diagnostics", &diagnostics,
                "Returns a dict of global quantities over the fluid cells, in lattice units: "
                "'mass' (sum of rho), 'momentum' (tuple, sum of rho u), 'max_speed' (largest "
                "|u|), 'max_mach' (max_speed / cs) and 'fluid_cells' (their number).");
    lattice.def("populations", &populations,
                "Returns the populations f_i (lattice units, unshifted, as stored after the last "
                "step, i.e. post-collision) as a float64 array of shape (19, nx, ny, nz), "
                "direction first.");
    lattice.def("state", &lattice_state,
                "Returns the stored state exactly (shifted populations in the storage precision, "
                "widened to float64), flat: set_state(state(), pushed) restores the lattice bit for bit. "
                "For checkpoints.");
    lattice.def("set_state", &set_lattice_state, py::arg("state"), py::arg("pushed") = false,
                "Restores a state returned by state() on a lattice of the same shape and precision; "
                "anything else raises ConfigError and leaves the lattice unchanged. pushed: the "
                "lattice's `pushed` when the state was taken (in place only), so that the steps "
                "that follow round as they would have.");
    lattice.def_property_readonly(
        "pushed",
        [](Lattice& L) {
            auto lk = L.lock();
            return L.impl().pushed_form();
        },
        "In place (in_place=True): whether the array is in its pushed form (after an odd number of "
        "steps since it was set); False for two arrays. Give it to set_state with the state.");
    lattice.def_property_readonly(
        "in_place",
        [](Lattice& L) {
            auto lk = L.lock();
            return L.impl().config().sweep.in_place;
        },
        "Whether one population array is streamed in place (True) or two are used (False).");
    lattice.def_property_readonly(
        "memory_bytes",
        [](Lattice& L) {
            auto lk = L.lock();
            return py::make_tuple(L.impl().population_bytes(), L.impl().memory_bytes());
        },
        "(population arrays, everything the lattice holds: populations, cell flags, link masks, "
        "coupling tables), in bytes.");
    lattice.def("set_populations", &set_populations, py::arg("f"),
                "Overwrites the stored populations with f, an array of shape (19, nx, ny, nz) in "
                "the layout populations() returns (lattice units). The step counter is kept. A "
                "wrong shape or a non-finite value raises ConfigError and leaves the lattice "
                "unchanged.");
    lattice.def("write_vti", &write_vti, py::arg("path"), py::arg("spacing") = 1.0,
                py::arg("origin") = py::make_tuple(0.0, 0.0, 0.0),
                "Writes density, pressure_deviation, velocity (all lattice units) and the solid "
                "flag to path as a VTK ImageData file (.vti) that ParaView reads. spacing is the "
                "distance between cell centres and origin the position of the centre of cell (0, "
                "0, 0), both in the unit you want the file to use (e.g. UnitConverter.dx and m). "
                "The file is written to path + '.tmp' and renamed. Raises ConfigError for a bad "
                "path (not a str, bytes or os.PathLike, empty, or with a NUL character), spacing or "
                "origin and OSError when the file cannot be written.");
}

py::dict diagnostics_dict(const lbm::Diagnostics& d) {
    py::dict out;
    out["mass"] = d.mass;
    out["momentum"] = py::make_tuple(d.momentum[0], d.momentum[1], d.momentum[2]);
    out["max_speed"] = d.max_speed;
    out["max_mach"] = d.max_mach;
    out["fluid_cells"] = d.fluid_cells;
    return out;
}

}  // namespace yadelbm::binding
