"""Calibrates the hydrodynamic radius of the partially saturated cells (Noble-Torczynski weighting).

    /usr/bin/python3 scripts/calibrate_radius.py [BUILD_DIR] [--jobs N] [--relax-covered] [--check]

For each sphere diameter D (cells) and relaxation time tau of the grid below, BGK and TRT, finds
the offset x (cells) that, added to the radius the lattice is given, makes the Stokes drag of a
simple cubic array (chi = D / L close to 0.65, Reynolds number 0.01) equal to the reference
(Sangani & Acrivos; BUILD_DIR/tests/lbm_validate --array L D --radius geometric
--radius-offset x): a secant search on log(K / K_ref), to |K / K_ref - 1| < 0.002. Writes
out/calibration/radius[_relax].json (every run), out/calibration/radius[_relax].png (offset
against 1/R) and, unless --check, lbm/src/psc/radius_table.hpp, the tables that
lbm::hydrodynamic_radius_offset interpolates: trt and bgk, or with --relax-covered
(LatticeConfig::relax_covered_cells, lbm_validate --relax-covered on) trt_relax and bgk_relax; the
other pair is kept as committed. With --check it only compares the tables found with the
committed ones.

Below tau = 0.51 the drag hardly changes any more (measured: K / K_ref at tau = 0.5001, 0.501
and 0.51 within 0.2% of each other at 3-8 cells per diameter), so the table's lowest tau is 0.51
and the offset is held constant below it; `make validate` checks tau = 0.5001.
"""
import glob
import json
import math
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

DIAMETERS = [2, 3, 4, 5, 6, 8, 11, 16]
TAUS = [0.51, 0.55, 0.6, 0.7, 0.8, 1.0, 1.25, 1.5]
CHI = 0.65
TOL = 0.002
BRACKET = 2e-4  # cells


def drag_ratio(exe, L, D, tau, collision, offset, relax=False):
    with tempfile.TemporaryDirectory() as tmp:
        r = subprocess.run([exe, "--array", str(L), str(D), "--tau", str(tau), "--collision", collision,
                            "--radius", "geometric", "--radius-offset", f"{offset:.6f}"]
                           + ["--relax-covered", "on" if relax else "off", tmp],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                           env=dict(os.environ, OMP_NUM_THREADS="1"))
        files = glob.glob(os.path.join(tmp, "*.json"))
        if not files:
            raise RuntimeError(f"calibrate_radius: no result for L={L} D={D} tau={tau} {collision} "
                               f"offset={offset}:\n{r.stdout}")
        with open(files[0]) as f:
            c = json.load(f)
    return c["details"]["K_over_reference"], c["wall_s"]


def calibrate(exe, D, tau, collision, guess, relax=False, chi=CHI):
    """The offset x with K(x) / K_ref = 1, and the runs made: secant steps on log(K / K_ref),
    bisection of the narrowest bracket of 1 where a step leaves it (the drag of a lattice sphere
    wiggles by a percent or two with the radius at low resolution, as cells change their
    fractions). Where the bracket narrows below BRACKET cells without a ratio within TOL (a step
    of the drag across 1), the bracket's end nearest 1 is taken and the result marked."""
    L = max(D + 2, round(D / chi))  # (room for the offset: R + x at most L / 2)
    hi_limit = 0.5 * L - 0.5 * D
    runs = []

    def measure(x):
        r, w = drag_ratio(exe, L, D, tau, collision, x, relax)
        runs.append({"offset": x, "ratio": r, "wall_s": w})
        return r

    def bracket():
        below = [q for q in runs if q["ratio"] < 1.0]
        above = [q for q in runs if q["ratio"] > 1.0]
        pairs = [(abs(a["offset"] - b["offset"]), a, b) for a in below for b in above]
        return min(pairs, key=lambda t: t[0])[1:] if pairs else None

    x0, x1 = 0.0, guess
    r0 = measure(x0)
    stepped = False
    for _ in range(16):
        r1 = measure(x1)
        if abs(r1 - 1.0) < TOL:
            break
        br = bracket()
        if br is not None and abs(br[0]["offset"] - br[1]["offset"]) < BRACKET:
            best = min(br, key=lambda q: abs(q["ratio"] - 1.0))
            x1, r1, stepped = best["offset"], best["ratio"], True
            break
        g0, g1 = math.log(r0), math.log(r1)
        x2 = x1 - g1 * (x1 - x0) / (g1 - g0) if g1 != g0 else x1 + 0.05
        if br is not None:
            lo, hi = sorted((br[0]["offset"], br[1]["offset"]))
            if not lo < x2 < hi:
                x2 = 0.5 * (lo + hi)
        x0, r0, x1 = x1, r1, max(-0.9, min(hi_limit, x2))
    else:
        raise RuntimeError(f"calibrate_radius: no convergence at D={D} tau={tau} {collision}: {runs}")
    return {"D": D, "L": L, "chi": D / L, "tau": tau, "collision": collision, "relax_covered": relax, "offset": x1,
            "ratio": r1, "step_across_one": stepped, "runs": runs}


VARIANTS = {False: ("trt", "bgk"), True: ("trt_relax", "bgk_relax")}  # table names per relax_covered


def table_rows(results, col):
    out = []
    for D in DIAMETERS:
        vals = [next(r["offset"] for r in results if r["D"] == D and r["tau"] == t and r["collision"] == col)
                for t in TAUS]
        out.append("    {" + ", ".join(f"{v:.4f}" for v in vals) + "},  // R = " + f"{0.5 * D:g}")
    return "\n".join(out)


def committed_rows(text, name):
    """The rows of table `name` in the committed header (None when it has no such table)."""
    head = f"constexpr double {name}[kRadii][kTaus] = {{\n"
    if head not in text:
        return None
    body = text.split(head, 1)[1].split("\n};", 1)[0]
    return body


def table_text(tables):
    """The header, from {name: rows} for the four tables."""
    return (
        "// Generated by scripts/calibrate_radius.py [--relax-covered]: do not edit by hand. The\n"
        "// offsets (cells) that, added to a sphere's radius R, give the Stokes drag of a simple cubic\n"
        f"// array at solid fraction {math.pi / 6 * CHI ** 3:.3f} (chi = {CHI}) with the Noble-Torczynski weighting,\n"
        "// per radius (rows) and relaxation time tau (tau+ of TRT, columns); the *_relax tables with\n"
        "// LatticeConfig::relax_covered_cells.\n"
        "#pragma once\nnamespace lbm::radius_table {\n"
        f"constexpr int kRadii = {len(DIAMETERS)};\nconstexpr int kTaus = {len(TAUS)};\n"
        "constexpr double radius[kRadii] = {" + ", ".join(f"{0.5 * D:g}" for D in DIAMETERS) + "};\n"
        "constexpr double tau[kTaus] = {" + ", ".join(f"{t:g}" for t in TAUS) + "};\n"
        + "".join(f"constexpr double {name}[kRadii][kTaus] = {{\n" + tables[name] + "\n};\n"
                  for name in ("trt", "bgk", "trt_relax", "bgk_relax"))
        + "}  // namespace lbm::radius_table\n")


def main():
    argv = sys.argv[1:]
    if "--help" in argv or "-h" in argv:
        print(__doc__)
        return
    jobs, check, relax, positional = 2, False, False, []
    k = 0
    while k < len(argv):
        a = argv[k]
        if a == "--jobs" and k + 1 < len(argv) and argv[k + 1].isdigit() and int(argv[k + 1]) >= 1:
            jobs = int(argv[k + 1])
            k += 1
        elif a == "--check":
            check = True
        elif a == "--relax-covered":
            relax = True
        elif a.startswith("-") or positional:
            sys.exit(f"calibrate_radius: {a!r} is not allowed; usage: calibrate_radius.py [BUILD_DIR] [--jobs N >= 1] "
                     "[--relax-covered] [--check]")
        else:
            positional.append(a)
        k += 1
    build = positional[0] if positional else "build"
    exe = os.path.join(build, "tests", "lbm_validate")
    if not os.path.exists(exe):
        sys.exit(f"calibrate_radius: {exe} not found; run `make build` first")
    tasks = [(D, t, c) for c in ("trt", "bgk") for D in DIAMETERS for t in TAUS]
    # a first guess from the deficit's rough size: about 0.7 / R cells at tau = 1
    def run(task):
        D, t, c = task
        return calibrate(exe, D, t, c, guess=min(0.6, 1.4 / D), relax=relax)
    results = []
    with ThreadPoolExecutor(jobs) as ex:
        for r in ex.map(run, tasks):
            results.append(r)
            print(f"{r['collision']} D = {r['D']:2d} tau = {r['tau']:<5g}: offset {r['offset']:+.4f} cells "
                  f"(K/K_ref {r['ratio']:.4f} after {len(r['runs'])} runs, geometric radius "
                  f"{r['runs'][0]['ratio']:.4f}){'; the drag steps across 1 here' if r['step_across_one'] else ''}",
                  flush=True)
    os.makedirs("out/calibration", exist_ok=True)
    stem = "out/calibration/radius" + ("_relax" if relax else "")
    with open(stem + ".json", "w") as f:
        json.dump({"chi": CHI, "reynolds": 0.01, "tolerance": TOL, "relax_covered": relax, "results": results},
                  f, indent=1)
    target = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "lbm", "src", "psc", "radius_table.hpp")
    with open(target) as f:
        committed = f.read()
    # the variant calibrated here from this run, the other one as committed
    tables = {}
    for variant, names in VARIANTS.items():
        for name, col in zip(names, ("trt", "bgk")):
            tables[name] = table_rows(results, col) if variant == relax else committed_rows(committed, name)
            if tables[name] is None:
                sys.exit(f"calibrate_radius: {target} has no table '{name}'; run with"
                         f"{'' if variant else 'out'} --relax-covered first")
    text = table_text(tables)
    if check:
        with open(target) as f:
            same = f.read() == text
        print("calibrate_radius: the committed table", "matches" if same else "differs from", "this calibration")
    else:
        with open(target, "w") as f:
            f.write(text)
        print(f"calibrate_radius: wrote {os.path.normpath(target)}")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8), sharey=True)
    for ax, col in zip(axes, ("trt", "bgk")):
        for t in TAUS:
            pts = sorted((r["D"], r["offset"]) for r in results if r["collision"] == col and r["tau"] == t)
            ax.plot([2.0 / D for D, _ in pts], [x for _, x in pts], "o-", ms=3, label=f"tau {t:g}")
        ax.set_xlabel("1 / R (cells$^{-1}$)")
        ax.set_title(col.upper() + (" (relax_covered_cells)" if relax else ""), fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("hydrodynamic radius offset (cells)")
    axes[1].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(stem + ".png", dpi=120)


if __name__ == "__main__":
    main()
