"""Tests of the detachment indicators, yadelbm._analysis (paper Eqs. 13-16; stdlib unittest).

Run from the repository root after `make build`:

    PYTHONPATH=build/python /usr/bin/python3 -m unittest discover -s tests/python -v

The sliding index is checked against an independent NumPy evaluation of Eq. 16 and against a
central finite difference of the friction mobilisation computed from explicitly updated force
vectors; Delta / CN / CR against a NumPy reference; TMSD slopes on exact synthetic trajectories.
Tests that compare a measured value with a tolerance print both.
"""

import math
import unittest

import numpy as np

import yadelbm
from yadelbm import _analysis as A


def report(name, measured, tolerance):
    print(f"\n    {name}: measured {measured:.3e}, tolerance {tolerance:.1e}", end="")


def unit_rows(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_contacts(rng, n, xi_lo=0.01, xi_hi=0.95):
    """n random loaded contacts, forces over six decades and stiffnesses over five; fn_on_p is
    exactly normal (repulsive: along -normal) and ft_on_p exactly tangential."""
    normal = unit_rows(rng.normal(size=(n, 3)))
    f0 = 10.0 ** rng.uniform(-4, 2, n)
    k0 = 10.0 ** rng.uniform(2, 7, n)
    fn_mag = f0 * rng.uniform(0.1, 10, n)
    tanphi = rng.uniform(0.2, 1.0, n)
    kn = k0 * rng.uniform(0.2, 5, n)
    kt = k0 * rng.uniform(0.2, 5, n)
    v = rng.normal(size=(n, 3))
    tangent = unit_rows(v - np.sum(v * normal, axis=1, keepdims=True) * normal)
    fn = -fn_mag[:, None] * normal
    ft = (tanphi * fn_mag * rng.uniform(xi_lo, xi_hi, n))[:, None] * tangent
    return dict(fn_on_p=fn, ft_on_p=ft, normal_p_to_q=normal, kn=kn, kt=kt, tanphi=tanphi)


def p_reference(c, m):
    """Eq. 16 in NumPy for loaded, sheared contacts: P = (1/tanphi)(|Ft|/N)[kn (m.m_i)/N -
    kt (t_i.m)/|Ft|] with t_i = -Ft/|Ft| and N = |Fn|."""
    n = c["normal_p_to_q"]
    fn = np.linalg.norm(c["fn_on_p"], axis=1)
    ft = np.linalg.norm(c["ft_on_p"], axis=1)
    t_i = -c["ft_on_p"] / ft[:, None]
    mn = np.sum(m * n, axis=1)
    tm = np.sum(t_i * m, axis=1)
    return (ft / fn) * (c["kn"] * mn / fn - c["kt"] * tm / ft) / c["tanphi"]


def xi_displaced(c, m, delta):
    """Mobilisation |Ft| / (tanphi |Fn|) after a virtual displacement delta m of p: the normal
    force on p grows by kn (m.n) delta along -n, the tangential spring force on p changes by
    -kt delta (m - (m.n) n)."""
    n = c["normal_p_to_q"]
    mn = np.sum(m * n, axis=1, keepdims=True)
    fn = c["fn_on_p"] - (c["kn"][:, None] * delta[:, None] * mn) * n
    ft = c["ft_on_p"] - c["kt"][:, None] * delta[:, None] * (m - mn * n)
    return np.linalg.norm(ft, axis=1) / (c["tanphi"] * np.linalg.norm(fn, axis=1))


def one_per_particle(c, m):
    """particle_indices with one contact per particle and fluid force m."""
    n = len(c["kn"])
    return A.particle_indices(np.arange(n + 1), fluid_force=m, **c)


class SlidingIndexTest(unittest.TestCase):
    def test_equals_minus_derivative_of_mobilisation(self):
        rng = np.random.default_rng(2024)
        c = random_contacts(rng, 1000)
        m = unit_rows(rng.normal(size=(1000, 3)))
        p = one_per_particle(c, m)["p"]
        fn = np.linalg.norm(c["fn_on_p"], axis=1)
        ft = np.linalg.norm(c["ft_on_p"], axis=1)
        h = 1e-5 * np.minimum(ft / c["kt"], fn / c["kn"])
        p_fd = -(xi_displaced(c, m, h) - xi_displaced(c, m, -h)) / (2 * h)
        rel = np.max(np.abs(p - p_fd) / np.abs(p_fd))
        report("1000 random contacts: worst |P - P_fd| / |P_fd|", rel, 1e-6)
        self.assertLessEqual(rel, 1e-6)
        # The closed form against an independent NumPy evaluation of Eq. 16.
        ref = p_reference(c, m)
        rel_ref = np.max(np.abs(p - ref) / np.abs(ref))
        report("batch P vs NumPy Eq. 16, worst relative difference", rel_ref, 1e-10)
        self.assertLessEqual(rel_ref, 1e-10)
        # The single-contact function gives the batch's numbers.
        for k in range(0, 1000, 97):
            single = A.sliding_index(
                c["fn_on_p"][k], c["ft_on_p"][k], c["normal_p_to_q"][k], c["kn"][k],
                c["kt"][k], c["tanphi"][k], m[k])
            self.assertEqual(single, p[k])

    def test_signs(self):
        rng = np.random.default_rng(11)
        c = random_contacts(rng, 1000, 0.001, 0.9)
        n = c["normal_p_to_q"]
        along_ft = unit_rows(c["ft_on_p"])  # direction of the tangential force acting on p
        cases = [
            ("pull away (m = -m_i): P < 0", -n, -1),
            ("push in (m = m_i): P > 0", n, +1),
            ("move along Ft on p (spring relaxes): P > 0", along_ft, +1),
            ("move against Ft on p (spring loads): P < 0", -along_ft, -1),
        ]
        for name, m, sign in cases:
            with self.subTest(name):
                p = one_per_particle(c, m)["p"]
                wrong = int(np.count_nonzero(np.sign(p) != sign))
                print(f"\n    {name}: {wrong} wrong signs of 1000", end="")
                self.assertEqual(wrong, 0)
        # By hand: N = 2, |Ft| = 0.5 along +y on p, kn = 4, kt = 3, tanphi = 0.5, m_i = +x.
        args = ([-2, 0, 0], [0, 0.5, 0], [1, 0, 0], 4, 3, 0.5)
        self.assertEqual(A.sliding_index(*args, [-1, 0, 0]), -1.0)
        self.assertEqual(A.sliding_index(*args, [1, 0, 0]), 1.0)
        self.assertEqual(A.sliding_index(*args, [0, 1, 0]), 3.0)
        self.assertEqual(A.sliding_index(*args, [0, -1, 0]), -3.0)

    def test_unsheared_limit(self):
        n = np.array([1.0, 0.3, -0.2])
        n /= np.linalg.norm(n)
        m = np.array([0.4, -1.0, 0.7])
        m /= np.linalg.norm(m)
        kn, kt, tanphi, fn = 3.0, 1.5, 0.5, 2.0
        mt = m - (m @ n) * n
        p0, state = A.sliding_index(-fn * n, [0, 0, 0], n, kn, kt, tanphi, m, with_state=True)
        limit = -kt * np.linalg.norm(mt) / (tanphi * fn)
        self.assertEqual(state, A.UNSHEARED)
        self.assertAlmostEqual(p0, limit, delta=1e-14 * abs(limit))
        # |Ft| = 1e-9 along the direction the displacement loads the spring.
        p_eps, state = A.sliding_index(-fn * n, -1e-9 * mt / np.linalg.norm(mt), n, kn, kt,
                                       tanphi, m, with_state=True)
        rel = abs(p_eps - p0) / abs(p0)
        report("|P(|Ft| = 1e-9) - P(0)| / |P(0)|", rel, 1e-6)
        self.assertLessEqual(rel, 1e-6)
        self.assertEqual(state, A.LOADED)

    def test_degenerate_contacts(self):
        args = dict(ft_on_p=[0.1, 0, 0], normal_p_to_q=[0, 0, 1], kn=10, kt=5, tanphi=0.5,
                    m=[1, 0, 0])
        for fn in ([0, 0, 0], [0, 0, 0.3]):  # no force, tensile force
            p, state = A.sliding_index(fn_on_p=fn, with_state=True, **args)
            self.assertEqual((p, state), (0.0, A.UNLOADED))
        p, state = A.sliding_index(fn_on_p=[0, 0, -0.3], fn_min=0.3, with_state=True, **args)
        self.assertEqual((p, state), (0.0, A.UNLOADED))
        args["ft_on_p"] = [0.15, 0, 0]  # |Ft| = tanphi N
        p, state = A.sliding_index(fn_on_p=[0, 0, -0.3], with_state=True, **args)
        self.assertEqual(state, A.SLIDING)
        self.assertAlmostEqual(p, 5 / 0.3 / 0.5, places=12)
        self.assertEqual(A.mobilisation([0, 0, -0.3], [0.15, 0, 0], [0, 0, 1], 0.5), 1.0)


class ParticleIndicesTest(unittest.TestCase):
    def random_set(self, rng, n_particles):
        counts = rng.integers(0, 16, n_particles)
        offsets = np.concatenate([[0], np.cumsum(counts)])
        c = random_contacts(rng, int(offsets[-1]), 0.0, 1.0)
        u = rng.uniform(size=len(c["kn"]))
        c["fn_on_p"][u < 0.05] = 0.0  # unloaded
        c["fn_on_p"][(u >= 0.05) & (u < 0.1)] *= -1.0  # tensile
        ff = unit_rows(rng.normal(size=(n_particles, 3))) * rng.uniform(0.1, 10, (n_particles, 1))
        ff[::50] = 0.0
        return offsets, c, ff

    def test_delta_bounds_parity_and_reference(self):
        rng = np.random.default_rng(99)
        offsets, c, ff = self.random_set(rng, 3000)
        r = A.particle_indices(offsets, fluid_force=ff, **c)
        delta, cn, cr, p, state = r["delta"], r["cn"], r["cr"], r["p"], r["state"]
        self.assertTrue(np.all(np.abs(delta) <= cn))
        self.assertTrue(np.all(cn + r["unloaded"] == np.diff(offsets)))
        self.assertFalse(np.any(np.isnan(p)) or np.any(np.isnan(cr)))
        has_force = np.linalg.norm(ff, axis=1) > 0
        # Parity: Delta = CN (mod 2) wherever no loaded contact has P = 0.
        loaded = (state & A.UNLOADED) == 0
        zero_p = np.add.reduceat(np.r_[(loaded & (p == 0)).astype(int), 0], offsets[:-1])
        zero_p[np.diff(offsets) == 0] = 0
        check = has_force & (zero_p == 0)
        print(f"\n    parity checked on {int(check.sum())} of 3000 particles", end="")
        self.assertGreater(check.sum(), 2500)
        self.assertTrue(np.all((delta[check] - cn[check]) % 2 == 0))
        # Reference: Delta, CN, CR recomputed from the per-contact P and forces in NumPy.
        fn_signed = -np.sum(c["fn_on_p"] * c["normal_p_to_q"], axis=1)
        self.assertTrue(np.array_equal(loaded, fn_signed > 0))
        fmag = np.linalg.norm(c["fn_on_p"] + c["ft_on_p"], axis=1)
        for i in range(3000):
            s = slice(offsets[i], offsets[i + 1])
            pl, ld = p[s], loaded[s]
            self.assertEqual(delta[i], np.sum(pl[ld] > 0) - np.sum(pl[ld] < 0))
            self.assertEqual(cn[i], np.sum(ld))
            if cn[i] == 0:
                self.assertEqual(cr[i], 0.0)
            elif not has_force[i]:
                self.assertEqual(cr[i], math.inf)
                self.assertTrue(np.all(state[s][ld] & A.NO_DIRECTION))
                self.assertEqual(delta[i], 0)
            else:
                ref = np.mean(fmag[s][ld]) / np.linalg.norm(ff[i])
                self.assertAlmostEqual(cr[i], ref, delta=1e-12 * ref)

    def test_contact_ratio_without_contacts_is_zero(self):
        z = np.zeros((0, 3))
        r = A.particle_indices([0, 0, 0], z, z, z, 1.0, 1.0, 0.5, [[1, 0, 0], [0, 0, 0]])
        self.assertEqual(r["cr"].tolist(), [0.0, 0.0])
        self.assertEqual(r["cn"].tolist(), [0, 0])
        self.assertEqual(r["delta"].tolist(), [0, 0])
        self.assertEqual(r["p"].shape, (0,))
        # No particle at all.
        r = A.particle_indices([0], z, z, z, 1.0, 1.0, 0.5, np.zeros((0, 3)))
        self.assertEqual(r["cr"].shape, (0,))

    def test_scalar_coefficients_and_dtypes(self):
        rng = np.random.default_rng(5)
        c = random_contacts(rng, 40)
        offsets = np.array([0, 10, 25, 25, 40], dtype=np.int32)
        ff = rng.normal(size=(4, 3))
        c["kn"][:] = 2e5
        c["tanphi"][:] = 0.5
        a = A.particle_indices(offsets, fluid_force=ff, **c)
        c2 = dict(c, kn=2e5, tanphi=np.float32(0.5))
        c2["fn_on_p"] = c["fn_on_p"].T.copy().T  # Fortran order
        b = A.particle_indices(offsets.astype(np.uint64), fluid_force=ff.tolist(), **c2)
        for key in a:
            self.assertTrue(np.array_equal(a[key], b[key]), key)

    def test_threads_do_not_change_results(self):
        rng = np.random.default_rng(3)
        offsets, c, ff = self.random_set(rng, 4000)
        n0 = yadelbm.num_threads()
        try:
            yadelbm.set_num_threads(1)
            a = A.particle_indices(offsets, fluid_force=ff, **c)
            yadelbm.set_num_threads(max(2, n0))
            b = A.particle_indices(offsets, fluid_force=ff, **c)
        finally:
            yadelbm.set_num_threads(n0)
        for key in a:
            self.assertTrue(np.array_equal(a[key], b[key]), key)


class TMSDTest(unittest.TestCase):
    def trajectories(self, seed, accelerate, nt=200, n=64, dt=1e-3):
        rng = np.random.default_rng(seed)
        r0 = rng.uniform(size=(n, 3))
        v = unit_rows(rng.normal(size=(n, 3))) * rng.uniform(0.1, 2, (n, 1))
        t = np.arange(nt) * dt
        s = 0.5 * t**2 if accelerate else t
        return t, r0[None] + s[:, None, None] * v[None], np.mean(np.sum(v * v, axis=1))

    def test_constant_velocity_slope_two(self):
        t, pos, v2 = self.trajectories(1, False)
        y = A.tmsd(pos)
        self.assertEqual(y[0], 0.0)
        ref = np.mean(np.sum((pos - pos[0]) ** 2, axis=2), axis=1)
        rel = np.max(np.abs(y[1:] - ref[1:]) / ref[1:])
        report("TMSD vs NumPy mean squared displacement, relative", rel, 1e-12)
        self.assertLessEqual(rel, 1e-12)
        rel = np.max(np.abs(y[1:] / (v2 * t[1:] ** 2) - 1))
        report("TMSD vs <|v|^2> t^2, relative", rel, 1e-9)
        self.assertLessEqual(rel, 1e-9)
        slope = A.loglog_slope(t, y)
        print(f"\n    constant velocity: slope {slope:.12f}, reference 2", end="")
        report("|slope - 2|", abs(slope - 2), 1e-6)
        self.assertAlmostEqual(slope, 2.0, delta=1e-6)

    def test_constant_force_from_rest_slope_four(self):
        t, pos, _ = self.trajectories(2, True, dt=1e-2)
        slope = A.loglog_slope(t, A.tmsd(pos), 0.05, 1.5)
        print(f"\n    constant force from rest: slope {slope:.12f}, reference 4", end="")
        report("|slope - 4|", abs(slope - 4), 1e-6)
        self.assertAlmostEqual(slope, 4.0, delta=1e-6)


class BadInputTest(unittest.TestCase):
    def setUp(self):
        self.single = dict(fn_on_p=[-1, 0, 0], ft_on_p=[0, 0.1, 0], normal_p_to_q=[1, 0, 0],
                           kn=1e4, kt=1e4, tanphi=0.5, m=[0, 1, 0])
        z = np.zeros((2, 3))
        fn = z.copy()
        fn[:, 0] = -1
        n = z.copy()
        n[:, 0] = 1
        self.batch = dict(offsets=[0, 1, 2], fn_on_p=fn, ft_on_p=z, normal_p_to_q=n, kn=1e4,
                          kt=1e4, tanphi=0.5, fluid_force=np.ones((2, 3)))

    def check(self, fn, kwargs, needle):
        with self.assertRaises(A.ConfigError) as ctx:
            fn(**kwargs)
        msg = str(ctx.exception)
        self.assertIn(needle, msg)
        self.assertIn("expected", msg)

    def test_config_error_is_the_package_class(self):
        self.assertIs(A.ConfigError, yadelbm.ConfigError)
        self.assertTrue(issubclass(A.ConfigError, ValueError))

    def test_single(self):
        bad = [
            (dict(tanphi=0), "tanphi = 0"), (dict(tanphi=-1), "tanphi = -1"),
            (dict(tanphi=math.nan), "tanphi = nan"), (dict(tanphi=math.inf), "tanphi = inf"),
            (dict(kn=-1), "kn = -1"), (dict(kt=-2), "kt = -2"), (dict(kn="stiff"), "kn = 'stiff'"),
            (dict(fn_on_p=[math.nan, 0, 0]), "fn_on_p = (nan"), (dict(ft_on_p=[0, 0]), "ft_on_p has shape (2,)"),
            (dict(normal_p_to_q=[0, 0, 0]), "normal_p_to_q = (0, 0, 0)"),
            (dict(m=[0, 0, 0]), "m = (0, 0, 0)"), (dict(m=[[1, 0, 0]]), "m has shape (1, 3)"),
            (dict(fn_min=-1), "fn_min = -1"), (dict(sliding_tol=1.5), "sliding_tol = 1.5"),
        ]
        for change, needle in bad:
            with self.subTest(needle):
                self.check(A.sliding_index, dict(self.single, **change), needle)

    def test_batch(self):
        bad = [
            (dict(offsets=[0, 1.0, 2]), "offsets has dtype"),
            (dict(offsets=[]), "offsets has shape (0,)"),
            (dict(offsets=[0, 2, 1]), "offsets[2] = 1"),
            (dict(offsets=[1, 1, 2]), "offsets[0] = 1"),
            (dict(offsets=[0, 1, 3]), "offsets[2] = 3"),
            (dict(fn_on_p=np.zeros((2, 2))), "fn_on_p has shape (2, 2)"),
            (dict(ft_on_p=np.zeros((3, 3))), "ft_on_p has shape (3, 3)"),
            (dict(normal_p_to_q=np.zeros((2, 3))), "normal_p_to_q[0] = (0, 0, 0)"),
            (dict(kn=np.array([1.0, -1.0])), "kn[1] = -1"),
            (dict(kn=np.ones(3)), "kn has shape (3,)"),
            (dict(kt=-1.0), "kt = -1"),
            (dict(tanphi=0.0), "tanphi = 0"),
            (dict(tanphi=[0.5, math.nan]), "tanphi[1] = nan"),
            (dict(fluid_force=np.ones((3, 3))), "fluid_force has shape (3, 3)"),
            (dict(fluid_force=[[1, 1, 1], [0, math.inf, 0]]), "fluid_force[1] = (0, inf, 0)"),
            (dict(fn_min=math.nan), "fn_min = nan"),
        ]
        for change, needle in bad:
            with self.subTest(needle):
                self.check(A.particle_indices, dict(self.batch, **change), needle)

    def test_tmsd_and_slope(self):
        self.check(A.tmsd, dict(positions=np.zeros((3, 4))), "positions has shape (3, 4)")
        self.check(A.tmsd, dict(positions=np.zeros((3, 0, 3))), "positions has shape (3, 0, 3)")
        pos = np.zeros((2, 2, 3))
        pos[1, 0, 2] = math.nan
        self.check(A.tmsd, dict(positions=pos), "positions[1, 0, 2] = nan")
        self.check(A.tmsd, dict(positions="abc"), "positions = 'abc'")
        t, y = [0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 4.0, 9.0]
        self.check(A.loglog_slope, dict(t=t, y=y[:2]), "y has shape (2,)")
        self.check(A.loglog_slope, dict(t=t, y=y, t_min=2.5), "holds 1 time(s)")
        self.check(A.loglog_slope, dict(t=t, y=y, t_min=3.0, t_max=1.0), "t_min = 3")
        self.check(A.loglog_slope, dict(t=t, y=[0.0, 0.0, 4.0, 9.0]), "y[1] = 0")
        self.check(A.loglog_slope, dict(t=[0.0, 1.0, math.nan, 3.0], y=y), "t[2] = nan")


if __name__ == "__main__":
    unittest.main()
