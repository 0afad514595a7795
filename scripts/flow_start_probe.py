"""The first milliseconds of a suffusion stage, watched: where the fluid's speed peaks and what the
grains do there (doc/design/2026-12-24-twisting-stiffness.md).

    yade -j1 -n -x scripts/flow_start_probe.py case=4 out=out/paper until=0.0015 twist=0
    yade -j1 -n -x scripts/flow_start_probe.py --help

Parameters: case (1-4, a flow case of Table 1), scale ("paper" or "quick"), out (the folder whose
samples/ holds the prepared sample; prepared there first if missing, as scripts/suffusion.py
does), until (s of flow, in (0, 0.02]), every (s between lines, in (0, until]), twist (1: the
contacts' twisting stiffness as the scenes set it; 0: none, YADE's default, set after the stage's
physics), release (DEM steps of the permeable walls' release before the flow, >= 0),
local_damping (Cundall's while the fluid acts, in [0, 1); -1: the scale's), gradient (the
hydraulic gradient I in [0, 20], 0: the fluid at rest; -1: Table 1's), cells_per_fine (lattice
cells per fine diameter, 2-8; 0: the scale's), velocity_filter (LBMEngine's, lattice steps;
default 3, 0: none) and smagorinsky (the lattice's subgrid model constant, in [0, 0.5]; default 0: none).

Each line: the wall stresses, the lattice Mach number, the fastest fluid cell (m/s) and its
index, the fastest fine's speed and rim speed (|omega| r), the counts of fines whose rim moves
faster than 0.3 and 1 m/s, the coarse grains' mean speed; then the grains within 1.5 cells of
the fastest fluid cell with their velocity and angular velocity (lattice units: cells per
lattice step, radians per lattice step) and the fluid force on them, and for a spinning one (rim above 1 m/s)
the angle between its spin and its contact normals (|cos| near 1: it turns about the normal,
which only the twisting stiffness resists).
"""
import os
from dataclasses import replace

import numpy as np

from yadelbm.scenes import cases, cli

PROG = "flow_start_probe"
P = cli.params(dict(case=4, scale="paper", out="out/paper", until=1.5e-3, every=2.5e-4, twist=1, release=3000, local_damping=-1.0, gradient=-1.0,
                    cells_per_fine=0, velocity_filter=3.0, smagorinsky=0.0),
               doc=__doc__, prog=PROG)
cli.check(PROG, "case", P.case, lambda v: v in (1, 2, 3, 4), "a flow case of Table 1, 1-4")
cli.check(PROG, "scale", P.scale, lambda v: v in ("paper", "quick"), "\"paper\" or \"quick\"")
cli.number(PROG, "until", P.until, 1e-9, 0.02, "s of flow")
cli.number(PROG, "every", P.every, 1e-9, P.until, "s between lines")
cli.check(PROG, "twist", P.twist, lambda v: v in (0, 1), "1 (the scenes' twisting stiffness) or 0 (none)",
          allow_bool=True)
cli.number(PROG, "release", P.release, 0, 10 ** 6, "DEM steps of the release", integer=True)
cli.check(PROG, "local_damping", P.local_damping, lambda v: v == -1 or 0 <= v < 1,
          "Cundall's local damping while the fluid acts, in [0, 1), or -1 for the scale's")
cli.number(PROG, "cells_per_fine", P.cells_per_fine, 0, 8, "cells per fine diameter (0: the scale's)", integer=True)
cli.number(PROG, "velocity_filter", P.velocity_filter, 0, 1000, "lattice steps (0: no filter)")
cli.number(PROG, "smagorinsky", P.smagorinsky, 0, 0.5, "the Smagorinsky constant (0: no subgrid model)")
cli.check(PROG, "gradient", P.gradient, lambda v: v == -1 or 0 <= v <= 20,
          "the hydraulic gradient I in [0, 20] (0: the fluid at rest), or -1 for Table 1's")

from yade import O, utils  # noqa: E402

from yadelbm.scenes import dem, erosion, sample  # noqa: E402

log = cli.log
case, S = cases.resolve(P.case, P.scale, 0.0, 0.0, 0.0, 0.0)
if P.gradient != -1:
    case = replace(case, gradient=float(P.gradient))
if P.cells_per_fine:
    S = replace(S, cells_per_fine=int(P.cells_per_fine))
T2 = cases.TABLE2
d_f = S.d_coarse / T2.size_ratio
file, info = sample.prepare_case(os.path.join(P.out, "samples"), P.scale, S, case, 1, "eta")
triax, newton = sample.load(file)
stage = erosion.Stage(triax, newton, direction=case.direction, fine_limit=0.3 * S.d_coarse)
stage.release(steps=int(P.release))
if P.local_damping != -1:
    S = replace(S, flow_damping=float(P.local_damping))
stage.set_physics(S, flow=True)
if not P.twist:
    for f in dem.find("InteractionLoop").physDispatcher.functors:
        if hasattr(f, "ktwist"):
            f.ktwist = 0.0
    for i in O.interactions:
        if i.isReal and hasattr(i.phys, "ktw"):
            i.phys.ktw = 0.0
stage.set_dem_time_step("stiffness")
lbm = stage.add_fluid(gradient=case.gradient, d_fine=d_f, cells_per_fine=S.cells_per_fine,
                      viscosity=T2.nu_f * S.viscosity_factor, tau_excess=S.tau_excess,
                      velocity_filter=float(P.velocity_filter), smagorinsky=float(P.smagorinsky))
fines = [i for i in stage.tracker.fines]
fine_set = set(fines)
coarse = [b.id for b in dem.spheres() if b.id not in fine_set]
log(f"case {P.case}, {P.scale} scale: twisting stiffness {'on' if P.twist else 'off'}, DEM step {O.dt:.4g} s, "
    f"{stage.substeps} DEM steps per lattice step; {len(fines)} fines, {len(coarse)} coarse grains")


def spin_line(b):
    w = np.array(b.state.angVel)
    wn = w / max(np.linalg.norm(w), 1e-30)
    parts = [f"{abs(wn @ np.array(i.geom.normal)):.3f}" for i in O.interactions.withBody(b.id) if i.isReal]
    return f"|cos(spin, normal)| of its {len(parts)} contacts: {', '.join(parts) or '-'}"


t0 = O.time
dt_lat = stage.substeps * O.dt
chunk = max(stage.substeps, int(P.every / O.dt) // stage.substeps * stage.substeps)
while O.time - t0 < P.until - 0.5 * O.dt:
    O.run(chunk, True)
    sp = np.linalg.norm(np.asarray(lbm.fluid_velocity()), axis=-1)
    k = np.unravel_index(int(np.nanargmax(sp)), sp.shape)
    alive = [O.bodies[i] for i in fines if O.bodies[i] is not None]
    vf = np.array([b.state.vel.norm() for b in alive])
    rim = np.array([b.state.angVel.norm() * b.shape.radius for b in alive])
    vc = np.array([O.bodies[i].state.vel.norm() for i in coarse])
    st = dem.stresses(triax)
    log(f"t = {1e3 * (O.time - t0):.2f} ms: stresses {tuple(round(s / 1e3, 1) for s in st)} kPa, Mach "
        f"{lbm.lattice.diagnostics()['max_mach']:.3g}, fastest fluid {sp[k]:.3g} m/s at cell {tuple(int(x) for x in k)}; "
        f"fines: fastest {vf.max():.3g} m/s, rim {rim.max():.3g} m/s ({int((rim > 0.3).sum())} above 0.3, "
        f"{int((rim > 1).sum())} above 1); coarse mean speed {vc.mean():.3g} m/s")
    c = np.asarray(lbm.origin) + (np.array(k) + 0.5) * lbm.dx
    for b in dem.spheres():
        gap = (np.linalg.norm(np.array(b.state.pos) - c) - b.shape.radius) / lbm.dx
        if gap < 1.5:
            r = b.state.angVel.norm() * b.shape.radius
            v = np.array(b.state.vel) * dt_lat / lbm.dx
            w = np.array(b.state.angVel) * dt_lat
            f = lbm.fluid_forces_by_id([b.id])[0]
            print(f"    body {b.id} ({'fine' if b.id in fine_set else 'coarse'}): {gap:.2f} cells from the cell, speed "
                  f"{b.state.vel.norm():.3g} m/s, rim {r:.3g} m/s; v {np.round(v, 4).tolist()}, omega "
                  f"{np.round(w, 4).tolist()}, fluid force {np.round(f, 9).tolist()} N"
                  + (f"; {spin_line(b)}" if r > 1 else ""), flush=True)
