// Python binding of the detachment indicators (pkg/src/analysis.hpp): the module yadelbm._analysis.
//
// Conventions of the binding:
//  - Arrays in are any array-like of numbers (any dtype convertible to float64, any strides);
//    arrays out are new NumPy arrays. Vectors are the last axis (length 3).
//  - Every force acts ON the particle p; normal_p_to_q points from p towards its neighbour
//    (doc/detachment.md explains how to fill these from YADE's interactions).
//  - Bad input raises ConfigError (a ValueError) naming the argument, the value given and what is
//    allowed. It is yadelbm.ConfigError, the same class the lattice core raises, when
//    yadelbm._core can be imported, and a class of this module otherwise.
//  - The batch function and tmsd release the GIL while they compute (OpenMP inside).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <cstdint>
#include <exception>
#include <limits>
#include <string>
#include <vector>

#include "analysis.hpp"
#include "lbm/format.hpp"

namespace py = pybind11;
namespace an = yadelbm::analysis;

namespace {

using an::InputError;
using an::Vec3;
using Index = py::ssize_t;
using CArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// The Python exception class InputError is translated into (a strong reference kept for the life
// of the process: exception classes are never collected, and this avoids a destructor running
// after the interpreter is finalised).
PyObject* g_config_error = nullptr;

std::string repr_of(py::handle h) { return py::repr(h).cast<std::string>(); }

std::string shape_str(const py::array& a) {
    std::string s = "(";
    for (Index k = 0; k < a.ndim(); ++k) s += (k ? ", " : "") + std::to_string(a.shape(k));
    if (a.ndim() == 1) s += ",";
    return s + ")";
}

CArray as_array(py::handle obj, const std::string& name, const std::string& expected) {
    auto a = CArray::ensure(obj);  // clears the Python error when the conversion fails
    if (!a) throw InputError(name + " = " + repr_of(obj) + " is not allowed: expected " + expected);
    return a;
}

double as_number(py::handle obj, const std::string& name, const std::string& expected) {
    if (py::isinstance<py::str>(obj) || py::isinstance<py::bytes>(obj))
        throw InputError(name + " = " + repr_of(obj) + " is not allowed: expected " + expected);
    try {
        return py::cast<double>(obj);
    } catch (const py::cast_error&) {
        throw InputError(name + " = " + repr_of(obj) + " is not allowed: expected " + expected);
    }
}

// (M, 3) array of vectors; M < 0: any M (returned through M).
CArray as_vectors(py::handle obj, const std::string& name, Index& m, const std::string& meaning) {
    const std::string expected = "an array of shape (" + (m < 0 ? std::string("M") : std::to_string(m)) +
                                 ", 3): " + meaning;
    CArray a = as_array(obj, name, expected);
    if (a.ndim() != 2 || a.shape(1) != 3 || (m >= 0 && a.shape(0) != m))
        throw InputError(name + " has shape " + shape_str(a) + " and is not allowed: expected " +
                         expected);
    m = a.shape(0);
    return a;
}

Vec3 as_vec3(py::handle obj, const std::string& name) {
    const std::string expected = "three numbers (x, y, z)";
    CArray a = as_array(obj, name, expected);
    if (a.ndim() != 1 || a.shape(0) != 3)
        throw InputError(name + " has shape " + shape_str(a) + " and is not allowed: expected " +
                         expected);
    const double* d = a.data();
    return {d[0], d[1], d[2]};
}

Vec3 row(const CArray& a, Index i) {
    const double* d = a.data() + 3 * i;
    return {d[0], d[1], d[2]};
}

// A per-contact coefficient: a number (the same for every contact) or an array of shape (M,).
// A single number is checked here, so that the message names it without an index.
struct Coefficient {
    CArray array;
    double value = 0.0;
    bool scalar = true;
    double operator[](Index i) const { return scalar ? value : array.data()[i]; }
};

Coefficient as_coefficient(py::handle obj, const std::string& name, Index m, bool strictly_positive,
                           const std::string& meaning) {
    const std::string range = strictly_positive ? "> 0" : ">= 0";
    const std::string expected = "a finite number " + range + " or an array of shape (" +
                                 std::to_string(m) + ",) of them (" + meaning + ")";
    Coefficient c;
    c.array = as_array(obj, name, expected);
    if (c.array.ndim() == 0) {
        c.value = c.array.data()[0];
        if (!std::isfinite(c.value) || (strictly_positive ? !(c.value > 0.0) : c.value < 0.0))
            throw InputError(name + " = " + lbm::fmt(c.value) + " is not allowed: expected " + expected);
        return c;
    }
    if (c.array.ndim() != 1 || c.array.shape(0) != m)
        throw InputError(name + " has shape " + shape_str(c.array) +
                         " and is not allowed: expected " + expected);
    c.scalar = false;
    return c;
}

an::IndexOptions as_options(py::handle fn_min, py::handle sliding_tol) {
    an::IndexOptions opt;
    opt.fn_min = as_number(fn_min, "fn_min", "a finite number >= 0 (force units)");
    opt.sliding_tol = as_number(sliding_tol, "sliding_tol", "a number in [0, 1)");
    return opt;  // ranges are checked by the core
}

py::array_t<std::int32_t> int_array(Index n) { return py::array_t<std::int32_t>(n); }

// ---- the functions -------------------------------------------------------------------------------

py::object sliding_index(py::handle fn_on_p, py::handle ft_on_p, py::handle normal_p_to_q,
                         py::handle kn, py::handle kt, py::handle tanphi, py::handle m,
                         py::handle fn_min, py::handle sliding_tol, bool with_state) {
    an::Contact c;
    c.fn_on_p = as_vec3(fn_on_p, "fn_on_p");
    c.ft_on_p = as_vec3(ft_on_p, "ft_on_p");
    c.normal_p_to_q = as_vec3(normal_p_to_q, "normal_p_to_q");
    c.kn = as_number(kn, "kn", "a finite number >= 0 (the normal stiffness)");
    c.kt = as_number(kt, "kt", "a finite number >= 0 (the tangential stiffness)");
    c.tanphi = as_number(tanphi, "tanphi", "a finite number > 0 (the friction coefficient)");
    const Vec3 dir = as_vec3(m, "m");
    const an::IndexOptions opt = as_options(fn_min, sliding_tol);
    an::ContactState state = an::kLoaded;
    const double p = an::sliding_index(c, dir, &state, opt);
    if (with_state) return py::make_tuple(p, static_cast<int>(state));
    return py::float_(p);
}

double mobilisation(py::handle fn_on_p, py::handle ft_on_p, py::handle normal_p_to_q,
                    py::handle tanphi, py::handle fn_min) {
    an::Contact c;
    c.fn_on_p = as_vec3(fn_on_p, "fn_on_p");
    c.ft_on_p = as_vec3(ft_on_p, "ft_on_p");
    c.normal_p_to_q = as_vec3(normal_p_to_q, "normal_p_to_q");
    c.tanphi = as_number(tanphi, "tanphi", "a finite number > 0 (the friction coefficient)");
    an::IndexOptions opt;
    opt.fn_min = as_number(fn_min, "fn_min", "a finite number >= 0 (force units)");
    return an::mobilisation(c, opt);
}

py::dict particle_indices(py::handle offsets, py::handle fn_on_p, py::handle ft_on_p,
                          py::handle normal_p_to_q, py::handle kn, py::handle kt, py::handle tanphi,
                          py::handle fluid_force, py::handle fn_min, py::handle sliding_tol) {
    // offsets: integers, shape (n + 1,).
    const std::string off_expected =
        "an integer array of shape (n_particles + 1,): the contacts of particle i are rows "
        "offsets[i] .. offsets[i+1] of the contact arrays";
    py::array off = py::array::ensure(offsets);
    if (!off) throw InputError("offsets = " + repr_of(offsets) + " is not allowed: expected " + off_expected);
    if (off.ndim() != 1 || off.shape(0) < 1)
        throw InputError("offsets has shape " + shape_str(off) + " and is not allowed: expected " +
                         off_expected);
    if (off.size() > 0 && off.dtype().kind() != 'i' && off.dtype().kind() != 'u')
        throw InputError("offsets has dtype " + repr_of(off.dtype()) +
                         " and is not allowed: expected " + off_expected);
    const auto off64 = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(off);
    const Index n = off.shape(0) - 1;

    Index m = -1;
    const CArray fn = as_vectors(fn_on_p, "fn_on_p", m, "normal contact force on p, one row per contact");
    const CArray ft = as_vectors(ft_on_p, "ft_on_p", m, "tangential contact force on p, one row per contact");
    const CArray nq = as_vectors(normal_p_to_q, "normal_p_to_q", m,
                                 "contact normal from p towards its neighbour, one row per contact");
    const Coefficient ckn = as_coefficient(kn, "kn", m, false, "the normal stiffness");
    const Coefficient ckt = as_coefficient(kt, "kt", m, false, "the tangential stiffness");
    const Coefficient ctan = as_coefficient(tanphi, "tanphi", m, true, "the friction coefficient");
    Index nf = n;
    const CArray ff = as_vectors(fluid_force, "fluid_force", nf,
                                 "fluid force on each particle, n_particles = len(offsets) - 1");
    const an::IndexOptions opt = as_options(fn_min, sliding_tol);

    std::vector<an::Contact> contacts(static_cast<size_t>(m));
    for (Index k = 0; k < m; ++k) {
        an::Contact& c = contacts[static_cast<size_t>(k)];
        c.fn_on_p = row(fn, k);
        c.ft_on_p = row(ft, k);
        c.normal_p_to_q = row(nq, k);
        c.kn = ckn[k];
        c.kt = ckt[k];
        c.tanphi = ctan[k];
    }
    std::vector<Vec3> forces(static_cast<size_t>(n));
    for (Index i = 0; i < n; ++i) forces[static_cast<size_t>(i)] = row(ff, i);

    auto delta = int_array(n), cn = int_array(n), unloaded = int_array(n), sliding = int_array(n);
    py::array_t<double> cr(n), p(m);
    py::array_t<std::uint8_t> state(m);
    an::BatchOutput out;
    out.delta = delta.mutable_data();
    out.cn = cn.mutable_data();
    out.unloaded = unloaded.mutable_data();
    out.sliding = sliding.mutable_data();
    out.cr = cr.mutable_data();
    out.p = p.mutable_data();
    out.state = state.mutable_data();
    {
        py::gil_scoped_release release;
        an::particle_indices(off64.data(), static_cast<size_t>(n), contacts.data(),
                             static_cast<size_t>(m), forces.data(), out, opt);
    }
    py::dict r;
    r["delta"] = delta;
    r["cn"] = cn;
    r["cr"] = cr;
    r["unloaded"] = unloaded;
    r["sliding"] = sliding;
    r["p"] = p;
    r["state"] = state;
    return r;
}

py::array_t<double> tmsd(py::handle positions) {
    const std::string expected =
        "an array of shape (T, N, 3): positions of N >= 1 particles at T >= 1 record times, "
        "the first time being the reference r(0)";
    const CArray a = as_array(positions, "positions", expected);
    if (a.ndim() != 3 || a.shape(2) != 3 || a.shape(0) < 1 || a.shape(1) < 1)
        throw InputError("positions has shape " + shape_str(a) + " and is not allowed: expected " +
                         expected);
    const Index t = a.shape(0);
    py::array_t<double> out(t);
    double* o = out.mutable_data();
    {
        py::gil_scoped_release release;
        an::tmsd(a.data(), static_cast<size_t>(t), static_cast<size_t>(a.shape(1)), o);
    }
    return out;
}

double loglog_slope(py::handle t, py::handle y, py::handle t_min, py::handle t_max) {
    const std::string expected = "a 1-D array of numbers";
    const CArray ta = as_array(t, "t", expected);
    const CArray ya = as_array(y, "y", expected);
    if (ta.ndim() != 1)
        throw InputError("t has shape " + shape_str(ta) + " and is not allowed: expected " + expected);
    if (ya.ndim() != 1 || ya.shape(0) != ta.shape(0))
        throw InputError("y has shape " + shape_str(ya) + " and is not allowed: expected shape (" +
                         std::to_string(ta.shape(0)) + ",), the shape of t");
    const double lo = as_number(t_min, "t_min", "a number");
    const double hi = as_number(t_max, "t_max", "a number");
    return an::loglog_fit(ta.data(), ya.data(), static_cast<size_t>(ta.shape(0)), lo, hi).slope;
}

}  // namespace

PYBIND11_MODULE(_analysis, m) {
    m.doc() =
        "Detachment indicators of yadelbm (paper Eqs. 13-16): sliding index P of a contact, "
        "Delta / CN / CR of particles (batch over CSR contact arrays), TMSD and its log-log "
        "slope. Forces act on the particle p; normal_p_to_q points from p to its neighbour. "
        "See doc/detachment.md.";

    // -- ConfigError: the package-wide class when the lattice core is there ---------------------
    try {
        py::object cls = py::module_::import("yadelbm._core").attr("ConfigError");
        g_config_error = cls.release().ptr();  // strong reference, kept (see g_config_error)
    } catch (const py::error_already_set&) {
        g_config_error = PyErr_NewExceptionWithDoc(
            "yadelbm._analysis.ConfigError",
            "Raised for an argument outside its allowed range; the message names the argument, "
            "the value given and what is allowed. A subclass of ValueError.",
            PyExc_ValueError, nullptr);
        if (!g_config_error) throw py::error_already_set();
    }
    m.attr("ConfigError") = py::handle(g_config_error);
    py::register_local_exception_translator([](std::exception_ptr e) {
        try {
            if (e) std::rethrow_exception(e);
        } catch (const InputError& err) {
            PyErr_SetString(g_config_error, err.what());
        }
    });

    // -- contact flags -----------------------------------------------------------------------------
    m.attr("LOADED") = static_cast<int>(an::kLoaded);
    m.attr("UNLOADED") = static_cast<int>(an::kUnloaded);
    m.attr("SLIDING") = static_cast<int>(an::kSliding);
    m.attr("UNSHEARED") = static_cast<int>(an::kUnsheared);
    m.attr("NO_DIRECTION") = static_cast<int>(an::kNoDirection);
    m.attr("SLIDING_TOL") = an::IndexOptions{}.sliding_tol;

    m.def("sliding_index", &sliding_index, py::arg("fn_on_p"), py::arg("ft_on_p"),
          py::arg("normal_p_to_q"), py::arg("kn"), py::arg("kt"), py::arg("tanphi"), py::arg("m"),
          py::kw_only(), py::arg("fn_min") = 0.0, py::arg("sliding_tol") = an::IndexOptions{}.sliding_tol,
          py::arg("with_state") = false,
          R"(Sliding index P (Eq. 16) of one contact of particle p pushed along m.

fn_on_p, ft_on_p: normal and tangential contact forces acting ON p (3 numbers each);
normal_p_to_q: contact normal from p towards the neighbour (normalised here);
kn, kt: current normal and tangential stiffnesses (>= 0); tanphi: friction coefficient (> 0);
m: direction of the fluid force on p (normalised here).

P = (1/tanphi)(|Ft|/N)[kn (m.m_i)/N - kt (t_i.m)/|Ft|], N = -fn_on_p.m_i, t_i = -Ft/|Ft|:
P < 0 the contact goes towards sliding or opening, P > 0 it is reinforced. Degenerate contacts
(N <= fn_min: P = 0, UNLOADED; |Ft| = 0: one-sided limit, UNSHEARED; |Ft| >= tanphi N (1 -
sliding_tol): SLIDING) are described in doc/detachment.md. with_state=True returns (P, flags).)");

    m.def("mobilisation", &mobilisation, py::arg("fn_on_p"), py::arg("ft_on_p"),
          py::arg("normal_p_to_q"), py::arg("tanphi"), py::kw_only(), py::arg("fn_min") = 0.0,
          "Friction mobilisation xi = |Ft| / (tanphi N) of a contact (0 when N <= fn_min).");

    m.def("particle_indices", &particle_indices, py::arg("offsets"), py::arg("fn_on_p"),
          py::arg("ft_on_p"), py::arg("normal_p_to_q"), py::arg("kn"), py::arg("kt"),
          py::arg("tanphi"), py::arg("fluid_force"), py::kw_only(), py::arg("fn_min") = 0.0,
          py::arg("sliding_tol") = an::IndexOptions{}.sliding_tol,
          R"(Delta, CN and CR (Eq. 15) of many particles, and P of each of their contacts.

offsets: integers, shape (n + 1,), offsets[0] = 0, non-decreasing, offsets[n] = M; the contacts
of particle i are rows offsets[i] .. offsets[i+1] of fn_on_p, ft_on_p, normal_p_to_q (M, 3).
kn, kt, tanphi: a number or shape (M,). fluid_force: (n, 3), the fluid force on each particle.
Returns a dict: delta, cn, unloaded, sliding (int32, (n,)), cr (float64, (n,)), p (float64,
(M,)), state (uint8 flags, (M,)). A particle with zero fluid force gets P = 0 on its contacts
(NO_DIRECTION), delta = 0 and cr = inf (0 if it has no loaded contact).)");

    m.def("tmsd", &tmsd, py::arg("positions"),
          "TMSD (Eq. 13): out[t] = mean_j |r_j(t) - r_j(0)|^2 from positions of shape (T, N, 3).");

    m.def("loglog_slope", &loglog_slope, py::arg("t"), py::arg("y"), py::arg("t_min") = 0.0,
          py::arg("t_max") = std::numeric_limits<double>::infinity(),
          "Least-squares slope of log y against log t over the points with t > 0 and "
          "t_min <= t <= t_max (y > 0 there; at least two distinct times).");
}
