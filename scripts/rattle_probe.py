"""A fine on a contact spring in a periodic box of fluid at rest, integrated as the YADE engine
couples it: the DEM sub-steps the spring (with a dashpot of coefficient of restitution `e` on the
translation; the rotation's spring undamped, as YADE's rolling and twisting springs are), the
fluid's force and torque of the last lattice step are held over the next one, and the fluid sees
the grain's velocity and spin sampled at the lattice step, through the engine's exponential
filter of time constant n lattice steps (LBMEngine's velocity_filter; 0: none). The spring's
natural period P (lattice steps) is scanned: does an oscillation started at 0.005 cells per step
(and a rim speed of 0.005) die out, as the dashpot alone would make it, or grow?
(doc/design/2026-12-25-velocity-filter.md)

    PYTHONPATH=build/python /usr/bin/python3 scripts/rattle_probe.py [--steps 300] [--filters 0,1,3]

Prints, per filter and period, the grain's energy (translation and rotation, lattice units)
after the given steps relative to its start; above 1: the coupling fed the oscillation. The quick
scale's fine at 6 cells per diameter (radius 3 cells, density ratio 2.6, tau - 1/2 = 0.0143,
7 DEM steps per lattice step, float, TRT).
"""
import argparse
import math

import numpy as np

from yadelbm import InstabilityError, Lattice


def run(period, filter_steps, steps=300, e=0.5, mean=False, tau=0.5143, R=3.0, ratio=2.6, substeps=7, n=24, amp=0.005):
    """Energy of the grain (relative to its start) after `steps` lattice steps."""
    lat = Lattice((n, n, n), tau=tau, collision="trt", precision="float")
    m = ratio * 4.0 / 3.0 * math.pi * R ** 3
    inertia = 0.4 * m * R * R
    omega0 = 2.0 * math.pi / period  # per lattice step
    k, kr = m * omega0 ** 2, inertia * omega0 ** 2
    zeta = -math.log(e) / math.sqrt(math.pi ** 2 + math.log(e) ** 2) if e < 1 else 0.0
    c, cr = 2 * zeta * math.sqrt(k * m), 0.0
    home = np.array([n / 2 + 0.3, n / 2 + 0.1, n / 2 - 0.2])
    x, v = home.copy(), np.array([amp, 0.5 * amp, 0.0])
    angle, w = np.zeros(3), np.array([0.0, 0.0, amp / R])
    a = 1.0 - math.exp(-1.0 / filter_steps) if filter_steps > 0 else 1.0
    vf, wf = v.copy(), w.copy()
    energy = lambda: 0.5 * m * v @ v + 0.5 * k * (x - home) @ (x - home) + 0.5 * inertia * w @ w + 0.5 * kr * angle @ angle
    e0 = energy()
    h = 1.0 / substeps
    x_last, angle_last = x.copy(), angle.copy()
    for _ in range(steps):
        # the sample: the velocity at the lattice step, or (mean) the mean over the last lattice step
        sv, sw = (x - x_last, angle - angle_last) if mean else (v, w)
        x_last, angle_last = x.copy(), angle.copy()
        vf, wf = vf + a * (sv - vf), wf + a * (sw - wf)
        lat.set_particles(x[None, :], [R], vf[None, :], wf[None, :])
        try:
            lat.step(1)
        except InstabilityError:  # the fluid around the grain left the lattice's density range
            return math.inf
        F, T = np.asarray(lat.particle_forces())[0], np.asarray(lat.particle_torques())[0]
        for _ in range(substeps):  # the DEM: spring, dashpot and the held fluid force
            v += h * (F - k * (x - home) - c * v) / m
            x += h * v
            w += h * (T - kr * angle - cr * w) / inertia
            angle += h * w
        if not np.isfinite(energy()) or np.abs(v).max() > 0.5 or R * np.abs(w).max() > 0.5:
            return math.inf
    return energy() / e0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--filters", default="0,1,3")
    ap.add_argument("--periods", default="1.5,2,2.5,3,4,6,10,20")
    ap.add_argument("--restitution", type=float, default=0.5, help="of the translation's dashpot (1: none)")
    ap.add_argument("--mean", action="store_true", help="sample the mean velocity over the lattice step")
    args = ap.parse_args()
    periods = [float(p) for p in args.periods.split(",")]
    print(f"energy after {args.steps} lattice steps / energy at the start (inf: the grain passed 0.5 cells per step or the lattice stopped)")
    print("filter \\ period " + " ".join(f"{p:>8g}" for p in periods))
    for f in [float(v) for v in args.filters.split(",")]:
        print(f"{f:>15g} " + " ".join(f"{run(p, f, args.steps, args.restitution, args.mean):8.3g}" for p in periods), flush=True)


if __name__ == "__main__":
    main()
