"""The Smagorinsky subgrid model of the lattice (Lattice(smagorinsky=C)), stdlib unittest.

Run from the repository root after `make build`:

    PYTHONPATH=build/python /usr/bin/python3 -m unittest tests/python/test_subgrid.py -v

- a channel flow whose eddy viscosity is known in closed form: the lattice's velocity profile
  against it (BGK and TRT, double and float);
- a shear layer at tau - 1/2 = 1e-4 that stops the lattice without the model within a few hundred
  steps and runs 20,000 with it, kinetic energy decaying, mass and momentum conserved;
- bad values of the constant refused with the parameter's name and range.
"""

import math
import unittest

import numpy as np

from yadelbm import ConfigError, InstabilityError, Lattice


def report(name, measured, tolerance):
    print(f"\n    {name}: measured {measured:.3e}, tolerance {tolerance:.1e}", end="")


def channel_profile(ny, nu0, c, force):
    """The steady velocity at the cell centres of a channel of ny cells between half-way walls,
    driven by the force density `force` (lattice units, rho = 1), with the Smagorinsky viscosity
    nu0 + c^2 |du/dy|: the shear stress balance (nu0 + c^2 |s|) s = -force y (y from the centre)
    solved for s = du/dy and integrated from the wall."""
    h = ny / 2.0
    y = np.linspace(0.0, h, 200001)
    if c > 0:
        s = (nu0 - np.sqrt(nu0 ** 2 + 4.0 * c * c * force * y)) / (2.0 * c * c)
    else:
        s = -force * y / nu0
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(y))])
    u = integral - integral[-1]  # u(y) = -int_y^h s
    return np.interp(np.abs(np.arange(ny) + 0.5 - h), y, u)


class ChannelFlow(unittest.TestCase):
    """Walls across y, periodic x and z, tau = 0.51: at C = 0.3 and 0.5 the eddy viscosity at
    the walls is 1.2 and 1.7 times the fluid's and the centre velocity 0.58 and 0.42 times the
    laminar one; the profile follows the closed form within 1.5% (BGK, whose own wall slip at
    this tau is 0.7%) and 4% (TRT: its magic parameter is held while tau+ varies across the
    channel, measured 3.4% at C = 0.3). A constant off by sqrt(2) in C^2 moves the centre
    velocity by 10-13%."""

    NY, TAU, FORCE = 12, 0.51, 4e-5

    def run_channel(self, collision, precision, c):
        lat = Lattice((8, self.NY, 2), self.TAU, collision=collision, precision=precision,
                      boundary=("periodic", "wall", "periodic"), body_force=(self.FORCE, 0.0, 0.0), smagorinsky=c)
        lat.step(80000)
        return np.asarray(lat.velocity())[..., 0].mean(axis=(0, 2))

    def test_profile_follows_the_eddy_viscosity(self):
        nu0 = (self.TAU - 0.5) / 3.0
        laminar = channel_profile(self.NY, nu0, 0.0, self.FORCE)
        for collision, tol in (("bgk", 0.015), ("trt", 0.04)):
            for precision in ("double", "float"):
                for c in (0.3, 0.5):
                    with self.subTest(collision=collision, precision=precision, c=c):
                        u = self.run_channel(collision, precision, c)
                        expected = channel_profile(self.NY, nu0, c, self.FORCE)
                        err = np.abs(u - expected).max() / expected.max()
                        report(f"{collision}, {precision}, C = {c}: max |u - u_model| / u_max "
                               f"(centre {u.max():.5f}, model {expected.max():.5f}, laminar {laminar.max():.5f})",
                               err, tol)
                        self.assertLess(err, tol)
                        # the model acts: far from the laminar profile
                        self.assertLess(u.max(), 0.7 * laminar.max())

    def test_no_model_is_the_lattice_without_it(self):
        a = Lattice((8, self.NY, 2), self.TAU, collision="trt", boundary=("periodic", "wall", "periodic"),
                    body_force=(self.FORCE, 0.0, 0.0))
        b = Lattice((8, self.NY, 2), self.TAU, collision="trt", boundary=("periodic", "wall", "periodic"),
                    body_force=(self.FORCE, 0.0, 0.0), smagorinsky=0.0)
        a.step(500)
        b.step(500)
        self.assertTrue(np.array_equal(a.state(), b.state()))
        self.assertEqual(b.smagorinsky, 0.0)
        self.assertNotIn("smagorinsky", repr(b))


def shear_layer(n=32):
    """Two shear layers of speed +-0.1 and width 1 cell in a periodic box, a small transverse
    perturbation: far more shear than the lattice resolves at tau - 1/2 = 1e-4."""
    x, y, _ = np.meshgrid(np.arange(n), np.arange(n), np.arange(4), indexing="ij")
    u = np.zeros((n, n, 4, 3))
    u[..., 0] = np.where(y < n / 2, 0.1 * np.tanh(y - n / 4), 0.1 * np.tanh(3 * n / 4 - y))
    u[..., 1] = 0.005 * np.sin(2 * np.pi * (x + 0.5) / n)
    return u


class UnresolvedShear(unittest.TestCase):
    TAU = 0.5001

    def test_without_the_model_the_lattice_stops(self):
        for collision in ("bgk", "trt"):
            with self.subTest(collision=collision):
                lat = Lattice((32, 32, 4), self.TAU, collision=collision)
                lat.initialize(None, shear_layer())
                with self.assertRaises(InstabilityError):
                    lat.step(5000)
                print(f"\n    {collision}, no model: stopped after {lat.steps} steps", end="")

    def test_with_the_model_it_runs_and_conserves(self):
        for collision in ("bgk", "trt"):
            with self.subTest(collision=collision):
                lat = Lattice((32, 32, 4), self.TAU, collision=collision, smagorinsky=0.17)
                u0 = shear_layer()
                lat.initialize(None, u0)
                d0 = lat.diagnostics()
                e0 = 0.5 * float((np.asarray(lat.density())[..., None] * np.asarray(lat.velocity()) ** 2).sum())
                lat.step(20000)
                d = lat.diagnostics()
                u = np.asarray(lat.velocity())
                e = 0.5 * float((np.asarray(lat.density())[..., None] * u ** 2).sum())
                dm = abs(d["mass"] - d0["mass"]) / d0["mass"]
                dp = max(abs(a - b) for a, b in zip(d["momentum"], d0["momentum"])) / d0["mass"]
                report(f"{collision}, C = 0.17, 20,000 steps: relative mass change", dm, 1e-12)
                report(f"{collision}: momentum change per unit mass", dp, 1e-12)
                print(f"\n    {collision}: kinetic energy {e / e0:.3f} of the initial, Mach {d['max_mach']:.3f}", end="")
                self.assertTrue(np.isfinite(u).all())
                self.assertLess(dm, 1e-12)
                self.assertLess(dp, 1e-12)
                self.assertLess(e, e0)
                self.assertLess(d["max_speed"], 0.1)


class EddyViscosityReport(unittest.TestCase):
    def test_linear_shear(self):
        """u_x = s y: |S| = s everywhere, so nu_total / nu = 1 + C^2 s / nu in every grain-free cell;
        cells of solid fraction > 0 are left out."""
        from yadelbm.engine import eddy_viscosity_ratio
        n, s, c, nu = 12, 0.004, 0.17, 1e-4 / 3
        y = np.arange(n)[None, :, None] * np.ones((n, n, n))
        u = np.zeros((n, n, n, 3))
        u[..., 0] = s * y
        fraction = np.zeros((n, n, n))
        fraction[:3] = 0.5
        r = eddy_viscosity_ratio(u, fraction, c, nu)
        expected = 1.0 + c * c * s / nu
        err = abs(r["mean_nu_total_over_nu"] - expected) / expected
        report(f"linear shear: mean nu_total / nu {r['mean_nu_total_over_nu']:.6g} against {expected:.6g}", err, 1e-12)
        self.assertLess(err, 1e-12)
        self.assertEqual(r["cells"], 9 * n * n)
        self.assertEqual(r["share_above_nu"], 1.0)
        self.assertAlmostEqual(r["max_nu_total_over_nu"], expected, places=9)
        self.assertEqual(eddy_viscosity_ratio(np.zeros((n, n, n, 3)), fraction, c, nu)["share_above_tenth_nu"], 0.0)


class BadInput(unittest.TestCase):
    def test_constant_outside_its_range_is_refused(self):
        for bad in (-0.1, 0.6, math.nan, math.inf, "a", None):
            with self.subTest(value=bad):
                with self.assertRaises(ConfigError) as cm:
                    Lattice((4, 4, 4), 0.8, smagorinsky=bad)
                self.assertIn("smagorinsky", str(cm.exception))
        with self.assertRaises(ConfigError) as cm:
            Lattice((4, 4, 4), 0.8, smagorinsky=0.7)
        self.assertIn("[0, 0.5]", str(cm.exception))


if __name__ == "__main__":
    unittest.main()
