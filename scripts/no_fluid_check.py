"""The suffusion stage without any fluid: the prepared sample of a flow case with its permeable
walls, gravity (the submerged weight) and the stage's DEM physics, run in YADE alone. Says what
the grains do where no seepage and no drag act (doc/scene_choices.md, "Without local damping").

    yade -j1 -n -x scripts/no_fluid_check.py local_damping=0 until=0.012
    yade -j1 -n -x scripts/no_fluid_check.py local_damping=0.2 until=0.04 every=0.004

Parameters: case (1-4), scale, out (the folder whose samples/ holds the prepared sample; prepared
there first if missing), until and every (s), local_damping (Cundall's, in [0, 1)), restitution
(the grain contacts' during the run; -1: the scale's), gravity (1/0), seed, servo (the top wall's
largest speed, m/s), dt_factor (on the DEM step of the stiffness bound), release (DEM steps of
the stage's damped release), permeable_from ("stage", "loading" or "reload", as scripts/suffusion.py; "": the scale's) and
release_held (1: the fines touching the walls when they become permeable are let go,
walls.make_permeable's release_held; 0: they stay held, as in the suffusion stage).
Prints every `every` s: the kinetic energy of the fines and of the coarse grains, the fastest
fine, the top wall's displacement, the wall stresses and eta, YADE's unbalanced force, the fines
that left through the permeable walls, and the six walls' displacements (um).
"""
import os
import numpy as np
from dataclasses import replace
from yadelbm.scenes import cases, cli
PROG = "no_fluid_check"
P = cli.params(dict(case=1, scale="quick", out="out/suffusion", until=0.02, every=1e-3, local_damping=0.0,
                    restitution=-1.0, gravity=1, seed=1, servo=0.01, dt_factor=1.0, release=3000, permeable_from="",
                    release_held=0), doc=__doc__, prog=PROG)
from yade import O, utils  # noqa: E402
from yadelbm.scenes import dem, erosion, sample, walls  # noqa: E402
log = cli.log
cli.check(PROG, "permeable_from", P.permeable_from, sample.permeable_from_ok, sample.PERMEABLE_FROM_TEXT)
case, S = cases.resolve(P.case, P.scale, 0.0, 0.0, 0.0, 0.0)
file, info = sample.prepare_case(os.path.join(P.out, "samples"), P.scale, S, case, P.seed, "eta",
                                 permeable_from=P.permeable_from or S.permeable_from)
S = replace(S, gravity=bool(P.gravity), flow_damping=float(P.local_damping),
            restitution=S.restitution if P.restitution == -1 else float(P.restitution))
triax, newton = sample.load(file)
if P.release_held:  # the fines touching the walls let go when they become permeable
    fines0, coarse0 = walls.split(0.3 * S.d_coarse)
    walls.set_masks(fines0, coarse0)
    walls.make_permeable(dem.wall_ids(triax), erosion.flow_axis(case.direction), fines0, release_held=True)
    triax, newton = dem.find("TriaxialStressController"), dem.find("NewtonIntegrator")
stage = erosion.Stage(triax, newton, direction=case.direction, fine_limit=0.3 * S.d_coarse)
stage.release(steps=int(P.release))
log(f"after the release: {walls.held_fines(stage.permeable, stage.fines)} fines held by the permeable walls")

stage.set_physics(S, flow=False)
triax.max_vel = P.servo
stage.set_dem_time_step("stiffness")
O.dt = O.dt * P.dt_factor
fines = list(stage.tracker.fines)
fs = set(fines)
coarse = [b.id for b in dem.spheres() if b.id not in fs]
top = O.bodies[triax.wall_top_id]
y0 = top.state.pos[1]
w0 = [O.bodies[i].state.pos[k] for i,k in zip(dem.wall_ids(triax),(0,0,1,1,2,2))]
log(f"local damping {newton.damping}, restitution {S.restitution}, gravity {tuple(newton.gravity)}, dt {O.dt:.4g} s, servo {P.servo} m/s")
def ke(ids):
    bs = [O.bodies[i] for i in ids if O.bodies[i] is not None]
    return sum(0.5 * b.state.mass * b.state.vel.squaredNorm() + 0.5 * b.state.inertia[0] * b.state.angVel.squaredNorm() for b in bs), max(b.state.vel.norm() for b in bs)
t0 = O.time
n = int(round(P.every / O.dt))
while O.time - t0 < P.until - 0.5 * O.dt:
    O.run(n, True)
    kf, vf = ke(fines)
    kc, _ = ke(coarse)
    st = dem.stress_state(triax)
    log(f"t = {1e3*(O.time-t0):6.2f} ms: KE fines {1e6*kf:8.3f} uJ (fastest {vf:.3f} m/s), coarse {1e6*kc:8.3f} uJ; top wall "
        f"{1e6*(top.state.pos[1]-y0):8.2f} um; stresses ({st['sx']/1e3:.1f}, {st['sv']/1e3:.1f}, {st['sz']/1e3:.1f}) kPa, eta {st['eta']:.3f}; "
        f"unbalanced {utils.unbalancedForce():.4f}; fines out {len(stage.tracker.records)}; walls " + " ".join(f"{1e6*(O.bodies[i].state.pos[k]-w0[j]):.1f}" for j,(i,k) in enumerate(zip(dem.wall_ids(triax),(0,0,1,1,2,2)))))
