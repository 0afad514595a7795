"""scripts/examples/cyclic_after_erosion.py at its defaults (tiny scale) into a temporary folder,
then checks of its outputs: fines eroded by the flow through the permeable x walls only, no
coarse grain out, and each load cycle reaching its stress amplitudes within 5% of the amplitude.
Run headless: yade -n -x tests/yade/test_example_cyclic.py (exit code 0 when all pass).
"""
import csv
import json
import os
import runpy
import shutil
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(sys.argv[0]))
EXAMPLE = os.path.join(os.path.dirname(os.path.dirname(HERE)), "scripts", "examples", "cyclic_after_erosion.py")
sys.path.insert(0, HERE)  # yade_checks, next to this script
from yade_checks import run_all  # noqa: E402

failures = []


def check(name, ok, detail):
    print(f"  {name:62s} {detail}  {'PASS' if ok else 'FAIL'}", flush=True)
    if not ok:
        failures.append(name)


def example():
    work = tempfile.mkdtemp(prefix="yadelbm_cyclic_")
    try:
        argv = sys.argv
        sys.argv = [EXAMPLE, f"out='{work}'"]
        try:
            # Not as "__main__": YADE runs its engine-label commands in the real __main__ module.
            runpy.run_path(EXAMPLE, run_name="cyclic_example")
        finally:
            sys.argv = argv
        run_dir = os.path.join(work, "cyclic_tiny")
        with open(os.path.join(run_dir, "summary.json")) as f:
            s = json.load(f)
        e, c = s["erosion"], s["cyclic"]
        check("erosion: fines eroded by the flow", e["eroded_grains"] > 0,
              f"{e['eroded_grains']} grains, {100 * e['eroded_mass_fraction']:.2f}% of the fines mass")
        check("erosion: through the permeable x faces only", set(e["eroded_faces"]) <= {"+x", "-x"}, f"{e['eroded_faces']}")
        check("erosion: no coarse grain outside", e["coarse_grains_outside_sample"] == 0,
              f"{e['coarse_grains_outside_sample']}")
        with open(os.path.join(run_dir, "eroded_grains.csv")) as f:
            rows = list(csv.DictReader(f))
        check("eroded_grains.csv lists every eroded grain", len(rows) == e["eroded_grains"] + c["fines_eroded_during_cycles"],
              f"{len(rows)} rows, {e['eroded_grains']} in the flow + {c['fines_eroded_during_cycles']} in the cycles")
        cycles = c["cycles"]
        check("cyclic: both cycles completed", len(cycles) == 2, f"{len(cycles)} cycles")
        mean, amp = c["mean_pa"], c["amplitude_pa"]
        tol = 0.05 * amp
        for cy in cycles:
            hi, lo = cy["sigma_max_pa"] - (mean + amp), cy["sigma_min_pa"] - (mean - amp)
            check(f"cycle {cy['cycle']}: peak and trough of sigma_v reached", abs(hi) <= tol and abs(lo) <= tol,
                  f"peak {cy['sigma_max_pa'] / 1e3:.2f} (goal {(mean + amp) / 1e3:.1f}), trough "
                  f"{cy['sigma_min_pa'] / 1e3:.2f} (goal {(mean - amp) / 1e3:.1f}) kPa, tolerance {tol / 1e3:.1f} kPa")
            check(f"cycle {cy['cycle']}: the sample compresses under the peak", cy["strain_range"] > 0
                  and cy["secant_modulus_pa"] > 0, f"strain range {cy['strain_range']:.4f}, secant modulus "
                  f"{cy['secant_modulus_pa'] / 1e6:.2f} MPa")
        with open(os.path.join(run_dir, "cyclic.csv")) as f:
            n = sum(1 for _ in f) - 1
        dt = e["dem_dt_s"]
        check("cyclic.csv: one row per DEM step of the cycles", abs(n - 2 * c["period_s"] / dt) <= 2,
              f"{n} rows, {2 * c['period_s'] / dt:.1f} steps")
    finally:
        shutil.rmtree(work, ignore_errors=True)


run_all((example,), failures, "cyclic example checks")
