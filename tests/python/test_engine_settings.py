"""Tests of the engine layer that run without YADE: the parameters of LBMEngine
(yadelbm.engine_settings), the engine's clamp policy and its restatement of the lattice's
particle errors (yadelbm.engine), the registry of the package's engines (yadelbm._runner) and the
command check of yadelbm.checkpoint.

Run from the repository root after `make build`:

    PYTHONPATH=build/python /usr/bin/python3 -m unittest discover -s tests/python -v
"""

import os
import tempfile
import unittest
from unittest import mock

import numpy as np

from yadelbm import ConfigError, InstabilityError, Lattice, UnitConverter
from yadelbm import _runner, checkpoint, engine, engine_settings
from yadelbm.engine_settings import KEYWORDS, EngineSettings, refuse_unknown

BOX = ((0.0, 0.0, 0.0), (0.01, 0.01, 0.01))


def settings(**kw):
    base = dict(box=BOX, dx=1e-3, nu=1e-5, rho=1000.0, tau=0.8)
    base.update(kw)
    return EngineSettings(**base)


class TestGoodInput(unittest.TestCase):
    def test_defaults(self):
        s = settings()
        self.assertEqual(s.shape, (10, 10, 10))
        np.testing.assert_array_equal(s.origin, [0.0, 0.0, 0.0])
        self.assertEqual((s.collision, s.precision, s.weighting), ("trt", "double", "nt"))
        self.assertEqual(s.magic, 3.0 / 16.0)
        self.assertEqual(s.boundary, ("wall", "wall", "wall"))
        self.assertEqual((s.fast_particles, s.clamp_speed), ("refuse", 0.1))
        self.assertIsNone(s.flow_axis)
        self.assertIsNone(s.drive)
        self.assertEqual(s.pressure_drop, 0.0)
        self.assertIsNone(s.substeps)
        self.assertTrue(s.buoyancy and s.couple_torques and s.verbose and s.report_at_exit)
        self.assertFalse(s.skip_interior)
        self.assertFalse(s.in_place)
        self.assertEqual(s.solid_radius, "calibrated")
        self.assertEqual(s.velocity_filter, 3.0)
        self.assertEqual(s.smagorinsky, 0.0)
        self.assertEqual(s.inner_fluid, "removed")
        np.testing.assert_array_equal(s.gravity, [0.0, 0.0, -9.81])

    def test_keywords(self):
        """Every keyword of LBMEngine except YADE's own PyRunner attributes."""
        self.assertEqual(set(KEYWORDS), {
            "box", "dx", "nu", "rho", "dt", "tau", "collision", "magic", "precision", "boundary",
            "flow_axis", "pressure_drop", "hydraulic_gradient", "gravity", "buoyancy", "ids", "mask",
            "couple_torques", "substeps", "verbose", "weighting", "report_at_exit", "fast_particles",
            "clamp_speed", "skip_interior", "drive", "solid_radius", "overlap_weight_cap",
            "relax_covered_cells", "velocity_filter", "fluid_box", "smagorinsky", "inner_fluid", "in_place", "slabs"})

    def test_box_rounded_to_whole_cells(self):
        s = settings(box=((0.001, 0.0, 0.0), (0.0114, 0.0096, 0.0030)))
        self.assertEqual(s.shape, (10, 10, 3))
        np.testing.assert_array_equal(s.origin, [0.001, 0.0, 0.0])

    def test_choices_case_insensitive(self):
        s = settings(collision="BGK", precision="Float", weighting="LINEAR",
                     boundary=("Periodic", "WALL", "wall"), fast_particles="Clamp")
        self.assertEqual((s.collision, s.precision, s.weighting, s.fast_particles),
                         ("bgk", "float", "linear", "clamp"))
        self.assertEqual(s.boundary, ("periodic", "wall", "wall"))

    def test_requested_time_step(self):
        """The converter of the requested step: from tau, or from dt."""
        s = settings(tau=0.8)
        ref = UnitConverter.from_tau(1e-3, 1e-5, 1000.0, 0.8)
        self.assertEqual(s.conv.tau, 0.8)
        self.assertEqual(s.requested_dt, ref.dt)
        s = settings(tau=None, dt=2e-3)
        self.assertEqual(s.conv.dt, 2e-3)
        self.assertEqual(s.conv.tau_excess, UnitConverter.from_dt(1e-3, 1e-5, 1000.0, 2e-3).tau_excess)

    def test_fix_time_step(self):
        """The lattice step becomes a whole number of DEM steps, and the converter follows."""
        s = settings(tau=None, dt=2.04e-3)
        warnings = s.fix_time_step(1e-4)
        self.assertEqual(s.substeps, 20)
        self.assertEqual(s.conv.dt, 20 * 1e-4)
        self.assertEqual(s.conv.tau, UnitConverter.from_dt(1e-3, 1e-5, 1000.0, 20 * 1e-4).tau)
        self.assertEqual(warnings, list(s.conv.stability_warnings("trt")))
        s = settings(tau=None, dt=2.04e-3, substeps=7)
        s.fix_time_step(1e-4)
        self.assertEqual((s.substeps, s.conv.dt), (7, 7 * 1e-4))
        s.fix_time_step(2e-4)  # again, from the request (a restored engine sets up again)
        self.assertEqual((s.substeps, s.conv.dt), (7, 7 * 2e-4))

    def test_paper_time_steps_warn(self):
        s = EngineSettings(box=((0, 0, 0), (0.003, 0.003, 0.003)), dx=3e-4, nu=1.01e-6, rho=1000.0,
                           dt=4.45e-7, collision="bgk")
        w = " ".join(s.fix_time_step(4.45e-8))
        self.assertEqual(s.substeps, 10)
        self.assertIn("tau", w)
        self.assertIn("trt", w.lower())

    def test_pressure_drive(self):
        s = settings(flow_axis="y", pressure_drop=0.05)
        self.assertEqual(s.boundary, ("wall", "pressure", "wall"))
        self.assertEqual((s.flow_axis, s.drive, s.pressure_drop), (1, "pressure", 0.05))
        s.fix_time_step(1e-4)
        drho = 3.0 * s.conv.pressure_to_lattice(0.05)
        self.assertEqual(s.density_difference, drho)
        args = s.lattice_arguments()
        self.assertEqual((args["rho_low"], args["rho_high"]), (1.0 + 0.5 * drho, 1.0 - 0.5 * drho))
        self.assertEqual(args["body_force"], (0.0, 0.0, 0.0))
        self.assertEqual(args["boundary"], ("wall", "pressure", "wall"))

    def test_body_force_drive(self):
        # I = 0.1: a body force of 0.098 per cell in lattice units, just below the limit of 0.1
        s = settings(flow_axis="x", hydraulic_gradient=0.1, drive="body_force", gravity=(0, -9.8, 0))
        self.assertEqual(s.boundary, ("periodic", "wall", "wall"))
        self.assertAlmostEqual(s.pressure_drop, 1000.0 * 9.8 * 0.01 * 0.1, places=12)  # rho g h I
        s.fix_time_step(1e-4)
        n = s.shape[0]
        self.assertEqual(s.body_force[0], s.conv.pressure_to_lattice(s.pressure_drop) / n)
        self.assertEqual(s.gradient_force[0], s.pressure_drop / (n * 1e-3))
        self.assertEqual(s.density_difference, 0.0)
        # a body force allows a pressure drop that pressure faces refuse (0.5 in lattice pressure:
        # 1.5 in density between the faces, a body force of 0.05 per cell)
        settings(flow_axis="x", pressure_drop=5.0, drive="body_force")
        with self.assertRaises(ConfigError):
            settings(flow_axis="x", pressure_drop=5.0)
        # a zero pressure drop without flow axis imposes nothing and is accepted
        settings(pressure_drop=0.0)

    def test_lattice_from_settings(self):
        s = settings(flow_axis="x", pressure_drop=0.01, boundary=("wall", "periodic", "periodic"))
        s.fix_time_step(1e-4)
        lat = Lattice(**s.lattice_arguments())
        self.assertEqual(lat.shape, s.shape)
        self.assertAlmostEqual(lat.tau, s.conv.tau, places=12)
        lat.step(2)
        self.assertTrue(np.isfinite(lat.density()).all())
        self.assertEqual(lat.smagorinsky, 0.0)
        s = settings(smagorinsky=0.17)
        s.fix_time_step(1e-4)
        self.assertEqual(Lattice(**s.lattice_arguments()).smagorinsky, 0.17)

    def test_conversions_are_the_converters(self):
        s = settings(box=((0.001, 0.002, 0.003), (0.011, 0.012, 0.013)))
        s.fix_time_step(1e-4)
        c = s.conv
        rng = np.random.default_rng(4)
        x = rng.uniform(0.0, 0.01, size=(50, 3))
        v = rng.normal(size=(50, 3)) * 1e-2
        f = rng.normal(size=(50, 3))
        np.testing.assert_array_equal(s.positions_to_lattice(x), c.length_to_lattice(x - s.origin))
        np.testing.assert_array_equal(s.lengths_to_lattice(x[:, 0]), c.length_to_lattice(x[:, 0]))
        np.testing.assert_array_equal(s.velocities_to_lattice(v), c.velocity_to_lattice(v))
        np.testing.assert_array_equal(s.angular_velocities_to_lattice(v), v * c.dt)
        np.testing.assert_array_equal(s.forces_to_si(f), f * c.force_to_si(1.0))
        np.testing.assert_array_equal(s.torques_to_si(f), f * c.torque_to_si(1.0))
        np.testing.assert_allclose(s.forces_to_si(f), c.force_to_si(f), rtol=1e-14)
        np.testing.assert_allclose(s.torques_to_si(f), c.torque_to_si(f), rtol=1e-14)

    def test_flow_axis_forms(self):
        for axis in ("z", 2, np.int64(2)):
            self.assertEqual(settings(flow_axis=axis, pressure_drop=0.01).flow_axis, 2)

    def test_ids_and_mask(self):
        self.assertEqual(settings(ids=(3, 1, np.int64(7))).ids, [3, 1, 7])
        self.assertEqual(settings(mask=5).mask, 5)

    def test_flags(self):
        s = settings(buoyancy=np.bool_(False), couple_torques=False, skip_interior=True, in_place=True)
        self.assertEqual((s.buoyancy, s.couple_torques, s.skip_interior, s.in_place), (False, False, True, True))
        self.assertTrue(s.lattice_arguments()["in_place"])
        self.assertIs(type(s.buoyancy), bool)

    def test_drive_case_insensitive(self):
        self.assertEqual(settings(flow_axis="x", pressure_drop=0.01, drive="Body_Force").drive, "body_force")

    def test_box_of_one_cell(self):
        """A box between one and 1.5 cells along an axis is one cell; below one cell it is refused."""
        self.assertEqual(settings(box=((0, 0, 0), (0.01, 0.01, 0.0014))).shape, (10, 10, 1))
        self.assertEqual(settings(box=((0, 0, 0), (0.01, 0.01, 0.001))).shape, (10, 10, 1))


class TestBadInput(unittest.TestCase):
    """Every bad value raises ConfigError naming the parameter (and its value where one was
    given)."""

    CASES = [
        # (keywords, words the message must hold)
        (dict(box=None), ["box", "dx"]),
        (dict(dx=None), ["box", "dx"]),
        (dict(dx=-1e-3), ["dx", "-0.001"]),
        (dict(dx="a"), ["dx", "'a'"]),
        (dict(nu=0.0), ["nu", "0.0"]),
        (dict(rho=float("nan")), ["rho", "nan"]),
        (dict(tau=0.4), ["tau", "0.4"]),
        (dict(tau="abc"), ["tau", "'abc'"]),
        (dict(tau=float("nan")), ["tau = nan is not allowed"]),
        (dict(tau=None, dt=-1.0), ["dt", "-1.0"]),
        (dict(tau=None), ["one of dt", "tau"]),
        (dict(dt=1e-3), ["one of dt", "dt = 0.001", "tau = 0.8"]),
        (dict(box=((0, 0, 0), (-1, 1, 1))), ["box", "x1 > x0"]),
        (dict(box="abc"), ["box", "'abc'"]),
        (dict(box=((0, 0), (1, 1))), ["box"]),
        (dict(box=((0, 0, 0), (1e-4, 1e-2, 1e-2))), ["box", "smaller than one cell"]),
        (dict(collision="mrt"), ["collision", "'mrt'", "'bgk'", "'trt'"]),
        (dict(collision=3), ["collision", "3"]),
        (dict(precision="half"), ["precision", "'half'", "'double'", "'float'"]),
        (dict(weighting="cubic"), ["weighting", "'cubic'", "'nt'", "'linear'"]),
        (dict(solid_radius="big"), ["solid_radius", "'big'", "'calibrated'", "'geometric'"]),
        (dict(overlap_weight_cap=0.0), ["overlap_weight_cap", "(0, 1]"]),
        (dict(overlap_weight_cap=True), ["overlap_weight_cap", "(0, 1]"]),
        (dict(overlap_weight_cap="x"), ["overlap_weight_cap", "'x'"]),
        (dict(relax_covered_cells="yes"), ["relax_covered_cells", "'yes'", "True or False"]),
        (dict(inner_fluid="rigid"), ["inner_fluid", "'rigid'", "'removed' or 'kept'"]),
        (dict(inner_fluid=1), ["inner_fluid", "1"]),
        (dict(velocity_filter="mean"), ["velocity_filter", "'mean'", "lattice steps"]),
        (dict(velocity_filter=-1.0), ["velocity_filter", "-1.0", ">= 0 and at most 1000"]),
        (dict(velocity_filter=float("nan")), ["velocity_filter", "nan"]),
        (dict(velocity_filter=True), ["velocity_filter", "True"]),
        (dict(smagorinsky=-0.1), ["smagorinsky", "-0.1", "[0, 0.5]"]),
        (dict(smagorinsky=0.8), ["smagorinsky", "0.8", "[0, 0.5]"]),
        (dict(smagorinsky=float("nan")), ["smagorinsky", "nan"]),
        (dict(smagorinsky=True), ["smagorinsky", "True"]),
        (dict(smagorinsky="les"), ["smagorinsky", "'les'"]),
        (dict(fluid_box=((0, 0, 0), (1, 1))), ["fluid_box", "x1 > x0"]),
        (dict(fluid_box=((0, 0, 1), (1, 1, 0))), ["fluid_box", "z1 > z0"]),
        (dict(fluid_box="box"), ["fluid_box", "'box'"]),
        (dict(magic=-1.0), ["magic", "-1.0"]),
        (dict(boundary=("wall", "wall")), ["boundary", "per axis"]),
        (dict(boundary="wall"), ["boundary", "'wall'", "per axis"]),
        (dict(boundary=("wall", "slip", "wall")), ["boundary[1] (y)", "'slip'", "'periodic'"]),
        (dict(boundary=("pressure", "wall", "wall")), ["pressure faces", "flow_axis"]),
        (dict(flow_axis="w", pressure_drop=1.0), ["flow_axis", "'w'", "'x'"]),
        (dict(flow_axis=[0], pressure_drop=1.0), ["flow_axis", "[0]"]),
        (dict(flow_axis="x"), ["pressure_drop", "hydraulic_gradient", "None"]),
        (dict(flow_axis="x", pressure_drop=1.0, hydraulic_gradient=1.0), ["exactly one of pressure_drop"]),
        (dict(flow_axis="x", hydraulic_gradient=-1), ["hydraulic_gradient", "-1", ">= 0"]),
        (dict(flow_axis="x", hydraulic_gradient="steep"), ["hydraulic_gradient", "'steep'"]),
        (dict(flow_axis="x", pressure_drop=float("inf")), ["pressure_drop", "inf"]),
        (dict(flow_axis="x", pressure_drop=1e3), ["pressure_drop", "1000 Pa", "0.05", "dt"]),
        (dict(pressure_drop=5.0), ["pressure_drop", "5.0", "flow_axis"]),
        (dict(hydraulic_gradient=1.0), ["hydraulic_gradient", "1.0", "flow_axis"]),
        (dict(drive="gravity"), ["drive", "'gravity'", "'pressure'", "'body_force'"]),
        (dict(flow_axis="x", pressure_drop=1.0, drive="push"), ["drive", "'push'"]),
        (dict(substeps=0), ["substeps", "0", "integer >= 1"]),
        (dict(substeps=2.5), ["substeps", "2.5"]),
        (dict(substeps="ten"), ["substeps", "'ten'"]),
        (dict(ids=[1], mask=1), ["ids or mask"]),
        (dict(ids=[1, -2]), ["ids", "-2"]),
        (dict(ids=["a"]), ["ids", "'a'"]),
        (dict(ids=5), ["ids", "5"]),
        (dict(mask=1.5), ["mask", "1.5"]),
        (dict(gravity=(0, 0, float("inf"))), ["gravity", "inf"]),
        (dict(gravity=(0, -9.81)), ["gravity", "three numbers"]),
        (dict(fast_particles="ignore"), ["fast_particles", "'ignore'", "'refuse'", "'clamp'"]),
        (dict(clamp_speed=0.0), ["clamp_speed", "0.0"]),
        (dict(clamp_speed=1.5), ["clamp_speed", "1.5", "< 1"]),
        # second round: what was accepted silently before
        (dict(box=((0, 0, 0), (0.01, 0.0006, 0.01))), ["smaller than one cell along y", "dx = 0.001 m"]),
        (dict(box=((0, 0, 0), (1.0, 1.0, 1.0)), dx=5e-4), ["dx = 0.0005 m", "8e+09 cells", "4e+09"]),
        (dict(ids=[4, 2, 4, 2]), ["body 4, body 2 given more than once"]),
        (dict(ids=[]), ["ids = []", "couples no body"]),
        (dict(mask=0), ["mask = 0", "matches no body"]),
        (dict(buoyancy="no"), ["buoyancy = 'no'", "True or False"]),
        (dict(couple_torques=1), ["couple_torques = 1", "True or False"]),
        (dict(skip_interior="False"), ["skip_interior = 'False'"]),
        (dict(in_place="yes"), ["in_place = 'yes'"]),
        (dict(slabs="yes"), ["slabs = 'yes'", "mpi4py communicator"]),
        (dict(verbose=None), ["verbose = None"]),
        (dict(report_at_exit="yes"), ["report_at_exit = 'yes'"]),
        (dict(drive="body_force"), ["drive = 'body_force' needs flow_axis"]),
        (dict(drive=["pressure"]), ["drive = ['pressure']"]),
        (dict(flow_axis="x", hydraulic_gradient=1.0, gravity=(0, 0, 0)),
         ["hydraulic_gradient = 1.0", "non-zero gravity"]),
        (dict(flow_axis="x", pressure_drop=0.01, boundary=("wall", "pressure", "wall")),
         ["boundary[1] (y) = 'pressure'", "flow_axis = 'x'"]),
        (dict(flow_axis="x", pressure_drop=1e3, drive="body_force"),
         ["pressure_drop = 1000 Pa", "body force of 10", "0.1", "dt"]),
    ]

    def test_cases(self):
        for kw, words in self.CASES:
            with self.subTest(kw=kw):
                with self.assertRaises(ConfigError) as cm:
                    settings(**kw)
                for w in words:
                    self.assertIn(w, str(cm.exception))

    def test_dem_time_step(self):
        for bad in (0.0, -1e-4, float("nan"), float("inf")):
            with self.subTest(dem_dt=bad):
                with self.assertRaises(ConfigError) as cm:
                    settings().fix_time_step(bad)
                self.assertIn("O.dt", str(cm.exception))

    def test_memory(self):
        """A lattice whose populations need more than the machine's memory is refused when the
        engine is built, naming dx, the cells and the memory."""
        with mock.patch.object(engine_settings, "physical_memory", lambda: 1e5):
            with self.assertRaises(ConfigError) as cm:
                settings()  # 1000 cells, 2 x 19 doubles each: 304 kB
            for w in ("dx = 0.001 m", "10 x 10 x 10 cells", "0.000304 GB", "precision='float'"):
                self.assertIn(w, str(cm.exception))
            with mock.patch.object(engine_settings, "physical_memory", lambda: 2e5):
                settings(precision="float")  # 152 kB

    def test_unknown_keywords(self):
        """An unknown keyword is refused with its value and the nearest valid name."""
        for given, nearest in (("substep", "substeps"), ("boundaries", "boundary"), ("visc", None),
                               ("hydraulic_gradiant", "hydraulic_gradient"), ("lable", "label")):
            with self.subTest(keyword=given):
                with self.assertRaises(ConfigError) as cm:
                    refuse_unknown("LBMEngine", {"dx": 1e-3, given: 5}, KEYWORDS, ("label", "dead"),
                                   "and YADE's PyRunner attributes")
                msg = str(cm.exception)
                self.assertIn(f"unknown keyword {given} = 5", msg)
                self.assertIn("the keywords are box, dx", msg)
                if nearest:
                    self.assertIn(f"(did you mean {nearest}?)", msg)
                else:
                    self.assertNotIn("did you mean", msg)
        refuse_unknown("LBMEngine", {"dx": 1e-3, "label": "lbm"}, KEYWORDS, ("label",))  # accepted

    def test_body_force_after_rounding(self):
        """A body force that the requested step allows but not the DEM-rounded one: refused at
        set-up by the settings (not by the lattice), and the converter is kept."""
        s = settings(tau=None, dt=1e-3, flow_axis="x", pressure_drop=900.0, drive="body_force")
        conv = s.conv
        with self.assertRaises(ConfigError) as cm:
            s.fix_time_step(1.5e-3)
        self.assertIn("body force", str(cm.exception))
        self.assertIs(s.conv, conv)

    def test_pressure_drop_after_rounding(self):
        """A pressure drop that the requested step allows, but not the step the DEM step rounds
        it to: refused at set-up, and the settings keep their converter."""
        s = settings(tau=None, dt=1e-3, flow_axis="x", pressure_drop=15.0)  # 0.045 in density
        conv = s.conv
        with self.assertRaises(ConfigError) as cm:
            s.fix_time_step(1.5e-3)  # substeps 1: dt 1.5e-3, 0.10 in density
        self.assertIn("pressure_drop", str(cm.exception))
        self.assertIs(s.conv, conv)
        self.assertIsNone(s.substeps)


class TestEngineHelpers(unittest.TestCase):
    def test_clamp(self):
        v = np.array([[0.5, 0.0, 0.0], [0.01, 0.0, 0.0]])
        w = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.2]])
        r = np.array([2.0, 2.0])
        n = engine.clamp(v, w, r, 0.1)
        self.assertEqual(n, 2)  # the centre of the first, the rim of the second
        np.testing.assert_allclose(v[0], [0.1, 0.0, 0.0], rtol=1e-15)
        np.testing.assert_array_equal(v[1], [0.01, 0.0, 0.0])
        self.assertAlmostEqual(w[1, 2] * 2.0, 0.1, places=15)

    def test_fast_particle_names_the_body(self):
        """The lattice refuses a sphere of 5 cells per step; the engine's error names the YADE
        body, its SI speed, dx, dt and the remedies."""
        s = settings(tau=None, dt=1e-3, boundary=("periodic",) * 3)
        s.fix_time_step(1e-4)
        lat = Lattice(**s.lattice_arguments())
        body_ids = np.array([12, 40])
        v_lat = np.array([[0.01, 0.0, 0.0], [3.0, 4.0, 0.0]])
        with self.assertRaises(ConfigError) as cm:
            lat.set_particles(np.array([[3.0, 3.0, 3.0], [6.0, 6.0, 6.0]]), np.array([1.0, 1.0]), v_lat)
        e = engine.particle_error(cm.exception, body_ids, v_lat, s)
        msg = str(e)
        self.assertIsInstance(e, ConfigError)
        speed_si = 5.0 * 1e-3 / s.conv.dt
        for w in ("body 40", f"{speed_si:.4g} m/s", "5 cells per lattice step", "dx = 0.001 m",
                  f"dt = {s.conv.dt:.4g} s", "smaller lattice time step", "fast_particles='clamp'"):
            self.assertIn(w, msg)

    def test_core_message_format(self):
        """The core's own wording ("particle i: speed ... cells per lattice step")."""
        s = settings(fast_particles="clamp")
        core = ConfigError("particle 1: speed 2.000000 cells per lattice step; a particle may move less "
                           "than one cell per step (and should stay below 0.1 for low Mach): use a smaller "
                           "lattice time step")
        e = engine.particle_error(core, np.array([7, 9]), np.array([[0.0, 0.0, 0.0], [0.0, 2.0, 0.0]]), s)
        self.assertIn("body 9: speed", str(e))
        self.assertIn("2 cells per lattice step", str(e))
        self.assertNotIn("fast_particles", str(e))  # already clamping: only the time step helps
        other = ConfigError("particle 0: position component 1 is not finite")
        e = engine.particle_error(other, np.array([5]), np.zeros((1, 3)), s)
        self.assertIn("body 5 (particle 0 of the lattice): particle 0: position", str(e))
        unrelated = ConfigError("tau = 0.4 is not allowed")
        self.assertIs(engine.particle_error(unrelated, np.array([5]), np.zeros((1, 3)), s), unrelated)


class TestFaultMessages(unittest.TestCase):
    """The engine's errors for a diverged DEM state and for non-finite fluid forces."""

    def test_state_error(self):
        state = np.zeros((3, 13))
        radius = np.full(3, 1e-3)
        self.assertIsNone(engine.state_error(np.array([4, 9, 11]), state, radius, 120, 0.5, "'lbm'"))
        state[1, 3] = np.nan
        state[2, 0] = np.inf
        e = engine.state_error(np.array([4, 9, 11]), state, radius, 120, 0.5, "'lbm'")
        self.assertIsInstance(e, InstabilityError)
        for w in ("body 9: velocity (nan, 0, 0) m/s is not finite", "O.iter = 120", "1 other coupled",
                  "LBMEngine 'lbm'", "O.dt"):
            self.assertIn(w, str(e))
        state[:] = 0.0
        state[0, 7] = -np.inf
        self.assertIn("body 4: angular velocity (0, -inf, 0) rad/s",
                      str(engine.state_error(np.array([4, 9, 11]), state, radius, 1, 0.0, "'lbm'")))
        state[:] = 0.0
        radius[2] = np.nan
        self.assertIn("body 11: radius nan m",
                      str(engine.state_error(np.array([4, 9, 11]), state, radius, 1, 0.0, "'lbm'")))

    def test_force_error(self):
        f = np.ones((2, 3))
        t = np.zeros((2, 3))
        self.assertIsNone(engine.force_error(np.array([3, 5]), f, t, 7, 70, "'lbm'"))
        t[1, 2] = np.inf
        e = engine.force_error(np.array([3, 5]), f, t, 7, 70, "'lbm'")
        self.assertIsInstance(e, InstabilityError)
        for w in ("body 5: the fluid force (1, 1, 1) N and torque (0, 0, inf) N m", "lattice step 7",
                  "O.iter = 70", "did not apply them"):
            self.assertIn(w, str(e))


class Dummy:
    def __init__(self):
        self.runs = 0

    def _run(self):
        self.runs += 1


class TestRegistry(unittest.TestCase):
    def test_register_run_unregister(self):
        a, b = Dummy(), Dummy()
        ka, kb = _runner.register(a), _runner.register(b)
        self.assertNotEqual(ka, kb)
        self.assertEqual((a._key, b._key), (ka, kb))
        eval(a.command)  # what YADE does with a PyRunner's command
        eval(a.command)
        eval(b.command)
        self.assertEqual((a.runs, b.runs), (2, 1))
        listed = _runner.engines(Dummy)
        self.assertLess(listed.index(a), listed.index(b))
        _runner.unregister(a)
        eval(a.command)
        self.assertEqual(a.runs, 2)
        self.assertNotIn(a, _runner.engines(Dummy))
        _runner.unregister(b)

    def test_checkpoint_recognises_registered_commands(self):
        d = Dummy()
        _runner.register(d)
        self.assertTrue(checkpoint._PACKAGE_COMMAND.search(d.command))
        for old in ("__import__('yadelbm.engine').engine._run_engine(1)",
                    "__import__('yadelbm.analyzers').analyzers._run_recorder(0)"):
            self.assertTrue(checkpoint._PACKAGE_COMMAND.search(old))
        self.assertFalse(checkpoint._PACKAGE_COMMAND.search("print(O.iter)"))
        _runner.unregister(d)

    def test_checkpoint_latest(self):
        with tempfile.TemporaryDirectory() as folder:
            self.assertIsNone(checkpoint.latest(folder))
            ck = os.path.join(folder, "ckpt-000000000150")
            os.makedirs(ck)
            with open(os.path.join(folder, "LATEST"), "w") as f:
                f.write("ckpt-000000000150\n")
            with self.assertRaisesRegex(checkpoint.CheckpointError, "ckpt-000000000150.*meta.json is missing"):
                checkpoint.latest(folder)  # no meta.json: incomplete, and no other checkpoint
            with open(os.path.join(ck, "meta.json"), "w") as f:
                f.write("{}")
            with self.assertRaisesRegex(checkpoint.CheckpointError, "lacks iter and engines"):
                checkpoint.latest(folder)  # the full checks are in tests/yade/test_checkpoint.py


if __name__ == "__main__":
    unittest.main()
