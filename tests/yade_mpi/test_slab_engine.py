"""LBMEngine with its lattice split over MPI ranks (slabs=True), YADE on rank 0 and the lattice
alone on the others, against the same scene with one lattice: 240 grains settling through an
upward seepage flow between walls (a few hundred grains, the grains crossing the slab planes),
the grains' positions, velocities and fluid forces bit for bit after 600 DEM steps.

    mpirun -np 1 yade -j1 -n -x tests/yade_mpi/test_slab_engine.py : -np 2 /usr/bin/python3 -m yadelbm.slab

(ctest mpi.yade_np3, np4). Exit code 0 when every check passes.
"""
import sys

import numpy as np
from mpi4py import MPI
from yade import (O, utils, ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Wall_Aabb, InteractionLoop,
                  Ig2_Sphere_Sphere_ScGeom, Ig2_Wall_Sphere_ScGeom, Ip2_FrictMat_FrictMat_FrictPhys,
                  Law2_ScGeom_FrictPhys_CundallStrack, NewtonIntegrator, FrictMat)
import yadelbm

comm = MPI.COMM_WORLD
L = (0.016, 0.012, 0.03)
STEPS = 600


def scene(slabs):
    O.reset()
    mat = O.materials.append(FrictMat(density=2650, young=5e6, poisson=0.3, frictionAngle=0.5))
    rng = np.random.default_rng(7)
    for i in range(240):  # on a grid of 2 mm, radii 0.6-0.9 mm: no overlaps
        gx, gy, gz = i % 6, (i // 6) % 5, i // 30
        c = (0.002 + 0.0024 * gx, 0.0015 + 0.0022 * gy, 0.003 + 0.0032 * gz)
        O.bodies.append(utils.sphere(c, float(rng.uniform(6e-4, 9e-4)), material=mat))
    for k in range(3):
        for side in (0, 1):
            O.bodies.append(utils.wall(L[k] * side, axis=k, sense=1 - 2 * side, material=mat))
    lbm = yadelbm.LBMEngine(box=((0, 0, 0), L), dx=5e-4, nu=1e-4, rho=1000.0, tau=0.6, precision="float",
                            boundary=("wall", "wall", "pressure"), flow_axis="z", pressure_drop=20.0,
                            label="lbm", report_at_exit=False, verbose=False, slabs=slabs,
                            ids=[b.id for b in O.bodies if isinstance(b.shape, utils.Sphere)])
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
                 InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
                                 [Ip2_FrictMat_FrictMat_FrictPhys()], [Law2_ScGeom_FrictPhys_CundallStrack()]),
                 lbm, NewtonIntegrator(gravity=(0, 0, -9.81), damping=0.0)]
    O.dt = 2e-5
    return lbm


def run(slabs):
    lbm = scene(slabs)
    O.run(STEPS, True)
    spheres = [b for b in O.bodies if isinstance(b.shape, utils.Sphere)]
    out = {"pos": np.array([tuple(b.state.pos) for b in spheres]),
           "vel": np.array([tuple(b.state.vel) for b in spheres]),
           "angvel": np.array([tuple(b.state.angVel) for b in spheres]),
           "force": np.array([tuple(O.forces.permF(b.id)) for b in spheres]),
           "steps": lbm.lattice_steps}
    if slabs:
        out["timing"] = lbm.timing()["ranks"]
        print("  " + lbm.report(), flush=True)
        lbm.lattice.close()
    return out


split = run(True)
one = run(None)
failures = []
for k in ("pos", "vel", "angvel", "force"):
    same = np.array_equal(split[k], one[k])
    diff = float(np.abs(split[k] - one[k]).max())
    print(f"  {k:8s} {comm.Get_size() - 1} serving ranks against one lattice: largest difference {diff:.3g} "
          f"(bit for bit: {same})", flush=True)
    if not same:
        failures.append(k)
moved = float(np.abs(split["pos"][:, 2] - (0.003 + 0.0032 * (np.arange(240) // 30))).max())
force = float(np.abs(one["force"]).max())
print(f"  {split['steps']} lattice steps; grains moved up to {moved * 1e3:.3f} mm; largest fluid force {force:.3g} N; "
      f"{len(split['timing'])} ranks' timings", flush=True)
if not (split["steps"] > 10 and force > 0 and moved > 0):
    failures.append("a scene that moves")
ranks = split["timing"]
if not (len(ranks) == comm.Get_size() and all(r["steps"] == split["steps"] and r["bytes_sent"] > 0 for r in ranks)):
    failures.append("every rank's timing in the engine's report")
print("FAILED: " + ", ".join(failures) if failures else "all passed", flush=True)
sys.exit(1 if failures else 0)
