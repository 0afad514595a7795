"""Cost of the engine's velocity filter (yadelbm.engine.filter_velocities) per lattice step, timed
alone for the quick scale's and the paper scale's number of grains (best of 5 runs of 100 steps).

    PYTHONPATH=build/python /usr/bin/python3 bench/velocity_filter_cost.py
"""
import time

import numpy as np

from yadelbm.engine import filter_velocities


def per_step(n, steps=100, reps=5):
    rng = np.random.default_rng(1)
    ids = np.arange(n, dtype=np.int64)
    v, w = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    best = float("inf")
    for _ in range(reps):
        state = None
        t = time.perf_counter()
        for _ in range(steps):
            state = filter_velocities(state, ids, v, w, 3.0)
        best = min(best, (time.perf_counter() - t) / steps)
    return best


for n in (3300, 26600):
    print(f"{n} grains: {1e3 * per_step(n):.2f} ms per lattice step")
