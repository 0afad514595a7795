"""Tests of the Python binding yadelbm._core (stdlib unittest).

Run from the repository root after `make build`:

    PYTHONPATH=build/python /usr/bin/python3 -m unittest discover -s tests/python -v

Every quantity is in lattice units unless a test says otherwise. Tests that compare a measured
value with a tolerance print both.
"""

import math
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import textwrap
import threading
import unittest

import numpy as np

import yadelbm
from yadelbm import ConfigError, InstabilityError, Lattice, UnitConverter


def report(name, measured, tolerance):
    print(f"\n    {name}: measured {measured:.3e}, tolerance {tolerance:.1e}", end="")


def smooth_random_velocity(shape, amplitude, seed, mean=(0.0, 0.0, 0.0)):
    """A random, smooth, periodic velocity field of shape shape + (3,): a mean flow plus a few
    low Fourier modes with random amplitudes and phases."""
    rng = np.random.default_rng(seed)
    nx, ny, nz = shape
    x, y, z = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    u = np.zeros(tuple(shape) + (3,))
    for k in range(3):
        u[..., k] = mean[k]
        for _ in range(4):
            m = rng.integers(0, 3, size=3)
            phase = rng.uniform(0, 2 * math.pi)
            a = rng.uniform(-amplitude, amplitude)
            arg = 2 * math.pi * (m[0] * x / nx + m[1] * y / ny + m[2] * z / nz) + phase
            u[..., k] += a * np.sin(arg)
    return u


def taylor_green(n, amplitude):
    """2-D Taylor-Green vortex on an n x n x 1 periodic box: velocity and matching density."""
    k = 2 * math.pi / n
    x, y = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    u = np.zeros((n, n, 1, 3))
    u[:, :, 0, 0] = amplitude * np.sin(k * x) * np.cos(k * y)
    u[:, :, 0, 1] = -amplitude * np.cos(k * x) * np.sin(k * y)
    # p - p0 = -(rho0 U^2 / 4)(cos 2kx + cos 2ky) and rho - 1 = 3 (p - p0).
    rho = 1.0 - 0.75 * amplitude**2 * (np.cos(2 * k * x) + np.cos(2 * k * y))
    return rho[:, :, None], u


class TestPackage(unittest.TestCase):
    def test_public_names(self):
        for name in ("Lattice", "UnitConverter", "ConfigError", "InstabilityError",
                     "set_num_threads", "num_threads", "weights", "velocities", "opposite", "cs2"):
            self.assertTrue(hasattr(yadelbm, name), name)
            self.assertIn(name, yadelbm.__all__)
        self.assertEqual(yadelbm.__version__, "0.1.0")
        self.assertTrue(issubclass(ConfigError, ValueError))
        self.assertTrue(issubclass(InstabilityError, RuntimeError))
        self.assertTrue(yadelbm.__doc__)
        for obj in (Lattice, UnitConverter, ConfigError, InstabilityError, Lattice.step,
                    Lattice.density, UnitConverter.from_dt, UnitConverter.velocity_to_lattice,
                    yadelbm.weights):
            self.assertTrue(obj.__doc__ and len(obj.__doc__) > 40, obj)

    def test_threads(self):
        before = yadelbm.num_threads()
        self.assertGreaterEqual(before, 1)
        yadelbm.set_num_threads(1)
        self.assertEqual(yadelbm.num_threads(), 1)
        yadelbm.set_num_threads(before)
        self.assertEqual(yadelbm.num_threads(), before)


class TestD3Q19(unittest.TestCase):
    def test_invariants(self):
        w = yadelbm.weights()
        c = yadelbm.velocities()
        opp = yadelbm.opposite()
        self.assertEqual(w.shape, (19,))
        self.assertEqual(c.shape, (19, 3))
        self.assertEqual(opp.shape, (19,))
        self.assertTrue(np.issubdtype(c.dtype, np.integer))
        self.assertTrue(np.issubdtype(opp.dtype, np.integer))
        self.assertAlmostEqual(yadelbm.cs2, 1.0 / 3.0, places=15)
        report("|sum w - 1|", abs(w.sum() - 1.0), 1e-15)
        self.assertLess(abs(w.sum() - 1.0), 1e-15)
        first = np.abs(w @ c).max()
        report("max |sum w c|", first, 1e-15)
        self.assertLess(first, 1e-15)
        second = np.abs(np.einsum("i,ia,ib->ab", w, c, c) - yadelbm.cs2 * np.eye(3)).max()
        report("max |sum w c c - cs2 I|", second, 1e-15)
        self.assertLess(second, 1e-15)
        np.testing.assert_array_equal(opp[opp], np.arange(19))
        np.testing.assert_array_equal(c[opp], -c)
        np.testing.assert_array_equal(w[opp], w)
        np.testing.assert_array_equal(c[0], [0, 0, 0])
        self.assertEqual(len({tuple(v) for v in c}), 19)


class TestLatticeBasics(unittest.TestCase):
    def test_properties_and_case_insensitive_strings(self):
        lat = Lattice((6, 5, 4), 0.7, collision="TRT", magic=0.25, precision="Float",
                      boundary=("Periodic", "WALL", "pressure"), rho_low=1.01, rho_high=0.99)
        self.assertEqual(lat.shape, (6, 5, 4))
        self.assertEqual(lat.cells, 120)
        self.assertEqual(lat.tau, 0.7)
        self.assertEqual(lat.collision, "trt")
        self.assertEqual(lat.magic, 0.25)
        self.assertEqual(lat.precision, "float")
        self.assertEqual(lat.boundary, ("periodic", "wall", "pressure"))
        self.assertEqual((lat.rho_low, lat.rho_high), (1.01, 0.99))
        self.assertEqual(lat.steps, 0)
        self.assertEqual(lat.bytes_per_cell_update, 153.0)
        self.assertEqual(Lattice((2, 2, 2), 0.8).bytes_per_cell_update, 305.0)
        self.assertEqual(Lattice((2, 2, 2), 0.8, boundary="wall").boundary, ("wall",) * 3)
        self.assertIn("Lattice(shape=(6, 5, 4)", repr(lat))
        self.assertIn("tau=0.7,", repr(lat))
        lat.step(3)
        self.assertEqual(lat.steps, 3)
        lat.step(0)
        self.assertEqual(lat.steps, 3)
        with self.assertRaises(AttributeError):
            lat.tau = 0.9

    def test_starts_at_rest(self):
        lat = Lattice((4, 3, 2), 0.8)
        np.testing.assert_array_equal(lat.density(), np.ones((4, 3, 2)))
        np.testing.assert_array_equal(lat.velocity(), np.zeros((4, 3, 2, 3)))
        np.testing.assert_array_equal(lat.pressure(), np.zeros((4, 3, 2)))
        self.assertFalse(lat.solid.any())
        d = lat.diagnostics()
        self.assertEqual(set(d), {"mass", "momentum", "max_speed", "max_mach", "fluid_cells"})
        self.assertEqual(d["fluid_cells"], 24)
        self.assertAlmostEqual(d["mass"], 24.0, places=12)
        self.assertEqual(d["momentum"], (0.0, 0.0, 0.0))

    def test_body_force_property(self):
        lat = Lattice((4, 4, 4), 0.8, body_force=(1e-5, 0, -2e-5))
        self.assertEqual(lat.body_force, (1e-5, 0.0, -2e-5))
        lat.body_force = np.array([0.0, 3e-6, 0.0], dtype=np.float32)
        self.assertAlmostEqual(lat.body_force[1], 3e-6, places=12)
        lat.body_force = [0, 0, 0]
        self.assertEqual(lat.body_force, (0.0, 0.0, 0.0))

    def test_body_force_drives_momentum(self):
        # Guo forcing adds F to the momentum of every fluid cell per step; the reported velocity
        # carries the half-force correction.
        n, force, steps = 4 * 4 * 4, 1e-5, 10
        lat = Lattice((4, 4, 4), 0.8, body_force=(force, 0.0, 0.0))
        p0 = lat.diagnostics()["momentum"][0]
        lat.step(steps)
        p1 = lat.diagnostics()["momentum"][0]
        gained = (p1 - p0) / (n * force * steps)
        report("momentum gained / (N F t) - 1", abs(gained - 1.0), 1e-9)
        self.assertLess(abs(gained - 1.0), 1e-9)

    def test_pressure_drop_drives_flow(self):
        lat = Lattice((16, 8, 1), 0.8, boundary=("pressure", "wall", "periodic"),
                      rho_low=1.003, rho_high=0.997)
        lat.step(400)
        u = lat.velocity()
        self.assertGreater(u[..., 0].mean(), 0.0)
        rho = lat.density()
        self.assertGreater(rho[0].mean(), rho[-1].mean())
        lat.set_pressure(0.997, 1.003)
        self.assertEqual((lat.rho_low, lat.rho_high), (0.997, 1.003))
        lat.step(1500)
        self.assertLess(lat.velocity()[..., 0].mean(), 0.0)


class TestConservation(unittest.TestCase):
    def check(self, collision, precision="double", tolerance=1e-12):
        shape = (12, 10, 8)
        u = smooth_random_velocity(shape, 0.02, seed=7, mean=(0.01, -0.005, 0.003))
        rng = np.random.default_rng(11)
        x = np.arange(shape[0])[:, None, None]
        rho = 1.0 + 0.01 * rng.uniform() * np.sin(2 * math.pi * x / shape[0]) * np.ones(shape)
        lat = Lattice(shape, 0.6, collision=collision, precision=precision)
        lat.initialize(rho=rho, u=u)
        d0 = lat.diagnostics()
        lat.step(50)
        d1 = lat.diagnostics()
        self.assertEqual(lat.steps, 50)
        dm = abs(d1["mass"] - d0["mass"]) / d0["mass"]
        p0 = np.array(d0["momentum"])
        p1 = np.array(d1["momentum"])
        dp = np.linalg.norm(p1 - p0) / np.linalg.norm(p0)
        report(f"{collision}/{precision} relative mass change over 50 steps", dm, tolerance)
        report(f"{collision}/{precision} relative momentum change over 50 steps", dp, tolerance)
        self.assertLess(dm, tolerance)
        self.assertLess(dp, tolerance)
        # The flow did evolve (the test is not trivially satisfied by a frozen state).
        self.assertGreater(np.abs(lat.velocity() - u).max(), 1e-4)

    def test_bgk_double(self):
        self.check("bgk")

    def test_trt_double(self):
        self.check("trt")


class TestPrecision(unittest.TestCase):
    def test_float_matches_double_taylor_green(self):
        n, amplitude, tau = 16, 0.02, 0.8
        rho, u = taylor_green(n, amplitude)
        results = {}
        for precision in ("double", "float"):
            lat = Lattice((n, n, 1), tau, precision=precision)
            lat.initialize(rho=rho, u=u)
            lat.step(100)
            results[precision] = lat.velocity()
            self.assertEqual(results[precision].dtype, np.float64)
        diff = np.abs(results["float"] - results["double"]).max() / np.abs(results["double"]).max()
        report("float vs double Taylor-Green velocity after 100 steps (relative)", diff, 1e-4)
        self.assertLess(diff, 1e-4)

    def test_taylor_green_decay_rate(self):
        # Between steps 50 and 100 the amplitude decays by exp(-2 nu k^2 * 50) with
        # nu = (tau - 1/2)/3; 16 cells per wavelength resolve it to well under 1 %.
        n, amplitude, tau = 16, 0.02, 0.8
        rho, u = taylor_green(n, amplitude)
        lat = Lattice((n, n, 1), tau)
        lat.initialize(rho=rho, u=u)
        lat.step(50)
        a50 = np.abs(lat.velocity()[..., 0]).max()
        lat.step(50)
        a100 = np.abs(lat.velocity()[..., 0]).max()
        nu = (tau - 0.5) / 3.0
        k = 2 * math.pi / n
        expected = math.exp(-2 * nu * k * k * 50)
        error = abs(a100 / a50 / expected - 1.0)
        report("Taylor-Green decay factor over 50 steps vs analytic (relative)", error, 1e-2)
        self.assertLess(error, 1e-2)


class TestNumpyRoundTrips(unittest.TestCase):
    shape = (5, 4, 3)

    def test_uniform_state(self):
        lat = Lattice(self.shape, 0.9)
        rho = np.full(self.shape, 1.02)
        u = np.empty(self.shape + (3,))
        u[...] = (0.01, -0.02, 0.005)
        lat.initialize(rho=rho, u=u)
        self.assertEqual(lat.density().shape, self.shape)
        self.assertEqual(lat.velocity().shape, self.shape + (3,))
        self.assertEqual(lat.density().dtype, np.float64)
        np.testing.assert_allclose(lat.density(), rho, rtol=0, atol=1e-14)
        np.testing.assert_allclose(lat.velocity(), u, rtol=0, atol=1e-14)
        np.testing.assert_allclose(lat.pressure(), (rho - 1.0) / 3.0, rtol=0, atol=1e-14)
        d = lat.diagnostics()
        np.testing.assert_allclose(d["momentum"], 1.02 * 60 * np.array([0.01, -0.02, 0.005]),
                                   rtol=1e-12)
        self.assertAlmostEqual(d["max_speed"], np.linalg.norm([0.01, -0.02, 0.005]), places=14)
        self.assertAlmostEqual(d["max_mach"], d["max_speed"] * math.sqrt(3.0), places=14)

    def test_any_dtype_and_layout(self):
        # Integer, float32, Fortran-ordered and strided inputs are all accepted.
        lat = Lattice(self.shape, 0.9)
        lat.initialize(rho=np.ones(self.shape, dtype=np.int32),
                       u=np.zeros(self.shape + (3,), dtype=np.float32, order="F"))
        big = np.zeros((10, 8, 6, 6))
        big[..., :] = 0.01
        lat.initialize(rho=np.full((3, 4, 5), 1.01).T, u=big[::2, ::2, ::2, ::2])
        np.testing.assert_allclose(lat.density(), 1.01, atol=1e-14)
        np.testing.assert_allclose(lat.velocity(), 0.01, atol=1e-14)
        lat.initialize(u=[[[[0.0, 0.0, 0.0]] * 3] * 4] * 5)  # nested lists too
        np.testing.assert_allclose(lat.velocity(), 0.0, atol=1e-15)

    def test_solid_mask_index_order(self):
        rng = np.random.default_rng(3)
        mask = rng.uniform(size=self.shape) < 0.3
        lat = Lattice(self.shape, 0.9)
        lat.set_solid(mask)
        self.assertEqual(lat.solid.dtype, np.bool_)
        np.testing.assert_array_equal(lat.solid, mask)
        # Same mask as a transposed (non-contiguous) int array, and as floats.
        lat.set_solid(np.ascontiguousarray(mask.T.astype(np.int64)).T)
        np.testing.assert_array_equal(lat.solid, mask)
        lat.set_solid(mask.astype(float) * 2.5)
        np.testing.assert_array_equal(lat.solid, mask)
        self.assertEqual(lat.diagnostics()["fluid_cells"], int((~mask).sum()))
        # Solid cells report rho = 1 and u = 0.
        np.testing.assert_array_equal(lat.density()[mask], 1.0)
        np.testing.assert_array_equal(lat.velocity()[mask], 0.0)
        lat.set_solid(np.zeros(self.shape, dtype=bool))
        self.assertFalse(lat.solid.any())

    def test_populations_round_trip(self):
        rng = np.random.default_rng(5)
        lat = Lattice(self.shape, 0.9)
        f = lat.populations()
        self.assertEqual(f.shape, (19,) + self.shape)
        np.testing.assert_allclose(f.sum(axis=0), 1.0, atol=1e-15)
        np.testing.assert_allclose(f, yadelbm.weights()[:, None, None, None] * np.ones(self.shape),
                                   atol=1e-16)
        g = f * (1.0 + 0.01 * rng.uniform(-1, 1, size=f.shape))
        lat.set_populations(np.asfortranarray(g))
        np.testing.assert_array_equal(lat.populations(), g)
        lat.set_populations(g[::-1].copy()[::-1])  # negative strides
        np.testing.assert_array_equal(lat.populations(), g)
        # The density is the sum of the populations (stored ones, for a state streamed in place).
        lat.set_populations(np.broadcast_to(g[:, :1, :1, :1], g.shape))
        np.testing.assert_allclose(lat.density(), g[:, 0, 0, 0].sum(), atol=1e-14)

    def test_returned_arrays_are_independent(self):
        lat = Lattice(self.shape, 0.9)
        rho = lat.density()
        rho[...] = 7.0
        np.testing.assert_array_equal(lat.density(), 1.0)


class TestVti(unittest.TestCase):
    def test_write_vti(self):
        lat = Lattice((4, 3, 2), 0.8)
        lat.step(2)
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "field.vti")
            lat.write_vti(path, spacing=0.5, origin=(1.0, 2.0, 3.0))
            with open(path, "rb") as fh:
                data = fh.read()
            self.assertTrue(data.startswith(b"<?xml"), data[:40])
            self.assertIn(b"ImageData", data)
            self.assertIn(b"density", data)
            self.assertIn(b"velocity", data)
            lat.write_vti(pathlib.Path(tmp) / "second.vti")  # os.PathLike works too
            self.assertTrue((pathlib.Path(tmp) / "second.vti").exists())
            with self.assertRaises(OSError):
                lat.write_vti(os.path.join(tmp, "no", "such", "dir", "x.vti"))
            with self.assertRaises(ConfigError) as cm:
                lat.write_vti(path, spacing=-1.0)
            self.assertIn("spacing", str(cm.exception))


class TestBadInputs(unittest.TestCase):
    """Each bad input raises ConfigError (a ValueError) naming the parameter."""

    def expect(self, needle, func, *args, **kwargs):
        with self.assertRaises(ConfigError) as cm:
            func(*args, **kwargs)
        self.assertIsInstance(cm.exception, ValueError)
        message = str(cm.exception)
        self.assertIn(needle, message)
        return message

    def test_lattice_parameters(self):
        nan = float("nan")
        cases = [
            ("tau", dict(shape=(4, 4, 4), tau=0.5)),
            ("tau", dict(shape=(4, 4, 4), tau=0.3)),
            ("tau", dict(shape=(4, 4, 4), tau=nan)),
            ("shape", dict(shape=(0, 4, 4), tau=0.8)),
            ("shape", dict(shape=(4, 4), tau=0.8)),
            ("shape", dict(shape=(4, 4, 4, 4), tau=0.8)),
            ("shape", dict(shape=(4.5, 4, 4), tau=0.8)),
            ("shape", dict(shape="444", tau=0.8)),
            ("collision", dict(shape=(4, 4, 4), tau=0.8, collision="xyz")),
            ("precision", dict(shape=(4, 4, 4), tau=0.8, precision="half")),
            ("boundary", dict(shape=(4, 4, 4), tau=0.8, boundary=("periodic", "wall", "bogus"))),
            ("boundary", dict(shape=(4, 4, 4), tau=0.8, boundary=("periodic", "wall"))),
            ("boundary", dict(shape=(4, 4, 4), tau=0.8,
                              boundary=("pressure", "pressure", "periodic"))),
            ("rho_low", dict(shape=(4, 4, 4), tau=0.8, rho_low=nan)),
            ("rho_high", dict(shape=(4, 4, 4), tau=0.8, rho_high=5.0)),
            ("body_force", dict(shape=(4, 4, 4), tau=0.8, body_force=(nan, 0, 0))),
            ("body_force", dict(shape=(4, 4, 4), tau=0.8, body_force=(0, 0))),
            ("magic", dict(shape=(4, 4, 4), tau=0.8, collision="trt", magic=-1.0)),
            ("rho_min", dict(shape=(4, 4, 4), tau=0.8, rho_min=1.5)),
        ]
        for needle, kwargs in cases:
            with self.subTest(**{k: repr(v) for k, v in kwargs.items()}):
                msg = self.expect(needle, Lattice, **kwargs)
                print(f"\n    {kwargs!r:<70.70} -> {msg[:90]}", end="")
        # The value and the allowed choices are named for string choices.
        msg = self.expect("collision", Lattice, (4, 4, 4), 0.8, collision="xyz")
        self.assertIn("xyz", msg)
        self.assertIn("'bgk'", msg)
        self.assertIn("'trt'", msg)
        msg = self.expect("boundary", Lattice, (4, 4, 4), 0.8,
                          boundary=("periodic", "wall", "bogus"))
        self.assertIn("bogus", msg)
        self.assertIn("'pressure'", msg)
        msg = self.expect("precision", Lattice, (4, 4, 4), 0.8, precision="half")
        self.assertIn("half", msg)
        self.assertIn("'float'", msg)

    def test_lattice_methods(self):
        nan = float("nan")
        lat = Lattice((4, 3, 2), 0.8)
        self.expect("mask", lat.set_solid, np.zeros((4, 3)))
        msg = self.expect("mask", lat.set_solid, np.zeros((3, 4, 2)))
        self.assertIn("(4, 3, 2)", msg)  # the expected shape
        self.expect("mask", lat.set_solid, np.zeros((3, 4, 2), dtype=bool))
        self.expect("rho has shape", lat.initialize, rho=np.ones((4, 3)))
        self.expect("rho has shape", lat.initialize, rho=np.ones((2, 3, 4)))
        self.expect("u has shape", lat.initialize, u=np.zeros((4, 3, 2)))
        self.expect("u has shape", lat.initialize, u=np.zeros((4, 3, 2, 2)))
        self.expect("u[", lat.initialize, u=np.full((4, 3, 2, 3), nan))
        self.expect("rho[", lat.initialize, rho=np.full((4, 3, 2), 3.0))
        self.expect("rho[", lat.initialize, rho=np.full((4, 3, 2), float("inf")))
        self.expect("f has shape", lat.set_populations, np.zeros((19, 4, 3)))
        f = lat.populations()
        f[5, 1, 2, 0] = nan
        self.expect("f[5, 1, 2, 0]", lat.set_populations, f)
        self.expect("body_force", setattr, lat, "body_force", (nan, 0.0, 0.0))
        self.expect("body_force", setattr, lat, "body_force", (1.0, 0.0, 0.0))
        self.expect("rho_low", lat.set_pressure, nan, 1.0)
        self.expect("rho_high", lat.set_pressure, 1.0, nan)
        self.expect("n", lat.step, -1)
        self.expect("origin", lat.write_vti, "unused.vti", 1.0, (0.0, nan, 0.0))
        self.expect("n", yadelbm.set_num_threads, 0)
        # A rejected call leaves the lattice as it was.
        np.testing.assert_array_equal(lat.density(), 1.0)
        self.assertEqual(lat.body_force, (0.0, 0.0, 0.0))
        self.assertEqual((lat.rho_low, lat.rho_high), (1.0, 1.0))
        self.assertFalse(lat.solid.any())

    def test_initialize_failure_keeps_state(self):
        lat = Lattice((4, 3, 2), 0.8)
        u = np.full((4, 3, 2, 3), 0.01)
        lat.initialize(u=u)
        lat.step(2)
        before = lat.populations()
        bad = np.zeros((4, 3, 2, 3))
        bad[3, 2, 1, 2] = float("nan")  # the very last cell
        self.expect("u[3, 2, 1, 2]", lat.initialize, u=bad)
        np.testing.assert_array_equal(lat.populations(), before)
        self.assertEqual(lat.steps, 2)

    def test_unit_converter(self):
        nan, inf = float("nan"), float("inf")
        good = dict(dx=1e-3, nu=1e-6, rho=1000.0, dt=1e-4)
        for needle, change in [("dx", dict(dx=0.0)), ("nu", dict(nu=-1.0)), ("dt", dict(dt=nan)),
                               ("rho", dict(rho=inf)), ("dx", dict(dx=nan))]:
            with self.subTest(**change):
                msg = self.expect(needle, UnitConverter.from_dt, **{**good, **change})
                print(f"\n    from_dt {change!r:<20} -> {msg[:90]}", end="")
        self.expect("tau", UnitConverter.from_tau, dx=1e-3, nu=1e-6, rho=1000.0, tau=0.5)
        self.expect("nu", UnitConverter.from_tau, dx=1e-3, nu=0.0, rho=1000.0, tau=0.6)
        uc = UnitConverter.from_dt(**good)
        self.expect("collision", uc.stability_warnings, "foo")


class TestUnitConverter(unittest.TestCase):
    def test_scales_and_round_trips(self):
        dx, nu, rho, dt = 1e-3, 1e-6, 1000.0, 1e-4
        uc = UnitConverter.from_dt(dx, nu, rho, dt)
        self.assertEqual((uc.dx, uc.nu, uc.rho, uc.dt), (dx, nu, rho, dt))
        self.assertAlmostEqual(uc.nu_lattice, nu * dt / dx**2, places=15)
        self.assertAlmostEqual(uc.tau, 0.5 + 3 * nu * dt / dx**2, places=15)
        self.assertAlmostEqual(uc.tau_excess, 3 * nu * dt / dx**2, places=15)
        self.assertAlmostEqual(uc.velocity_to_lattice(0.1), 0.1 * dt / dx, places=15)
        self.assertAlmostEqual(uc.mach(0.1), 0.1 * dt / dx * math.sqrt(3.0), places=14)
        self.assertAlmostEqual(uc.density_to_lattice(rho), 1.0, places=15)
        self.assertGreater(uc.comfortable_tau, 0.5)
        worst = 0.0
        values = np.array([-2.5, 1e-3, 0.7, 42.0])
        for quantity in ("length", "time", "velocity", "acceleration", "force", "torque",
                         "pressure", "force_density", "density", "viscosity", "mass"):
            to_lat = getattr(uc, quantity + "_to_lattice")
            to_si = getattr(uc, quantity + "_to_si")
            self.assertIsInstance(to_lat(1.5), float)
            back = to_si(to_lat(values))
            self.assertEqual(back.shape, values.shape)
            worst = max(worst, np.abs(back / values - 1.0).max())
        report("worst relative SI -> lattice -> SI round-trip error", worst, 1e-14)
        self.assertLess(worst, 1e-14)

    def test_from_tau_and_advice(self):
        uc = UnitConverter.from_tau(dx=1e-3, nu=1e-6, rho=1000.0, tau=0.5001)
        expected_dt = 1e-4 * (1e-3) ** 2 / (3 * 1e-6)
        self.assertLess(abs(uc.dt / expected_dt - 1.0), 1e-11)
        self.assertAlmostEqual(uc.tau_excess, 1e-4, places=15)
        self.assertIsInstance(uc.stability_warnings(), list)
        self.assertGreater(len(uc.stability_warnings("BGK")), 0)
        self.assertTrue(all(isinstance(s, str) for s in uc.stability_warnings()))
        ok = UnitConverter.from_tau(dx=1e-3, nu=1e-6, rho=1000.0, tau=0.8)
        self.assertEqual(ok.stability_warnings("bgk"), [])
        self.assertEqual(ok.stability_warnings("trt"), [])
        self.assertEqual(ok.velocity_warnings(1e-6), [])
        fast = ok.velocity_to_si(0.5)  # Mach 0.87 in lattice units
        self.assertGreater(len(ok.velocity_warnings(fast)), 0)
        self.assertIn("tau", ok.describe())
        again = eval(repr(ok), {"UnitConverter": UnitConverter})
        self.assertAlmostEqual(again.tau, ok.tau, places=12)
        self.assertAlmostEqual(again.dt, ok.dt, delta=1e-15 * ok.dt)


class TestInstability(unittest.TestCase):
    def test_bgk_near_half_blows_up(self):
        n = 16
        y = np.arange(n)
        u = np.zeros((n, n, 1, 3))
        u[:, :, 0, 0] = 0.2 * np.sin(2 * math.pi * y / n)[None, :]
        # A cross mode makes the flow unstable within a few hundred steps, independent of
        # round-off (a single shear wave can stay stable for very long).
        u[:, :, 0, 1] = 0.1 * np.cos(2 * math.pi * y / n)[:, None]
        lat = Lattice((n, n, 1), 0.5001, collision="bgk")
        lat.initialize(u=u)
        with self.assertRaises(InstabilityError) as cm:
            lat.step(2000)
        message = str(cm.exception)
        print(f"\n    blew up after {lat.steps} good steps: {message[:100]}", end="")
        self.assertIsInstance(cm.exception, RuntimeError)
        self.assertIn("step", message)
        self.assertIn("cell", message)
        self.assertIn(f"step {lat.steps + 1}", message)
        self.assertLess(lat.steps, 2000)
        # The last good state is kept and can be inspected.
        rho = lat.density()
        self.assertTrue(np.isfinite(rho).all())
        self.assertTrue(np.isfinite(lat.velocity()).all())
        self.assertTrue(np.isfinite(lat.diagnostics()["mass"]))
        # The kept populations (step lat.steps) all have densities inside (rho_min, rho_max).
        # (density() itself is not checked against the range: it reports the moments of the
        # streamed populations, i.e. the densities the failing step was about to produce.)
        kept = lat.populations().sum(axis=0)
        self.assertTrue(((kept > lat.rho_min) & (kept < lat.rho_max)).all())
        # A further step fails again instead of crashing.
        with self.assertRaises(InstabilityError):
            lat.step(1)


class TestThreads(unittest.TestCase):
    def test_step_in_background_thread(self):
        lat = Lattice((24, 24, 24), 0.8, body_force=(1e-6, 0.0, 0.0))
        errors = []

        def run():
            try:
                lat.step(30)
            except Exception as exc:  # pragma: no cover - reported below
                errors.append(exc)

        thread = threading.Thread(target=run)
        thread.start()
        polls = 0
        while thread.is_alive():
            self.assertTrue(np.isfinite(lat.diagnostics()["mass"]))
            _ = lat.steps
            polls += 1
        thread.join()
        self.assertEqual(errors, [])
        self.assertEqual(lat.steps, 30)
        print(f"\n    {polls} diagnostics() calls made while another thread stepped "
              "(each waits for the run)", end="")


    @unittest.skipUnless(hasattr(signal, "setitimer"), "needs POSIX interval timers")
    def test_long_step_is_interruptible(self):
        # step() serves signals about every 0.1 s; the handler may even use the lattice.
        lat = Lattice((24, 24, 24), 0.8)
        seen = []

        class Stop(Exception):
            pass

        def handler(signum, frame):
            seen.append(lat.steps)
            raise Stop()

        previous = signal.signal(signal.SIGALRM, handler)
        try:
            signal.setitimer(signal.ITIMER_REAL, 0.2)
            with self.assertRaises(Stop):
                lat.step(20000)
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
        self.assertEqual(len(seen), 1)
        self.assertLess(lat.steps, 20000)
        self.assertGreaterEqual(lat.steps, seen[0])
        print(f"\n    interrupted after {lat.steps} steps", end="")
        lat.step(2)  # still usable
        self.assertTrue(np.isfinite(lat.density()).all())


class TestNoCrash(unittest.TestCase):
    def test_errors_do_not_crash_a_fresh_interpreter(self):
        script = textwrap.dedent(
            """
            import numpy as np, yadelbm
            from yadelbm import Lattice, ConfigError, InstabilityError, UnitConverter
            caught = 0
            bad = [
                lambda: Lattice((4, 4), 0.8),
                lambda: Lattice((4, 4, 4), float("nan")),
                lambda: Lattice((-1, 4, 4), 0.8),
                lambda: Lattice((2**40, 4, 4), 0.8),
                lambda: Lattice((4, 4, 4), 0.8, boundary=None),
                lambda: Lattice((4, 4, 4), 0.8, collision=3),
                lambda: Lattice((4, 4, 4), 0.8, body_force="abc"),
                lambda: Lattice((4, 4, 4), 0.8).set_solid("abc"),
                lambda: Lattice((4, 4, 4), 0.8).set_solid(None),
                lambda: Lattice((4, 4, 4), 0.8).initialize(rho=[[1.0]]),
                lambda: Lattice((4, 4, 4), 0.8).initialize(u=np.zeros(0)),
                lambda: Lattice((4, 4, 4), 0.8).set_populations(np.zeros((19, 4, 4, 4, 1))),
                lambda: Lattice((4, 4, 4), 0.8).step(-5),
                lambda: UnitConverter.from_dt(0.0, 0.0, 0.0, 0.0),
                lambda: UnitConverter.from_tau(1.0, 1.0, 1.0, float("inf")),
                lambda: yadelbm.set_num_threads(-3),
            ]
            for f in bad:
                try:
                    f()
                except (ConfigError, TypeError) as e:
                    caught += 1
            lat = Lattice((16, 16, 1), 0.5001)
            u = np.zeros((16, 16, 1, 3))
            u[..., 0] = 0.3 * np.sin(2 * np.pi * np.arange(16) / 16)[None, :, None]
            u[..., 1] = 0.1 * np.cos(2 * np.pi * np.arange(16) / 16)[:, None, None]
            lat.initialize(u=u)
            try:
                lat.step(5000)
            except InstabilityError:
                caught += 1
            print("CAUGHT", caught, "OF", len(bad) + 1)
            """
        )
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
        proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                              env=env, timeout=120)
        self.assertEqual(proc.returncode, 0, proc.stderr)
        self.assertIn("CAUGHT 17 OF 17", proc.stdout, proc.stdout + proc.stderr)


if __name__ == "__main__":
    unittest.main()
