"""The two passes of in-place streaming timed apart, beside the two-array pull, in one run:
Lattice.step(1) repeated, each time booked on the form the array started in (Lattice.pushed:
False, the pull-and-push pass from the canonical form; True, the local pass back), best of 30.

Run: PYTHONPATH=build/python OMP_NUM_THREADS=2 /usr/bin/python3 bench/in_place_passes.py [float|double] [N]
(default float, 120: a periodic box of fluid, TRT, tau 0.8, body force on, as lbm_bench's plain case).
"""
import sys
import time

import yadelbm

prec = sys.argv[1] if len(sys.argv) > 1 else "float"
N = int(sys.argv[2]) if len(sys.argv) > 2 else 120
if prec not in ("float", "double") or N < 8:
    sys.exit(f"precision = {prec!r}, N = {N} are not allowed: float or double, and N >= 8")
for in_place in (False, True):
    lat = yadelbm.Lattice((N, N, N), 0.8, collision="trt", precision=prec, body_force=(1e-6, 0, 0), in_place=in_place)
    lat.step(2)
    best = {}
    for _ in range(30):
        form = lat.pushed
        t0 = time.perf_counter()
        lat.step(1)
        best[form] = min(best.get(form, 1e300), time.perf_counter() - t0)
    rates = ", ".join(f"{'local pass' if k else ('pull and push' if in_place else 'pull')} "
                      f"{N ** 3 / v / 1e6:.1f} MLUPS" for k, v in sorted(best.items()))
    print(f"{prec}, {N}^3, {yadelbm.num_threads()} threads, {'in place' if in_place else 'two arrays'}: {rates}")
