// Parsing of the Python-side arguments of yadelbm._core (see convert.hpp).
#include "convert.hpp"

#include <cctype>
#include <climits>

#include "lbm/format.hpp"

namespace yadelbm::binding {

std::string repr_of(py::handle h) { return py::repr(h).cast<std::string>(); }

std::string lower(std::string s) {
    for (auto& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    return s;
}

std::string tuple_str(const std::vector<Index>& v) {
    std::string s = "(";
    for (std::size_t k = 0; k < v.size(); ++k) s += (k ? ", " : "") + std::to_string(v[k]);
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

namespace {

// NumPy's kind letter ('b', 'i', 'u', 'f', 'c', 'U', 'S', 'O', ...) of a NumPy array or scalar,
// 0 for any other object; ndim: the array's dimensions (0 for a scalar).
char numpy_kind(py::handle obj, Index& ndim) {
    ndim = 0;
    if (py::isinstance<py::array>(obj)) {
        const auto a = py::reinterpret_borrow<py::array>(obj);
        ndim = a.ndim();
        return a.dtype().kind();
    }
    static const py::handle generic = py::object(py::module_::import("numpy").attr("generic")).release();
    if (PyObject_IsInstance(obj.ptr(), generic.ptr()) == 1)
        return py::dtype::from_args(obj.attr("dtype")).kind();
    PyErr_Clear();
    return 0;
}

// Strings, bytes, bools and complex numbers are numbers to Python or NumPy in some places, never
// here.
bool never_a_number(py::handle obj) {
    return PyBool_Check(obj.ptr()) || PyUnicode_Check(obj.ptr()) || PyBytes_Check(obj.ptr()) ||
           PyComplex_Check(obj.ptr()) || obj.is_none();
}

std::string with_note(const std::string& what) { return what.empty() ? "" : " (" + what + ")"; }

}  // namespace

double parse_number(py::handle obj, const std::string& param, const std::string& allowed) {
    const auto refused = [&](const std::string& why) {
        return ConfigError(param + " = " + repr_of(obj) + " is not allowed: expected a real number" +
                           with_note(allowed) + why);
    };
    if (never_a_number(obj)) throw refused("");
    Index ndim = 0;
    const char kind = numpy_kind(obj, ndim);
    py::object value = py::reinterpret_borrow<py::object>(obj);
    if (kind != 0) {
        if (kind != 'i' && kind != 'u' && kind != 'f')
            throw refused(", not a NumPy value of kind '" + std::string(1, kind) + "'");
        if (ndim != 0) throw refused(", not an array of " + std::to_string(ndim) + " dimension(s)");
        value = obj.attr("item")();
    }
    const double v = PyFloat_AsDouble(value.ptr());
    if (v == -1.0 && PyErr_Occurred()) {
        const bool overflow = PyErr_ExceptionMatches(PyExc_OverflowError) != 0;
        PyErr_Clear();
        throw refused(overflow ? ", and this one is too large for a double" : "");
    }
    return v;
}

long long parse_integer(py::handle obj, const std::string& param, long long lo, long long hi,
                        const std::string& meaning, const std::string& note) {
    const auto refused = [&]() {
        return ConfigError(param + " = " + repr_of(obj) + " is not allowed: " + meaning +
                           " must be an integer in [" + std::to_string(lo) + ", " +
                           std::to_string(hi) + "]" + note);
    };
    if (never_a_number(obj) || PyFloat_Check(obj.ptr())) throw refused();
    Index ndim = 0;
    const char kind = numpy_kind(obj, ndim);
    py::object value = py::reinterpret_borrow<py::object>(obj);
    if (kind != 0) {
        if ((kind != 'i' && kind != 'u') || ndim != 0) throw refused();
        value = obj.attr("item")();
    }
    PyObject* index = PyNumber_Index(value.ptr());
    if (index == nullptr) {
        PyErr_Clear();
        throw refused();
    }
    const auto owned = py::reinterpret_steal<py::object>(index);
    int overflow = 0;
    const long long v = PyLong_AsLongLongAndOverflow(owned.ptr(), &overflow);
    if (v == -1 && PyErr_Occurred()) {
        PyErr_Clear();
        throw refused();
    }
    if (overflow != 0 || v < lo || v > hi) throw refused();
    return v;
}

bool parse_flag(py::handle obj, const std::string& param, const std::string& meaning) {
    const auto refused = [&]() {
        return ConfigError(param + " = " + repr_of(obj) + " is not allowed: expected True or False" +
                           with_note(meaning));
    };
    if (PyBool_Check(obj.ptr())) return obj.ptr() == Py_True;
    Index ndim = 0;
    const char kind = numpy_kind(obj, ndim);
    if (kind == 'b' && ndim == 0) return obj.attr("item")().ptr() == Py_True;
    if (PyLong_Check(obj.ptr()) || ((kind == 'i' || kind == 'u') && ndim == 0)) {
        try {
            return parse_integer(obj, param, 0, 1, "a flag given as a number") != 0;
        } catch (const ConfigError&) {
            throw refused();  // 2, -1: said as "True or False"
        }
    }
    throw refused();
}

std::string parse_path(py::handle obj, const std::string& param) {
    const std::string expected = " is not allowed: expected a file name (str, bytes or os.PathLike)";
    py::object encoded;
    try {
        encoded = py::module_::import("os").attr("fsencode")(obj);
    } catch (py::error_already_set& e) {
        if (!e.matches(PyExc_TypeError) && !e.matches(PyExc_ValueError) &&
            !e.matches(PyExc_UnicodeError))
            throw;
        throw ConfigError(param + " = " + repr_of(obj) + expected);
    }
    const std::string s = encoded.cast<std::string>();
    if (s.empty()) throw ConfigError(param + " = " + repr_of(obj) + expected + ", not empty");
    const std::size_t nul = s.find('\0');
    if (nul != std::string::npos)
        throw ConfigError(param + " = " + repr_of(obj) + expected + " without NUL characters (one is at " +
                          "position " + std::to_string(nul) + "; the system would write to the name cut there)");
    return s;
}

std::array<int, 3> parse_shape(py::handle obj) {
    const std::string expected = "expected a sequence of three integers (nx, ny, nz), in cells";
    if (py::isinstance<py::str>(obj) || py::isinstance<py::bytes>(obj) ||
        !py::isinstance<py::sequence>(obj))
        throw ConfigError("shape = " + repr_of(obj) + " is not allowed: " + expected);
    const auto seq = py::reinterpret_borrow<py::sequence>(obj);
    const std::size_t len = seq.size();
    if (len != 3)
        throw ConfigError("shape = " + repr_of(obj) + " has " + std::to_string(len) +
                          " entries and is not allowed: " + expected);
    std::array<int, 3> shape{};
    for (std::size_t k = 0; k < 3; ++k) {
        const py::object item = seq[k];
        const std::string name = "shape[" + std::to_string(k) + "] (" +
                                 lbm::axis_name(static_cast<int>(k)) + ")";
        if (PyBool_Check(item.ptr()))
            throw ConfigError(name + " = " + repr_of(item) +
                              " is not allowed: each dimension must be an integer number of cells, not a bool");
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
                              " is not allowed: each dimension must be an integer in [1, " +
                              std::to_string(INT_MAX) + "] cells (and the lattice at most 4e9 cells)");
        shape[k] = static_cast<int>(v);
    }
    return shape;
}

DArray as_double_array(py::handle obj, const std::string& param, const std::string& expected) {
    const auto refused = [&](const std::string& why) {
        return ConfigError(param + " = " + repr_of(obj) + " is not allowed: expected " + expected + why);
    };
    if (PyUnicode_Check(obj.ptr()) || PyBytes_Check(obj.ptr())) throw refused(", not a string");
    py::object arr;
    if (py::isinstance<py::array>(obj)) {
        arr = py::reinterpret_borrow<py::object>(obj);
    } else {
        try {
            static const py::handle asarray = py::object(py::module_::import("numpy").attr("asarray")).release();
            arr = asarray(obj);
        } catch (py::error_already_set& e) {
            if (!e.matches(PyExc_Exception)) throw;  // KeyboardInterrupt and the like go on
            throw refused("");
        }
    }
    const auto view = py::reinterpret_borrow<py::array>(arr);
    const char kind = view.dtype().kind();
    if (kind == 'U' || kind == 'S')
        throw refused(", not strings (dtype " + repr_of(view.dtype()) + ")");
    if (kind == 'c') throw refused(", not complex numbers (dtype " + repr_of(view.dtype()) + ")");
    if (kind == 'V' || kind == 'M' || kind == 'm')
        throw refused(", not values of dtype " + repr_of(view.dtype()));
    if (kind == 'O')
        for (const py::handle item : py::object(arr.attr("flat")))
            if (never_a_number(item) && !PyBool_Check(item.ptr()))
                throw refused(", and it holds " + repr_of(item) + ", which is not a number");
    auto a = DArray::ensure(arr);  // ensure() clears the Python error when conversion fails
    if (!a) throw refused("");
    return a;
}

std::vector<Index> shape_of(const py::array& a) {
    std::vector<Index> s(static_cast<std::size_t>(a.ndim()));
    for (std::size_t k = 0; k < s.size(); ++k) s[k] = a.shape(static_cast<Index>(k));
    return s;
}

void require_shape(const py::array& a, const std::string& param, const std::vector<Index>& expected,
                   const std::string& meaning) {
    if (shape_of(a) != expected)
        throw ConfigError(param + " has shape " + tuple_str(shape_of(a)) +
                          " and is not allowed: expected " + meaning + " = " + tuple_str(expected));
}

std::array<double, 3> parse_vec3(py::handle obj, const std::string& param) {
    const std::string expected = "three numbers (x, y, z)";
    const DArray a = as_double_array(obj, param, expected);
    if (a.ndim() != 1 || a.shape(0) != 3)
        throw ConfigError(param + " = " + repr_of(obj) + " is not allowed: expected " + expected);
    const auto r = a.unchecked<1>();
    return {r(0), r(1), r(2)};
}

}  // namespace yadelbm::binding
