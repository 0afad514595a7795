// yadelbm._slab: the lattice in slabs over MPI ranks (lbm/slab.hpp) from Python, built with
// -DYADELBM_MPI=ON. Every method is collective: every rank of the communicator calls it, in the
// same order (the same script under mpirun). The communicator is an mpi4py one, passed by its
// Fortran handle (yadelbm.slab.SlabLattice does that).
#include <mpi.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "bindings.hpp"
#include "lbm/slab.hpp"

namespace yadelbm::binding {

namespace {

std::unique_ptr<lbm::SlabLattice> make_slabs(long comm_f, bool bitwise, const py::object& shape, const py::object& tau,
                                             const py::object& collision, const py::object& magic,
                                             const py::object& precision, const py::object& boundary,
                                             const py::object& rho_low, const py::object& rho_high,
                                             const py::object& body_force, const py::object& rho_min,
                                             const py::object& rho_max, const py::object& weighting,
                                             const py::object& link_velocity, const py::object& solid_radius,
                                             const py::object& overlap_weight_cap,
                                             const py::object& relax_covered_cells, const py::object& smagorinsky) {
    lbm::Precision prec;
    const lbm::LatticeConfig cfg = parse_config(shape, tau, collision, magic, precision, boundary, rho_low, rho_high,
                                                body_force, rho_min, rho_max, weighting, link_velocity, py::bool_(false),
                                                solid_radius, overlap_weight_cap, relax_covered_cells, smagorinsky,
                                                py::bool_(false), prec);
    const MPI_Comm comm = MPI_Comm_f2c(static_cast<MPI_Fint>(comm_f));
    py::gil_scoped_release release;
    return std::make_unique<lbm::SlabLattice>(cfg, prec, comm, bitwise);
}

}  // namespace

}  // namespace yadelbm::binding

PYBIND11_MODULE(_slab, m) {
    namespace b = yadelbm::binding;
    namespace py = pybind11;
    py::module_::import("yadelbm._core");  // its ConfigError and InstabilityError
    m.doc() = "The lattice in slabs of z planes over MPI ranks (lbm::SlabLattice); use yadelbm.slab.SlabLattice.";
    py::class_<lbm::SlabLattice> s(m, "SlabLattice");
    s.def(py::init(&b::make_slabs), py::arg("comm_f"), py::arg("bitwise"), py::arg("shape"), py::arg("tau"),
          py::arg("collision") = "bgk", py::arg("magic") = 3.0 / 16.0, py::arg("precision") = "double",
          py::arg("boundary") = py::make_tuple("periodic", "periodic", "periodic"), py::arg("rho_low") = 1.0,
          py::arg("rho_high") = 1.0, py::arg("body_force") = py::make_tuple(0.0, 0.0, 0.0),
          py::arg("rho_min") = 0.5, py::arg("rho_max") = 2.0, py::arg("weighting") = "nt",
          py::arg("link_velocity") = true, py::arg("solid_radius") = "calibrated",
          py::arg("overlap_weight_cap") = 1.0, py::arg("relax_covered_cells") = true, py::arg("smagorinsky") = 0.0);
    s.def_property_readonly("rank", &lbm::SlabLattice::rank);
    s.def_property_readonly("ranks", &lbm::SlabLattice::ranks);
    s.def_property_readonly("z_planes", [](const lbm::SlabLattice& l) { return py::make_tuple(l.z_begin(), l.z_end()); });
    s.def("step", [](lbm::SlabLattice& l, int n) {
        py::gil_scoped_release release;
        l.step(n);
    }, py::arg("n") = 1);
    s.def_property_readonly("steps_done", &lbm::SlabLattice::steps_done);
    s.def("set_particles", [](lbm::SlabLattice& l, const py::object& pos, const py::object& radius, const py::object& vel,
                              const py::object& omega) {
        const lbm::ParticleSet p = l.rank() == 0 ? b::parse_particles(pos, radius, vel, omega) : lbm::ParticleSet{};
        py::gil_scoped_release release;
        l.set_particles(p);
    }, py::arg("pos"), py::arg("radius"), py::arg("vel") = py::none(), py::arg("omega") = py::none());
    s.def("set_solid", [](lbm::SlabLattice& l, const py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>& mask) {
        std::vector<std::uint8_t> v(mask.data(), mask.data() + mask.size());
        py::gil_scoped_release release;
        l.set_solid(v);
    }, py::arg("mask"), "The solid mask, one byte per cell (x fastest), the same on every rank.");
    s.def("particle_forces", [](const lbm::SlabLattice& l) { return b::rows_of_three(std::vector<double>(l.particle_forces())); });
    s.def("particle_torques", [](const lbm::SlabLattice& l) { return b::rows_of_three(std::vector<double>(l.particle_torques())); });
    s.def("state", [](const lbm::SlabLattice& l) {
        std::vector<double> v;
        {
            py::gil_scoped_release release;
            v = l.state();
        }
        const b::Index n = static_cast<b::Index>(v.size());
        return b::owning_array(std::move(v), {n}, {b::Index(sizeof(double))});
    });
    s.def("set_state", [](lbm::SlabLattice& l, const py::object& state) {
        std::vector<double> v;
        if (l.rank() == 0) {
            const b::DArray a = b::as_double_array(state, "state", "a flat array of 19 values per cell");
            v.assign(a.data(), a.data() + a.size());
        }
        py::gil_scoped_release release;
        l.set_state(v);
    }, py::arg("state"));
    s.def("diagnostics", [](const lbm::SlabLattice& l) { return b::diagnostics_dict(l.diagnostics()); });
    s.def("timing", [](const lbm::SlabLattice& l) {
        const lbm::SlabTiming t = l.timing();
        py::dict out;
        out["steps"] = t.steps;
        out["sweep_s"] = t.sweep_seconds;
        out["exchange_s"] = t.exchange_seconds;
        out["bytes_sent"] = t.bytes_sent;
        out["bytes_per_step"] = t.bytes_per_step;
        return out;
    });
}
