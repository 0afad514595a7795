"""Writes doc/performance.md, one page of current figures, from the records of one `make bench` run:

    out/bench/lbm.json              build/bench/lbm_bench: lattice rates against the triad bandwidth
    out/bench/psc.json              build/bench/psc_bench: skipping interior cells, geometry update
    out/bench/speed_vs_error.json   bench/speed_vs_error.py (with out/bench/speed_vs_error.png)
    out/bench/coupled_step.json     bench/coupled_step.py: the paper-scale coupled step
    out/bench/exchange_floor.json   bench/exchange_floor.py (optional)
    out/bench/geometry.json         build/bench/geometry_bench paper (optional)
    out/bench/suffusion_profile_quick_{pwave,stiffness}.json   bench/suffusion_profile.py (optional)

    /usr/bin/python3 bench/performance_report.py [doc/performance.md]    (from the repository root)

Every file and key is required: if one is missing, the script names it and exits with an error
without writing anything, so that the page is never half a run.
"""
import glob
import json
import os
import shutil
import sys

OUT = "out/bench"


class Missing(Exception):
    pass


class Rec:
    """A JSON object whose missing keys raise Missing naming the file and the record."""

    def __init__(self, data, where):
        self.data, self.where = data, where

    def __getitem__(self, key):
        if not isinstance(self.data, dict) or key not in self.data:
            raise Missing(f"{self.where} has no key '{key}'")
        v = self.data[key]
        if v is None:
            raise Missing(f"{self.where}: '{key}' is null")
        if isinstance(v, dict):
            return Rec(v, f"{self.where}['{key}']")
        if isinstance(v, list):
            return [Rec(x, f"{self.where}['{key}'][{i}]") if isinstance(x, dict) else x for i, x in enumerate(v)]
        return v


def load(name):
    path = os.path.join(OUT, name)
    if not os.path.exists(path):
        raise Missing(f"{path} is missing (it is written by `make bench`)")
    with open(path) as f:
        data = json.load(f)
    if isinstance(data, list):
        return [Rec(x, f"{path}[{i}]") for i, x in enumerate(data)]
    return Rec(data, path)


def lattice_section(lbm):
    """The roofline table and the ratios, from lbm_bench's records."""
    if not lbm:
        raise Missing(f"{OUT}/lbm.json holds no records")
    rows = {}
    for r in lbm:
        rows[(r["case"], r["precision"], r["collision"], r["threads"])] = r
    threads = sorted({k[3] for k in rows})
    th = threads[-1]
    cases = ["plain", "packing", "cached", "plain-nostream", "plain-walls", "packing-walls", "plain-les", "packing-les",
             "plain-inplace", "packing-inplace", "plain-walls-inplace", "packing-walls-inplace"]

    def get(case, prec, col, t=th):
        k = (case, prec, col, t)
        if k not in rows:
            raise Missing(f"{OUT}/lbm.json has no record for case {case}, {prec}, {col}, {t} thread(s)")
        return rows[k]

    bw = {t: get("plain", "double", "trt", t)["bandwidth_gb_per_s"] for t in threads}
    plain = get("plain", "double", "trt", threads[0])
    n = round(plain["cells"] ** (1 / 3))
    pk = get("packing", "double", "trt", threads[0])
    L = ["## Lattice update against the bandwidth roofline", "",
         f"`./build/bench/lbm_bench` ({n}³ cells, τ = 0.8, body force on; best of 9 interleaved "
         "repetitions): million cell updates per second (MLUPS), and for TRT the fraction of the "
         "roofline, the triad bandwidth measured in the same run at the same thread count. Host: "
         f"{plain['cpu_model']}; caches {plain['caches']}.", ""]
    head = "| case | precision | B per update |"
    rule = "|---|---|---|"
    for t in threads:
        s = "thread" if t == 1 else "threads"
        head += f" {t} {s}: BGK | TRT | roofline |"
        rule += "---|---|---|"
    L += [head, rule]
    for case in cases:
        for prec in ("double", "float"):
            line = f"| {case} | {prec} | {get(case, prec, 'trt')['bytes_per_cell_update']:.0f} |"
            for t in threads:
                b, r = get(case, prec, "bgk", t), get(case, prec, "trt", t)
                line += f" {b['mlups']:.1f} | {r['mlups']:.1f} | {r['roofline_fraction']:.2f} |"
            L.append(line)
    cells = ["triad GB/s", "", ""] + [c for t in threads for c in ("", "", f"{bw[t]:.1f}")]
    L += ["| " + " | ".join(cells) + " |", ""]
    L += ["*plain*: a periodic box of fluid; *packing*: the same box holding "
          f"{pk['coarse']} coarse and {pk['fines']} fine spheres (bench/packing.hpp; partially "
          "saturated cells, every cell updated); *cached*: plain fluid on 256 × 4 × 4 cells, whose "
          "populations stay in the caches, i.e. the compute ceiling (its roofline fraction is not a "
          "bandwidth figure); *plain-nostream*: plain with normal instead of streaming stores; "
          "*-walls*: wall faces on every axis instead of periodic ones, the YADE engine's default; "
          "*-les*: with the Smagorinsky subgrid model (C = 0.17, every cell at its own rates); "
          "*-inplace*: one population array streamed in place (`in_place`, the AA pattern) instead of two. "
          "The traffic is counted as the D3Q19 minimum, 2 × 19 values per cell update; the triad is "
          "the faster of a normal-store and a streaming-store triad (both in lbm.json).", ""]

    def ratio(num, den, col, t=th):
        return num(col, t)["mlups"] / den(col, t)["mlups"]

    targets = []  # the rows with a target, for doc/performance.md

    def r2(label, f, target=""):
        row = f"| {label} | {f('bgk'):.2f} | {f('trt'):.2f} | {target} |"
        if target:
            targets.append(row)
        return row

    s = "thread" if th == 1 else "threads"
    t1 = threads[0]
    L += [f"Ratios of the rates above ({th} {s} unless stated):", "",
          "| ratio | BGK | TRT | target |", "|---|---|---|---|",
          r2("plain double, fraction of the roofline",
             lambda c: get("plain", "double", c)["roofline_fraction"], "≥ 0.40"),
          r2("float / double, plain", lambda c: ratio(lambda c_, t: get("plain", "float", c_, t),
                                                      lambda c_, t: get("plain", "double", c_, t), c), "≥ 1.6")]
    for prec, target in (("double", "≤ 2"), ("float", "")):
        L.append(r2(f"plain / packing (cost of a packing cell update), {prec}",
                    lambda c, p=prec: get("plain", p, c)["mlups"] / get("packing", p, c)["mlups"], target))
    def variant_rows(label, suffix, bases, t=th, when=""):
        """variant / base for each base case and precision: the rate of case base + suffix over base's."""
        for case in bases:
            for prec in ("double", "float"):
                L.append(r2(f"{label}, {case} {prec}{when}",
                            lambda c, a=case, p=prec: get(a + suffix, p, c, t)["mlups"] / get(a, p, c, t)["mlups"]))

    variant_rows("walls / periodic", "-walls", ("plain", "packing"))
    variant_rows("subgrid model / none", "-les", ("plain", "packing"))
    variant_rows("in place / two arrays", "-inplace", ("plain", "packing", "plain-walls", "packing-walls"))
    variant_rows("in place / two arrays", "-inplace", ("plain", "packing"), t1, f", {t1} thread{'s' if t1 > 1 else ''}")
    L.append(r2("in place: plain double, fraction of the roofline",
                lambda c: get("plain-inplace", "double", c)["roofline_fraction"], "≥ 0.50"))
    L.append(r2("in place: float / double, plain",
                lambda c: get("plain-inplace", "float", c)["mlups"] / get("plain-inplace", "double", c)["mlups"], "≥ 1.8"))
    L.append(r2("in place: plain / packing, double",
                lambda c: get("plain-inplace", "double", c)["mlups"] / get("packing-inplace", "double", c)["mlups"], "≤ 1.5"))
    for prec in ("double", "float"):
        L.append(r2(f"streaming / normal stores (plain / plain-nostream), {prec}",
                    lambda c, p=prec: get("plain", p, c)["mlups"] / get("plain-nostream", p, c)["mlups"]))
    for prec in ("double", "float"):
        L.append(r2(f"plain / cached (share of the compute ceiling), {prec}, {t1} thread{'s' if t1 > 1 else ''}",
                    lambda c, p=prec: get("plain", p, c, t1)["mlups"] / get("cached", p, c, t1)["mlups"]))
    L.append("")
    summary = ["## Lattice update against the bandwidth roofline", "",
               f"`./build/bench/lbm_bench` ({n}³ cells; host: {plain['cpu_model']}): every case, both thread "
               "counts and every ratio are in doc/performance_lattice.md. The ratios with a target "
               f"({th} {s}):", "", "| ratio | BGK | TRT | target |", "|---|---|---|---|"] + targets + [""]
    return L, th, summary


def psc_section(psc):
    s = "thread" if psc["threads"] == 1 else "threads"
    return ["## Partially saturated cells: interior cells and the geometry update", "",
            f"`OMP_NUM_THREADS={psc['threads']} ./build/bench/psc_bench` ({psc['N']}³ cells, the same "
            f"packing, double, TRT, {psc['threads']} {s}; its whole output is doc/psc_cost.md):", "",
            "| plain fluid | packing, every cell updated | packing, interior cells skipped | "
            "interior cells | geometry update | of which the coupled-cell table |",
            "|---|---|---|---|---|---|",
            f"| {psc['plain_mlups']:.1f} MLUPS | {psc['packed_mlups_noskip']:.1f} MLUPS | "
            f"{psc['packed_mlups_skip']:.1f} MLUPS | {100 * psc['interior_fraction']:.0f}% | "
            f"{psc['geometry_update_s']:.3f} s ({psc['geometry_update_per_step_fraction']:.1f} packed steps) | "
            f"{psc['geometry_table_build_s']:.3f} s |", "",
            "Skipping pays where its column is the faster packing column; the lattice and the "
            "engine update every cell unless asked (`skip_interior_cells`, `skip_interior=True`). "
            "Geometry update: `set_particles` after every sphere moved under 0.1 cell, in steps of "
            "the skipping lattice.", ""]


def bytes_section(lbm, psc, cs):
    def per_update(prec):
        for r in lbm:
            if r["precision"] == prec and r["case"] == "plain":
                return r["bytes_per_cell_update"]
        raise Missing(f"{OUT}/lbm.json has no plain {prec} record")

    cells = cs["lattice_cells"]

    def memory(case, key):
        for r in lbm:
            if r["case"] == case and r["precision"] == "float" and key in r.data:
                return r[key]
        raise Missing(f"{OUT}/lbm.json has no {case} float record with {key}")

    return ["## Bytes per cell", "",
            "| quantity | bytes per cell | measured by |", "|---|---|---|",
            f"| population arrays, float: two arrays / in place | {memory('plain', 'population_bytes_per_cell'):.0f} / "
            f"{memory('plain-inplace', 'population_bytes_per_cell'):.0f} | lbm_bench (Lattice.memory_bytes) |",
            f"| the whole lattice with the packing's coupling tables, float: two arrays / in place | "
            f"{memory('packing', 'memory_bytes_per_cell'):.0f} / {memory('packing-inplace', 'memory_bytes_per_cell'):.0f} | "
            "lbm_bench (populations, flags, link masks, coupling tables) |",
            f"| minimum traffic of one update, double / float | {per_update('double'):.0f} / "
            f"{per_update('float'):.0f} | lbm_bench (2 × 19 values) |",
            f"| traffic of one update as the lattice counts it, double | {psc['bytes_per_cell_update']:.0f} | "
            "psc_bench (with the cell's flag byte) |",
            f"| population arrays at the paper scale, float | {cs['bytes_per_cell_populations']:.0f} | "
            "coupled_step.py |",
            f"| peak memory of the paper-scale run | {cs['peak_memory_mb'] * 1e6 / cells:.0f} "
            f"({cs['peak_memory_mb']:.0f} MB for {cells:,} cells) | coupled_step.py (YADE and the "
            "coupling tables included) |", ""]


def speed_section(sve):
    rows = sve["rows"]
    by = {}
    for r in rows:
        by[(r["cells_per_diameter"], r["collision"], r["precision"], r.data.get("coupling", "default"))] = r
    sizes = sorted({k[0] for k in by})
    L = ["## Speed against error", "",
         "`/usr/bin/python3 bench/speed_vs_error.py build`: " + sve["case"] + "; the error of the "
         "drag K against Sangani–Acrivos and the wall time to steady state, by cells per "
         "diameter D, with the default coupling (calibrated radius, covered cells relaxed), the "
         "radius calibrated without relaxing covered cells, and the geometric radius without it "
         "(* marks the settings on the Pareto front: none is both faster and more accurate; times "
         "are the default's; two figures where double and float differ).", "",
         "![error against wall time](performance_speed_vs_error.png)", "",
         "| D | error BGK | error TRT | BGK, no relax | TRT, no relax | BGK, geometric | TRT, geometric | "
         "s BGK double | s TRT double | s BGK float | s TRT float |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]

    def err(D, col, coupling):
        vals = sorted({f"{100 * by[k]['rel_error']:.2f}%" for k in by if k[0] == D and k[1] == col and k[3] == coupling})
        return " / ".join(vals) if vals else "–"

    def wall(D, col, prec):
        r = by.get((D, col, prec, "default"))
        return "–" if r is None else f"{r['wall_s']:.2f}{'*' if r['pareto'] else ''}"

    for D in sizes:
        L.append(f"| {D} | {err(D, 'bgk', 'default')} | {err(D, 'trt', 'default')} | "
                 f"{err(D, 'bgk', 'calibrated, no relax')} | {err(D, 'trt', 'calibrated, no relax')} | "
                 f"{err(D, 'bgk', 'geometric')} | {err(D, 'trt', 'geometric')} | {wall(D, 'bgk', 'double')} | "
                 f"{wall(D, 'trt', 'double')} | {wall(D, 'bgk', 'float')} | {wall(D, 'trt', 'float')} |")
    L.append("")
    rec = sve["recommended"]
    for tol in ("0.05", "0.02"):
        if tol not in rec.data:
            raise Missing(f"{rec.where} has no key '{tol}'")
        r = rec.data[tol]
        if r is None:
            L.append(f"- Error ≤ {100 * float(tol):.0f}%: no setting of the sweep reaches it.")
        else:
            r = Rec(r, f"{rec.where}['{tol}']")
            L.append(f"- Error ≤ {100 * float(tol):.0f}%: **{r['cells_per_diameter']} cells per diameter, "
                     f"{r['collision'].upper()}, {r['precision']}, {r.data.get('coupling', 'default')} coupling** "
                     f"({100 * r['rel_error']:.2f}%, {r['wall_s']:.1f} s).")
    L += ["", "This case lies close to the calibration's (χ = 0.65, `scripts/calibrate_radius.py`); the "
          "other solid fractions and relaxation times are the `stokes_array_*` rows of "
          "doc/validation_cases.csv (summary: doc/validation.md).", ""]
    return L


def coupled_section(cs, floor):
    s = cs["seconds_per_coupled_step"]
    parts = ("lattice", "geometry", "exchange", "dem")
    sec = {k: s[k] for k in parts}
    tot = sum(sec.values())
    shape = cs["shape"]
    th = cs["threads"]
    young = None
    sj = str(cs["sample"]).replace(".yade.gz", ".json")
    if os.path.exists(sj):
        with open(sj) as f:
            young = json.load(f).get("young_pa")
    at = f" at E = {young / 1e6:g} MPa" if young and young != 25e9 else ""
    L = ["## Coupled step at the paper scale", "",
         f"`yade -j{th} -n -x bench/coupled_step.py {cs['lattice_steps']}`: the paper's grains, prepared{at} (a dense "
         f"sample of case 1: {cs['bodies']} bodies, {cs['real_interactions']:,} contacts, consolidated and loaded at "
         "100 kPa; the cost of a DEM step does not depend on the modulus), the "
         f"suffusion stage as scripts/suffusion.py builds it, {shape[0]} × {shape[1]} × {shape[2]} = "
         f"{cs['lattice_cells']:,} cells of {cs['dx_m'] * 1e3:.2f} mm (float, TRT), {cs['substeps']} DEM steps of "
         f"{cs['dem_dt_s']:.3g} s per lattice step, {th} threads. Per lattice step:", "",
         "| part | s | % |", "|---|---|---|"]
    for k in parts:
        L.append(f"| {k} | {sec[k]:.3f} | {100 * sec[k] / tot:.1f} |")
    L += ["", f"Sphere geometry / lattice update: **{cs['geometry_over_lattice']:.2f}**; exchange with YADE: "
          f"**{cs['exchange_percent']:.1f}%** of the coupled step.", "",
          "*lattice*: the sweep and the force reduction; *geometry*: the solid fractions and coupled-cell records "
          "after the spheres moved; *exchange*: reading the spheres' state from YADE and giving it the forces, "
          "through YADE's Python API; *dem*: the rest of the step (YADE's engines).", "",
          "YADE's own timing of the same steps (`O.timingEnabled`), per lattice step:", "",
          "| engine | s | % |", "|---|---|---|"]
    for r in sorted(cs["engines"], key=lambda r: -r["seconds_per_lattice_step"]):
        L.append(f"| {r['engine']} | {r['seconds_per_lattice_step']:.4f} | {r['percent']:.1f} |")
    L.append("")
    if floor is not None:
        f = floor["seconds"]
        L += [f"The floor of the exchange through YADE's Python API (`yade -n -x bench/exchange_floor.py`, "
              f"{floor['bodies']:,} spheres, each call timed alone, best of 5): the pass over the bodies for ids and "
              f"radii {1e3 * f['scan_ids_and_radii']:.1f} ms, the state read {1e3 * f['read_state_chunked']:.1f} ms "
              f"in chunks of {floor['chunk']} ({floor['read_one_call_over_chunked']:.1f} × faster than one call), "
              f"forces {1e3 * f['set_force_chunked']:.1f} ms and torques {1e3 * f['set_torque_chunked']:.1f} ms: "
              f"{1e3 * f['floor']:.1f} ms per lattice step. The engine makes the pass over the bodies only when the "
              "scene's signature changes (body count and the spheres' sum of pi r^2, `utils.getSpheresVolume2D`).", ""]
    return L


def geometry_section(g):
    """The geometry update after small moves against a lattice step (bench/geometry_bench)."""
    if g is None:
        return []
    parts = g["parts_s"]
    L = ["## Sphere geometry after small moves", "",
         f"`OMP_NUM_THREADS={g['threads']} ./build/bench/geometry_bench paper`: {g['N']}³ cells, {g['precision']}, "
         f"{g['n_coarse']} coarse spheres of radius {g['r_coarse']:.3g} cells and {g['n_fine']:,} fines of radius "
         f"{g['r_fine']:.3g}, {g['coupled_cells']:,} coupled cells, every sphere moved by under {g['move_cells']:g} cell "
         f"before each update (best of {g['repetitions']}): the update costs **{g['geometry_per_step']:.2f}** lattice "
         "steps of the same run. Its parts, in steps:", "",
         "| part | steps |", "|---|---|"]
    for k, v in parts.data.items():
        L.append(f"| {k} | {v / g['step_s']:.2f} |")
    L += ["", "Every share's solid velocity and fraction change after a move, so every record is written again "
          "(doc/design/2026-12-17-geometry-update.md).", ""]
    alone = [(k, g[k + "_alone"]) for k in ("fines", "coarse")]
    fines = alone[0][1]
    part = 1.0 - fines["covered_cells"] / fines["coupled_cells"]
    L += ["The same update with one kind of sphere alone in the lattice, in steps of the whole packing's "
          f"lattice step. {100 * part:.0f}% of the fines' coupled cells are covered in part, and their "
          "fractions change after any move: an exact update that left the coarse grains' fully covered "
          "cells untouched would still pay about the fines' row.", "",
          "| spheres | update (steps) | coupled cells | fully covered |", "|---|---|---|---|"]
    for k, a in alone:
        L.append(f"| {k} alone | {a['geometry_per_step']:.2f} | {a['coupled_cells']:,} | {a['covered_cells']:,} |")
    L.append("")
    return L


def physics_note(physics):
    """One line on the suffusion stage's physics of the runs (None for runs that did not record it:
    the stage before Table 1's stress path, gravity and the elastic contacts without local damping)."""
    if not physics or any(p is None for p in physics):
        return ("Runs with the stage's earlier physics (rigid lateral walls, eta about 0.02, local damping 0.2, "
                "no gravity, the grains at their geometric radius, no twisting stiffness, the DEM step from the "
                "bound that treated rotation apart); the commands rerun them with the current one.")
    p = physics[0]
    return (f"Stage physics: eta = q/p {p['eta']:.2f}, local damping {p['local_damping_during_flow']:g}, "
            f"restitution {p['restitution'] if p['restitution'] is not None else 'none (elastic)'}, "
            f"gravity {'on' if p['gravity'] else 'off'}, solid radius {(p.data if isinstance(p, Rec) else p).get('solid_radius', 'geometric')}.")


def profile_section(prof):
    """Per-engine profile of the suffusion stage at the quick scale, both DEM time steps."""
    if not prof:
        return []
    L = ["## The suffusion stage at the quick scale, per engine", "",
         "`yade -j1 -n -x bench/suffusion_profile.py dem_dt=pwave` and `dem_dt=stiffness` (case 1, the saved quick "
         "sample, the stage as scripts/suffusion.py builds it, one thread; YADE's timing and the fluid engine's "
         "parts):", "",
         physics_note([p.data.get("physics") if isinstance(p.data, dict) else None for p in prof]), "",
         "| engine | " + " | ".join(f"% ({p['dem_dt']})" for p in prof) + " |",
         "|---|" + "---|" * len(prof)]
    names = []
    for p in prof:
        for r in p["engines"]:
            if r["engine"] not in names:
                names.append(r["engine"])
    for n in names:
        cells = []
        for p in prof:
            v = [r["percent"] for r in p["engines"] if r["engine"] == n]
            cells.append(f"{v[0]:.1f}" if v else "–")
        L.append(f"| {n} | " + " | ".join(cells) + " |")
    for p in prof:
        parts = p["fluid_engine_parts_per_lattice_step_s"]
        L.append("")
        L.append(f"- {p['dem_dt']}: DEM step {p['dem_dt_s']:.3g} s, {p['substeps']} DEM steps per lattice step, "
                 f"{p['cpu_seconds_per_simulated_ms']:.2f} CPU s per simulated ms (DEM engines "
                 f"{p['dem_engines_seconds_per_simulated_ms']:.2f} s); fluid engine per lattice step: "
                 + ", ".join(f"{k} {1e3 * v:.1f} ms" for k, v in parts.data.items())
                 + f"; the collider ran {p['collider_runs']} times in {p['dem_steps']} DEM steps.")
    if len(prof) == 2:
        a, b = prof
        L.append("")
        L.append(f"Per simulated ms, {a['dem_dt']} / {b['dem_dt']}: the DEM's engines (all but the fluid engine, "
                 f"YADE's timing) **{a['dem_engines_seconds_per_simulated_ms'] / b['dem_engines_seconds_per_simulated_ms']:.2f}**"
                 f", the whole stage's CPU time {a['cpu_seconds_per_simulated_ms'] / b['cpu_seconds_per_simulated_ms']:.2f}.")
    L.append("")
    return L


def dem_step_section():
    """bench/dem_time_step.py's table (out/dem_time_step/table.md), where it was run."""
    path = "out/dem_time_step/table.md"
    if not os.path.exists(path):
        return []
    with open(path) as f:
        table = f.read().rstrip()
    # (a table kept from an earlier run carries its own physics line when its runs' folders are gone)
    physics = [] if table.startswith("Stage physics:") else [dem_step_physics(), ""]
    return ["## DEM time step", "",
            "`/usr/bin/python3 bench/dem_time_step.py` (about an hour: case 1 at the quick scale, seeds 1–3, each "
            "with `dem_dt=pwave` and `dem_dt=stiffness` on the same prepared sample, `yade -j1`; CPU time of the "
            "stage per simulated ms):", ""] + physics + [table, ""]


def dem_step_physics():
    """physics_note of bench/dem_time_step.py's runs, from their summary.json."""
    physics = []
    for name in sorted(glob.glob("out/dem_time_step/*/summary.json")):
        with open(name) as f:
            s = json.load(f)
        physics.append({"eta": s.get("stress_ratio_eta_q_over_p", s["sample"]["stress_ratio_eta_q_over_p"]),
                        "local_damping_during_flow": s["local_damping_during_flow"], "restitution": s.get("restitution"),
                        "gravity": s["gravity"], "solid_radius": s.get("solid_radius", "geometric")}
                       if "local_damping_during_flow" in s else None)
    return physics_note(physics)


def paper_run_section(path="doc/results/case1_paper/summary.json"):
    """The committed paper-scale run's own timing (scripts/paper_runs.sh), where it exists."""
    if not os.path.exists(path):
        return []
    with open(path) as f:
        r = json.load(f)
    t = r["lbm"]["timing"]
    shape = r["lbm"]["shape"]
    log = os.path.join(os.path.dirname(path), "run.log")
    how = ""
    if os.path.exists(log):
        with open(log) as f:
            first = f.readline().strip()
        if first.startswith("#"):
            how = f" Run as `{first.lstrip('# ')}`."
    return ["## The paper-scale run, whole", "",
            f"Case {r['case']} at the paper scale (`bash scripts/paper_runs.sh`, {path}, the engine's own "
            f"timing `lbm.timing`): {r['duration_s'] * 1e3:.1f} ms of suffusion, {t['lattice_steps']:,} lattice "
            f"steps of {t['substeps']} DEM steps on {shape[0]}×{shape[1]}×{shape[2]} cells and "
            f"{r['fines_initial'] + r['sample']['n_coarse']:,} grains, in **{r['wall_s'] / 60:.1f} min** of wall "
            f"time: lattice {t['lattice_pct']:.1f}%, sphere geometry {t['geometry_pct']:.1f}% "
            f"({t['geometry_s'] / t['lattice_s']:.1f} × the lattice update), exchange with YADE "
            f"{t['exchange_pct']:.1f}%, DEM and the rest {t['dem_pct']:.1f}%.{how}", ""]


def optional(name):
    try:
        return load(name)
    except Missing:
        return None


def main():
    out_md = sys.argv[1] if len(sys.argv) > 1 else "doc/performance.md"
    try:
        lbm = load("lbm.json")
        psc = load("psc.json")
        sve = load("speed_vs_error.json")
        cs = load("coupled_step.json")
        png = os.path.join(OUT, "speed_vs_error.png")
        if not os.path.exists(png):
            raise Missing(f"{png} is missing (it is written by bench/speed_vs_error.py)")
        lat, th, lat_summary = lattice_section(lbm)
        L = ["# Performance", "",
             "Generated by `make bench` (bench/performance_report.py, from out/bench/*.json); do not "
             "edit by hand. Every figure is from one run on one machine, with its command. On a "
             "shared machine rates move between runs by more than most changes gain: compare ratios "
             "within a run, and time both commits in one process: `bash bench/side_by_side.sh "
             "COMMIT` (doc/developer.md).", ""]
        L += lat_summary
        lattice_md = ["# Performance: the lattice update", "",
                      "Generated by `make bench` (bench/performance_report.py, from out/bench/lbm.json); do not "
                      "edit by hand. The rest of the measurements: doc/performance.md.", ""] + lat[1:]
        L += psc_section(psc)
        L += speed_section(sve)
        L += geometry_section(optional("geometry.json"))
        L += paper_run_section()
        L += coupled_section(cs, optional("exchange_floor.json"))
        prof = [p for p in (optional("suffusion_profile_quick_pwave.json"),
                            optional("suffusion_profile_quick_stiffness.json")) if p is not None]
        L += profile_section(prof)
        L += dem_step_section()
        L += bytes_section(lbm, psc, cs)
        L += ["What was tried and not kept, with its measured effect, is in doc/design/.", ""]
    except Missing as e:
        sys.exit(f"performance_report: {e}; {out_md} not written")
    os.makedirs(os.path.dirname(out_md) or ".", exist_ok=True)
    shutil.copy(png, os.path.join(os.path.dirname(out_md) or ".", "performance_speed_vs_error.png"))
    lattice_out = os.path.join(os.path.dirname(out_md) or ".", "performance_lattice.md")
    for path, lines in ((out_md, L), (lattice_out, lattice_md)):
        tmp = path + ".tmp"
        with open(tmp, "w") as f:
            f.write("\n".join(lines))
        os.replace(tmp, path)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
