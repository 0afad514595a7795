"""Free fines in a periodic box of fluid at rest, spun at random and integrated explicitly with the
fluid's torque and force held over each lattice step (as the YADE engine applies them): does the
spin decay? Lone fines, touching and overlapping pairs, a cluster of four, and a fine on or between
fixed coarse grains, at the quick scale's tau - 1/2 = 0.0148, at the calibrated and the geometric
radius (doc/design/2026-12-25-reloaded-faces.md).

    PYTHONPATH=build/python /usr/bin/python3 scripts/spin_probe.py

Prints, per case, the free grains' rotational energy (lattice units) at steps 0, 20, 50, 100, 200
and 399.
"""
import math

import numpy as np

from yadelbm import Lattice


def run(pos, R, fixed, tau=0.5148, ratio=2.6, radius="calibrated", steps=400, n=24, seed=1, w0=0.01):
    rng = np.random.default_rng(seed)
    lat = Lattice((n, n, n), tau=tau, collision="trt", precision="float", solid_radius=radius)
    pos, R = np.array(pos, float), np.array(R, float)
    m = ratio * 4.0 / 3.0 * math.pi * R ** 3
    inertia = 0.4 * m * R * R
    w, v = rng.normal(size=(len(R), 3)) * w0, np.zeros((len(R), 3))
    w[fixed] = 0.0
    free = [i for i in range(len(R)) if i not in fixed]
    energy = []
    for _ in range(steps):
        lat.set_particles(pos, R, v, w)
        lat.step(1)
        w[free] += lat.particle_torques()[free] / inertia[free, None]
        v[free] += lat.particle_forces()[free] / m[free, None]
        energy.append(0.5 * np.sum(inertia[free] * np.sum(w[free] ** 2, 1)))
    return energy


c = 12.0
CASES = {
    "lone fine": ([[c + 0.3, c + 0.1, c - 0.2]], [1.5], []),
    "two fines touching": ([[c, c, c], [c + 2.9, c, c]], [1.5, 1.5], []),
    "two fines overlapping 0.2": ([[c, c, c], [c + 2.8, c, c]], [1.5, 1.5], []),
    "fine on fixed coarse": ([[c - 15.0 + 0.1, c, c], [c + 1.5, c, c]], [15.0, 1.5], [0]),
    "fine between two fixed coarse": ([[c - 16.45, c, c], [c, c, c], [c + 16.45, c, c]], [15.0, 1.5, 15.0], [0, 2]),
    "cluster of 4 fines": ([[c, c, c], [c + 2.95, c, c], [c + 1.47, c + 2.55, c], [c + 1.47, c + 0.85, c + 2.4]],
                           [1.5] * 4, []),
}
if __name__ == "__main__":
    for name, (p, r, f) in CASES.items():
        for radius in ("calibrated", "geometric"):
            e = run(p, r, f, radius=radius, n=48 if max(r) > 5 else 24)
            print(f"{name:32s} {radius:10s}", " ".join(f"{e[k]:.2e}" for k in (0, 20, 50, 100, 200, 399)), flush=True)
