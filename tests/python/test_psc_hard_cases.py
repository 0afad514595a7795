"""Hard cases of the partially saturated cells with moving spheres (scripts/psc_hard_cases.py),
with the default coupling (calibrated radius, relax_covered_cells): overlapping spheres moving
through each other and spheres spinning at up to 0.1 cell per step (the scenes' clamp speed), cells
uncovered and covered every step, one large sphere spinning alone; and what holds without
relax_covered_cells.

Run from the repository root after `make build`:

    PYTHONPATH=build/python /usr/bin/python3 -m unittest discover -s tests/python -p 'test_psc_hard*' -v

Beyond the clamp speed the coupling does not hold (overlapping spheres at 0.2 cell per step leave
the density range within 34-59 steps: `scripts/psc_hard_cases.py --cases overlap_0.2`); that is
measured by the script, not tested here.
"""

import os
import sys
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
import psc_hard_cases  # noqa: E402


class TestHardCases(unittest.TestCase):
    def check(self, case, tau, steps=1000, cap=1.0, mass=1e-13, band=(0.5, 2.0), relax=None):
        row = psc_hard_cases.run(case, tau, "calibrated", steps, cap=cap, relax=relax)
        print(f"\n    {case} tau {tau} cap {cap} relax {row['relax_covered_cells']}: {row['steps']} of {steps} steps, mass change "
              f"{row['mass_change']:+.2e} (tolerance {mass:.0e}), density {row['rho_min']:.3f} .. {row['rho_max']:.3f} "
              f"(allowed {band[0]} .. {band[1]})", end="")
        self.assertIsNone(row["failure"], row["failure"])
        self.assertLessEqual(abs(row["mass_change"]), mass)
        self.assertGreater(row["rho_min"], band[0])
        self.assertLess(row["rho_max"], band[1])

    def test_overlapping_spheres_moving_through_each_other(self):
        for tau in (0.51, 0.6, 1.0):
            self.check("overlap_0.1", tau)
        self.check("overlap_0.05", 0.6, band=(0.8, 1.25))

    def test_overlapping_spheres_spinning(self):
        for tau in (0.51, 1.0):
            self.check("spin_0.1", tau)

    def test_one_large_sphere_spinning(self):
        # its interior stays near rest density: the fluid inside is relaxed
        self.check("spinone_8", 0.6, band=(0.9, 1.1))

    def test_non_overlapping_layers_at_a_tenth_of_a_cell_per_step(self):
        for tau in (0.51, 1.0):
            self.check("layers_0.1", tau, band=(0.9, 1.1))

    def test_sphere_reversing_every_15_steps(self):
        # cells uncovered and covered every step
        self.check("uncover", 0.6, band=(0.6, 1.4))

    def test_without_relax_covered_cells(self):
        # what the coupling holds without it: layers, and moving overlaps with the overlap cap
        self.check("layers_0.1", 0.6, relax=False, band=(0.9, 1.1))
        self.check("overlap_0.1", 0.6, cap=0.7, relax=False)

    def test_skip_interior_conserves_mass(self):
        # spheres with interior cells: moving too little for any cell to enter or leave the
        # interior, moving so that cells enter and leave it, and overlapping large spheres moving
        # through each other (mass counted with what the skipped cells keep)
        self.check("skiplayers_1e-06", 0.6, steps=500, mass=1e-15, band=(0.999, 1.001))
        self.check("skiplayers_0.01", 0.6, steps=500, mass=1e-13, band=(0.99, 1.01))
        row = psc_hard_cases.run("overlapbig_0.05_skip", 0.6, "calibrated", 300)
        print(f"\n    overlapbig_0.05_skip: {row['interior_cells']} interior cells at the end, mass change "
              f"{row['mass_change']:+.2e} (tolerance 1e-13)", end="")
        self.assertIsNone(row["failure"], row["failure"])
        self.assertGreater(row["interior_cells"], 50)
        self.assertLessEqual(abs(row["mass_change"]), 1e-13)


if __name__ == "__main__":
    unittest.main()
