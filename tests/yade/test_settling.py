"""Settling sphere (ten Cate et al. 2002, case E1) at 8 cells per diameter with 10 and with 1
DEM steps per lattice step: each within 5% of the measured maximum settling velocity, and the
two within 1% of each other. Run: yade -n -x tests/yade/test_settling.py
"""
import sys

import settling_sphere  # scripts/ is on PYTHONPATH (set by ctest)

failures = []
r10 = settling_sphere.run("E1", 8, 10)
r1 = settling_sphere.run("E1", 8, 1)
for r in (r10, r1):
    if r["rel_error"] > r["tolerance"]:
        failures.append(r["case"])
diff = abs(r10["measured"] - r1["measured"]) / r1["measured"]
print(f"sub-cycling: N = 10 vs N = 1 max settling velocity differ by {diff:.3e} (tolerance 1e-2)")
if diff > 0.01:
    failures.append("sub-cycling")
print("FAILED: " + ", ".join(failures) if failures else "settling checks passed")
sys.exit(1 if failures else 0)
