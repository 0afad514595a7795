"""Time of the Table 1 batch at the paper scale, extrapolated from measured per-step costs.

    /usr/bin/python3 scripts/paper_scale_estimate.py [coupled_step.json] [quick summary.json]

Inputs (both measured on this machine, in the same session if the figures are to be compared):
  - out/bench/coupled_step.json (`yade -n -x bench/coupled_step.py 4 5`): seconds per lattice
    step of the paper-scale lattice (169^3 cells, 0.65 mm, float, TRT) with 25,000 spheres for
    the lattice update, the sphere geometry and the exchange with YADE;
  - out/suffusion/case1_quick/summary.json (`make demo`): the DEM cost per grain and per step
    in a dense, loaded packing (the bench's loose cloud has few contacts, so its DEM time is a
    lower bound), scaled linearly to 26,788 grains.
Prints a Markdown table and writes out/suffusion/paper_scale_estimate.json.
"""
import json
import math
import os
import sys

bench = sys.argv[1] if len(sys.argv) > 1 else "out/bench/coupled_step.json"
quick = sys.argv[2] if len(sys.argv) > 2 else "out/suffusion/case1_quick/summary.json"
for p in (bench, quick):
    if not os.path.exists(p):
        sys.exit(f"paper_scale_estimate: {p} is missing; run `yade -n -x bench/coupled_step.py 4 5` and `make demo`")
with open(bench) as f:
    b = json.load(f)
with open(quick) as f:
    q = json.load(f)

N_PAPER = 26788
per_lattice = b["seconds_per_coupled_step"]
lattice_step_s = per_lattice["lattice"] + per_lattice["geometry"] + per_lattice["exchange"]
t = q["lbm"]["timing"]
n_quick = q["sample"]["n_coarse"] + q["sample"]["n_fine"]
dem_grain_step = t["dem_s"] / t["dem_steps"] / n_quick
dem_step_s = dem_grain_step * N_PAPER
dem_step_bench = per_lattice["dem"] / b["substeps"]

# Paper-scale time steps: DEM at 0.5 x the P-wave step of a 2.6 mm grain at E = 25 GPa.
r_f, rho_s, young = 1.3e-3, 2600.0, 25e9
dt_dem_stable = 0.5 * r_f * math.sqrt(rho_s / young)
dx, nu = 0.65e-3, 1.01e-6
tau_excess = 1e-4  # scripts/suffusion.py, SCALES["paper"]
dt_lbm_stable = tau_excess * dx * dx / (3 * nu)
settings = {
    "stable": (dt_dem_stable, max(1, round(dt_lbm_stable / dt_dem_stable))),
    "paper": (4.45e-8, 10),
}
duration = 0.02  # s of suffusion per case (SCALES["paper"]["duration"])
prep_steps = q["sample"]["steps"]  # DEM steps the quick preparation took; assumed the same count
rows = []
for name, (dt_dem, sub) in settings.items():
    n_dem = duration / dt_dem
    n_lat = n_dem / sub
    flow_case = n_dem * dem_step_s + n_lat * lattice_step_s
    dry_case = n_dem * dem_step_s
    prep = 2 * prep_steps * dem_step_s  # two prepared states (0.1 and 0.5 MPa)
    rows.append({"timesteps": name, "dt_dem_s": dt_dem, "substeps": sub, "tau": 0.5 + 3 * nu * dt_dem * sub / dx ** 2,
                 "dem_steps_per_case": n_dem, "lattice_steps_per_case": n_lat,
                 "flow_case_h": flow_case / 3600, "dry_case_h": dry_case / 3600, "preparation_h": prep / 3600,
                 "batch_h": (4 * flow_case + 2 * dry_case + prep) / 3600})
out = {"inputs": {"coupled_step": bench, "quick_summary": quick},
       "seconds_per_lattice_step": lattice_step_s, "seconds_per_dem_step_dense": dem_step_s,
       "seconds_per_dem_step_bench_loose": dem_step_bench, "dem_seconds_per_grain_step": dem_grain_step,
       "duration_s": duration, "rows": rows}
os.makedirs("out/suffusion", exist_ok=True)
with open("out/suffusion/paper_scale_estimate.json", "w") as f:
    json.dump(out, f, indent=2)
print(f"measured: {lattice_step_s:.2f} s per paper-scale lattice step (lattice + geometry + exchange), "
      f"{dem_step_s * 1e3:.1f} ms per DEM step of 26,788 grains (dense, from {dem_grain_step * 1e6:.2f} us per "
      f"grain-step at the quick scale; the loose-cloud bench gives {dem_step_bench * 1e3:.1f} ms)")
print("| time steps | DEM step | DEM steps per lattice step | tau | one flow case (20 ms) | one dry case | "
      "preparation (2 samples) | Table 1 batch |")
print("|---|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r['timesteps']} | {r['dt_dem_s']:.3g} s | {r['substeps']} | {r['tau']:.6f} | {r['flow_case_h']:.1f} h | "
          f"{r['dry_case_h']:.1f} h | {r['preparation_h']:.2f} h | {r['batch_h']:.0f} h |")
