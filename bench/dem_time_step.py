"""The DEM time step of the suffusion stage, side by side: scripts/suffusion.py with dem_dt="pwave"
(0.5 x the P-wave step, fixed) and dem_dt="stiffness" (YADE's GlobalStiffnessTimeStepper x 0.8) on
the same prepared samples, several seeds, so that the change of the results can be set against
their run-to-run spread, and the cost per simulated millisecond against each other.

Run: /usr/bin/python3 bench/dem_time_step.py [seeds=1,2,3] [case=1] [scale=quick] [duration=0]
     [jobs=1] [out=out/dem_time_step]
Each run is `yade -j<jobs> -n -x scripts/suffusion.py` (PYTHONPATH=build/python); a seed's sample
is prepared once (first run of the seed) and shared. Writes <out>/summary.json and
<out>/table.md (the table of doc/performance.md, "DEM time step"). Cost: the stage's CPU time per
simulated ms (with jobs=1 the work done, whatever else the machine runs) and wall time.
"""
import json
import os
import re
import shutil
import statistics
import subprocess
import sys

MODES = ("pwave", "stiffness")


def parse(argv):
    opts = {"seeds": "1,2,3", "case": "1", "scale": "quick", "duration": "0", "jobs": "1",
            "out": "out/dem_time_step"}
    for a in argv:
        k, sep, v = a.partition("=")
        if not sep or k not in opts:
            sys.exit(f"dem_time_step: argument {a!r}: expected key=value with key in {sorted(opts)}")
        opts[k] = v
    try:
        seeds = [int(s) for s in opts["seeds"].split(",")]
        jobs = int(opts["jobs"])
    except ValueError:
        sys.exit(f"dem_time_step: seeds = {opts['seeds']!r} and jobs = {opts['jobs']!r} must be integers "
                 "(seeds separated by commas)")
    if not seeds or jobs < 1:
        sys.exit("dem_time_step: at least one seed and jobs >= 1 are required")
    return opts, seeds, jobs


def run(opts, seed, mode, jobs):
    out = opts["out"]
    run_dir = os.path.join(out, f"{mode}_seed{seed}")
    target = os.path.join(run_dir, "summary.json")
    if os.path.exists(target):  # a finished run is kept (the driver can be started again)
        with open(target) as f:
            return json.load(f)
    env = dict(os.environ, PYTHONPATH="build/python")
    cmd = ["yade", f"-j{jobs}", "-n", "-x", "scripts/suffusion.py", f"case={opts['case']}",
           f"scale={opts['scale']}", f"seed={seed}", f"dem_dt={mode}", f"duration={opts['duration']}",
           f"out={out}", "overwrite=1"]
    print("dem_time_step:", " ".join(cmd), flush=True)
    with open(os.path.join(out, f"{mode}_seed{seed}.log"), "w") as log:
        rc = subprocess.call(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
    produced = os.path.join(out, f"case{opts['case']}_{opts['scale']}")
    if rc != 0 or not os.path.exists(os.path.join(produced, "summary.json")):
        sys.exit(f"dem_time_step: the run {mode} seed {seed} failed (exit status {rc}); see "
                 f"{os.path.join(out, mode + '_seed' + str(seed) + '.log')}")
    if os.path.exists(run_dir):
        shutil.rmtree(run_dir)
    os.replace(produced, run_dir)
    with open(target) as f:
        return json.load(f)


def fastest_fine(log_file):
    """The largest "fastest fine X m/s" of the run's progress lines (m/s): a grain shot out by a
    DEM step too long for its contacts shows here first."""
    best = 0.0
    with open(log_file) as f:
        for line in f:
            m = re.search(r"fastest fine ([0-9.eE+-]+) m/s", line)
            if m:
                best = max(best, float(m.group(1)))
    return best


def figures(s, log_file):
    d = s.get("detachment") or {}
    sim_ms = 1e3 * s["duration_s"]
    return {"fastest_fine_m_s": fastest_fine(log_file),"eroded_mass_fraction": s["eroded_mass_fraction"], "eroded_grains": s["eroded_grains"],
            "fraction_p_negative": d.get("fraction_p_negative"),
            "fraction_delta_negative": d.get("fraction_delta_negative"),
            "tmsd_loglog_slope": d.get("tmsd_loglog_slope"),
            "dem_dt_s": s["dem_dt_s"], "substeps": (s.get("lbm") or {}).get("substeps"),
            "cpu_s_per_simulated_ms": s["cpu_s"] / sim_ms, "wall_s_per_simulated_ms": s["wall_s"] / sim_ms}


def main():
    opts, seeds, jobs = parse(sys.argv[1:])
    os.makedirs(opts["out"], exist_ok=True)
    rows = {m: [] for m in MODES}
    for seed in seeds:
        for mode in MODES:
            summary = run(opts, seed, mode, jobs)
            log_file = os.path.join(opts["out"], f"{mode}_seed{seed}.log")
            rows[mode].append(dict(seed=seed, **figures(summary, log_file)))
    keys = ("eroded_mass_fraction", "eroded_grains", "fraction_p_negative", "fraction_delta_negative",
            "tmsd_loglog_slope", "fastest_fine_m_s", "cpu_s_per_simulated_ms", "wall_s_per_simulated_ms", "dem_dt_s", "substeps")
    stats = {}
    for m in MODES:
        stats[m] = {}
        for k in keys:
            v = [r[k] for r in rows[m] if r[k] is not None]
            stats[m][k] = {"mean": statistics.fmean(v) if v else None,
                           "stdev": statistics.stdev(v) if len(v) > 1 else None}
    ratio = {k: stats["pwave"][k]["mean"] / stats["stiffness"][k]["mean"]
             for k in ("cpu_s_per_simulated_ms", "wall_s_per_simulated_ms")}
    diff = {}
    for k in ("eroded_mass_fraction", "fraction_p_negative", "fraction_delta_negative", "tmsd_loglog_slope"):
        a, b = stats["pwave"][k], stats["stiffness"][k]
        spread = max(x for x in (a["stdev"], b["stdev"], 0.0) if x is not None)
        diff[k] = {"difference_of_means": b["mean"] - a["mean"], "largest_stdev": spread,
                   "within_spread": abs(b["mean"] - a["mean"]) <= 2 * spread if spread else None}
    res = {"options": opts, "seeds": seeds, "runs": rows, "stats": stats,
           "cost_pwave_over_stiffness": ratio, "change_against_spread": diff}
    with open(os.path.join(opts["out"], "summary.json"), "w") as f:
        json.dump(res, f, indent=2)
    fmt = {"eroded_mass_fraction": lambda v: f"{100 * v:.2f}%", "eroded_grains": lambda v: f"{v:.0f}",
           "fraction_p_negative": lambda v: f"{100 * v:.0f}%", "fraction_delta_negative": lambda v: f"{100 * v:.0f}%",
           "tmsd_loglog_slope": lambda v: f"{v:.2f}", "fastest_fine_m_s": lambda v: f"{v:.3g}",
           "cpu_s_per_simulated_ms": lambda v: f"{v:.2f}",
           "wall_s_per_simulated_ms": lambda v: f"{v:.2f}", "dem_dt_s": lambda v: f"{v:.3g}",
           "substeps": lambda v: f"{v:.0f}"}
    lines = [f"| quantity | pwave (mean ± sd, seeds {','.join(map(str, seeds))}) | stiffness | per seed, pwave / stiffness |",
             "|---|---|---|---|"]
    for k in keys:
        cells = []
        for m in MODES:
            st = stats[m][k]
            sd = f" ± {fmt[k](st['stdev'])}" if st["stdev"] is not None else ""
            cells.append(fmt[k](st["mean"]) + sd if st["mean"] is not None else "–")
        per = "; ".join(f"{fmt[k](a[k])} / {fmt[k](b[k])}" for a, b in zip(rows["pwave"], rows["stiffness"])
                        if a[k] is not None and b[k] is not None)
        lines.append(f"| {k} | {cells[0]} | {cells[1]} | {per} |")
    lines.append("")
    lines.append(f"Cost per simulated ms, pwave / stiffness: CPU {ratio['cpu_s_per_simulated_ms']:.2f} x, "
                 f"wall {ratio['wall_s_per_simulated_ms']:.2f} x.")
    for k, d in diff.items():
        lines.append(f"- {k}: stiffness - pwave = {d['difference_of_means']:+.3g}, largest run-to-run sd "
                     f"{d['largest_stdev']:.3g}" + ("" if d["within_spread"] is None else
                                                   f" ({'within' if d['within_spread'] else 'beyond'} 2 sd)"))
    with open(os.path.join(opts["out"], "table.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
