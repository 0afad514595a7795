// Python binding of the D3Q19 lattice Boltzmann core: the extension module yadelbm._core.
//
// Conventions of the binding:
//  - Every quantity of the lattice is in lattice units (dx = dt = 1, reference density 1);
//    UnitConverter maps between SI units and lattice units.
//  - NumPy arrays are indexed [x, y, z] (plus a trailing component axis for vectors, or a leading
//    direction axis for populations). The C++ core stores cell (x, y, z) at x + nx*(y + ny*z), so
//    the arrays returned here own that buffer directly and have Fortran-like strides (x fastest);
//    arrays passed in may have any dtype, memory order and strides.
//  - Bad input raises ConfigError (a ValueError) naming the parameter; a run that blows up raises
//    InstabilityError (a RuntimeError). No C++ exception crosses into Python untranslated.
//  - Long-running C++ calls (step, macroscopic queries, write_vti) release the GIL. A per-lattice
//    recursive mutex keeps a second Python thread from touching a lattice while it is being
//    stepped; the waiting thread does not hold the GIL while it waits.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <cctype>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "lbm/d3q19.hpp"
#include "lbm/errors.hpp"
#include "lbm/lattice.hpp"
#include "lbm/psc.hpp"
#include "lbm/units.hpp"

namespace py = pybind11;

namespace {

using lbm::ConfigError;
using DArray = py::array_t<double, py::array::forcecast>;
using Index = py::ssize_t;

constexpr int Q = lbm::D3Q19::Q;
const char* const kAxis[3] = {"x", "y", "z"};

// ------------------------------------------------------------------------------------------------
// Small helpers: formatting and parsing of the Python-side arguments.

std::string fmt(double v) {
    std::ostringstream s;
    s.precision(6);
    s << v;
    return s.str();
}

std::string repr_of(py::handle h) { return py::repr(h).cast<std::string>(); }

std::string lower(std::string s) {
    for (auto& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    return s;
}

std::string tuple_str(const std::vector<Index>& v) {
    std::string s = "(";
    for (size_t k = 0; k < v.size(); ++k) s += (k ? ", " : "") + std::to_string(v[k]);
    if (v.size() == 1) s += ",";
    return s + ")";
}

std::string index_str(std::initializer_list<Index> idx) {
    std::string s = "[";
    bool first = true;
    for (Index i : idx) {
        s += (first ? "" : ", ") + std::to_string(i);
        first = false;
    }
    return s + "]";
}

template <class E>
struct Choice {
    const char* name;
    E value;
};

const std::array<Choice<lbm::Collision>, 2> kCollisions{
    {{"bgk", lbm::Collision::BGK}, {"trt", lbm::Collision::TRT}}};
const std::array<Choice<lbm::Precision>, 2> kPrecisions{
    {{"double", lbm::Precision::Double}, {"float", lbm::Precision::Float}}};
const std::array<Choice<lbm::Boundary>, 3> kBoundaries{{{"periodic", lbm::Boundary::Periodic},
                                                        {"wall", lbm::Boundary::Wall},
                                                        {"pressure", lbm::Boundary::Pressure}}};
const std::array<Choice<lbm::Weighting>, 2> kWeightings{
    {{"nt", lbm::Weighting::NobleTorczynski}, {"linear", lbm::Weighting::Linear}}};

// Maps a case-insensitive string onto one of the choices; anything else is a ConfigError that
// names the parameter, the value given and the allowed choices.
template <class E, size_t N>
E parse_choice(py::handle value, const std::string& param,
               const std::array<Choice<E>, N>& choices) {
    std::string allowed;
    for (size_t k = 0; k < N; ++k)
        allowed += (k ? ", '" : "'") + std::string(choices[k].name) + "'";
    if (!py::isinstance<py::str>(value))
        throw ConfigError(param + " = " + repr_of(value) +
                          " is not allowed: expected a string, one of " + allowed +
                          " (case-insensitive)");
    const std::string s = lower(value.cast<std::string>());
    for (const auto& c : choices)
        if (s == c.name) return c.value;
    throw ConfigError(param + " = " + repr_of(value) + " is not allowed: choose one of " + allowed +
                      " (case-insensitive)");
}

template <class E, size_t N>
const char* choice_name(E value, const std::array<Choice<E>, N>& choices) {
    for (const auto& c : choices)
        if (c.value == value) return c.name;
    return "unknown";
}

// A sequence of exactly three integers (nx, ny, nz). Sizes < 1 are left to lbm::validate, which
// names the offending dimension.
std::array<int, 3> parse_shape(py::handle obj) {
    const std::string expected = "expected a sequence of three integers (nx, ny, nz), in cells";
    if (py::isinstance<py::str>(obj) || py::isinstance<py::bytes>(obj) ||
        !py::isinstance<py::sequence>(obj))
        throw ConfigError("shape = " + repr_of(obj) + " is not allowed: " + expected);
    const auto seq = py::reinterpret_borrow<py::sequence>(obj);
    const size_t len = seq.size();
    if (len != 3)
        throw ConfigError("shape = " + repr_of(obj) + " has " + std::to_string(len) +
                          " entries and is not allowed: " + expected);
    std::array<int, 3> shape{};
    for (size_t k = 0; k < 3; ++k) {
        const py::object item = seq[k];
        const std::string name = "shape[" + std::to_string(k) + "] (" + kAxis[k] + ")";
        PyObject* as_int = PyNumber_Index(item.ptr());
        if (as_int == nullptr) {
            PyErr_Clear();
            throw ConfigError(name + " = " + repr_of(item) +
                              " is not allowed: each dimension must be an integer number of cells");
        }
        const auto owned = py::reinterpret_steal<py::object>(as_int);
        int overflow = 0;
        const long long v = PyLong_AsLongLongAndOverflow(owned.ptr(), &overflow);
        if (overflow != 0 || v > INT_MAX || v < INT_MIN)
            throw ConfigError(name + " = " + repr_of(item) +
                              " is not allowed: the dimension is too large for the lattice");
        shape[k] = static_cast<int>(v);
    }
    return shape;
}

// Any array-like of numbers; a value NumPy cannot turn into float64 is a ConfigError.
DArray as_double_array(py::handle obj, const std::string& param, const std::string& expected) {
    auto a = DArray::ensure(obj);  // ensure() clears the Python error when conversion fails
    if (!a)
        throw ConfigError(param + " = " + repr_of(obj) + " is not allowed: expected " + expected);
    return a;
}

std::vector<Index> shape_of(const py::array& a) {
    std::vector<Index> s(static_cast<size_t>(a.ndim()));
    for (size_t k = 0; k < s.size(); ++k) s[k] = a.shape(static_cast<Index>(k));
    return s;
}

void require_shape(const py::array& a, const std::string& param, const std::vector<Index>& expected,
                   const std::string& meaning) {
    if (shape_of(a) != expected)
        throw ConfigError(param + " has shape " + tuple_str(shape_of(a)) +
                          " and is not allowed: expected " + meaning + " = " + tuple_str(expected));
}

// Three numbers (lists, tuples and 1-D arrays are accepted).
std::array<double, 3> parse_vec3(py::handle obj, const std::string& param) {
    const std::string expected = "three numbers (x, y, z)";
    const DArray a = as_double_array(obj, param, expected);
    if (a.ndim() != 1 || a.shape(0) != 3)
        throw ConfigError(param + " = " + repr_of(obj) + " is not allowed: expected " + expected);
    const auto r = a.unchecked<1>();
    return {r(0), r(1), r(2)};
}

// Hands a std::vector to NumPy without copying; the array keeps the vector alive.
template <class T>
py::array_t<T> owning_array(std::vector<T>&& v, std::vector<Index> shape,
                            std::vector<Index> strides) {
    std::unique_ptr<std::vector<T>> holder(new std::vector<T>(std::move(v)));
    py::capsule owner(holder.get(), [](void* p) { delete static_cast<std::vector<T>*>(p); });
    std::vector<T>* raw = holder.release();
    return py::array_t<T>(std::move(shape), std::move(strides), raw->data(), owner);
}

// ------------------------------------------------------------------------------------------------
// The lattice object seen from Python.

class Lattice {
public:
    Lattice(const lbm::LatticeConfig& config, lbm::Precision precision)
        : impl_(lbm::make_lattice(config, precision)),
          nx_(config.shape[0]),
          ny_(config.shape[1]),
          nz_(config.shape[2]) {}

    // Locks the lattice against use from other threads. Waiting for the lock happens without the
    // GIL (the thread that holds the lock may be waiting for the GIL itself). The mutex is
    // recursive so that Python code run by this thread while it holds the lock (signal handlers,
    // finalisers run by the garbage collector) can still use the lattice.
    std::unique_lock<std::recursive_mutex> lock() {
        std::unique_lock<std::recursive_mutex> lk(mutex_, std::try_to_lock);
        if (!lk.owns_lock()) {
            py::gil_scoped_release release;
            lk.lock();
        }
        return lk;
    }

    lbm::LatticeBase& impl() { return *impl_; }
    Index nx() const { return nx_; }
    Index ny() const { return ny_; }
    Index nz() const { return nz_; }
    Index cells() const { return nx_ * ny_ * nz_; }
    Index cell(Index x, Index y, Index z) const { return x + nx_ * (y + ny_ * z); }
    std::vector<Index> grid() const { return {nx_, ny_, nz_}; }
    // Strides (bytes) of an (nx, ny, nz) array stored x fastest.
    std::vector<Index> grid_strides(Index item) const {
        return {item, item * nx_, item * nx_ * ny_};
    }

private:
    std::unique_ptr<lbm::LatticeBase> impl_;
    std::recursive_mutex mutex_;
    Index nx_, ny_, nz_;
};

std::unique_ptr<Lattice> make_lattice(const py::object& shape, double tau,
                                      const py::object& collision, double magic,
                                      const py::object& precision, const py::object& boundary,
                                      double rho_low, double rho_high, const py::object& body_force,
                                      double rho_min, double rho_max,
                                      const py::object& weighting, bool link_velocity,
                                      bool skip_interior) {
    lbm::LatticeConfig cfg;
    cfg.shape = parse_shape(shape);
    cfg.tau = tau;
    cfg.collision = parse_choice(collision, "collision", kCollisions);
    cfg.magic = magic;
    const lbm::Precision prec = parse_choice(precision, "precision", kPrecisions);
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
        for (size_t k = 0; k < 3; ++k)
            cfg.boundary[k] = parse_choice(
                seq[k], "boundary[" + std::to_string(k) + "] (" + kAxis[k] + ")", kBoundaries);
    }
    cfg.rho_low = rho_low;
    cfg.rho_high = rho_high;
    cfg.body_force = parse_vec3(body_force, "body_force");
    cfg.rho_min = rho_min;
    cfg.rho_max = rho_max;
    cfg.weighting = parse_choice(weighting, "weighting", kWeightings);
    cfg.link_velocity = link_velocity;
    cfg.skip_interior_cells = skip_interior;
    lbm::validate(cfg);  // ConfigError naming the parameter, before anything is allocated
    return std::make_unique<Lattice>(cfg, prec);
}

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
                        throw ConfigError("rho" + index_str({x, y, z}) + " = " + fmt(v) +
                                          " is not allowed: the initial density (lattice units) "
                                          "must be finite and lie in (rho_min, rho_max) = (" +
                                          fmt(rho_min) + ", " + fmt(rho_max) + ")");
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
                            throw ConfigError("u" + index_str({x, y, z, k}) + " = " + fmt(v) +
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

void step(Lattice& L, long n) {
    if (n < 0)
        throw ConfigError("n = " + std::to_string(n) +
                          " is not allowed: the number of steps must be >= 0");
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
    py::dict out;
    out["mass"] = d.mass;
    out["momentum"] = py::make_tuple(d.momentum[0], d.momentum[1], d.momentum[2]);
    out["max_speed"] = d.max_speed;
    out["max_mach"] = d.max_mach;
    out["fluid_cells"] = d.fluid_cells;
    return out;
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
                        throw ConfigError("f" + index_str({i, x, y, z}) + " = " + fmt(v) +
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

void set_lattice_state(Lattice& L, const py::object& s_obj) {
    const DArray a = as_double_array(s_obj, "state", "a flat array from Lattice.state()");
    if (a.ndim() != 1 || a.shape(0) != static_cast<Index>(Q * L.cells()))
        throw ConfigError("state has shape " + std::to_string(a.ndim() == 1 ? a.shape(0) : -1) +
                          " is not allowed: give the flat array of 19 x cells values that state() returned");
    const auto r = a.unchecked<1>();
    std::vector<double> s(static_cast<size_t>(a.shape(0)));
    for (Index k = 0; k < a.shape(0); ++k) s[static_cast<size_t>(k)] = r(k);
    auto lk = L.lock();
    py::gil_scoped_release release;
    L.impl().set_state(s);
}

void write_vti(Lattice& L, const py::object& path, double spacing, const py::object& origin) {
    const std::string p = py::module_::import("os").attr("fspath")(path).cast<std::string>();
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

// ------------------------------------------------------------------------------------------------
// Spheres in the lattice (partially saturated cells).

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
                throw ConfigError(param + index_str({i, k}) + " = " + fmt(x) +
                                  " is not allowed: every component must be finite");
            v[static_cast<size_t>(3 * i + k)] = x;
        }
    return v;
}

void set_particles(Lattice& L, const py::object& pos_obj, const py::object& radius_obj,
                   const py::object& vel_obj, const py::object& omega_obj) {
    // The number of spheres n comes from pos; every other argument must match it. Everything is
    // checked before the C++ call, so that a bad value leaves the lattice untouched.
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
                throw ConfigError("radius" + index_str({i}) + " = " + fmt(v) +
                                  " is not allowed: a sphere radius (lattice units, cells) must "
                                  "be finite and > 0");
            p.radius[static_cast<size_t>(i)] = v;
        }
    }

    if (vel_obj.is_none())
        p.vel.assign(static_cast<size_t>(3 * n), 0.0);
    else
        p.vel = parse_rows3(vel_obj, "vel", n, "one velocity (x, y, z) per sphere");
    for (Index i = 0; i < n; ++i) {
        const double* v = &p.vel[static_cast<size_t>(3 * i)];
        const double speed = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        if (!(speed < 1.0))
            throw ConfigError("vel" + index_str({i}) + " = (" + fmt(v[0]) + ", " + fmt(v[1]) +
                              ", " + fmt(v[2]) + ") has speed " + fmt(speed) +
                              " cells per step and is not allowed: a sphere must move less than "
                              "one cell per lattice time step (and should stay below about 0.1 "
                              "for low Mach numbers); use a smaller lattice time step");
    }
    if (omega_obj.is_none())
        p.omega.assign(static_cast<size_t>(3 * n), 0.0);
    else
        p.omega = parse_rows3(omega_obj, "omega", n, "one angular velocity (x, y, z) per sphere");

    auto lk = L.lock();
    py::gil_scoped_release release;
    L.impl().set_particles(p);  // its own ConfigError (if any) reaches Python as ConfigError
}

// A copy of 3 values per sphere as an (n, 3) float64 array.
py::array_t<double> per_particle(Lattice& L, bool torques) {
    std::vector<double> v;
    {
        auto lk = L.lock();
        v = torques ? L.impl().particle_torques() : L.impl().particle_forces();
    }
    const Index d = sizeof(double);
    const Index n = static_cast<Index>(v.size() / 3);
    return owning_array(std::move(v), {n, 3}, {3 * d, d});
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
    s << ", precision='" << choice_name(L.impl().precision(), kPrecisions) << "', boundary=('"
      << choice_name(c.boundary[0], kBoundaries) << "', '"
      << choice_name(c.boundary[1], kBoundaries) << "', '"
      << choice_name(c.boundary[2], kBoundaries) << "'), steps=" << L.impl().steps_done() << ")";
    return s.str();
}

// ------------------------------------------------------------------------------------------------
// D3Q19 descriptor.

py::array_t<double> d3q19_weights() {
    py::array_t<double> w(Q);
    auto r = w.mutable_unchecked<1>();
    for (Index i = 0; i < Q; ++i) r(i) = lbm::D3Q19::w[static_cast<size_t>(i)];
    return w;
}

py::array_t<std::int64_t> d3q19_velocities() {
    py::array_t<std::int64_t> c({Index{Q}, Index{3}});
    auto r = c.mutable_unchecked<2>();
    for (Index i = 0; i < Q; ++i)
        for (Index k = 0; k < 3; ++k)
            r(i, k) = lbm::D3Q19::c[static_cast<size_t>(i)][static_cast<size_t>(k)];
    return c;
}

py::array_t<std::int64_t> d3q19_opposite() {
    py::array_t<std::int64_t> o(Q);
    auto r = o.mutable_unchecked<1>();
    for (Index i = 0; i < Q; ++i) r(i) = lbm::D3Q19::opp(static_cast<int>(i));
    return o;
}

// ------------------------------------------------------------------------------------------------
// Documentation of the conversions of UnitConverter: name, quantity and SI unit.

struct Conversion {
    const char* quantity;  // e.g. "velocity"
    const char* unit;      // SI unit
    const char* arg;       // name of the SI argument; the lattice one gets "_lat" appended
    double (lbm::UnitConverter::*to_lattice)(double) const;
    double (lbm::UnitConverter::*to_si)(double) const;
};

const Conversion kConversions[] = {
    {"length", "m", "x", &lbm::UnitConverter::length_to_lattice, &lbm::UnitConverter::length_to_si},
    {"time", "s", "t", &lbm::UnitConverter::time_to_lattice, &lbm::UnitConverter::time_to_si},
    {"velocity", "m/s", "u", &lbm::UnitConverter::velocity_to_lattice,
     &lbm::UnitConverter::velocity_to_si},
    {"acceleration", "m/s^2", "a", &lbm::UnitConverter::acceleration_to_lattice,
     &lbm::UnitConverter::acceleration_to_si},
    {"force", "N", "f", &lbm::UnitConverter::force_to_lattice, &lbm::UnitConverter::force_to_si},
    {"torque", "N m", "t", &lbm::UnitConverter::torque_to_lattice,
     &lbm::UnitConverter::torque_to_si},
    {"pressure", "Pa", "p", &lbm::UnitConverter::pressure_to_lattice,
     &lbm::UnitConverter::pressure_to_si},
    {"force_density", "N/m^3", "f", &lbm::UnitConverter::force_density_to_lattice,
     &lbm::UnitConverter::force_density_to_si},
    {"density", "kg/m^3", "r", &lbm::UnitConverter::density_to_lattice,
     &lbm::UnitConverter::density_to_si},
    {"viscosity", "m^2/s", "v", &lbm::UnitConverter::viscosity_to_lattice,
     &lbm::UnitConverter::viscosity_to_si},
    {"mass", "kg", "m", &lbm::UnitConverter::mass_to_lattice, &lbm::UnitConverter::mass_to_si},
};

std::string conversion_note(const std::string& quantity) {
    if (quantity == "pressure")
        return " Only pressure differences are meaningful: in lattice units p = cs^2 rho, and the "
               "reference pressure is not represented.";
    if (quantity == "force_density")
        return " A force density is a body force per volume, the quantity Lattice.body_force "
               "takes.";
    if (quantity == "density") return " The fluid density rho maps to 1.";
    return "";
}

std::string with_spaces(std::string s) {
    for (auto& ch : s)
        if (ch == '_') ch = ' ';
    return s;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
    m.doc() =
        "Compiled core of yadelbm: a D3Q19 lattice Boltzmann solver (BGK or TRT collision, "
        "periodic, wall and pressure boundaries, Guo body forcing, spheres as partially saturated "
        "cells) in single or double precision, and the conversion between SI units and lattice units. Import it through the "
        "package, `import yadelbm`.";

    // -- Exceptions ------------------------------------------------------------------------------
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

    // -- Threads ---------------------------------------------------------------------------------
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

    // -- D3Q19 descriptor ------------------------------------------------------------------------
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

    // -- Lattice ---------------------------------------------------------------------------------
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
    (anti-bounce-back imposing rho_low on the low face and rho_high on the high face). At most
    one axis may be 'pressure'.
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
    If True (the default), cells deep inside a sphere (fully covered, with all 18 neighbours
    fully covered) are not updated, which saves work without changing the force on the sphere.

Spheres (partially saturated cells) are placed with set_particles; the hydrodynamic force and
torque on each of them after every step are in particle_forces() and particle_torques().

Raises
------
ConfigError
    For any parameter outside its allowed range; the message names the parameter.

The lattice starts at rest with density 1 everywhere and no solid cells.
)doc");

    lattice.def(py::init(&make_lattice), py::arg("shape"), py::arg("tau"),
                py::arg("collision") = "bgk", py::arg("magic") = 3.0 / 16.0,
                py::arg("precision") = "double",
                py::arg("boundary") = py::make_tuple("periodic", "periodic", "periodic"),
                py::arg("rho_low") = 1.0, py::arg("rho_high") = 1.0,
                py::arg("body_force") = py::make_tuple(0.0, 0.0, 0.0), py::arg("rho_min") = 0.5,
                py::arg("rho_max") = 2.0, py::arg("weighting") = "nt",
                py::arg("link_velocity") = true, py::arg("skip_interior") = true,
                "Creates the lattice; see the class documentation for the parameters (all in "
                "lattice units).");

    lattice.def("set_solid", &set_solid, py::arg("mask"),
                "Marks solid cells. mask is an array of shape (nx, ny, nz) of bools or numbers; a "
                "non-zero entry makes the cell solid, zero makes it fluid, and NaN is refused. "
                "Solid cells are not updated and links into them bounce back (no slip half-way "
                "between the cells). Raises ConfigError for a wrong shape.");
    lattice.def_property_readonly("solid", &solid,
                                  "The solid mask as a new bool array of shape (nx, ny, nz); True "
                                  "marks a solid cell.");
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
        [](Lattice& L, double rho_low, double rho_high) {
            auto lk = L.lock();
            L.impl().set_pressure(rho_low, rho_high);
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
    lattice.def("initialize", &initialize, py::arg("rho") = py::none(), py::arg("u") = py::none(),
                "Sets every cell to the equilibrium of the given density and velocity (lattice "
                "units) and resets the step counter to 0. rho is None (uniform density 1) or an "
                "array of shape (nx, ny, nz) with values in (rho_min, rho_max); u is None (at "
                "rest) or an array of shape (nx, ny, nz, 3). Any dtype and memory layout are "
                "accepted. A wrong shape or a non-finite or out-of-range value raises ConfigError "
                "and leaves the lattice unchanged.");
    lattice.def("step", &step, py::arg("n") = 1,
                "Advances the lattice by n >= 0 time steps (one step is one lattice time unit). "
                "The GIL is released while the C++ core runs, and signals such as Ctrl-C are "
                "served about every 0.1 s (an interrupted run keeps the steps it completed). "
                "Other threads that use this lattice meanwhile wait until the run ends. "
                "Raises InstabilityError, keeping the state of the last good step, when a density "
                "leaves (rho_min, rho_max) or becomes non-finite.");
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
                "widened to float64), flat: set_state(state()) restores the lattice bit for bit. "
                "For checkpoints.");
    lattice.def("set_state", &set_lattice_state, py::arg("state"),
                "Restores a state returned by state() on a lattice of the same shape and precision; "
                "anything else raises ConfigError and leaves the lattice unchanged.");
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
                "spacing or origin and OSError when the file cannot be written.");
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

    // -- Spheres (partially saturated cells) -------------------------------------------------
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
                "zero until the next step. A wrong shape, a non-finite value, a radius <= 0 or a "
                "speed >= 1 raises ConfigError naming the argument and leaves the lattice "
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
                "'update_seconds' (wall time of that update, in seconds).");
    lattice.def("solid_fraction", &solid_fraction,
                "Returns the solid fraction eps (dimensionless, 0 = fluid, 1 = fully solid) of "
                "every cell as a new float64 array of shape (nx, ny, nz): the volume fraction of "
                "the cell covered by the spheres, and 1 in cells marked solid by set_solid. Its "
                "sum is the solid volume in cells (lattice units).");
    lattice.def_property_readonly(
        "weighting",
        [](Lattice& L) {
            auto lk = L.lock();
            return std::string(choice_name(L.impl().config().weighting, kWeightings));
        },
        "The weighting function of the solid term in partially covered cells, 'nt' "
        "(Noble-Torczynski) or 'linear' (B = eps).");
    lattice.def_property_readonly(
        "link_velocity",
        [](Lattice& L) {
            auto lk = L.lock();
            return L.impl().config().link_velocity;
        },
        "True when the solid velocity of a sphere is evaluated at the link midpoints, False when "
        "it is evaluated at the cell centres.");
    lattice.def_property_readonly(
        "skip_interior",
        [](Lattice& L) {
            auto lk = L.lock();
            return L.impl().config().skip_interior_cells;
        },
        "True when cells deep inside a sphere (fully covered, with all neighbours fully "
        "covered) are skipped by the sweep.");
    lattice.def("__repr__", &lattice_repr);

    // -- UnitConverter ---------------------------------------------------------------------------
    py::class_<lbm::UnitConverter> uc(m, "UnitConverter", R"doc(
Conversion between SI units and the lattice units of the D3Q19 solver.

The lattice unit system is fixed by three SI scales: the lattice spacing dx (m), the time step dt
(s) and the fluid density rho (kg/m^3). The relaxation time follows from the kinematic viscosity
nu (m^2/s): nu_lat = nu dt / dx^2 and tau = 1/2 + 3 nu_lat. Build a converter with
UnitConverter.from_dt or UnitConverter.from_tau. Every conversion accepts a number or a NumPy
array and returns the same kind.
)doc");
    uc.def_static("from_dt", &lbm::UnitConverter::from_dt, py::arg("dx"), py::arg("nu"),
                  py::arg("rho"), py::arg("dt"),
                  "Builds the converter from the lattice spacing dx (m), the kinematic viscosity "
                  "nu (m^2/s), the fluid density rho (kg/m^3) and the time step dt (s). Every "
                  "argument must be finite and > 0 and the resulting tau must exceed 1/2; "
                  "otherwise ConfigError is raised naming the argument.");
    uc.def_static("from_tau", &lbm::UnitConverter::from_tau, py::arg("dx"), py::arg("nu"),
                  py::arg("rho"), py::arg("tau"),
                  "Builds the converter from the lattice spacing dx (m), the kinematic viscosity "
                  "nu (m^2/s), the fluid density rho (kg/m^3) and the relaxation time tau "
                  "(dimensionless, > 1/2); the time step is dt = (tau - 1/2) dx^2 / (3 nu) in s. "
                  "Bad arguments raise ConfigError naming the argument.");
    uc.def_property_readonly("dx", &lbm::UnitConverter::dx, "The lattice spacing in m.");
    uc.def_property_readonly("dt", &lbm::UnitConverter::dt, "The time step in s.");
    uc.def_property_readonly("nu", &lbm::UnitConverter::nu, "The kinematic viscosity in m^2/s.");
    uc.def_property_readonly("rho", &lbm::UnitConverter::rho, "The fluid density in kg/m^3.");
    uc.def_property_readonly("tau", &lbm::UnitConverter::tau,
                             "The relaxation time, dimensionless (lattice units).");
    uc.def_property_readonly("nu_lattice", &lbm::UnitConverter::nu_lattice,
                             "The kinematic viscosity in lattice units, nu dt / dx^2 = (tau - "
                             "1/2)/3.");
    uc.def_property_readonly("tau_excess", &lbm::UnitConverter::tau_excess,
                             "tau - 1/2, dimensionless, kept separately so that it keeps its "
                             "digits when it is far smaller than tau.");
    uc.attr("comfortable_tau") = lbm::UnitConverter::comfortable_tau;
    for (const Conversion& c : kConversions) {
        const std::string q = c.quantity;
        const std::string words = with_spaces(q);
        const std::string note = conversion_note(q);
        const std::string article =
            std::string("aeiou").find(q[0]) != std::string::npos ? "an " : "a ";
        const std::string tail = ". Takes a number or an array and returns the same kind." + note;
        const std::string to_lat = "Converts " + article + words + " from SI units (" + c.unit +
                                   ") to lattice units" + tail;
        const std::string to_si = "Converts " + article + words +
                                  " from lattice units to SI units (" + c.unit + ")" + tail;
        const std::string arg_lat = std::string(c.arg) + "_lat";
        // pybind11 copies names and docstrings, so temporaries are fine here.
        uc.def((q + "_to_lattice").c_str(), py::vectorize(c.to_lattice), py::arg(c.arg),
               to_lat.c_str());
        uc.def((q + "_to_si").c_str(), py::vectorize(c.to_si), py::arg(arg_lat.c_str()),
               to_si.c_str());
    }
    uc.def("mach", py::vectorize(&lbm::UnitConverter::mach), py::arg("u"),
           "Returns the lattice Mach number |u_lat| / cs (dimensionless, cs = sqrt(1/3)) of an SI "
           "velocity u in m/s. Takes a number or an array and returns the same kind.");
    uc.def(
        "stability_warnings",
        [](const lbm::UnitConverter& self, const py::object& collision) {
            return self.stability_warnings(parse_choice(collision, "collision", kCollisions));
        },
        py::arg("collision") = "bgk",
        "Returns advice about the relaxation time for the collision operator 'bgk' or 'trt' as a "
        "list of str; the list is empty when tau is comfortable.");
    uc.def("velocity_warnings", &lbm::UnitConverter::velocity_warnings, py::arg("u"),
           "Returns advice about a characteristic SI velocity u (m/s) as a list of str: a warning "
           "about compressibility above Mach 0.1 and about invalidity above Mach 0.3; the list is "
           "empty below Mach 0.1.");
    uc.def("describe", &lbm::UnitConverter::describe,
           "Returns one line with dx (m), dt (s), nu (m^2/s), rho (kg/m^3), tau and tau - 1/2.");
    uc.def("__repr__", [](const lbm::UnitConverter& self) {
        return py::str("UnitConverter.from_dt(dx={!r}, nu={!r}, rho={!r}, dt={!r})")
            .format(self.dx(), self.nu(), self.rho(), self.dt())
            .cast<std::string>();
    });
}
