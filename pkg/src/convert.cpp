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

DArray as_double_array(py::handle obj, const std::string& param, const std::string& expected) {
    auto a = DArray::ensure(obj);  // ensure() clears the Python error when conversion fails
    if (!a)
        throw ConfigError(param + " = " + repr_of(obj) + " is not allowed: expected " + expected);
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
