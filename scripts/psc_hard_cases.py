"""The hard cases of the partially saturated cells with moving spheres: does the lattice stay in its
density range, and is mass conserved?

    PYTHONPATH=build/python /usr/bin/python3 scripts/psc_hard_cases.py [--steps N] [--out FILE]
        [--overlap-weight-cap B] [--relax-covered on|off] [--cases NAME,NAME]

Cases (periodic 24^3 lattice, TRT, every cell updated unless the name says otherwise):
- overlap_<speed>: 40 spheres of radius 1.5-3 cells at random places (many partly overlapping,
  some through each other), each moving in its own random direction at <speed> cells per step;
- layers_<speed>: the same spheres in non-overlapping layers, each layer moving along x at +-speed;
- spin_<rim>: the overlapping spheres at rest, each spinning at a rim speed of <rim> cells per step;
- spinone_<R>: one sphere of radius R cells spinning at a rim speed of 0.1 cell per step in a
  periodic 32^3 lattice (its interior and the fluid around it reported apart);
- uncover[_<speed>]: one sphere of radius 2 oscillating at <speed> (default 0.1) cell per step,
  reversing every 15 steps (cells uncovered and covered every step);
- overlapbig_<speed>: 12 spheres of radius 3.5-5 cells, with interior cells, overlapping and
  moving as in overlap_<speed>;
- <case>_skip: the case with skip_interior=True;
- skiplayers_<speed>: 27 spheres of radius 3.5 on a grid of 8 cells (no overlaps, interior cells),
  layers moving along x at +-speed, skip_interior=True (500 steps);
each for tau = 0.51, 0.6 and 1.0 and both radius models. Prints, per case, the steps run (or the
step where the density left its range), the relative change of the total mass and the density
range; writes the table as JSON (default out/psc_hard_cases.json). Exit status 0 whatever the
outcome: this is a measurement, the tests are in tests/.
"""
import json
import os
import sys

import numpy as np

import yadelbm


def spheres(rng, n=40, size=24):
    pos = rng.uniform(0, size, (n, 3))
    r = rng.uniform(1.5, 3.0, n)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    return pos, r, d


def run(case, tau, radius, steps, size=24, cap=1.0, relax=None):
    """One case; relax: relax_covered_cells (None: the lattice's default)."""
    rng = np.random.default_rng(3)
    pos, r, d = spheres(rng, size=size)
    vel = np.zeros_like(pos)
    om = np.zeros_like(pos)
    skip = case.endswith("_skip")
    name = case[:-5] if skip else case
    kind, _, value = name.partition("_")
    v = float(value) if value else 0.1
    if kind == "overlap":
        vel = v * d
    elif kind == "overlapbig":
        # 12 spheres of radius 3.5-5 (interior cells of their own), overlapping, each moving
        pos, r, d = pos[:12], rng.uniform(3.5, 5.0, 12), d[:12]
        vel, om = v * d, np.zeros((12, 3))
    elif kind == "layers":
        # four layers along z, radius <= 2.5, one row of spheres per layer spaced 6 cells apart
        xs = np.arange(0, size, 6.0) + 3.0
        pos = np.array([[x, y, z] for z in (3.0, 9.0, 15.0, 21.0) for x in xs for y in xs])
        r = np.full(len(pos), 2.5)
        vel = np.zeros_like(pos)
        vel[:, 0] = np.where((pos[:, 2] // 6) % 2 == 0, v, -v)
        om = np.zeros_like(pos)
    elif kind == "skiplayers":
        xs = np.arange(0, size, 8.0) + 4.0
        pos = np.array([[x, y, z] for z in xs for x in xs for y in xs])
        r = np.full(len(pos), 3.5)
        vel = np.zeros_like(pos)
        vel[:, 0] = np.where((pos[:, 2] // 8) % 2 == 0, v, -v)
        om = np.zeros_like(pos)
        skip = True
        steps = min(steps, 500)
    elif kind == "spin":
        om = v * d / r[:, None]
    elif kind == "spinone":
        size = 32
        axis = np.array([0.3, 0.5, 0.81]) / np.linalg.norm([0.3, 0.5, 0.81])
        pos, r = np.array([[16.3, 15.8, 16.1]]), np.array([v])
        vel, om = np.zeros((1, 3)), np.array([0.1 * axis / v])
    elif kind == "uncover":
        pos, r = np.array([[12.0, 12.0, 12.0]]), np.array([2.0])
        vel, om = np.zeros((1, 3)), np.zeros((1, 3))
    lat = yadelbm.Lattice((size,) * 3, tau=tau, collision="trt", skip_interior=skip, solid_radius=radius,
                          overlap_weight_cap=cap, **({} if relax is None else {"relax_covered_cells": relax}))
    m0 = None
    done, failure = steps, None
    for s in range(steps):
        if kind == "uncover":
            vel[0, 0] = v if (s // 15) % 2 == 0 else -v
        lat.set_particles(pos % size, r, vel, om)
        try:
            lat.step(1)
        except Exception as e:  # the instability detector (InstabilityError)
            done, failure = s, str(e).split(";")[0]
            break
        if m0 is None:
            m0 = lat.density().sum()
        pos = pos + vel
    rho = lat.density()
    fluid = lat.solid_fraction() == 0.0
    return {"case": case, "tau": tau, "radius": radius, "overlap_weight_cap": cap, "relax_covered_cells": lat.relax_covered_cells,
            "fluid_rho_min": float(rho[fluid].min()), "fluid_rho_max": float(rho[fluid].max()),
            "steps": done, "asked": steps, "failure": failure,
            "interior_cells": lat.coupling_stats()["interior_cells"],
            "mass_change": float(rho.sum() / m0 - 1.0) if m0 else None,
            "rho_min": float(rho.min()), "rho_max": float(rho.max())}


def main():
    steps = int(sys.argv[sys.argv.index("--steps") + 1]) if "--steps" in sys.argv else 1000
    out = sys.argv[sys.argv.index("--out") + 1] if "--out" in sys.argv else "out/psc_hard_cases.json"
    cap = float(sys.argv[sys.argv.index("--overlap-weight-cap") + 1]) if "--overlap-weight-cap" in sys.argv else 1.0
    cases = ["overlap_0.03", "overlap_0.05", "overlap_0.1", "layers_0.1", "spin_0.1", "spinone_2.5", "spinone_4",
             "spinone_8", "uncover", "overlap_0.2", "layers_0.2", "spin_0.2", "uncover_0.2", "overlap_0.05_skip", "overlapbig_0.05_skip",
             "skiplayers_1e-06", "skiplayers_0.001", "skiplayers_0.01"]
    relax = None  # the lattice's default
    if "--relax-covered" in sys.argv:
        choice = sys.argv[sys.argv.index("--relax-covered") + 1]
        if choice not in ("on", "off"):
            sys.exit(f"psc_hard_cases: --relax-covered {choice!r} is not allowed: 'on' or 'off'")
        relax = choice == "on"
    if "--cases" in sys.argv:
        cases = sys.argv[sys.argv.index("--cases") + 1].split(",")
    rows = []
    for case in cases:
        for tau in (0.51, 0.6, 1.0):
            for radius in ("calibrated", "geometric"):
                row = run(case, tau, radius, steps, cap=cap, relax=relax)
                rows.append(row)
                state = "ok" if row["failure"] is None else f"stopped at step {row['steps']}"
                print(f"{case:18s} tau {tau:<4g} {radius:10s}: {state:20s} mass change "
                      f"{row['mass_change']:+.2e}  density {row['rho_min']:.3f} .. {row['rho_max']:.3f} "
                      f"(fluid cells {row['fluid_rho_min']:.3f} .. {row['fluid_rho_max']:.3f})", flush=True)
    os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
    with open(out, "w") as f:
        json.dump({"steps": steps, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
