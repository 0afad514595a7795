"""A battery of bad inputs and faults across the layers (core, bindings, engines, checkpoints,
the suffusion script), each classified by what the user gets:

  clear       refused with an error whose message names the cause (the expected words)
  accepted    a valid input accepted, as it should be
  vague       refused, but the message does not name the cause
  silent      a bad input accepted without a word
  crash       the process died (segfault, abort) or ran past its time limit

Run headless:  yade -n -x tests/yade/test_battery.py      (exit code 0: no crash, no silent
acceptance and at most three vague messages). The cases that could take the process down
run in a process of their own (yade -n -x test_battery.py CASE).
"""
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from yade import O, utils, ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, NewtonIntegrator

import yadelbm
import yadelbm.checkpoint as ckpt

HERE = os.path.abspath(sys.argv[0])
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
CASES = []


def case(expect=None, own_process=False, valid=False):
    """expect: words the message must hold (all of them, case-insensitive); valid: the input is
    good and must be accepted."""
    def wrap(f):
        CASES.append((f.__name__, f, tuple(w.lower() for w in (expect or ())), own_process, valid))
        return f
    return wrap


def lattice(**kw):
    args = dict(shape=(8, 8, 8), tau=0.8)
    args.update(kw)
    return yadelbm.Lattice(**args)


def scene(n=3, r=2e-3):
    O.reset()
    ids = [O.bodies.append(utils.sphere((0.01 + 0.008 * k, 0.02, 0.02), r)) for k in range(n)]
    O.dt = 1e-5
    return ids


def engine(ids=None, **kw):
    args = dict(box=((0, 0, 0), (0.04, 0.04, 0.04)), dx=1e-3, nu=1e-6, rho=1000.0, tau=0.8, verbose=False,
                report_at_exit=False)
    if ids is not None:
        args["ids"] = ids
    args.update(kw)
    return yadelbm.LBMEngine(**args)


def run_with(lbm, steps=3):
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]), lbm, NewtonIntegrator(damping=0.0)]
    O.run(steps, True)


# --- core and bindings ---------------------------------------------------------------------
@case(expect=["shape"])
def lattice_larger_than_memory():
    lattice(shape=(1500, 1500, 1500))  # 3.4e9 cells, about 1 TB of populations


@case(expect=["shape"])
def lattice_shape_of_strings():
    lattice(shape=("a", 8, 8))


@case(expect=["tau"])
def lattice_tau_string():
    lattice(tau="fast")


@case(valid=True)
def lattice_numpy_scalars():
    lattice(shape=(np.int64(8), np.int32(8), 8), tau=np.float32(0.8))


@case(expect=["boundary"])
def lattice_bad_boundary():
    lattice(boundary=("wal", "wall", "wall"))


@case(expect=["precision"])
def lattice_bad_precision():
    lattice(precision="quad")


@case(expect=["collision"])
def lattice_bad_collision():
    lattice(collision="mrt")


@case(expect=["n"])
def lattice_step_huge_count():
    lattice().step(2 ** 70)


@case(expect=["n"])
def lattice_step_negative():
    lattice().step(-3)


@case(expect=["thread"], own_process=True)
def threads_absurd():
    yadelbm.set_num_threads(10 ** 7)
    lattice().step(1)


@case(expect=["thread"])
def threads_negative():
    yadelbm.set_num_threads(-2)


@case(expect=["radius"], own_process=True)
def sphere_far_larger_than_lattice():
    t0 = time.time()
    lat = lattice(boundary=("periodic", "periodic", "periodic"))
    lat.set_particles(pos=[[4, 4, 4]], radius=[1e5])
    if time.time() - t0 > 20:
        raise SystemExit("took more than 20 s")


@case(expect=["particle", "velocity"])
def particle_nan_velocity():
    lattice().set_particles(pos=[[4, 4, 4]], radius=[2.0], vel=[[float("nan"), 0, 0]])


@case(expect=["particle", "speed"])
def particle_too_fast():
    lattice().set_particles(pos=[[4, 4, 4]], radius=[2.0], vel=[[2.0, 0, 0]])


@case(expect=["dt"])
def converter_negative_dt():
    yadelbm.UnitConverter.from_dt(dx=1e-3, nu=1e-6, rho=1000.0, dt=-1.0)


# --- the fluid engine in YADE --------------------------------------------------------------
@case(expect=["substep", "substeps"])
def engine_misspelt_keyword():
    engine(ids=scene(), substep=3)


@case(expect=["ids", "999"])
def engine_id_of_no_body():
    scene()
    run_with(engine(ids=[999]))


@case(expect=["ids", "-1"])
def engine_negative_id():
    scene()
    run_with(engine(ids=[-1]))


@case(expect=["ids", "1"])
def engine_repeated_id():
    ids = scene()
    run_with(engine(ids=[ids[1], ids[1]]))


@case(expect=["mask"])
def engine_mask_matches_nothing():
    scene()
    run_with(engine(mask=1 << 20))


@case(expect=["flow_axis"])
def engine_gradient_without_axis():
    engine(ids=scene(), hydraulic_gradient=1.0)


@case(expect=["dx"])
def engine_cell_larger_than_box():
    engine(ids=scene(), dx=1.0)


@case(expect=["boundary"])
def engine_bad_boundary_at_construction():
    engine(ids=scene(), boundary=("wall", "wal", "wall"))


@case(expect=["precision"])
def engine_bad_precision_at_construction():
    engine(ids=scene(), precision="half")


@case(expect=["body", "pos"])
def engine_nan_position():
    ids = scene()
    lbm = engine(ids=ids)
    run_with(lbm, 2)
    O.bodies[ids[0]].state.pos = (float("nan"), 0.02, 0.02)
    O.run(2 * lbm.substeps + 2, True)


@case(expect=["lbm"])
def engine_two_fluids_on_one_scene():
    ids = scene()
    a, b = engine(ids=ids, label="lbm_a"), engine(ids=ids, label="lbm_b")
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]), a, b, NewtonIntegrator(damping=0.0)]
    O.run(3, True)


@case(valid=True)
def engine_follows_changed_dt():
    ids = scene()
    lbm = engine(ids=ids)
    run_with(lbm, 4)
    t_lat = lbm.lattice.steps * lbm.conv.dt
    O.dt = O.dt / 2
    O.run(40, True)
    t_lat = lbm.lattice.steps * lbm.conv.dt
    if abs(t_lat - O.time) > lbm.conv.dt * 1.01:
        raise SystemExit(f"silent: the lattice clock {t_lat:.6g} s does not follow O.time {O.time:.6g} s")


@case(expect=["idz", "ids"])
def recorder_misspelt_keyword():
    ids = scene()
    lbm = engine(ids=ids, label="lbm")
    yadelbm.DetachmentRecorder(idz=ids, lbm=lbm)


@case(valid=True, own_process=True)
def recorder_body_erased_under_it():
    ids = scene(6)
    lbm = engine(ids=ids, label="lbm")
    rec = yadelbm.DetachmentRecorder(ids=ids, lbm=lbm, iterPeriod=1, verbose=False)
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]), lbm, rec, NewtonIntegrator(damping=0.0)]
    O.run(3, True)
    O.bodies.erase(ids[2])
    O.run(3, True)


# --- checkpoints -----------------------------------------------------------------------------
def ckpt_scene(folder):
    ids = scene()
    lbm = engine(ids=ids, label="lbm")
    ck = yadelbm.CheckpointEngine(folder=folder, engines=[lbm], iterPeriod=2, keep=3)
    O.engines = [ck, ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]), lbm, NewtonIntegrator(damping=0.0)]
    O.run(5, True)
    return lbm, ck


@case(expect=["overwrite"])
def checkpoint_save_over_results():
    folder = tempfile.mkdtemp()
    with open(os.path.join(folder, "results.csv"), "w") as f:
        f.write("precious\n")
    ids = scene()
    lbm = engine(ids=ids, label="lbm")
    run_with(lbm, 2)
    ckpt.save(folder, engines=[lbm])


@case(expect=["ckpt"])
def checkpoint_truncated_file():
    folder = tempfile.mkdtemp()
    lbm, ck = ckpt_scene(folder)
    path = ckpt.latest(folder)
    big = max((os.path.join(path, f) for f in os.listdir(path)), key=os.path.getsize)
    with open(big, "r+b") as f:
        f.truncate(os.path.getsize(big) // 2)
    it = O.iter
    try:
        ckpt.restore(path, engines=[lbm, ck])
    finally:
        if O.iter != it:
            raise SystemExit("silent: the scene was replaced before the refusal")


@case(valid=True)
def checkpoint_latest_with_empty_pointer():
    folder = tempfile.mkdtemp()
    ckpt_scene(folder)
    with open(os.path.join(folder, "LATEST"), "w"):
        pass
    if not ckpt.latest(folder):
        raise SystemExit("silent: latest() found nothing although complete checkpoints exist")


# --- the suffusion script ------------------------------------------------------------------
def suffusion(*args):
    out = tempfile.mkdtemp()
    try:
        r = subprocess.run(["yade", "-n", "-x", os.path.join(ROOT, "scripts", "suffusion.py"), "scale=tiny",
                            f"out={out}/o", *args], capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        raise SystemExit("silent: the script accepted " + " ".join(args) + " and ran on")
    text = r.stdout + r.stderr
    if r.returncode == 0:
        raise SystemExit("silent: the script accepted " + " ".join(args))
    if "Traceback" in text:
        raise RuntimeError("traceback: " + text.strip().splitlines()[-1])
    raise ValueError(text.strip().splitlines()[-1] if text.strip() else "no message")


@case(expect=["duration"])
def script_boolean_duration():
    suffusion("duration=True")


@case(expect=["gradient"])
def script_infinite_gradient():
    suffusion("gradient=inf")


def script_out_is_a_file_case():
    fd, path = tempfile.mkstemp()
    os.close(fd)
    r = subprocess.run(["yade", "-n", "-x", os.path.join(ROOT, "scripts", "suffusion.py"), "scale=tiny", f"out={path}"],
                       capture_output=True, text=True, timeout=120)
    text = r.stdout + r.stderr
    if r.returncode == 0:
        raise SystemExit("silent: an output path that is a file was accepted")
    if "Traceback" in text:
        raise RuntimeError("traceback: " + text.strip().splitlines()[-1])
    raise ValueError(text.strip().splitlines()[-1])


case(expect=["out"])(script_out_is_a_file_case)


# --- the driver ----------------------------------------------------------------------------
def classify(fn, expect, valid):
    try:
        fn()
    except SystemExit as e:
        msg = str(e)
        return ("silent" if msg.startswith("silent") else "crash"), msg
    except Exception as e:  # noqa: BLE001 - every error is classified
        msg = f"{type(e).__name__}: {e}"
        if valid:
            return "vague", "a valid input refused: " + msg
        if "incompatible" in msg or "traceback:" in msg:
            return "vague", msg
        low = msg.lower()
        return ("clear" if all(w in low for w in expect) else "vague"), msg
    return ("accepted" if valid else "silent"), "no error"


def main():
    if len(sys.argv) > 1 and sys.argv[1] != "--all":
        name = sys.argv[1]
        fn, expect, valid = next((f, e, v) for n, f, e, _, v in CASES if n == name)
        kind, msg = classify(fn, expect, valid)
        print(f"RESULT {kind} {msg}", flush=True)
        os._exit(0)
    counts = {}
    for name, fn, expect, own, valid in CASES:
        if own:
            try:
                r = subprocess.run(["yade", "-n", "-x", HERE, name], capture_output=True, text=True, timeout=180)
                line = next((ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")), None)
                if line is None:
                    kind, msg = "crash", f"exit code {r.returncode}: " + (r.stderr.strip().splitlines() or ["?"])[-1]
                else:
                    kind, msg = line.split(" ", 2)[1], line.split(" ", 2)[2]
            except subprocess.TimeoutExpired:
                kind, msg = "crash", "ran past 180 s"
        else:
            kind, msg = classify(fn, expect, valid)
        counts[kind] = counts.get(kind, 0) + 1
        print(f"  {kind:8s} {name:40s} {msg[:160]}", flush=True)
    total = sum(counts.values())
    print(f"{total} cases: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    ok = counts.get("crash", 0) == 0 and counts.get("silent", 0) == 0 and counts.get("vague", 0) <= 3
    print("battery: " + ("passed (no crash, no silent acceptance, at most three vague messages)" if ok else "FAILED"))
    os._exit(0 if ok else 1)


main()
