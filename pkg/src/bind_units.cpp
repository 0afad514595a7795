// yadelbm._core: the UnitConverter class, between SI units and lattice units.
#include <string>
#include <utility>

#include "bindings.hpp"

namespace yadelbm::binding {

namespace {

// The conversions of UnitConverter, for their names and docstrings: quantity, SI unit, argument.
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

using Member = double (lbm::UnitConverter::*)(double) const;

// One conversion applied to a number (a float back) or to an array-like of numbers (a new
// float64 array of its shape back), as pybind11's vectorize would, but with the argument parsed
// here: anything that is not a number or an array of numbers is a ConfigError naming it.
py::object convert_each(const lbm::UnitConverter& self, Member f, const py::object& x, const std::string& arg) {
    const std::string expected = "a number or an array of numbers";
    if (!py::isinstance<py::array>(x) && !py::isinstance<py::sequence>(x))
        return py::float_((self.*f)(parse_number(x, arg, expected)));
    const DArray a = as_double_array(x, arg, expected);
    if (a.ndim() == 0) return py::float_((self.*f)(*a.data()));
    using CArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
    const CArray in = CArray::ensure(a);
    CArray out(shape_of(in));
    const double* src = in.data();
    double* dst = out.mutable_data();
    for (Index k = 0; k < in.size(); ++k) dst[k] = (self.*f)(src[k]);
    py::object result = std::move(out);
    return result;
}

// The SI scales of the factory functions.
double scale(const py::object& v, const char* name, const char* meaning) {
    return parse_number(v, name, meaning);
}

std::string with_spaces(std::string s) {
    for (auto& ch : s)
        if (ch == '_') ch = ' ';
    return s;
}

}  // namespace

void bind_units(py::module_& m) {
    py::class_<lbm::UnitConverter> uc(m, "UnitConverter", R"doc(
Conversion between SI units and the lattice units of the D3Q19 solver.

The lattice unit system is fixed by three SI scales: the lattice spacing dx (m), the time step dt
(s) and the fluid density rho (kg/m^3). The relaxation time follows from the kinematic viscosity
nu (m^2/s): nu_lat = nu dt / dx^2 and tau = 1/2 + 3 nu_lat. Build a converter with
UnitConverter.from_dt or UnitConverter.from_tau. Every conversion accepts a number or a NumPy
array and returns the same kind.
)doc");
    uc.def_static("from_dt",
                  [](const py::object& dx, const py::object& nu, const py::object& rho,
                     const py::object& dt) {
                      return lbm::UnitConverter::from_dt(
                          scale(dx, "dx", "the lattice spacing in m, > 0"),
                          scale(nu, "nu", "the kinematic viscosity in m^2/s, > 0"),
                          scale(rho, "rho", "the fluid density in kg/m^3, > 0"),
                          scale(dt, "dt", "the time step in s, > 0"));
                  },
                  py::arg("dx"), py::arg("nu"),
                  py::arg("rho"), py::arg("dt"),
                  "Builds the converter from the lattice spacing dx (m), the kinematic viscosity "
                  "nu (m^2/s), the fluid density rho (kg/m^3) and the time step dt (s). Every "
                  "argument must be finite and > 0 and the resulting tau must exceed 1/2; "
                  "otherwise ConfigError is raised naming the argument.");
    uc.def_static("from_tau",
                  [](const py::object& dx, const py::object& nu, const py::object& rho,
                     const py::object& tau) {
                      return lbm::UnitConverter::from_tau(
                          scale(dx, "dx", "the lattice spacing in m, > 0"),
                          scale(nu, "nu", "the kinematic viscosity in m^2/s, > 0"),
                          scale(rho, "rho", "the fluid density in kg/m^3, > 0"),
                          scale(tau, "tau", "the relaxation time, > 1/2"));
                  },
                  py::arg("dx"), py::arg("nu"),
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
        const Member to_lattice = c.to_lattice, to_si_f = c.to_si;
        const std::string arg = c.arg;
        uc.def((q + "_to_lattice").c_str(),
               [to_lattice, arg](const lbm::UnitConverter& self, const py::object& x) {
                   return convert_each(self, to_lattice, x, arg);
               },
               py::arg(c.arg), to_lat.c_str());
        uc.def((q + "_to_si").c_str(),
               [to_si_f, arg_lat](const lbm::UnitConverter& self, const py::object& x) {
                   return convert_each(self, to_si_f, x, arg_lat);
               },
               py::arg(arg_lat.c_str()), to_si.c_str());
    }
    uc.def("mach",
           [](const lbm::UnitConverter& self, const py::object& u) {
               return convert_each(self, &lbm::UnitConverter::mach, u, "u");
           },
           py::arg("u"),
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
    uc.def("velocity_warnings",
           [](const lbm::UnitConverter& self, const py::object& u) {
               return self.velocity_warnings(parse_number(u, "u", "a velocity in m/s"));
           },
           py::arg("u"),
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

}  // namespace yadelbm::binding
