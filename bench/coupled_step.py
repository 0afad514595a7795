"""Cost of a coupled step with 25,000 spheres: lattice update, sphere geometry, exchange with
YADE and DEM, per lattice step, at 10 DEM steps per lattice step (the paper's ratio).

Run: yade -n -x bench/coupled_step.py [cells_per_fine_diameter] [lattice_steps]
The sample is the paper's 0.11 m cube with 60 coarse (d = 25 mm) and 25,000 fine (d = 2.6 mm)
spheres, inserted as a loose cloud (few contacts, so the DEM share is a lower bound and the
exchange share an upper bound). The lattice resolves the fines with the given number of cells per
diameter (default 4: 0.65 mm cells, 169^3 = 4.8 million cells), float storage, TRT.
Writes out/bench/coupled_step.json.
"""
import json
import os
import resource
import sys
import time

from yade import O, pack, utils, ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, \
    InteractionLoop, Ig2_Sphere_Sphere_ScGeom, Ip2_FrictMat_FrictMat_MindlinPhys, \
    Law2_ScGeom_MindlinPhys_Mindlin, NewtonIntegrator, FrictMat
import yadelbm

cells = int(sys.argv[1]) if len(sys.argv) > 1 else 4
steps = int(sys.argv[2]) if len(sys.argv) > 2 else 6
if cells < 2 or steps < 1:
    sys.exit(f"cells_per_fine_diameter = {cells} (>= 2) and lattice_steps = {steps} (>= 1) required")
L, d_fine = 0.11, 0.0026
mat = O.materials.append(FrictMat(density=2600, young=25e9, poisson=0.3, frictionAngle=0.4636))
sp = pack.SpherePack()
sp.makeCloud((0, 0, 0), (L, L, L), rMean=0.0125, rRelFuzz=0.0, num=60, seed=1)
sp.makeCloud((0, 0, 0), (L, L, L), rMean=d_fine / 2, rRelFuzz=0.0, num=25000, seed=2)
sp.toSimulation(material=mat)
nb = len(O.bodies)
O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]),
             InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_MindlinPhys(krot=0.1, eta=0.1)],
                             [Law2_ScGeom_MindlinPhys_Mindlin(includeMoment=True)])]
O.dt = 0.5 * utils.PWaveTimeStep()
dx = d_fine / cells
lbm = yadelbm.LBMEngine(box=((0, 0, 0), (L, L, L)), dx=dx, nu=1.01e-6, rho=1000.0, dt=10 * O.dt,
                        collision="trt", precision="float", substeps=10, label="lbm", verbose=True,
                        report_at_exit=False)
O.engines = O.engines + [lbm, NewtonIntegrator(gravity=(0, 0, -9.81), damping=0.0)]
O.run(1, True)
O.run(10, True)  # warm-up: first coupled step (allocations)
for k in ("lattice", "geometry", "exchange"):
    lbm.timing_s[k] = 0.0
lbm._t_start = time.perf_counter()
lbm._iter_start = O.iter
lbm.lattice_steps = 0
O.run(10 * steps, True)
t = lbm.timing()
per = {k: t[k + "_s"] / steps for k in ("lattice", "geometry", "exchange", "dem")}
total = sum(per.values())
cells_n = lbm.lattice.cells
rec = {"bodies": nb, "lattice_cells": cells_n, "shape": list(lbm.shape), "dx_m": dx,
       "cells_per_fine_diameter": cells, "substeps": lbm.substeps, "lattice_steps": steps,
       "seconds_per_coupled_step": per, "percent": {k: 100 * v / total for k, v in per.items()},
       "exchange_percent": 100 * per["exchange"] / total,
       "bytes_per_cell_populations": 2 * 19 * 4,
       "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
       "coupling_stats": lbm.lattice.coupling_stats(), "threads": yadelbm.num_threads()}
print(f"coupled step with {nb} spheres on {lbm.shape} = {cells_n} cells, {lbm.substeps} DEM steps per lattice step:")
for k, v in per.items():
    print(f"  {k:9s} {v:8.4f} s  {100 * v / total:5.1f} %")
print(f"  exchange with YADE: {rec['exchange_percent']:.1f}% of the coupled step (target <= 15%)")
print(f"  peak memory {rec['peak_memory_mb']:.0f} MB; populations {rec['bytes_per_cell_populations']} B per cell (float)")
os.makedirs("out/bench", exist_ok=True)
with open("out/bench/coupled_step.json", "w") as f:
    json.dump(rec, f, indent=2)
