"""Scene for tests/yade/test_checkpoint.py: 40 spheres settling in a fluid box (LBMEngine, double,
TRT) with a detachment recorder and a checkpoint every 150 DEM steps.

    yade -n -x tests/yade/checkpoint_scene.py MODE FOLDER STEPS
MODE: "run" (from the start; checkpoints in FOLDER/ckpt), "resume" (from FOLDER/ckpt's latest),
"resume_without_recorder" (restore() given the fluid engine and the checkpoint engine only: it
must refuse, since the saved recorder's command would run nothing; prints "refused: ...") or
"faults" (the bad inputs and faults of checkpoint_faults.py; prints "check|NAME|0 or 1|DETAIL"
per check and "faults done" at the end; STEPS unused).
At the end of "run" and "resume" writes FOLDER/final_<MODE>.npz (positions, velocities, angular
velocities, the lattice state and the recorder's history). Prints "iter N" after every 50 steps.
"""
import os
import sys

import numpy as np
from yade import (O, utils, ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Box_Aabb, InteractionLoop,
                  Ig2_Sphere_Sphere_ScGeom, Ig2_Box_Sphere_ScGeom, Ip2_FrictMat_FrictMat_MindlinPhys,
                  Law2_ScGeom_MindlinPhys_Mindlin, NewtonIntegrator, FrictMat)
import yadelbm
import yadelbm.checkpoint as ckpt

mode, folder, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
L, dx = 0.02, 0.001


def build():
    O.reset()
    mat = O.materials.append(FrictMat(young=1e6, poisson=0.3, density=2600, frictionAngle=0.5))
    O.bodies.append(utils.aabbWalls([(0, 0, 0), (L, L, L)], thickness=0, material=mat))
    rng = np.random.default_rng(5)
    ids = []
    while len(ids) < 40:
        c = rng.uniform(0.0025, L - 0.0025, size=3)
        if all(np.linalg.norm(c - np.array(O.bodies[i].state.pos)) > 0.0042 for i in ids):
            ids.append(O.bodies.append(utils.sphere(tuple(c), 0.002, material=mat)))
    O.dt = 2e-5
    return ids


def engines(ids):
    lbm = yadelbm.LBMEngine(box=((0, 0, 0), (L, L, L)), dx=dx, nu=1e-5, rho=1000.0, dt=1e-4, substeps=5,
                            collision="trt", precision="double", gravity=(0, 0, -9.81), label="lbm",
                            report_at_exit=False, verbose=False)
    rec = yadelbm.DetachmentRecorder(ids=ids, lbm=lbm, iterPeriod=25, label="detach", verbose=False)
    ck = yadelbm.CheckpointEngine(folder=folder + "/ckpt", engines=[lbm, rec], iterPeriod=150, keep=2)
    base = [ck, ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Box_Aabb()]),
            InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Box_Sphere_ScGeom()],
                            [Ip2_FrictMat_FrictMat_MindlinPhys(krot=1e-7, eta=0.1)],
                            [Law2_ScGeom_MindlinPhys_Mindlin(includeMoment=True)]),
            lbm, NewtonIntegrator(gravity=(0, 0, -9.81), damping=0.0), rec]
    return base, lbm, rec, ck


ids = build()
eng, lbm, rec, ck = engines(ids)
if mode == "run":
    O.engines = eng
elif mode == "resume":
    path = ckpt.latest(folder + "/ckpt")
    if path is None:
        sys.exit("no checkpoint to resume from")
    meta = ckpt.restore(path, engines=[lbm, rec, ck])
    print(f"resumed from iter {meta['iter']}", flush=True)
elif mode == "faults":
    sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
    import checkpoint_faults
    checkpoint_faults.main(folder, ids, lbm, rec, ck, eng)
    print("faults done", flush=True)
    sys.exit(0)
elif mode == "resume_without_recorder":
    try:
        ckpt.restore(ckpt.latest(folder + "/ckpt"), engines=[lbm, ck])
    except yadelbm.ConfigError as e:
        print(f"refused: {e}", flush=True)
        sys.exit(0)
    sys.exit("restore() accepted a scene whose recorder was not passed to it")
else:
    sys.exit(f"mode {mode!r}")
while O.iter < steps:
    O.run(min(50, steps - O.iter), True)
    print(f"iter {O.iter}", flush=True)
st = O.bodies
np.savez(f"{folder}/final_{mode}.npz",
         pos=np.array([tuple(O.bodies[i].state.pos) for i in ids]),
         vel=np.array([tuple(O.bodies[i].state.vel) for i in ids]),
         angvel=np.array([tuple(O.bodies[i].state.angVel) for i in ids]),
         lattice=lbm.lattice.state(), rec_pos=np.stack(rec.pos), rec_cr=np.stack(rec.cr),
         lattice_steps=lbm.lattice_steps)
print("done", flush=True)
