"""Bad input at the yadelbm._core bindings, second round (stdlib unittest).

Every argument of the module is parsed by the binding itself: a value of the wrong kind (a string
where a number is expected, a float where an integer is, an integer out of range, None or 2
where a flag is) raises ConfigError naming the parameter, the value and what is allowed, never
pybind11's bare "incompatible function arguments" TypeError; NumPy scalars are numbers
everywhere. Resources are checked before they are taken: a lattice or coupling tables larger
than the memory, a sphere larger than half a periodic axis, an absurd thread count. The cases
that could take the machine's memory run in a subprocess whose address space is capped, so
that a check that fails to refuse meets MemoryError there instead of the out-of-memory killer.

Run from the repository root after `make build`:

    PYTHONPATH=build/python /usr/bin/python3 -m unittest tests/python/test_bad_input_core.py -v
"""

import fractions
import os
import subprocess
import sys
import tempfile
import textwrap
import unittest

import numpy as np

import yadelbm
from yadelbm import ConfigError, Lattice, UnitConverter


def mem_available():
    """MemAvailable of /proc/meminfo in bytes, or None."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return 1024 * int(line.split()[1])
    except OSError:
        pass
    return None


def run_capped(script, extra_bytes=2 * 10**9, timeout=120):
    """Runs script in a fresh interpreter, in a temporary folder, whose address space is capped
    at its size after importing yadelbm plus extra_bytes; returns (returncode, stdout, stderr)."""
    prologue = textwrap.dedent(
        f"""
        import resource
        import numpy as np, yadelbm
        from yadelbm import ConfigError, Lattice
        with open("/proc/self/status") as fh:
            vm = [int(l.split()[1]) * 1024 for l in fh if l.startswith("VmSize:")][0]
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        cap = vm + {int(extra_bytes)}
        if hard == resource.RLIM_INFINITY or hard > cap:
            resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
        """
    )
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(os.path.abspath(p) for p in sys.path if p)
    with tempfile.TemporaryDirectory() as tmp:  # where a file written by mistake lands
        proc = subprocess.run([sys.executable, "-c", prologue + textwrap.dedent(script)],
                              capture_output=True, text=True, env=env, timeout=timeout, cwd=tmp)
    return proc.returncode, proc.stdout, proc.stderr


class Expect(unittest.TestCase):
    def expect(self, needles, func, *args, **kwargs):
        """func(*args, **kwargs) must raise ConfigError whose message holds every needle."""
        if isinstance(needles, str):
            needles = [needles]
        with self.assertRaises(ConfigError) as cm:
            func(*args, **kwargs)
        message = str(cm.exception)
        for needle in needles:
            self.assertIn(needle, message)
        return message


class TestArgumentKinds(Expect):
    """Each value of the wrong kind is a ConfigError naming the parameter and the value."""

    def test_lattice_numbers(self):
        base = dict(shape=(4, 4, 4), tau=0.8)
        for name in ("tau", "magic", "rho_low", "rho_high", "rho_min", "rho_max"):
            for bad in ("a", None, True, 1 + 2j, [0.8], np.array([0.8, 0.9]), b"1",
                        np.complex128(1.0), "0.8"):
                with self.subTest(name=name, value=bad):
                    kwargs = {**base, name: bad}
                    if name == "magic":
                        kwargs["collision"] = "trt"
                    msg = self.expect([f"{name} = {bad!r}", "real number"], Lattice, **kwargs)
                    if bad == "a":
                        print(f"\n    {name}='a' -> {msg[:110]}", end="")

    def test_lattice_shape(self):
        for bad, needle in [(("a", 2, 3), "shape[0] (x) = 'a'"), ((4, 4.0, 4), "shape[1] (y) = 4.0"),
                            ((4, 4, True), "shape[2] (z) = True"),
                            ((4, 2**40, 4), "shape[1] (y) = 1099511627776"),
                            ((4, 4, None), "shape[2] (z) = None"),
                            ((4, 4, np.float32(4)), "shape[2] (z)")]:
            with self.subTest(shape=bad):
                msg = self.expect([needle, "integer"], Lattice, shape=bad, tau=0.8)
                print(f"\n    shape={bad!r} -> {msg[:110]}", end="")

    def test_lattice_flags(self):
        for name in ("link_velocity", "skip_interior"):
            for bad in (None, 2, -1, 0.5, "yes", "", np.float64(1.0), [True]):
                with self.subTest(name=name, value=bad):
                    msg = self.expect([f"{name} = {bad!r}", "True or False"], Lattice, (4, 4, 4), 0.8,
                                      **{name: bad})
                    if bad is None:
                        print(f"\n    {name}=None -> {msg[:110]}", end="")
        # the flags given as 0 and 1, NumPy bools and NumPy integers 0/1 are taken
        for ok in (0, 1, np.bool_(True), np.False_, np.int64(1), np.array(True)):
            Lattice((4, 4, 4), 0.8, link_velocity=ok, skip_interior=ok)
        self.assertFalse(Lattice((4, 4, 4), 0.8, link_velocity=np.False_).link_velocity)
        self.assertTrue(Lattice((4, 4, 4), 0.8, skip_interior=1).skip_interior)

    def test_step(self):
        lat = Lattice((4, 3, 2), 0.8)
        for bad in ("a", 2**40, 2**31, -1, 1.5, 2.0, True, None, np.float64(3), np.int64(-2),
                    [1], 10**30):
            with self.subTest(n=bad):
                msg = self.expect([f"n = {bad!r}", "number of steps", "[0, 2147483647]"], lat.step, bad)
                if bad in (2**40, "a"):
                    print(f"\n    step({bad!r}) -> {msg[:110]}", end="")
        self.assertEqual(lat.steps, 0)
        lat.step(np.int64(2))
        lat.step(np.uint8(1))
        lat.step(np.array(1))
        self.assertEqual(lat.steps, 4)

    def test_num_threads(self):
        before = yadelbm.num_threads()
        for bad in (-1, 0, 10**20, "a", 2.0, None, True, np.float32(2), 2**31):
            with self.subTest(n=bad):
                msg = self.expect([f"n = {bad!r}", "number of OpenMP threads", "[1, "],
                                  yadelbm.set_num_threads, bad)
                if bad in (-1, 10**20):
                    print(f"\n    set_num_threads({bad!r}) -> {msg[:140]}", end="")
        self.assertEqual(yadelbm.num_threads(), before)
        yadelbm.set_num_threads(np.int64(1))
        self.assertEqual(yadelbm.num_threads(), 1)
        yadelbm.set_num_threads(before)

    def test_lattice_methods(self):
        lat = Lattice((4, 3, 2), 0.8, boundary=("pressure", "wall", "periodic"))
        self.expect(["rho_low = 'a'", "real number"], lat.set_pressure, "a", 1.0)
        self.expect(["rho_high = None", "real number"], lat.set_pressure, 1.0, None)
        self.expect(["body_force = 'abc'", "not a string"], setattr, lat, "body_force", "abc")
        self.expect(["body_force", "strings"], setattr, lat, "body_force", ["1e-6", "0", "0"])
        self.expect(["body_force", "complex"], setattr, lat, "body_force", [1j, 0, 0])
        self.expect(["rho = '1.0'", "not a string"], lat.initialize, rho="1.0")
        self.expect(["u", "strings"], lat.initialize, u=np.full((4, 3, 2, 3), "0"))
        self.expect(["mask", "strings"], lat.set_solid, np.full((4, 3, 2), "1"))
        self.expect(["f", "complex"], lat.set_populations, lat.populations() + 0j)
        self.expect(["state", "not a number"], lat.set_state, np.array([None] * 10, dtype=object))
        # nothing changed
        self.assertEqual((lat.rho_low, lat.rho_high), (1.0, 1.0))
        self.assertEqual(lat.body_force, (0.0, 0.0, 0.0))
        np.testing.assert_array_equal(lat.density(), 1.0)

    def test_set_particles(self):
        lat = Lattice((8, 8, 8), 0.8)
        self.expect(["pos = 'abc'", "not a string"], lat.set_particles, "abc", [1.0])
        self.expect(["pos", "strings"], lat.set_particles, [["1", "2", "3"]], [1.0])
        self.expect(["radius", "complex"], lat.set_particles, [[4, 4, 4]], np.array([1 + 0j]))
        self.expect(["vel", "not a number"], lat.set_particles, [[4, 4, 4]], [1.0],
                    vel=np.array([[0, None, 0]], dtype=object))
        self.expect(["omega", "strings"], lat.set_particles, [[4, 4, 4]], [1.0], omega=[["0", "0", "0"]])
        self.assertEqual(lat.coupling_stats()["particles"], 0)
        # NumPy arrays of any real dtype, and object arrays of numbers, are taken
        lat.set_particles(np.array([[4, 4, 4]], dtype=np.int16), np.array([1.5], dtype=np.float32),
                          vel=np.array([[0, 0, 0]], dtype=object))
        self.assertEqual(lat.coupling_stats()["particles"], 1)

    def test_write_vti(self):
        lat = Lattice((3, 3, 3), 0.8)
        with tempfile.TemporaryDirectory() as tmp:
            cut = os.path.join(tmp, "cut")
            for bad, needle in [(3, "path = 3"), (None, "path = None"), ("", "path = ''"),
                                (cut + "\0tail.vti", "NUL"), (b"x\0y", "NUL"), ([cut], "path = [")]:
                with self.subTest(path=bad):
                    msg = self.expect([needle, "file name"], lat.write_vti, bad)
                    print(f"\n    write_vti({bad!r:.30}) -> {msg[:100]}", end="")
            self.assertFalse(os.path.exists(cut), "nothing may be written under the cut name")
            self.expect(["spacing = 'a'", "real number"], lat.write_vti, os.path.join(tmp, "a.vti"), "a")
            lat.write_vti(os.path.join(tmp, "b.vti").encode(), spacing=np.float32(0.5))
            self.assertTrue(os.path.exists(os.path.join(tmp, "b.vti")))

    def test_unit_converter(self):
        good = dict(dx=1e-3, nu=1e-6, rho=1000.0, dt=1e-4)
        for name in good:
            for bad in ("a", None, True, [1e-3], 1j):
                with self.subTest(name=name, value=bad):
                    self.expect([f"{name} = {bad!r}", "real number"], UnitConverter.from_dt,
                                **{**good, name: bad})
        msg = self.expect(["tau = '0.8'", "real number"], UnitConverter.from_tau, 1e-3, 1e-6, 1000.0, "0.8")
        print(f"\n    from_tau(tau='0.8') -> {msg[:100]}", end="")
        uc = UnitConverter.from_dt(**good)
        self.expect(["u = 'a'", "a number or an array"], uc.velocity_to_lattice, "a")
        self.expect(["x_lat", "strings"], uc.length_to_si, ["1", "2"])
        self.expect(["u = 1j"], uc.mach, 1j)
        self.expect(["u = None"], uc.mach, None)
        self.expect(["u = 'fast'", "real number"], uc.velocity_warnings, "fast")
        self.expect(["m", "complex"], uc.mass_to_lattice, np.array([1j]))


class TestNumpyScalarsAreNumbers(unittest.TestCase):
    def test_everywhere_a_number_is_taken(self):
        lat = Lattice(shape=(np.int64(4), np.int32(3), np.uint8(2)), tau=np.float32(0.8),
                      collision="trt", magic=np.float64(0.25), rho_low=np.float32(1.0),
                      rho_high=np.int64(1), rho_min=np.float16(0.5), rho_max=fractions.Fraction(2),
                      link_velocity=np.bool_(True), skip_interior=np.False_)
        self.assertEqual(lat.shape, (4, 3, 2))
        self.assertEqual(lat.tau, float(np.float32(0.8)))
        self.assertEqual(lat.magic, 0.25)
        self.assertFalse(lat.skip_interior)
        lat.step(np.int64(5))
        self.assertEqual(lat.steps, 5)
        lat.set_pressure(np.float32(1.0), np.array(1.0))
        with tempfile.TemporaryDirectory() as tmp:
            lat.write_vti(os.path.join(tmp, "x.vti"), spacing=np.float64(0.5),
                          origin=(np.float32(0), 0, np.int64(1)))
        uc = UnitConverter.from_dt(np.float64(1e-3), np.float32(1e-6), np.int64(1000), np.float64(1e-4))
        self.assertAlmostEqual(uc.dt, 1e-4, places=18)
        uc2 = UnitConverter.from_tau(dx=np.float32(1e-3), nu=1e-6, rho=1000, tau=np.float64(0.8))
        self.assertAlmostEqual(uc2.tau, 0.8, places=12)

    def test_conversions_keep_numbers_and_arrays(self):
        uc = UnitConverter.from_dt(1e-3, 1e-6, 1000.0, 1e-4)
        for x in (0.1, 1, np.float32(0.1), np.int64(2), np.array(0.3)):
            y = uc.velocity_to_lattice(x)
            self.assertIsInstance(y, float, repr(x))
            self.assertEqual(y, uc.velocity_to_lattice(float(x)))
            self.assertAlmostEqual(y, float(x) * 1e-4 / 1e-3, places=14)
        a = np.arange(6, dtype=np.float32).reshape(2, 3).T  # not contiguous
        y = uc.length_to_lattice(a)
        self.assertIsInstance(y, np.ndarray)
        self.assertEqual(y.shape, (3, 2))
        self.assertEqual(y.dtype, np.float64)
        np.testing.assert_array_equal(y, [[uc.length_to_lattice(float(v)) for v in row] for row in a])
        np.testing.assert_array_equal(uc.length_to_lattice([[1.0, 2.0]]),
                                      [[uc.length_to_lattice(1.0), uc.length_to_lattice(2.0)]])
        self.assertEqual(uc.mach(np.float64(0.0)), 0.0)
        self.assertEqual(uc.velocity_warnings(np.float32(1e-9)), [])
        self.assertEqual(uc.force_to_si(np.zeros(0)).shape, (0,))


class TestResources(Expect):
    def test_num_threads_limit(self):
        before = yadelbm.num_threads()
        hw = os.cpu_count() or 1
        try:
            # the limit the message states; its value follows the processors OpenMP sees
            msg = self.expect(["n = 100000", "number of OpenMP threads", "hardware threads"],
                              yadelbm.set_num_threads, 100000)
            limit = int(msg.split("[1, ")[1].split("]")[0])
            print(f"\n    {msg} (os.cpu_count() = {hw})", end="")
            self.assertGreaterEqual(limit, 4)
            self.expect(f"n = {limit + 1}", yadelbm.set_num_threads, limit + 1)
            yadelbm.set_num_threads(2)
            openmp = yadelbm.num_threads() == 2  # without OpenMP the core has one thread, whatever is set
            yadelbm.set_num_threads(limit)
            self.assertEqual(yadelbm.num_threads(), limit if openmp else 1)
        finally:
            yadelbm.set_num_threads(before)

    def test_absurd_thread_count_does_not_crash(self):
        rc, out, err = run_capped(
            """
            lat = Lattice((8, 8, 8), 0.8)
            for n in (10**6, 2**31 - 1, 10**20, -1):
                try:
                    yadelbm.set_num_threads(n)
                except ConfigError as e:
                    print("REFUSED", n)
            lat.step(3)
            print("STEPPED", lat.steps)
            """)
        self.assertEqual(rc, 0, out + err)
        self.assertEqual(out.count("REFUSED"), 4, out + err)
        self.assertIn("STEPPED 3", out)

    def test_lattice_larger_than_memory(self):
        avail = mem_available()
        if avail is None:
            self.skipTest("MemAvailable cannot be read")
        # two arrays of 19 doubles per cell that together need 1.5 x MemAvailable
        nz = int(np.ceil(1.5 * avail / (2 * 19 * 8) / 1e6))
        rc, out, err = run_capped(
            f"""
            import time
            t0 = time.perf_counter()
            try:
                Lattice((1000, 1000, {nz}), 0.8)
                print("ACCEPTED")
            except ConfigError as e:
                print("REFUSED", time.perf_counter() - t0)
                print(e)
            """)
        print(f"\n    MemAvailable {avail / 1e9:.3g} GB, shape (1000, 1000, {nz}): {out.strip()[:300]}", end="")
        self.assertEqual(rc, 0, out + err)
        self.assertIn("REFUSED", out, out + err)
        self.assertIn(f"shape = (1000, 1000, {nz})", out)
        self.assertIn(" bytes", out)
        self.assertIn("; this machine has ", out)  # refused before allocating
        self.assertIn("available (MemAvailable in /proc/meminfo)", out)
        self.assertLess(float(out.split()[1]), 1.0)

    def test_coupling_tables_larger_than_memory(self):
        avail = mem_available()
        if avail is None:
            self.skipTest("MemAvailable cannot be read")
        n = int(np.ceil(4.0 * avail / (64**3 * 100)))
        rc, out, err = run_capped(
            f"""
            lat = Lattice((64, 64, 64), 0.8, boundary="wall")
            lat.set_particles([[32, 32, 32]], [4.0])
            rng = np.random.default_rng(3)
            try:
                lat.set_particles(rng.uniform(0, 64, size=({n}, 3)), np.full({n}, 60.0))
                print("ACCEPTED")
            except ConfigError as e:
                print("REFUSED")
                print(e)
            print("PARTICLES", lat.coupling_stats()["particles"])
            """)
        print(f"\n    {n} spheres of radius 60 on 64^3: {out.strip()[:300]}", end="")
        self.assertEqual(rc, 0, out + err)
        self.assertIn("REFUSED", out, out + err)
        self.assertIn(f"set_particles: {n} particles", out)
        self.assertIn(" bytes", out)
        self.assertIn("available (MemAvailable in /proc/meminfo)", out)
        self.assertIn("PARTICLES 1", out)  # the lattice keeps its spheres

    def test_huge_sphere_on_walls(self):
        for r in (1e3, 1e300):
            lat = Lattice((12, 12, 12), 0.8, boundary="wall")
            lat.set_particles([[6, 6, 6]], [r])
            st = lat.coupling_stats()
            print(f"\n    radius {r:g} on 12^3 with walls: {st['coupled_cells']} coupled, "
                  f"{st['update_seconds']:.4f} s", end="")
            self.assertEqual(st["coupled_cells"], 12**3)
            self.assertEqual(st["covered_cells"], 12**3)
            self.assertLess(st["update_seconds"], 1.0)

    def test_sphere_larger_than_half_a_periodic_axis(self):
        lat = Lattice((16, 10, 16), 0.8, boundary=("wall", "periodic", "wall"))
        lat.set_particles([[8, 5, 8]], [3.0])
        msg = self.expect(["particle 1", "radius = 5.5", "periodic axis y", "limit is 5 cells"],
                          lat.set_particles, [[8, 5, 8], [8, 5, 8]], [3.0, 5.5])
        print(f"\n    {msg}", end="")
        self.assertEqual(lat.coupling_stats()["particles"], 1)
        lat.set_particles([[8, 5, 8]], [5.0])  # exactly half is taken
        self.expect(["position component y", "periodic"], lat.set_particles, [[8, 1e13, 8]], [2.0])


class TestNothingCrashes(unittest.TestCase):
    def test_bad_inputs_in_a_fresh_interpreter(self):
        rc, out, err = run_capped(
            """
            from yadelbm import UnitConverter
            bad = [
                lambda: Lattice(shape=("a", 2, 3), tau=0.8),
                lambda: Lattice((4, 4, 4), "0.8"),
                lambda: Lattice((4, 4, 4), 0.8, link_velocity=None),
                lambda: Lattice((4, 4, 4), 0.8).step(2**40),
                lambda: Lattice((4, 4, 4), 0.8).step("a"),
                lambda: yadelbm.set_num_threads(-1),
                lambda: yadelbm.set_num_threads(10**20),
                lambda: Lattice((4, 4, 4), 0.8).write_vti("x\\0y"),
                lambda: Lattice((8, 8, 8), 0.8).set_particles([[4, 4, 4]], [1e300]),
                lambda: Lattice((8, 8, 8), 0.8).set_particles([[4, 4, 1e300]], [1.0]),
                lambda: UnitConverter.from_dt("a", 1, 1, 1),
                lambda: UnitConverter.from_dt(1e-3, 1e-6, 1e3, 1e-4).mach("a"),
            ]
            caught = 0
            for f in bad:
                try:
                    f()
                except ConfigError:
                    caught += 1
            print("CAUGHT", caught, "OF", len(bad))
            """)
        self.assertEqual(rc, 0, out + err)
        self.assertIn("CAUGHT 12 OF 12", out, out + err)


if __name__ == "__main__":
    unittest.main()
