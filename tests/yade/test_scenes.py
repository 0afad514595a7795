"""The scene components of yadelbm.scenes inside YADE: Table 1's lookup refuses bad input (and
imports without YADE), the suffusion script refuses bad parameters (booleans, NaN, inf, out of
range, an output path that is a file, a run folder holding results) before it prepares anything, the permeable walls let a fine through and stop a coarse grain (an
ordinary wall stops the fine), the erosion tracker erases and records a fine beyond the outlet
(and its state survives a checkpoint), a small binary sample is prepared to its vertical stress
and reused, and the engines refuse bad input.
Run headless: yade -n -x tests/yade/test_scenes.py (exit code 0 when all pass).
"""
import math
import os
import shutil
import sys
import tempfile

import numpy as np

from yade import (O, utils, ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Box_Aabb, InteractionLoop,
                  Ig2_Sphere_Sphere_ScGeom, Ig2_Box_Sphere_ScGeom, Ip2_FrictMat_FrictMat_MindlinPhys,
                  Law2_ScGeom_MindlinPhys_Mindlin, NewtonIntegrator, FrictMat)
import yadelbm
import yadelbm.checkpoint
import yadelbm.scenes as scenes
from yadelbm.scenes import cases, dem, erosion, sample, walls

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))  # yade_checks, next to this script
from yade_checks import run_all  # noqa: E402

failures = []
L = 0.01  # box edge (m)


def check(name, ok, detail):
    print(f"  {name:62s} {detail}  {'PASS' if ok else 'FAIL'}", flush=True)
    if not ok:
        failures.append(name)


def refused(name, call, words):
    """call() must raise ConfigError whose message holds every string of words."""
    try:
        call()
    except yadelbm.ConfigError as e:
        msg = str(e)
        check(name, all(w in msg for w in words), f"refused: {msg}")
        return
    check(name, False, "accepted")


def box_scene():
    """Six walls of zero thickness around [0, L]^3 and the DEM engines (no gravity, no damping)."""
    O.reset()
    mat = O.materials.append(FrictMat(young=5e7, poisson=0.3, density=2600, frictionAngle=0.5))
    wall_ids = O.bodies.append(utils.aabbWalls([(0, 0, 0), (L, L, L)], thickness=0, material=mat))
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Box_Aabb()]),
                 InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Box_Sphere_ScGeom()],
                                 [Ip2_FrictMat_FrictMat_MindlinPhys()], [Law2_ScGeom_MindlinPhys_Mindlin()]),
                 NewtonIntegrator(damping=0.0)]
    return mat, wall_ids


def sphere(mat, pos, r, vel=(0, 0, 0)):
    i = O.bodies.append(utils.sphere(pos, r, material=mat))
    O.bodies[i].state.vel = vel
    return i


def cases_lookup():
    c = cases.case(4)
    check("case 4 is Table 1's", (c.sigma_v, c.gradient, c.direction) == (0.5e6, 1.0, "z"),
          f"sigma_v {c.sigma_v:g} Pa, I {c.gradient}, direction {c.direction}")
    refused("case 0 refused", lambda: cases.case(0), ["case = 0", "1-6"])
    refused("case 7 refused", lambda: cases.case(7), ["case = 7", "1-6"])
    refused("case '1' (a string) refused", lambda: cases.case("1"), ["case = '1'"])
    refused("case True refused", lambda: cases.case(True), ["case = True"])
    refused("scale 'Quick' refused", lambda: cases.scale("Quick"), ["scale = 'Quick'", "'quick'", "'tiny'", "'paper'"])
    refused("gradient 30 refused", lambda: cases.resolve(1, "tiny", gradient=30), ["gradient = 30", "[0, 20]"])
    refused("viscosity_factor -1 refused", lambda: cases.resolve(1, "tiny", viscosity_factor=-1),
            ["viscosity_factor = -1", "[0, 100]"])
    refused("tau_excess 2 refused", lambda: cases.resolve(1, "tiny", tau_excess=2), ["tau_excess = 2", "[0, 1]"])
    for name, value, words in (("gradient", True, ["gradient = True", "[0, 20]"]),
                               ("gradient", math.inf, ["gradient = inf"]),
                               ("gradient", math.nan, ["gradient = nan"]),
                               ("viscosity_factor", False, ["viscosity_factor = False"]),
                               ("tau_excess", math.inf, ["tau_excess = inf"]),
                               ("duration", True, ["duration = True", "[0, 10]"]),
                               ("duration", math.inf, ["duration = inf"]),
                               ("duration", math.nan, ["duration = nan"]),
                               ("duration", -0.01, ["duration = -0.01", "seconds"]),
                               ("duration", "0.1", ["duration = '0.1'"])):
        refused(f"resolve: {name} = {value!r} refused", lambda: cases.resolve(1, "tiny", **{name: value}), words)
    c, s = cases.resolve(3, "quick", gradient=2.5, viscosity_factor=4, tau_excess=0.02, duration=0.5)
    check("overrides applied", (c.gradient, s.viscosity_factor, s.tau_excess, s.duration) == (2.5, 4.0, 0.02, 0.5),
          f"I {c.gradient}, viscosity factor {s.viscosity_factor}, tau_excess {s.tau_excess}, duration {s.duration}")
    c, s = cases.resolve(5, "quick", gradient=2.5)
    check("no-flow case keeps no gradient", c.gradient is None and not c.flow and s == cases.SCALES["quick"],
          f"I {c.gradient}")
    refused("timesteps 'fast' refused", lambda: erosion.lattice_substeps("fast", 6e-4, 3, 1e-5, 0.05, 1e-6),
            ["timesteps = 'fast'", "'stable'", "'paper'"])
    dx = 6e-4 / 3
    n = erosion.lattice_substeps("stable", 6e-4, 3, 1.01e-5, 0.05, 1.082e-6)
    check("stable lattice step: round(tau_excess dx^2 / (3 nu) / dt_dem)",
          n == round(0.05 * dx * dx / (3 * 1.01e-5) / 1.082e-6) and erosion.lattice_substeps("paper", 1, 1, 1, 1, 1) == 10,
          f"{n} DEM steps per lattice step (paper: 10)")
    k1 = dem.rolling_stiffness(5e7, 0.3, 6e-4)
    k8 = dem.rolling_stiffness(8 * 5e7, 0.3, 6e-4)
    check("rolling stiffness ks r^2 grows as E^(2/3) (Hertz-Mindlin)", abs(k8 / k1 - 4) < 1e-12,
          f"ratio for 8 x E: {k8 / k1:.15f}, reference 4")
    p0 = sample.path("s", "tiny", 1e5, 1)
    p1 = sample.path("s", "tiny", 1e5, 1, size_ratio=5, fines_mass=0.2)
    p2 = sample.path("s", "tiny", 5e5, 2, eta=1.1, gravity=False)
    check("sample file names", p0 == os.path.join("s", "sample4_tiny_sv100kPa_rigid_seed1.yade.gz")
          and p1 == os.path.join("s", "sample4_tiny_sv100kPa_rigid_seed1_r5_fc20.yade.gz")
          and p2 == os.path.join("s", "sample4_tiny_sv500kPa_eta1.10_nog_seed2.yade.gz"), f"{p0}, {p1}, {p2}")


def stops(call):
    """(exit status, stderr) of call(), which must end in cli.fail (SystemExit); (None, '') if it returns."""
    import contextlib
    import io
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            call()
    except SystemExit as e:
        return e.code, err.getvalue()
    return None, err.getvalue()


def cli_checks():
    """cli.check and cli.number refuse booleans, NaN and inf where a number is expected."""
    from yadelbm.scenes import cli
    for value in (True, math.inf, -math.inf, math.nan, "3", 1.5, -1, 11):
        code, msg = stops(lambda: cli.number("prog", "seed", value, 0, 10, "a seed", integer=True))
        check(f"cli.number: seed = {value!r} refused", code == 2 and f"prog: seed = {value!r} is not allowed" in msg
              and "[0, 10]" in msg, f"exit {code}: {msg.strip()}")
    code, msg = stops(lambda: cli.check("prog", "d", math.inf, lambda v: v >= 0, "a number >= 0"))
    check("cli.check: inf refused although inf >= 0", code == 2 and "d = inf" in msg, f"exit {code}: {msg.strip()}")
    code, msg = stops(lambda: cli.check("prog", "d", True, lambda v: v >= 0, "a number >= 0"))
    check("cli.check: True refused although True >= 0", code == 2 and "d = True" in msg, f"exit {code}: {msg.strip()}")
    ok = cli.number("prog", "seed", 7, 0, 10, "a seed", integer=True) == 7 and \
        cli.check("prog", "o", True, lambda v: v in (0, 1), "0 or 1", allow_bool=True) is True
    check("cli: good values pass", ok, "seed 7, o True with allow_bool")


def result_folders():
    """outputs.results_folder refuses a run folder holding results (overwrite empties it) and a
    path that is a file."""
    from yadelbm.scenes import outputs
    work = tempfile.mkdtemp(prefix="yadelbm_out_")
    try:
        out = os.path.join(work, "out")
        folder, removed = outputs.results_folder(out, "case1_tiny")
        check("results folder: created", os.path.isdir(folder) and removed == [], folder)
        folder2, removed = outputs.results_folder(out, "case1_tiny")
        check("results folder: an empty one is taken", folder2 == folder and removed == [], folder2)
        for name in ("summary.json", "eroded.csv"):
            with open(os.path.join(folder, name), "w") as f:
                f.write("old\n")
        os.makedirs(os.path.join(folder, "particles_before"))
        refused("results folder holding results refused", lambda: outputs.results_folder(out, "case1_tiny"),
                [folder, "summary.json", "eroded.csv", "overwrite=1"])
        check("... and left as it was", sorted(os.listdir(folder)) == ["eroded.csv", "particles_before", "summary.json"],
              f"{sorted(os.listdir(folder))}")
        _, removed = outputs.results_folder(out, "case1_tiny", overwrite=True)
        check("overwrite: emptied, the entries returned", os.listdir(folder) == [] and len(removed) == 3, f"{removed}")
        a_file = os.path.join(work, "a_file")
        with open(a_file, "w") as f:
            f.write("x\n")
        refused("out is a file refused", lambda: outputs.results_folder(a_file, "case1_tiny"),
                ["out = ", "a_file", "is a file"])
        refused("run_folder: out is a file refused", lambda: outputs.run_folder(a_file, "samples"), ["a_file", "is a file"])
        refused("run_folder: under a file refused", lambda: outputs.run_folder(os.path.join(a_file, "sub"), "samples"),
                ["a_file", "cannot create"])
    finally:
        shutil.rmtree(work, ignore_errors=True)


def script_parameters():
    """scripts/suffusion.py stops with "suffusion: NAME = VALUE is not allowed: ..." (exit 2) on a bad
    parameter, before it prepares or writes anything; run in this process (runpy)."""
    import runpy
    script = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0])))),
                          "scripts", "suffusion.py")
    work = tempfile.mkdtemp(prefix="yadelbm_script_")
    try:
        out = os.path.join(work, "out")
        a_file = os.path.join(work, "a_file")
        with open(a_file, "w") as f:
            f.write("x\n")
        held = os.path.join(out, "case1_tiny")
        os.makedirs(held)
        with open(os.path.join(held, "summary.json"), "w") as f:
            f.write("{}\n")
        fresh = os.path.join(work, "fresh")

        def run(args):
            argv = sys.argv
            sys.argv = [script] + args
            try:
                return stops(lambda: runpy.run_path(script, run_name="suffusion_check"))
            finally:
                sys.argv = argv

        base = ["scale='tiny'", f"out='{fresh}'"]
        for args, words in ((["duration=True"], ["duration = True", "[0, 10]"]),
                            (["duration=1e999"], ["duration = inf"]),
                            (["duration=-1"], ["duration = -1"]),
                            (["duration='nan'"], ["duration = 'nan'"]),
                            (["gradient=True"], ["gradient = True"]),
                            (["gradient=1e999"], ["gradient = inf"]),
                            (["viscosity_factor=-1e999"], ["viscosity_factor = -inf"]),
                            (["seed=True"], ["seed = True", "integer"]),
                            (["seed=2.5"], ["seed = 2.5"]),
                            (["seed=-1"], ["seed = -1"]),
                            (["case=True"], ["case = True"]),
                            (["overwrite=2"], ["overwrite = 2", "0", "1"]),
                            (["timesteps=True"], ["timesteps = True"]),
                            (["seepage=2"], ["seepage = 2", "0 (the fluid at rest"]),
                            (["seepage=0", "case=5"], ["seepage = 0", "case 5", "1-4"])):
            code, msg = run(base + args)
            # (YADE warns on stderr that yade.params.table is set again: only the last line is the script's)
            msg = msg.strip().splitlines()[-1] if msg.strip() else ""
            check(f"suffusion.py {args[0]} refused", code == 2 and msg.startswith("suffusion: ")
                  and all(w in msg for w in words) and not os.path.exists(fresh), f"exit {code}: {msg.strip()}")
        code, msg = run(["scale='tiny'", f"out='{a_file}'"])
        check("suffusion.py out = a file: a clear error", code == 2 and "is a file" in msg and "a_file" in msg
              and "Traceback" not in msg, f"exit {code}: {msg.strip()}")
        code, msg = run(["scale='tiny'", f"out='{out}'"])
        check("suffusion.py: a run folder holding results refused", code == 2 and held in msg and "summary.json" in msg
              and "overwrite=1" in msg and os.listdir(held) == ["summary.json"], f"exit {code}: {msg.strip()}")
    finally:
        shutil.rmtree(work, ignore_errors=True)


def outside_yade():
    """cases (and the package's modules) import in a plain Python without YADE; the engines say
    they need YADE."""
    import subprocess
    code = ("import sys\n"
            "class NoYade:\n"  # no YADE in this interpreter
            "    def find_spec(self, name, path=None, target=None):\n"
            "        if name.split('.')[0] == 'yade':\n"
            "            raise ImportError('no YADE here')\n"
            "sys.meta_path.insert(0, NoYade())\n"
            "import yadelbm.scenes as s\n"
            "from yadelbm.scenes import cases, dem, sample, walls, erosion, outputs, tracker, loading\n"
            "print(cases.case(2).sigma_v, cases.scale('paper').n_coarse)\n"
            "try:\n    s.ErosionTracker\nexcept ImportError as e:\n    print('ImportError:', e)\n")
    env = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(yadelbm.__file__))))
    py = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable
    r = subprocess.run([py, "-c", code], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                       timeout=120)
    out = r.stdout.strip().splitlines()
    check("yadelbm.scenes imports without YADE", r.returncode == 0 and out[:1] == ["500000.0 62"],
          f"rc {r.returncode}, {out[:1]}")
    check("... and ErosionTracker says it needs YADE", len(out) > 1 and "yade -n -x" in out[-1], out[-1] if out else "")


def permeable_walls():
    mat, wall_ids = box_scene()
    r_f, r_c = 3e-4, 2e-3
    fine = sphere(mat, (2e-3, 2e-3, 2e-3), r_f, vel=(-1.0, 0, 0))        # towards the permeable x = 0 wall
    coarse = sphere(mat, (4e-3, 6.5e-3, 6.5e-3), r_c, vel=(-0.5, 0, 0))  # towards the same wall
    fine_z = sphere(mat, (6e-3, 2e-3, 2e-3), r_f, vel=(0, 0, -1.0))      # towards the ordinary z = 0 wall
    pressed = sphere(mat, (L - 0.9 * r_f, 8e-3, 2e-3), r_f)              # overlapping the x = L wall
    O.dt = 0.5 * utils.PWaveTimeStep()
    O.run(1, True)
    wall_xhi = [i for i in wall_ids if O.bodies[i].shape.extents[0] == 0 and O.bodies[i].state.pos[0] > L / 2][0]
    had = O.interactions.has(wall_xhi, pressed) and O.interactions[wall_xhi, pressed].isReal
    fines, coarse_ids = walls.split(0.3 * 2 * r_c)
    check("split by radius", fines == [fine, fine_z, pressed] and coarse_ids == [coarse], f"fines {fines}, coarse {coarse_ids}")
    walls.set_masks(fines, coarse_ids)
    permeable = walls.make_permeable(wall_ids, "x", fines)
    check("the two x walls become permeable", len(permeable) == 2
          and all(O.bodies[i].mask == walls.MASK_PERMEABLE for i in permeable), f"walls {permeable}")
    def real():
        return O.interactions.has(wall_xhi, pressed) and O.interactions[wall_xhi, pressed].isReal

    check("a fine's contact with a wall made permeable is erased", had and not real(),
          f"real before: {had}, after: {real()}")
    # Known limitation (doc/suffusion.md, "Known limits"): YADE keeps the erased contact as a
    # potential interaction (the bounds still overlap) and InteractionLoop, which does not look at
    # the masks, makes it real again at the next step. Checked here so that a fix shows up.
    O.run(1, True)
    check("known: a fine touching the wall at the switch is touched again", real(),
          f"contact real one step later: {real()}")
    x_min_coarse, z_min_fine = 1.0, 1.0
    for _ in range(250):
        O.run(20, True)
        x_min_coarse = min(x_min_coarse, O.bodies[coarse].state.pos[0])
        z_min_fine = min(z_min_fine, O.bodies[fine_z].state.pos[2])
    xf = O.bodies[fine].state.pos[0]
    check("a fine passes the permeable wall", xf < -r_f, f"fine centre at x = {xf * 1e3:.2f} mm (wall at 0)")
    vc = O.bodies[coarse].state.vel[0]
    check("a coarse grain is stopped by it (bounces back)", x_min_coarse > 0.9 * r_c and vc > 0,
          f"closest centre {x_min_coarse * 1e3:.3f} mm (radius {r_c * 1e3} mm), vx now {vc:.3f} m/s")
    vz = O.bodies[fine_z].state.vel[2]
    check("a fine is stopped by an ordinary wall", z_min_fine > 0.9 * r_f and vz > 0,
          f"closest centre {z_min_fine * 1e3:.3f} mm, vz now {vz:.3f} m/s")
    refused("axis 'w' refused", lambda: walls.make_permeable(wall_ids, "w", fines), ["axis = 'w'"])
    # release_held lets the fines touching the wall go (the known limitation's fix, sample.prepare's
    # permeable_axis): the pressed fine is free and leaves, a coarse grain pressed there is still held
    mat, wall_ids = box_scene()
    pressed = sphere(mat, (L - 0.9 * r_f, 8e-3, 2e-3), r_f)
    big = sphere(mat, (L - 0.99 * r_c, 5e-3, 5e-3), r_c)
    O.dt = 0.5 * utils.PWaveTimeStep()
    O.run(1, True)
    fines, coarse_ids = walls.split(0.3 * 2 * r_c)
    walls.set_masks(fines, coarse_ids)
    permeable = walls.make_permeable(wall_ids, "x", fines, release_held=True)
    O.run(20, True)
    wall_xhi = [i for i in permeable if O.bodies[i].state.pos[0] > L / 2][0]
    coarse_held = O.interactions.has(wall_xhi, big) and O.interactions[wall_xhi, big].isReal
    check("release_held: no fine held by the permeable walls, the coarse grain still is",
          walls.held_fines(permeable, fines) == 0 and coarse_held,
          f"{walls.held_fines(permeable, fines)} fines held, coarse contact real: {coarse_held}")


class Recorder:
    def __init__(self):
        self.calls = []

    def eroded(self, i, face):
        self.calls.append((i, face))


def tracker():
    mat, wall_ids = box_scene()
    out_x = sphere(mat, (L + 1e-3, 5e-3, 5e-3), 3e-4)   # beyond the outlet
    inside = sphere(mat, (5e-3, 5e-3, 5e-3), 3e-4)
    out_z = sphere(mat, (2e-3, 2e-3, -1e-3), 3e-4)      # back through the bottom
    coarse = sphere(mat, (5e-3, L + 3e-3, 5e-3), 2e-3)  # a coarse grain beyond +y
    O.dt = 1e-6
    rec = Recorder()
    tr = scenes.ErosionTracker(fines=[out_x, inside, out_z], coarse=[coarse], lo=(0, 0, 0), hi=(L, L, L),
                               iterPeriod=10, recorder=rec, label="tracker")
    check("the command goes through the engine registry", "yadelbm._runner" in tr.command and "__main__" not in tr.command,
          tr.command)
    O.engines = O.engines + [tr]
    O.run(20, True)
    erased = [O.bodies[i] is None for i in (out_x, inside, out_z, coarse)]
    check("fines beyond the faces erased, the others kept", erased == [True, False, True, False], f"erased {erased}")
    got = [(i, face) for i, t, m, face in tr.records]
    check("records (id, face)", got == [(out_x, "+x"), (out_z, "-z")], f"{got}")
    m = 4 / 3 * math.pi * 3e-4 ** 3 * 2600
    check("records hold time and mass", all(0 < t <= O.time and abs(mm - m) < 1e-9 * m for _, t, mm, _ in tr.records),
          f"times {[f'{r[1]:.1e}' for r in tr.records]} s, mass {tr.records[0][2]:.4e} kg (reference {m:.4e})")
    check("the recorder is told before the erasure", rec.calls == got, f"{rec.calls}")
    check("a coarse grain outside is counted, not erased", tr.coarse_outside == 1 and tr.fines == [inside],
          f"coarse outside {tr.coarse_outside}, fines tracked {tr.fines}")
    check("faces and eroded mass", tr.faces() == {"+x": 1, "-z": 1} and abs(tr.eroded_mass() - 2 * m) < 1e-9 * m,
          f"{tr.faces()}, {tr.eroded_mass():.4e} kg")

    # The state goes with a checkpoint and the restored tracker goes on.
    folder = tempfile.mkdtemp(prefix="yadelbm_scenes_")
    try:
        records, fines = list(tr.records), list(tr.fines)
        path = yadelbm.checkpoint.save(folder, engines=[tr])
        tr2 = scenes.ErosionTracker(fines=[inside], coarse=[coarse], lo=(0, 0, 0), hi=(L, L, L), iterPeriod=10,
                                    label="tracker")
        yadelbm.checkpoint.restore(path, engines=[tr2])
        same = tr2.records == records and tr2.fines == fines and tr2.coarse_passed == {coarse}
        check("tracker state restored from a checkpoint", same, f"{len(tr2.records)} records, fines {tr2.fines}")
        check("restored tracker in O.engines", any(e is tr2 or getattr(e, "_key", None) == tr2._key for e in O.engines),
              f"labels {[e.label for e in O.engines if e.label]}")
        O.bodies[inside].state.pos = (5e-3, 5e-3, L + 1e-3)
        O.run(20, True)
        check("the restored tracker records the next fine", [r[3] for r in tr2.records] == ["+x", "-z", "+z"]
              and O.bodies[inside] is None, f"faces {[r[3] for r in tr2.records]}")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    taken = tr2.take()
    check("take() returns the records and starts anew", len(taken) == 3 and tr2.records == [], f"{len(taken)} taken")

    mat, wall_ids = box_scene()
    f = sphere(mat, (5e-3, 5e-3, 5e-3), 3e-4)
    refused("tracker: iterPeriod 0 refused", lambda: scenes.ErosionTracker(fines=[f], lo=(0, 0, 0), hi=(L, L, L),
                                                                          iterPeriod=0), ["iterPeriod = 0"])
    refused("tracker: hi <= lo refused", lambda: scenes.ErosionTracker(fines=[f], lo=(0, 0, 0), hi=(L, 0, L)),
            ["lo, hi", "hi > lo"])
    refused("tracker: a wall's id refused", lambda: scenes.ErosionTracker(fines=[wall_ids[0]], lo=(0, 0, 0), hi=(L, L, L)),
            ["fines", "spheres"])
    refused("tracker: ids 'abc' refused", lambda: scenes.ErosionTracker(fines="abc", lo=(0, 0, 0), hi=(L, L, L)),
            ["fines = 'abc'"])


def prepared_sample():
    """One coarse grain and ~430 fines, consolidated at 100 kPa then loaded to 150 kPa; reused."""
    folder = tempfile.mkdtemp(prefix="yadelbm_sample_")
    try:
        f = sample.path(folder, "unit", 1.5e5, 3)
        info = sample.prepare(f, n_coarse=1, d_coarse=6e-3, young=5e7, sigma_v=1.5e5, seed=3, info={"scale": "unit"})
        sv = info["stresses_pa_x_vertical_z"][1]
        check("prepared: sigma_v within 2% of 150 kPa", abs(sv - 1.5e5) <= 0.02 * 1.5e5 and info["equilibrium_reached"],
              f"{sv / 1e3:.2f} kPa, equilibrium {info['equilibrium_reached']}")
        check("prepared: fines content 0.30 +- 0.01", abs(info["fines_mass_fraction"] - 0.30) <= 0.01,
              f"{info['fines_mass_fraction']:.4f} ({info['n_coarse']} coarse, {info['n_fine']} fines)")
        check("prepared: info starts with the caller's entries", list(info)[:2] == ["scale", "sigma_v_target_pa"],
              f"{list(info)[:3]}")
        # Table 1's stress path: eta = q/p by servo-controlled lateral walls, then held rigid, with
        # the submerged weight and the contacts' restitution.
        fe = sample.path(folder, "unit", 1.5e5, 3, eta=0.7)
        ie = sample.prepare(fe, n_coarse=1, d_coarse=6e-3, young=5e7, sigma_v=1.5e5, seed=3, eta=0.7,
                            gravity=cases.submerged_gravity(), restitution=0.3, info={"scale": "unit"})
        eta = ie["stress_ratio_eta_q_over_p"]
        sve = ie["stresses_pa_x_vertical_z"][1]
        check("prepared to eta = 0.7: eta within 0.05, sigma_v within 2%",
              abs(eta - 0.7) <= 0.05 and abs(sve - 1.5e5) <= 0.02 * 1.5e5 and ie["equilibrium_reached"]
              and ie["eta_goal"] == 0.7,
              f"eta {eta:.3f} (goal 0.7, tolerance 0.05), sigma_v {sve / 1e3:.2f} kPa, equilibrium "
              f"{ie['equilibrium_reached']}, {ie['equilibrium']}")
        gravity_y = tuple(dem.find("NewtonIntegrator").gravity)
        check("prepared with the submerged weight along -y", abs(gravity_y[1] + cases.submerged_gravity()) < 1e-12
              and gravity_y[0] == gravity_y[2] == 0, f"gravity {gravity_y}")
        # the contacts' damping ratio: as YADE gives a new contact of that restitution
        grain_contacts = [i for i in O.interactions if i.isReal and O.bodies[i.id1].material.label == "grains"
                          and O.bodies[i.id2].material.label == "grains"]
        wall_contacts = [i for i in O.interactions if i.isReal and i not in grain_contacts]
        bn, bs = dem.damping_ratios(0.3)
        check("restitution 0.3: grain contacts damped as YADE's new contacts, wall contacts not",
              grain_contacts and all(abs(i.phys.betan - bn) < 1e-12 for i in grain_contacts)
              and all(i.phys.betan == 0 for i in wall_contacts) and 0.3 < bn < 0.6,
              f"betan {bn:.4f} (YADE, measured in a second scene), {len(grain_contacts)} grain and "
              f"{len(wall_contacts)} wall contacts")
        n_changed = dem.set_restitution(0.5)
        bn5 = dem.damping_ratios(0.5)[0]
        check("set_restitution(0.5) changes every grain contact, the scene left as it was",
              n_changed == len(grain_contacts) and all(abs(i.phys.betan - bn5) < 1e-12 for i in grain_contacts)
              and sum(1 for b in O.bodies if b is not None) == ie["n_coarse"] + ie["n_fine"] + 6,
              f"{n_changed} contacts, betan {bn5:.4f}")
        # the x walls permeable to the fines from the loading on: eta reached on them, no fine held,
        # the fines that crossed them erased and counted, the file named for it
        fp = sample.path(folder, "unit", 1.5e5, 3, eta=0.7, permeable="x")
        ip = sample.prepare(fp, n_coarse=1, d_coarse=6e-3, young=5e7, sigma_v=1.5e5, seed=3, eta=0.7,
                            gravity=cases.submerged_gravity(), permeable_axis="x", info={"scale": "unit"})
        xw = [i for i in dem.wall_ids(dem.find("TriaxialStressController"))[:2]]
        fines_now = [b.id for b in O.bodies if b is not None and b.mask == walls.MASK_FINE]
        lo, hi = dem.box_bounds()
        inside = all(lo[0] <= O.bodies[i].state.pos[0] <= hi[0] for i in fines_now)
        check("prepared with permeable x walls: eta within 0.05, no fine held, the escaped ones erased",
              abs(ip["stress_ratio_eta_q_over_p"] - 0.7) <= 0.05 and walls.held_fines(xw, fines_now) == 0
              and inside and ip["permeable_axis"] == "x" and fp.endswith("_permx_seed3.yade.gz")
              and ip["n_fine"] == len(fines_now),
              f"eta {ip['stress_ratio_eta_q_over_p']:.3f}, {walls.held_fines(xw, fines_now)} fines held, "
              f"{ip['fines_out_at_permeable_walls']} fines out and erased, {ip['n_fine']} left, all inside: {inside}")
        # made permeable after the loading, the held fines let go and the loading run again: eta
        # reached on the coarse grains, none held, the count that of the fines erased
        fr = sample.path(folder, "unit", 1.5e5, 3, eta=0.7, permeable="x", reloaded=True)
        ir = sample.prepare(fr, n_coarse=1, d_coarse=6e-3, young=5e7, sigma_v=1.5e5, seed=3, eta=0.7,
                            gravity=cases.submerged_gravity(), permeable_axis="x", permeable_reload=True,
                            info={"scale": "unit"})
        xw = [i for i in dem.wall_ids(dem.find("TriaxialStressController"))[:2]]
        fines_now = [b.id for b in O.bodies if b is not None and b.mask == walls.MASK_FINE]
        first = ir["first_loading"]
        check("reloaded on permeable x walls: eta within 0.05 of both loadings, no fine held, the erased counted",
              abs(ir["stress_ratio_eta_q_over_p"] - 0.7) <= 0.05 and abs(first["stress_ratio_eta_q_over_p"] - 0.7) <= 0.05
              and walls.held_fines(xw, fines_now) == 0 and ir["permeable_reload"] and fr.endswith("_reloadx_seed3.yade.gz")
              and ir["n_fine"] == len(fines_now) and ir["n_fine"] + ir["fines_out_at_permeable_walls"] == ir["fines_before_permeable"],
              f"eta {first['stress_ratio_eta_q_over_p']:.3f} -> {first['after_release']['stress_ratio_eta_q_over_p']:.3f} "
              f"(held fines let go) -> {ir['stress_ratio_eta_q_over_p']:.3f}; {ir['fines_out_at_permeable_walls']} fines "
              f"erased, {ir['n_fine']} of {ir['fines_before_permeable']} left")
        # where no round reaches the goal, the round nearest it is the state kept
        import re
        triax_e, _ = sample.load(fe)
        lines = []
        eq_b = sample.load_anisotropic(triax_e, 1.5e5, 0.7, eta_tolerance=1e-9, attempts=3, log=lines.append)
        rounds = [float(m.group(1)) for m in (re.search(r"round \d+: lateral goals.*eta = q/p = ([0-9.]+)", ln)
                                               for ln in lines) if m]
        nearest = min(rounds, key=lambda e: abs(e - 0.7)) if rounds else None
        now = dem.stress_state(eq_b.triax)["eta"]
        check("load_anisotropic: the round nearest the goal kept where none reaches it",
              len(rounds) == 3 and abs(eq_b.eta - nearest) < 6e-4 and abs(now - nearest) < 0.01,
              f"rounds' eta {rounds}, kept {eq_b.eta:.4f}, the scene's eta now {now:.4f}")
        refused("load_anisotropic: eta 1.5 refused", lambda: sample.load_anisotropic(None, 1e5, 1.5), ["eta = 1.5"])
        refused("prepare_case: stress path 'k0' refused",
                lambda: sample.prepare_case(folder, "unit", cases.scale("tiny"), cases.case(1), stress_path="k0"),
                ["stress_path = 'k0'", "'eta'", "'rigid'"])
        it = O.iter
        again = sample.prepare(f, n_coarse=1, d_coarse=6e-3, young=5e7, sigma_v=1.5e5, seed=3)
        check("a saved sample is reused", again == info and O.iter == it, f"same state, O.iter {O.iter}")
        triax, newton = sample.load(f)
        O.run(1, True)  # the controller measures the wall stresses when it runs
        s = dem.stresses(triax)[1]
        check("loaded sample at its stress (one step later)", abs(s - sv) <= 0.02 * sv, f"{s / 1e3:.2f} kPa")
        refused("CyclicLoad: amplitude >= mean refused",
                lambda: scenes.CyclicLoad(triax=triax, mean=1e5, amplitude=1e5, period=1e-3), ["amplitude = 100000"])
        refused("CyclicLoad: period 0 refused",
                lambda: scenes.CyclicLoad(triax=triax, mean=1e5, amplitude=1e4, period=0), ["period = 0"])
        refused("load of a missing sample refused", lambda: sample.load(os.path.join(folder, "none.yade.gz")),
                ["file = ", "none.yade.gz"])
        # What O.save leaves on a full disk: a 0-byte file (here with a whole state file next to it).
        f0 = sample.path(folder, "zero", 1.5e5, 3)
        open(f0, "wb").close()
        shutil.copy(f.replace(".yade.gz", ".json"), f0.replace(".yade.gz", ".json"))
        refused("a 0-byte saved sample is not reused", lambda: sample.prepare(
            f0, n_coarse=1, d_coarse=6e-3, young=5e7, sigma_v=1.5e5, seed=3), [f0, "0 bytes", "remove it"])
        refused("a 0-byte sample is not loaded", lambda: sample.load(f0), [f0, "0 bytes"])
        refused("insert_cloud: fines_mass 1.2 refused",
                lambda: sample.insert_cloud(n_coarse=1, d_coarse=6e-3, young=5e7, fines_mass=1.2), ["fines_mass = 1.2"])
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def sphere_row(n, fixed, friction_angle=1.5, engines=None, dt=1e-9):
    """A fresh scene of n spheres of radius 1 mm in a row along x, each pressed 2 um into the next
    (50 MPa), those of index in `fixed` fixed; the engines (default: Hertz-Mindlin without moments,
    undamped NewtonIntegrator) run one step of dt so that the contacts exist. Returns (ids, r, d)."""
    O.reset()
    mat = O.materials.append(FrictMat(young=5e7, poisson=0.3, density=2600, frictionAngle=friction_angle,
                                      label="grains"))
    r, d = 1e-3, 2e-6
    ids = [O.bodies.append(utils.sphere(((2 * r - d) * k, 0, 0), r, material=mat, fixed=k in fixed)) for k in range(n)]
    O.engines = engines if engines is not None else [
        ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_MindlinPhys()],
                        [Law2_ScGeom_MindlinPhys_Mindlin()]),
        NewtonIntegrator(damping=0.0)]
    O.dt = dt
    O.step()
    return ids, r, d


def critical_step_pair():
    """erosion.critical_step on a sphere held between two fixed spheres (two contacts, no
    sliding): the bound is below the leapfrog's critical step of the pair's fastest mode,
    2 / sqrt(max(2 kn / m, 2 ks r^2 / I)) (normal; tangential and rotation decouple by symmetry),
    and within Gershgorin's sqrt(2) of it; with damped contacts it shrinks by sqrt(1 + beta^2) -
    beta; and the scene runs steadily at 0.9 x the bound and blows up at 1.3 x the true step."""
    import math
    (a, b, c), r, d = sphere_row(3, (0, 2))
    ints = [O.interactions[a, b], O.interactions[b, c]]
    st = O.bodies[b].state
    kn, ks = ints[0].phys.kn, ints[0].phys.ks
    true_dt = 2 / math.sqrt(max(2 * kn / st.mass, 2 * ks * r * r / st.inertia[0]))
    bound, body = erosion.critical_step()
    check("critical_step: a lower bound within sqrt(2) of the pair's critical step",
          body == b and true_dt / math.sqrt(2) * (1 - 1e-6) <= bound <= true_dt * (1 + 1e-9),
          f"bound {bound:.4e} s, critical {true_dt:.4e} s (ratio {bound / true_dt:.4f}, allowed [0.7071, 1]), body {body}")
    for i in ints:
        i.phys.betan = i.phys.betas = 0.4536
    damped, _ = erosion.critical_step()
    f = erosion.damped_step_factor(0.4536)
    check("critical_step: damped contacts (beta 0.4536) shrink it by sqrt(1 + beta^2) - beta",
          abs(damped / bound - f) < 1e-12 and abs(f - 0.6447) < 1e-3, f"ratio {damped / bound:.6f}, factor {f:.6f}")
    for i in ints:
        i.phys.betan = i.phys.betas = 0.0

    def blows_up(dt):
        st.pos, st.vel, st.angVel = (2 * r - d, 1e-7, 0), (1e-4, 1e-4, 0), (0, 0, 0.1)
        O.dt = dt
        top = 0.0
        for _ in range(6000):
            O.step()
            top = max(top, st.angVel.norm() * r + st.vel.norm())
            if top > 1e3:
                break
        return top > 0.1, top  # 1000 times the initial speed: the energy is not bounded
    stable, top_s = blows_up(0.9 * bound)
    unstable, top_u = blows_up(1.3 * true_dt)
    check("critical_step: steady at 0.9 x the bound, blows up at 1.3 x the critical step",
          not stable and unstable, f"largest speed {top_s:.3g} m/s at 0.9 x bound, {top_u:.3g} m/s at 1.3 x critical")


def critical_step_chain():
    """erosion.critical_step where a sphere's tangential mode moves and turns it together: two
    free spheres pressed between two fixed ones (a, b, c, d in a row). The exact largest angular
    frequency comes from the linearised contacts (normal kn, tangential ks at the levers r,
    rotation about the contact's axis free), as numpy's eigenvalues of M^-1/2 K M^-1/2; the bound
    must lie below 2 / omega_max and within a factor 2 of it. A bound that treats translation and
    rotation apart (omega^2 <= 2 K / m and 2 K_r / I, the two equal spheres' tangential mode 7 ks/m
    left out) lies above it; and the chain runs steadily at 0.9 x the bound, blows up at 1.15 x the
    exact step."""
    import math
    import numpy as np
    ids, r, d = sphere_row(4, (0, 3))
    phys = O.interactions[ids[0], ids[1]].phys
    kn, ks = phys.kn, phys.ks
    st = [O.bodies[i].state for i in ids]
    m, inertia = st[1].mass, st[1].inertia[0]
    # The in-plane (x, y, rotation z) motion of the free spheres 1, 2; contacts 0-1, 1-2, 2-3 along +x.
    # Relative tangential displacement of a contact (i left, j right): y_j - y_i - r (th_i + th_j).
    K = np.zeros((6, 6))
    for i, j in ((0, 1), (1, 2), (2, 3)):
        gn = np.zeros(6)
        gt = np.zeros(6)
        for body, sign in ((i, -1.0), (j, 1.0)):
            if body in (1, 2):
                o = 3 * (body - 1)
                gn[o] += sign
                gt[o + 1] += sign
                gt[o + 2] -= r
        K += kn * np.outer(gn, gn) + ks * np.outer(gt, gt)
    M = np.array([m, m, inertia] * 2)
    w_max = math.sqrt(np.linalg.eigvalsh(K / np.sqrt(np.outer(M, M))).max())
    exact = 2.0 / w_max
    bound, body = erosion.critical_step()
    apart = math.sqrt(2.0) * min(math.sqrt(m / (2 * max(kn, ks))), math.sqrt(inertia / (2 * ks * r * r)))
    check("critical_step (chain): a lower bound within a factor 2 of the exact step",
          body in (ids[1], ids[2]) and 0.5 * exact <= bound <= exact,
          f"bound {bound:.4e} s, exact {exact:.4e} s (ratio {bound / exact:.4f}, allowed [0.5, 1]); translation and "
          f"rotation apart would give {apart:.4e} s ({apart / exact:.3f} x the exact step)")

    def blows_up(dt):
        for k in (1, 2):
            st[k].pos = ((2 * r - d) * k, 1e-7 * k, 0)
            st[k].vel, st[k].angVel = (1e-4, 1e-4 * (-1) ** k, 0), (0, 0, 0.1 * k)
        O.dt = dt
        top = 0.0
        for _ in range(6000):
            O.step()
            top = max(top, max(s.angVel.norm() * r + s.vel.norm() for s in st[1:3]))
            if top > 1e3:
                break
        return top
    top_s, top_u = blows_up(0.9 * bound), blows_up(1.15 * exact)
    # the initial overlaps' energy alone gives speeds of a few cm/s
    check("critical_step (chain): steady at 0.9 x the bound (< 0.1 m/s), blows up at 1.15 x the exact step (> 1 m/s)",
          top_s < 0.1 and top_u > 1.0, f"largest speed {top_s:.3g} m/s at 0.9 x bound, {top_u:.3g} m/s at 1.15 x exact")


def twist_resisted():
    """dem.engines makes contacts with the twisting stiffness equal to the rolling one, and
    dem.set_twist_stiffness gives it to contacts made without it: a sphere pressed between two
    fixed ones and set spinning about their common normal at 1000 rad/s turns back within 2000
    DEM steps with it (the twist spring), and keeps its spin without it."""
    krot = dem.rolling_stiffness(5e7, 0.3, 2e-3)
    ids, r, _ = sphere_row(3, (0, 2), friction_angle=0.5, dt=1e-8,
                           engines=dem.engines(krot, 0.1, damping=0.0)[:3] + [NewtonIntegrator(damping=0.0)])
    ints = [i for i in O.interactions if i.isReal]
    made = [round(i.phys.ktw / i.phys.kr, 12) for i in ints]
    check("twist: new contacts get ktw = kr (dem.engines: ktwist = krot)", len(ints) == 2 and made == [1.0, 1.0],
          f"{len(ints)} contacts, ktw / kr = {made}, krot {krot:.3g} N m/rad")
    st = O.bodies[ids[1]].state
    mb = st.inertia[0]
    dt = 0.5 * erosion.critical_step()[0]

    def spin_after(steps=2000):
        st.angVel, st.vel = (1000.0, 0, 0), (0, 0, 0)
        for i in ints:
            i.phys.momentTwist = (0.0, 0.0, 0.0)
        O.dt = dt
        low = 1e300
        for _ in range(steps):
            O.step()
            low = min(low, st.angVel[0])
        return low
    with_twist = spin_after()
    for i in ints:
        i.phys.ktw = 0.0
    without = spin_after()
    n = dem.set_twist_stiffness()
    again = [i.phys.ktw == i.phys.kr for i in ints]
    check("twist: the spin about the contact normal turns back with ktw, stays without it",
          with_twist < 0 and without > 999.0 and n == 2 and all(again),
          f"lowest spin {with_twist:.4g} rad/s with ktw (I = {mb:.3g} kg m^2), {without:.6g} rad/s without; "
          f"set_twist_stiffness changed {n} contacts")


def stiffened_sample():
    """prepare with prep_young: grown and consolidated at 50 MPa, stiffened to 5 GPa under 100 kPa
    (sample.stiffen), then to eta = 0.7 at 150 kPa: the materials and every contact as YADE makes
    them at 5 GPa (Hertz-Mindlin kno = 4/3 E* sqrt(R*), the rolling stiffness at 5 GPa), the
    stresses at their goals, and the consolidated sample reused by a second stress state."""
    folder = tempfile.mkdtemp(prefix="yadelbm_stiff_")
    try:
        iso = sample.consolidated_path(folder, "unit", 3)
        lines = []
        kw = dict(n_coarse=1, d_coarse=6e-3, young=5e9, prep_young=5e7, seed=3, consolidated_file=iso,
                  gravity=cases.submerged_gravity(), info={"scale": "unit"}, log=lines.append)
        info = sample.prepare(sample.path(folder, "unit", 1.5e5, 3, eta=0.7), sigma_v=1.5e5, eta=0.7, **kw)
        sv, eta = info["stresses_pa_x_vertical_z"][1], info["stress_ratio_eta_q_over_p"]
        check("stiffened: sigma_v within 2%, eta within 0.05 of 0.7",
              abs(sv - 1.5e5) <= 0.02 * 1.5e5 and abs(eta - 0.7) <= 0.05 and info["equilibrium_reached"],
              f"{sv / 1e3:.2f} kPa, eta {eta:.3f}, {info['equilibrium']}")
        youngs = [m.young for m in O.materials]
        check("stiffened: every material at 5 GPa, the JSON says from 50 MPa",
              all(abs(e - 5e9) <= 1e-6 * 5e9 for e in youngs) and info["young_pa"] == 5e9
              and info["prep_young_pa"] == 5e7, f"{youngs}, {info['young_pa']:g} from {info['prep_young_pa']:g}")
        m = O.materials[dem.grain_material()]
        e_star = m.young / (2 * (1 - m.poisson ** 2))
        krot = dem.rolling_stiffness(m.young, m.poisson, 6e-4)
        worst, n = 0.0, 0
        for i in O.interactions:
            if not i.isReal or O.bodies[i.id1].material.label != "grains" or O.bodies[i.id2].material.label != "grains":
                continue
            r1, r2 = i.geom.refR1, i.geom.refR2
            kno = 4.0 / 3.0 * e_star * math.sqrt(r1 * r2 / (r1 + r2))
            worst = max(worst, abs(i.phys.kno / kno - 1), abs(i.phys.kr / krot - 1))
            n += 1
        check("stiffened: grain contacts' kno and kr those of a 5 GPa contact", n > 0 and worst < 1e-9,
              f"{n} contacts, largest relative difference {worst:.2e} (allowed 1e-9)")
        made = len(lines)
        i2 = sample.prepare(sample.path(folder, "unit", 5e5, 3, eta=1.1), sigma_v=5e5, eta=1.1, **kw)
        check("stiffened: a second stress state reuses the consolidated sample",
              any("reusing the consolidated sample" in x for x in lines[made:])
              and not any("radius expansion" in x for x in lines[made:])
              and abs(i2["stress_ratio_eta_q_over_p"] - 1.1) <= 0.05,
              f"eta {i2['stress_ratio_eta_q_over_p']:.3f} (goal 1.1), {len(lines) - made} log lines")
        refused("prepare: prep_young above young refused",
                lambda: sample.prepare(os.path.join(folder, "x.yade.gz"), n_coarse=1, d_coarse=6e-3, young=5e7,
                                       prep_young=5e8, sigma_v=1e5), ["prep_young = 500000000", "young = 5e+07"])
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def seepage_buffer():
    """The seepage lattice adds erosion.buffer_cells of clear fluid along its periodic flow axis, so
    that grains at the inlet and the outlet face do not meet through the wrap, and the pressure drop
    still reaches the grains: a fixed simple cubic array of 512 spheres (1 mm, 4 cells per
    diameter, solid fraction 0.27) filling a 10 mm box takes the same total force along the flow
    with the buffer as without it, within 3% (with the body force dp/h in place of dp over the
    lattice's length it would take (h + b)/h = 1.25 times more); the force is dp A within 10%
    (the box's no-slip side walls take the rest)."""
    d_f, cpf, nu = 1e-3, 4, 1e-4  # 100 x water's viscosity: tau = 1 at a low lattice pressure drop
    dx = d_f / cpf
    nb = erosion.buffer_cells(cpf)
    pitch = 1.25e-3
    out = {}
    for buffer in (0, None):
        mat, _ = box_scene()
        ids = []
        for i in range(8):
            for j in range(8):
                for k in range(8):
                    ids.append(sphere(mat, ((i + 0.5) * pitch, (j + 0.5) * pitch, (k + 0.5) * pitch), 0.5 * d_f))
        for i in ids:
            O.bodies[i].state.blockedDOFs = "xyzXYZ"
        lo, hi = np.zeros(3), np.full(3, L)
        dt_lbm = dx * dx / (6 * nu)  # tau = 1
        O.dt = dt_lbm
        lbm, dp, h = erosion.seepage_engine(lo, hi, direction="x", gradient=1.0, d_fine=d_f, cells_per_fine=cpf,
                                            viscosity=nu, substeps=1, dt_dem=dt_lbm, buffer=buffer)
        dem.insert_before(lbm, "NewtonIntegrator")
        fx = []
        for _ in range(2):
            O.run(600, True)
            fx.append(sum(O.forces.permF(i)[0] for i in ids))
        out[buffer] = (fx, tuple(lbm.shape), dp)
    (f0, shape0, dp), (f1, shape1, _) = out[0], out[None]
    check("seepage lattice: the buffer's cells along the flow axis", shape1[0] == shape0[0] + nb == 40 + nb,
          f"{shape0[0]} cells without, {shape1[0]} with (buffer {nb})")
    steady = abs(f1[1] / f1[0] - 1) < 0.01 and abs(f0[1] / f0[0] - 1) < 0.01
    ratio = f1[1] / f0[1]
    check("seepage lattice: total force on the grains the same with the buffer", steady and abs(ratio - 1) < 0.03,
          f"{f1[1]:.4g} N against {f0[1]:.4g} N without: ratio {ratio:.4f} (allowed 1 +- 0.03; steady: "
          f"{f0[0]:.4g} -> {f0[1]:.4g}, {f1[0]:.4g} -> {f1[1]:.4g})")
    check("seepage lattice: total force dp A within 10%", abs(f1[1] / (dp * L * L) - 1) < 0.1,
          f"{f1[1]:.4g} N against dp A = {dp * L * L:.4g} N")


def seepage_walls_solid():
    """The seepage lattice makes the cells beyond the box's walls solid off the flow axis
    (LBMEngine's fluid_box): a box 0.6 cells short of whole cells along y and z has its last plane
    of cells solid along each (centres 0.1 cells beyond the wall), none along the flow axis x."""
    d_f, cpf, nu = 1e-3, 4, 1e-4
    dx = d_f / cpf
    mat, _ = box_scene()
    i = sphere(mat, (0.5 * L, 0.5 * L, 0.5 * L), 0.5 * d_f)
    O.bodies[i].state.blockedDOFs = "xyzXYZ"
    lo, hi = np.zeros(3), np.array([L, L - 0.6 * dx, L - 0.6 * dx])
    dt_lbm = dx * dx / (6 * nu)
    O.dt = dt_lbm
    lbm, _, _ = erosion.seepage_engine(lo, hi, direction="x", gradient=1.0, d_fine=d_f, cells_per_fine=cpf,
                                       viscosity=nu, substeps=1, dt_dem=dt_lbm)
    dem.insert_before(lbm, "NewtonIntegrator")
    O.run(2, True)
    solid = lbm.lattice.solid
    n = lbm.shape
    expect = np.zeros(n, bool)
    expect[:, n[1] - 1, :] = True
    expect[:, :, n[2] - 1] = True
    check("seepage lattice: the cells beyond the walls solid, off the flow axis", (solid == expect).all(),
          f"lattice {tuple(n)}, {int(solid.sum())} solid cells, {int(expect.sum())} expected (the planes y = {n[1] - 1} "
          f"and z = {n[2] - 1})")


run_all((seepage_buffer, seepage_walls_solid, critical_step_pair, critical_step_chain, twist_resisted, cases_lookup, cli_checks, result_folders, script_parameters, outside_yade, permeable_walls, tracker,
         prepared_sample, stiffened_sample), failures, "scene component checks")
