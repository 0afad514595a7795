"""Time of 20 ms of suffusion at the paper scale and of the Table 1 batch, from measured parts.

    /usr/bin/python3 scripts/paper_scale_estimate.py [coupled_step.json]

Input: out/bench/coupled_step.json (`yade -j2 -n -x bench/coupled_step.py 5`), measured on the dense
prepared paper-scale sample with the suffusion stage's engines: seconds per lattice step of the
lattice update, the sphere geometry and the exchange with YADE, the DEM seconds of its 10 DEM
steps per lattice step, and the DEM step from the contacts' stiffness (dem_dt="stiffness") of
that sample; for a sample at another Young's modulus E (the default bench sample is the paper's
grains at the quick scale's 50 MPa) that step is scaled to 25 GPa as Hertzian contacts at the
same stress scale, by (E / 25 GPa)^(1/3). The preparation is the sample's own measured wall time (its .json).
Two lattice steps: "stable" (the paper scale's tau - 1/2 and viscosity, from the bench: dt = (tau - 1/2) dx^2 / (3 nu)) and
"paper" (Table 2's ratio: 10 DEM steps per lattice step). Prints a Markdown table and writes
out/suffusion/paper_scale_estimate.json.
"""
import json
import os
import sys

bench = sys.argv[1] if len(sys.argv) > 1 else "out/bench/coupled_step.json"
if not os.path.exists(bench):
    sys.exit(f"paper_scale_estimate: {bench} is missing; run `yade -j2 -n -x bench/coupled_step.py 5`")
with open(bench) as f:
    b = json.load(f)
per = b["seconds_per_coupled_step"]
lattice_step_s = per["lattice"] + per["geometry"] + per["exchange"]
dem_step_s = per["dem"] / b["substeps"]
dt_dem = b["dem_dt_s"]
if "viscosity_m2_s" not in b:
    sys.exit(f"paper_scale_estimate: {bench} has no viscosity_m2_s (written by an older bench/coupled_step.py); run it again")
dx, nu, tau_excess = b["dx_m"], b["viscosity_m2_s"], b["scale_tau_excess"]  # the paper scale's
dt_lbm_stable = tau_excess * dx * dx / (3 * nu)
prep_s, young = None, 25e9
sample_json = b.get("sample", "").replace(".yade.gz", ".json")
if sample_json and os.path.exists(sample_json):
    with open(sample_json) as f:
        sj = json.load(f)
    prep_s, young = sj.get("wall_s"), sj.get("young_pa", 25e9)
# A sample at another modulus: Hertzian contacts at the same stress have a stiffness ~ E^(2/3), so
# the critical step scales as E^(-1/3).
dt_measured = dt_dem
dt_dem = dt_measured * (young / 25e9) ** (1.0 / 3.0)
if young != 25e9:
    prep_s = None  # that sample's preparation says nothing of one at 25 GPa
duration = 0.02  # s of suffusion per case (SCALES["paper"].duration)
rows = []
for name, sub in (("stable", max(1, round(dt_lbm_stable / dt_dem))), ("paper", 10)):
    n_dem = duration / dt_dem
    n_lat = n_dem / sub
    flow = n_dem * dem_step_s + n_lat * lattice_step_s
    dry = n_dem * dem_step_s
    rows.append({"timesteps": name, "dt_dem_s": dt_dem, "substeps": sub, "tau": 0.5 + 3 * nu * dt_dem * sub / dx ** 2,
                 "dem_steps_per_case": n_dem, "lattice_steps_per_case": n_lat,
                 "flow_case_min": flow / 60, "dry_case_min": dry / 60,
                 "fluid_share": n_lat * lattice_step_s / flow,
                 "preparation_min": None if prep_s is None else 2 * prep_s / 60,
                 "batch_h": (4 * flow + 2 * dry + (2 * prep_s if prep_s else 0.0)) / 3600})
out = {"input": bench, "seconds_per_lattice_step": lattice_step_s, "seconds_per_dem_step": dem_step_s,
       "dem_dt_s": dt_dem, "dem_dt_measured_s": dt_measured, "sample_young_pa": young, "duration_s": duration, "preparation_s_one_sample": prep_s, "rows": rows}
os.makedirs("out/suffusion", exist_ok=True)
with open("out/suffusion/paper_scale_estimate.json", "w") as f:
    json.dump(out, f, indent=2)
print(f"measured ({bench}): {lattice_step_s:.3f} s per paper-scale lattice step (lattice {per['lattice']:.3f}, "
      f"geometry {per['geometry']:.3f}, exchange {per['exchange']:.3f}), {1e3 * dem_step_s:.1f} ms per DEM step of "
      f"{b['bodies']} bodies, DEM step {dt_dem:.3g} s at 25 GPa (0.9 x the contacts' critical-step bound"
      + (f"; {dt_measured:.3g} s measured at E = {young:.3g} Pa, scaled by (E / 25 GPa)^(1/3))" if young != 25e9 else ")"))
print("| lattice step | DEM steps per lattice step | tau | 20 ms of a flow case | of which fluid | one dry case | "
      "preparation (2 samples) | Table 1 batch |")
print("|---|---|---|---|---|---|---|---|")
for r in rows:
    prep = "–" if r["preparation_min"] is None else f"{r['preparation_min']:.0f} min"
    print(f"| {r['timesteps']} | {r['substeps']} | {r['tau']:.6f} | {r['flow_case_min']:.0f} min | "
          f"{100 * r['fluid_share']:.0f}% | {r['dry_case_min']:.0f} min | {prep} | {r['batch_h']:.1f} h |")
