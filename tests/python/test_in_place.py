"""In-place streaming through the Python API: Lattice(in_place=True) gives the flow of the two-array
lattice (state, forces, torques) in half the population memory, and a state taken in the pushed
form continues bit for bit when given back with its form. Run: PYTHONPATH=build/python
/usr/bin/python3 -m unittest tests/python/test_in_place.py -v
"""
import unittest

import numpy as np

import yadelbm


def lattice(in_place, precision="double"):
    lat = yadelbm.Lattice((30, 24, 22), 0.7, collision="trt", precision=precision,
                          boundary=("pressure", "wall", "periodic"), rho_low=0.999, rho_high=1.001,
                          body_force=(1e-5, 0, 0), in_place=in_place)
    return lat


def spheres(t):
    pos = [[9 + t, 12, 11], [20 - t, 7 + 0.5 * t, 9], [22.5 - t, 7 + 0.5 * t, 10]]
    return pos, [4.6, 2.2, 1.6], [[0.01, 0, 0.002], [-0.01, 0.005, 0], [-0.01, 0.005, 0]], \
        [[0, 0, 0.02], [0.01, 0, 0], [0, 0.03, 0]]


class InPlace(unittest.TestCase):
    def test_same_flow_as_two_arrays(self):
        """Moving spheres, pressure faces and walls, 3 rounds of 7 steps: the largest difference of
        the state, the forces and the torques is within round-off (1e-14 in double, 1e-6 in
        float)."""
        for precision, tol in (("double", 1e-14), ("float", 1e-6)):
            a, b = lattice(False, precision), lattice(True, precision)
            d = 0.0
            for r in range(3):
                for lat in (a, b):
                    lat.set_particles(*spheres(0.7 * r))
                    lat.step(7)
                d = max(d, float(np.abs(a.state() - b.state()).max()),
                        float(np.abs(a.particle_forces() - b.particle_forces()).max()),
                        float(np.abs(a.particle_torques() - b.particle_torques()).max()))
            print(f"\n  {precision}: in place vs two arrays, largest difference {d:.3e} (tolerance {tol:g})")
            self.assertLessEqual(d, tol)
            self.assertTrue(b.in_place and not a.in_place)
            self.assertIn("in_place=True", repr(b))

    def test_half_the_population_memory(self):
        a, b = lattice(False), lattice(True)
        pa, pb = a.memory_bytes[0], b.memory_bytes[0]
        print(f"\n  population bytes per cell: two arrays {pa / a.cells:.1f}, in place {pb / b.cells:.1f}")
        self.assertEqual(pb / pa, 0.5)
        self.assertGreaterEqual(b.memory_bytes[1], pb)

    def test_checkpoint_in_the_pushed_form(self):
        """After an odd number of steps the array is in its pushed form; set_state(state, pushed)
        on a new lattice continues bit for bit."""
        a = lattice(True)
        a.set_particles(*spheres(0.0))
        a.step(5)
        self.assertTrue(a.pushed)
        b = lattice(True)
        b.set_particles(*spheres(0.0))
        b.set_state(a.state(), pushed=a.pushed)
        a.step(4)
        b.step(4)
        d = float(np.abs(a.state() - b.state()).max())
        print(f"\n  restored in the pushed form: largest difference after 4 steps {d:.3e} (expected 0)")
        self.assertEqual(d, 0.0)
        self.assertEqual(a.pushed, b.pushed)

    def test_bad_input(self):
        with self.assertRaisesRegex(yadelbm.ConfigError, "in_place"):
            yadelbm.Lattice((8, 8, 8), 0.7, in_place="yes")
        with self.assertRaisesRegex(yadelbm.ConfigError, "pushed = true needs a lattice streamed in place"):
            two = lattice(False)
            two.set_state(two.state(), pushed=True)
        with self.assertRaisesRegex(yadelbm.ConfigError, "pushed"):
            lattice(True).set_state(lattice(True).state(), pushed="no")


if __name__ == "__main__":
    unittest.main()
