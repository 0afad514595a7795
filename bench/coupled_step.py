"""Cost of a coupled step at the paper's scale, on the dense prepared sample: the lattice update,
the sphere geometry, the exchange with YADE and the DEM, per lattice step, and YADE's own timing
of every engine of the suffusion stage.

Run: yade -j2 -n -x bench/coupled_step.py [lattice_steps] [paper | soft | FILE.yade.gz] [inplace]
The sample: "paper" (default), scripts/suffusion.py's paper-scale sample of case 1 (62 coarse of
26 mm and about 26,500 fines of 2.6 mm in a 0.11 m cube, Table 2's 25 GPa, grown at 50 MPa and
stiffened, loaded to eta = 0.7; prepared in out/suffusion/samples first if missing, about 8
minutes, progress lines with the time left); "soft", the same grains prepared at the quick
scale's 50 MPa and not stiffened (denser, more contacts; its DEM step is that modulus's); or a
.yade.gz file (e.g. out/paper/samples/sample4_paper_sv100kPa_eta0.70_seed1.yade.gz of
scripts/paper_runs.sh). The cost of a DEM step depends on the contacts, not on the modulus; its
length does (printed). The suffusion stage is built as scripts/suffusion.py builds it for case 1 at
the paper scale (permeable walls normal to x, local damping, the DEM step from the contacts'
stiffness, water, 4 cells per fine diameter: 169^3 cells of 0.65 mm, float, TRT, the paper's 10
DEM steps per lattice step, the detachment recorder) without the release stage. After three
lattice steps of warm-up, `lattice_steps` (default 5) are timed. Writes out/bench/coupled_step.json.
"""
import json
import os
from dataclasses import replace
import resource
import sys
import time

from yade import O
import yadelbm
from yadelbm.scenes import cases, erosion, sample

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))  # yade_timing, next to this script
import yade_timing  # noqa: E402

steps = int(sys.argv[1]) if len(sys.argv) > 1 else 5
if steps < 1:
    sys.exit(f"lattice_steps = {steps} is not allowed: an integer >= 1")
case, S = cases.resolve(1, "paper")
T2 = cases.TABLE2
d_f = S.d_coarse / T2.size_ratio
which = sys.argv[2] if len(sys.argv) > 2 else "paper"
in_place = len(sys.argv) > 3 and sys.argv[3] == "inplace"
if len(sys.argv) > 3 and not in_place:
    sys.exit(f"the third argument is {sys.argv[3]!r}: 'inplace' (one population array streamed in place) or nothing")
if which == "soft":
    # The paper's grains and box at the quick scale's modulus, prepared as the quick scale.
    q = cases.scale("quick")
    soft = replace(q, n_coarse=S.n_coarse, d_coarse=S.d_coarse)
    f, _ = sample.prepare_case("out/suffusion/samples", "paper-E50MPa", soft, case,
                               info={"scale": "paper grains, quick modulus"})
elif which == "paper":
    f, _ = sample.prepare_case("out/suffusion/samples", "paper", S, case)
else:
    f = which
triax, newton = sample.load(f)
stage = erosion.Stage(triax, newton, direction=case.direction, fine_limit=0.3 * S.d_coarse)
stage.set_physics(S)
dt_info = stage.set_dem_time_step("stiffness")
lbm = stage.add_fluid(gradient=case.gradient, d_fine=d_f, cells_per_fine=S.cells_per_fine,
                      viscosity=T2.nu_f * S.viscosity_factor, tau_excess=S.tau_excess, timesteps="paper",
                      in_place=in_place)
stage.add_recorder()
nb = len(O.bodies)
O.run(3 * stage.substeps, True)  # warm-up: the first lattice step allocates the coupling tables
yade_timing.start(lbm)
lat0 = lbm.lattice_steps
t0 = time.perf_counter()
O.run(stage.substeps * steps, True)
wall = time.perf_counter() - t0
O.timingEnabled = False
done = lbm.lattice_steps - lat0
per = {k: lbm.timing_s[k] / done for k in ("lattice", "geometry", "exchange")}
per["dem"] = max(0.0, wall / done - sum(per.values()))
total = sum(per.values())
engines = yade_timing.engines("seconds_per_lattice_step", done)
cells_n = lbm.lattice.cells
rec = {"sample": f, "bodies": nb, "real_interactions": sum(1 for i in O.interactions if i.isReal),
       "interactions": len(O.interactions),  # with the potential ones, which InteractionLoop walks too
       "lattice_cells": cells_n, "shape": list(lbm.shape), "dx_m": lbm.dx,
       "cells_per_fine_diameter": S.cells_per_fine, "viscosity_m2_s": T2.nu_f * S.viscosity_factor,
       "scale_tau_excess": S.tau_excess, "substeps": lbm.substeps, "dem_dt_s": O.dt,
       "dem_time_step": dt_info, "lattice_steps": done,
       "seconds_per_coupled_step": per, "percent": {k: 100 * v / total for k, v in per.items()},
       "exchange_percent": 100 * per["exchange"] / total,
       "geometry_over_lattice": per["geometry"] / per["lattice"],
       "engines": engines,
       "bytes_per_cell_populations": lbm.lattice.memory_bytes[0] / cells_n,
       "bytes_per_cell_lattice": lbm.lattice.memory_bytes[1] / cells_n, "in_place": in_place,
       "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
       "coupling_stats": lbm.lattice.coupling_stats(), "threads": yadelbm.num_threads()}
print(f"coupled step with {nb} bodies ({rec['real_interactions']} contacts, {rec['interactions']} interactions "
      f"with the potential ones) on {lbm.shape} = {cells_n} cells, "
      f"{lbm.substeps} DEM steps of {O.dt:.4g} s per lattice step:")
for k, v in per.items():
    print(f"  {k:9s} {v:8.4f} s  {100 * v / total:5.1f} %")
print(f"  geometry / lattice = {rec['geometry_over_lattice']:.2f}; exchange {rec['exchange_percent']:.1f}% of the step")
print("  YADE's timing per lattice step:")
for r in sorted(engines, key=lambda r: -r["seconds_per_lattice_step"]):
    print(f"    {r['engine']:40s} {r['seconds_per_lattice_step']:8.4f} s {r['percent']:6.1f} %")
print(f"  peak memory {rec['peak_memory_mb']:.0f} MB; populations {rec['bytes_per_cell_populations']:.0f} B per cell "
      f"(float), the lattice with its coupling tables {rec['bytes_per_cell_lattice']:.0f} B per cell")
os.makedirs("out/bench", exist_ok=True)
with open("out/bench/coupled_step.json", "w") as fh:
    json.dump(rec, fh, indent=2)
