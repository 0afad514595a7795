"""The grains' energy budget during a suffusion stage: where the kinetic energy of the fines comes
from when the local damping is off (doc/scene_choices.md, "Without local damping").

    yade -j1 -n -x scripts/energy_budget.py local_damping=0 until=0.01
    yade -j1 -n -x scripts/energy_budget.py --help

Parameters: case (1-4), scale ("quick" or "paper"), out (the folder whose samples/ holds the
prepared sample; prepared there first if missing, as scripts/suffusion.py does), until (s of flow),
every (s between lines), local_damping (Cundall's, in [0, 1); -1: the scale's), gravity (1/0),
gradient (I; -1: Table 1's), fluid (1: the seepage engine; 0: none, DEM alone), seed,
viscosity_factor and tau_excess (0: the scale's, as scripts/suffusion.py), restitution (the grain
contacts' during the run; -1: the scale's) and permeable_from (as scripts/suffusion.py).

Every lattice step (substeps DEM steps) it adds up, over the fines and over the coarse grains,
the work of the fluid's held force and torque (F . dx + T . omega dt), of gravity (m g . dx) and
of the walls on the grains (the walls' contact forces times their displacement), and prints, each
`every` seconds, these works beside the change of the grains' kinetic energy and of the contacts'
elastic energy (YADE's Mindlin law: normal and shear), the energy YADE's integrator and law say
they dissipated (O.energy), and what is left over: the work that no force accounts for.
"""
import os

import numpy as np

from yadelbm.scenes import cases, cli

PROG = "energy_budget"
P = cli.params(dict(case=1, scale="quick", out="out/suffusion", until=0.01, every=5e-4, local_damping=0.0,
                    gravity=1, gradient=-1.0, fluid=1, seed=1, viscosity_factor=0.0, tau_excess=0.0,
                    permeable_from="", restitution=-1.0),
               doc=__doc__, prog=PROG)
cli.check(PROG, "case", P.case, lambda v: v in (1, 2, 3, 4), "a flow case of Table 1, 1-4")
cli.check(PROG, "scale", P.scale, lambda v: v in ("paper", "quick"), "\"paper\" or \"quick\"")
cli.number(PROG, "until", P.until, 1e-9, 1.0, "s of flow")
cli.number(PROG, "every", P.every, 1e-9, P.until, "s between lines")
cli.check(PROG, "local_damping", P.local_damping, lambda v: v == -1 or 0 <= v < 1, "in [0, 1), or -1")
cli.check(PROG, "gravity", P.gravity, lambda v: v in (0, 1), "1 or 0", allow_bool=True)
cli.check(PROG, "fluid", P.fluid, lambda v: v in (0, 1), "1 or 0", allow_bool=True)
cli.check(PROG, "restitution", P.restitution, lambda v: v == -1 or 0 < v <= 1, "in (0, 1], or -1 for the scale's")
cli.check(PROG, "gradient", P.gradient, lambda v: v == -1 or 0 <= v <= 20, "I in [0, 20], or -1 for Table 1's")

from dataclasses import replace  # noqa: E402

from yade import O  # noqa: E402

from yadelbm.scenes import dem, erosion, sample  # noqa: E402

log = cli.log
try:
    case, S = cases.resolve(P.case, P.scale, 0.0, P.viscosity_factor, P.tau_excess, 0.0)
except ValueError as e:
    cli.fail(PROG, str(e))
T2 = cases.TABLE2
d_f = S.d_coarse / T2.size_ratio
cli.check(PROG, "permeable_from", P.permeable_from, sample.permeable_from_ok, sample.PERMEABLE_FROM_TEXT)
file, info = sample.prepare_case(os.path.join(P.out, "samples"), P.scale, S, case, P.seed, "eta",
                                 permeable_from=P.permeable_from or S.permeable_from)
S = replace(S, gravity=bool(P.gravity))
if P.local_damping != -1:
    S = replace(S, flow_damping=float(P.local_damping))
if P.restitution != -1:
    S = replace(S, restitution=float(P.restitution))
triax, newton = sample.load(file)
stage = erosion.Stage(triax, newton, direction=case.direction, fine_limit=0.3 * S.d_coarse)
stage.release()
stage.set_physics(S, flow=bool(P.fluid))
stage.set_dem_time_step("stiffness")
gradient = case.gradient if P.gradient == -1 else P.gradient
lbm = None
if P.fluid:
    lbm = stage.add_fluid(gradient=gradient, d_fine=d_f, cells_per_fine=S.cells_per_fine,
                          viscosity=T2.nu_f * S.viscosity_factor, tau_excess=S.tau_excess)
law = [f for f in dem.find("InteractionLoop").lawDispatcher.functors][0]
law.calcEnergy = True
O.trackEnergy = True
fines = list(stage.tracker.fines)
fine_set = set(fines)
coarse = [b.id for b in dem.spheres() if b.id not in fine_set]
wall_ids = dem.wall_ids(triax)
g = np.array(newton.gravity)
log(f"case {P.case}, {P.scale} scale: local damping {newton.damping:g}, gravity {tuple(g)}, fluid "
    f"{'on, I = %g' % gradient if lbm else 'off'}, DEM step {O.dt:.4g} s, {stage.substeps} DEM steps per lattice "
    f"step; {len(fines)} fines, {len(coarse)} coarse grains")


def state(ids):
    bs = [O.bodies[i] for i in ids]
    alive = np.array([b is not None for b in bs])
    bs = [b if b is not None else O.bodies[wall_ids[0]] for b in bs]
    x = np.array([tuple(b.state.pos) for b in bs])
    v = np.array([tuple(b.state.vel) for b in bs])
    w = np.array([tuple(b.state.angVel) for b in bs])
    m = np.array([b.state.mass for b in bs])
    inertia = np.array([b.state.inertia[0] for b in bs])
    f = np.array([tuple(O.forces.permF(i)) for i in ids])
    t = np.array([tuple(O.forces.permT(i)) for i in ids])
    return dict(alive=alive, x=x, v=v, w=w, m=m, I=inertia, f=f, t=t)


def kinetic(s):
    a = s["alive"]
    return (0.5 * (s["m"][a] * (s["v"][a] ** 2).sum(1)).sum(), 0.5 * (s["I"][a] * (s["w"][a] ** 2).sum(1)).sum())


def wall_state():
    return np.array([tuple(O.bodies[i].state.pos) for i in wall_ids]), np.array([tuple(O.forces.f(i)) for i in wall_ids])


def elastic():
    return float(law.normElastEnergy()) + float(law.shearEnergy)


groups = {"fines": fines, "coarse": coarse}
# YADE 2023.02's permF reads past its table before any permanent force is set: size it first
O.forces.setPermF(len(O.bodies) - 1, (0, 0, 0))
O.forces.setPermT(len(O.bodies) - 1, (0, 0, 0))
W = {k: dict(fluid_f=0.0, fluid_t=0.0, grav=0.0) for k in groups}
W_walls = 0.0
prev = {k: state(ids) for k, ids in groups.items()}
ke0 = {k: kinetic(s) for k, s in prev.items()}
el0 = elastic()
wx0, _ = wall_state()
t0 = O.time
n_chunk = max(1, stage.substeps)
next_line = P.every
log("columns: t (ms) | fines: KE trans, rot; work of fluid force, torque, gravity | coarse: KE; work of fluid, "
    "gravity | walls' work on grains | elastic energy change | YADE's dissipation | left over (all in uJ) | "
    "fastest fine (m/s), Mach | the fluid's power on the ten fastest fines")
while O.time - t0 < P.until - 0.5 * O.dt:
    wx_a, _ = wall_state()
    O.run(n_chunk, True)
    wx_b, wf_b = wall_state()
    # the walls push the grains with -F_wall (the force the grains exert on them is O.forces.f)
    W_walls += float((-wf_b * (wx_b - wx_a)).sum())
    dt = n_chunk * O.dt
    for k, ids in groups.items():
        s = state(ids)
        a = prev[k]["alive"] & s["alive"]
        dx = s["x"][a] - prev[k]["x"][a]
        W[k]["fluid_f"] += float((prev[k]["f"][a] * dx).sum())
        W[k]["fluid_t"] += float((prev[k]["t"][a] * 0.5 * (prev[k]["w"][a] + s["w"][a])).sum() * dt)
        W[k]["grav"] += float((prev[k]["m"][a][:, None] * g[None, :] * dx).sum())
        prev[k] = s
    if O.time - t0 >= next_line - 0.5 * O.dt:
        next_line += P.every
        kf = kinetic(prev["fines"])
        kc = kinetic(prev["coarse"])
        dke = sum(kf) + sum(kc) - sum(ke0["fines"]) - sum(ke0["coarse"])
        de = elastic() - el0
        diss = sum(float(v) for k, v in O.energy.items() if k in ("nonviscDamp", "plastDissip", "normDampDissip",
                                                                 "shearDampDissip"))
        inputs = sum(W["fines"].values()) + sum(W["coarse"].values()) + W_walls
        left = dke + de + diss - inputs
        pf = prev["fines"]
        speed = np.where(pf["alive"], np.linalg.norm(pf["v"], axis=1), 0.0)
        vmax = float(speed.max())
        fast = np.argsort(speed)[-10:]
        # the fluid's power on the ten fastest fines (W): > 0 where the fluid drives them
        p_fast = float((pf["f"][fast] * pf["v"][fast]).sum() + (pf["t"][fast] * pf["w"][fast]).sum())
        mach = lbm.lattice.diagnostics()["max_mach"] if lbm else 0.0
        u = 1e6
        log(f"{1e3 * (O.time - t0):6.2f} | {u * kf[0]:9.3f} {u * kf[1]:9.3f}; {u * W['fines']['fluid_f']:9.3f} "
            f"{u * W['fines']['fluid_t']:9.3f} {u * W['fines']['grav']:9.3f} | {u * sum(kc):9.3f}; "
            f"{u * (W['coarse']['fluid_f'] + W['coarse']['fluid_t']):9.3f} {u * W['coarse']['grav']:9.3f} | "
            f"{u * W_walls:9.3f} | {u * de:9.3f} | {u * diss:9.3f} | {u * left:9.3f} | {vmax:.3g} {mach:.3g} | "
            f"{1e6 * p_fast:.4g} uW")
log("YADE's energies (uJ): " + ", ".join(f"{k} {1e6 * float(v):.3f}" for k, v in O.energy.items()))
