"""Speed against error on the periodic-array drag case (Sangani-Acrivos, chi = 0.5).

    /usr/bin/python3 bench/speed_vs_error.py [BUILD_DIR] [--quick]

Runs BUILD_DIR/tests/lbm_validate --stokes 0.5 D for D = 4, 6, 8, 12, 16 cells per diameter,
BGK and TRT, double and float (and D = 24 in double without --quick), with three couplings: the
default (calibrated radius, relax_covered_cells), the radius calibrated without relax_covered_cells,
and the geometric radius without it (the coupling before calibration), one process at a time, and records the wall time to steady
state and the error of the drag K against the reference. Writes
out/bench/speed_vs_error.json and out/bench/speed_vs_error.png (error against wall time,
log-log, Pareto front marked) and prints the cheapest setting for <= 5% and <= 2% error.
"""
import glob
import json
import os
import subprocess
import sys
import tempfile


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    quick = "--quick" in sys.argv
    build = args[0] if args else "build"
    exe = os.path.join(build, "tests", "lbm_validate")
    if not os.path.exists(exe):
        sys.exit(f"speed_vs_error: {exe} not found; run `make build` first")
    sizes = [4, 6, 8, 12, 16] + ([] if quick else [24])
    rows = []
    # (label, --radius, --relax-covered)
    couplings = [("default", "calibrated", "on"), ("calibrated, no relax", "calibrated", "off"),
                 ("geometric", "geometric", "off")]
    settings = [(D, prec, col, coupling) for D in sizes for coupling in couplings
                for prec in (("double",) if D > 16 else ("double", "float")) for col in ("bgk", "trt")]
    with tempfile.TemporaryDirectory() as tmp:
        for D, prec, col, (label, radius, relax) in settings:
            for f in glob.glob(os.path.join(tmp, "*.json")):
                os.remove(f)
            r = subprocess.run([exe, "--stokes", "0.5", str(D), "--collision", col, "--precision", prec,
                                "--radius", radius, "--relax-covered", relax, tmp],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            files = glob.glob(os.path.join(tmp, "*.json"))
            if not files:
                sys.exit(f"speed_vs_error: no result for D={D} {col} {prec} {label}:\n{r.stdout}")
            with open(files[0]) as fh:
                c = json.load(fh)
            rows.append({"cells_per_diameter": D, "collision": col, "precision": prec, "coupling": label,
                         "radius": radius, "relax_covered_cells": relax == "on",
                         "wall_s": c["wall_s"], "rel_error": c["rel_error"], "K": c["measured"],
                         "K_reference": c["reference"]})
            print(f"D = {D:2d} {col} {prec:6s} {label:20s}: error {100 * c['rel_error']:6.2f}%  "
                  f"wall {c['wall_s']:7.2f} s", flush=True)
    # Pareto front: no other setting is both faster and more accurate.
    for r in rows:
        r["pareto"] = not any(o is not r and o["wall_s"] <= r["wall_s"] and o["rel_error"] <= r["rel_error"]
                              and (o["wall_s"] < r["wall_s"] or o["rel_error"] < r["rel_error"]) for o in rows)
    rec = {}
    for tol in (0.05, 0.02):
        ok = [r for r in rows if r["rel_error"] <= tol]
        rec[f"{tol:.2f}"] = min(ok, key=lambda r: r["wall_s"]) if ok else None
    os.makedirs("out/bench", exist_ok=True)
    with open("out/bench/speed_vs_error.json", "w") as f:
        json.dump({"case": "periodic simple cubic array, chi = 0.5 (solid fraction 0.065), tau = 1", "rows": rows,
                   "recommended": rec}, f, indent=2)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    marks = {("bgk", "double"): "o", ("trt", "double"): "s", ("bgk", "float"): "^", ("trt", "float"): "D"}
    for (label, _, _), fill, colour in zip(couplings, ("full", "full", "none"), ("C0", "C2", "C3")):
        for key, m in marks.items():
            pts = [r for r in rows if (r["collision"], r["precision"]) == key and r["coupling"] == label]
            ax.loglog([r["wall_s"] for r in pts], [100 * r["rel_error"] for r in pts], m, ms=6,
                      mfc=None if fill == "full" else "none", color=colour,
                      label=f"{key[0].upper()}, {key[1]}, {label}")
            for r in pts:
                ax.annotate(str(r["cells_per_diameter"]), (r["wall_s"], 100 * r["rel_error"]), fontsize=6,
                            xytext=(3, 2), textcoords="offset points")
    front = sorted([r for r in rows if r["pareto"]], key=lambda r: r["wall_s"])
    ax.loglog([r["wall_s"] for r in front], [100 * r["rel_error"] for r in front], "k-", lw=1, label="Pareto front")
    for tol in (5, 2):
        ax.axhline(tol, color="gray", ls=":", lw=0.8)
    ax.set_xlabel("wall time to steady state (s, this machine)")
    ax.set_ylabel("error of the drag K (%)")
    ax.set_title("Speed against error: periodic array, chi = 0.5, tau = 1 (labels: cells per diameter)", fontsize=8)
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig("out/bench/speed_vs_error.png", dpi=120)
    for tol, r in rec.items():
        if r:
            print(f"cheapest setting for error <= {float(tol):.0%}: {r['cells_per_diameter']} cells per diameter, "
                  f"{r['collision'].upper()}, {r['precision']}, {r['coupling']} "
                  f"({100 * r['rel_error']:.2f}%, {r['wall_s']:.1f} s)")
        else:
            print(f"no setting reaches error <= {float(tol):.0%}")


main()
