"""Checkpoint and restart (yadelbm.checkpoint), run with /usr/bin/python3 (it starts YADE):

    python3 tests/yade/test_checkpoint.py [BUILD_PYTHON_DIR]

1. A run of tests/yade/checkpoint_scene.py (40 spheres settling in the fluid, double, with a
   detachment recorder, a checkpoint every 150 DEM steps) goes uninterrupted to step 900.
2. The same run is killed with SIGKILL after step 500, then resumed from its latest checkpoint
   and taken to step 900: positions, velocities, spins, the lattice state and the recorder's
   history must equal the uninterrupted run's bit for bit, and the resumed run must have lost at
   most one checkpoint interval.
3. A checkpoint folder with a half-written checkpoint (a crash while writing) still resumes from
   the previous complete one.
4. restore() refuses a saved scene with one of the package's engines (the recorder) not passed
   to it, naming that engine's label.
5. Faults and bad inputs (tests/yade/checkpoint_faults.py, in one YADE process): a 0-byte or cut
   scene file refused at save; a folder with other results or another run's checkpoints refused
   unless overwrite=True; a cut, missing or changed file refused by restore() before the scene
   changes (O.iter, bodies, lattice, engines compared); latest() falls back to the newest
   complete checkpoint with a warning; strings of any length come back whole.
"""
import os
import shutil
import signal
import subprocess
import sys
import tempfile

import numpy as np

from driver_support import ROOT, check, env, finish, failures  # noqa: F401
SCENE = os.path.join(ROOT, "tests", "yade", "checkpoint_scene.py")
STEPS, PERIOD = 900, 150


def yade(mode, folder, kill_after=None, steps=STEPS):
    p = subprocess.Popen(["yade", "-n", "-x", SCENE, mode, folder, str(steps)], env=env(),
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    last, lines = 0, []
    for line in p.stdout:
        lines.append(line)
        if line.startswith("iter "):
            last = int(line.split()[1])
            if kill_after is not None and last >= kill_after:
                p.send_signal(signal.SIGKILL)
                break
    rc = p.wait()
    if kill_after is None and rc != 0:
        print("".join(lines[-20:]))
    return rc, last, "".join(lines)


def compare(a_path, b_path):
    a, b = np.load(a_path), np.load(b_path)
    worst = {}
    for k in a.files:
        same = a[k].shape == b[k].shape and np.array_equal(a[k], b[k])
        worst[k] = same
    return worst


def main():
    work = tempfile.mkdtemp(prefix="yadelbm_ckpt_")
    try:
        full, killed = os.path.join(work, "full"), os.path.join(work, "killed")
        os.makedirs(full)
        os.makedirs(killed)
        rc, _, _ = yade("run", full)
        check("uninterrupted run", rc == 0, f"rc {rc}")
        rc, last, _ = yade("run", killed, kill_after=500)
        check("run killed with SIGKILL", rc == -signal.SIGKILL, f"rc {rc}, last step printed {last}")
        rc, _, log = yade("resume", killed)
        resumed = int(log.split("resumed from iter")[1].split()[0]) if "resumed from iter" in log else -1
        check("resumed run", rc == 0, f"rc {rc}, resumed from step {resumed}")
        check("at most one checkpoint interval lost", 0 <= last - resumed <= PERIOD,
              f"killed after step {last}, resumed from {resumed}, interval {PERIOD}")
        if rc == 0:
            same = compare(os.path.join(full, "final_run.npz"), os.path.join(killed, "final_resume.npz"))
            for k, ok in same.items():
                check(f"resumed = uninterrupted, bit for bit: {k}", ok, "identical" if ok else "differs")
        # A crash while writing: a half-written checkpoint next to the complete ones.
        ck = os.path.join(killed, "ckpt")
        partial = os.path.join(ck, "ckpt-000000099999.partial")
        os.makedirs(partial)
        with open(os.path.join(partial, "scene.yade.gz"), "wb") as f:
            f.write(b"\x1f\x8b truncated")
        with open(os.path.join(ck, "LATEST")) as f:
            latest = f.read().strip()
        rc, _, log = yade("resume", killed, steps=STEPS + PERIOD + 50)
        check("half-written checkpoint ignored", rc == 0 and f"resumed from iter {int(latest.split('-')[1])}" in log,
              f"rc {rc}, LATEST {latest}")
        check("stale .partial removed by the next save", not os.path.exists(partial),
              "removed" if not os.path.exists(partial) else "still there")
        rc, _, log = yade("resume_without_recorder", killed)
        refusal = [line for line in log.splitlines() if line.startswith("refused:")]
        check("restore() without the recorder: refused, recorder named",
              rc == 0 and bool(refusal) and "detach" in refusal[0], refusal[0][:150] if refusal else f"rc {rc}")
        faults()
    finally:
        shutil.rmtree(work, ignore_errors=True)


FAULT_CHECKS = 28  # the "check|" lines checkpoint_faults.py prints


def faults():
    work = tempfile.mkdtemp(prefix="yadelbm_ckpt_faults_")
    try:
        rc, _, log = yade("faults", work)
        lines = [line.split("|", 3) for line in log.splitlines() if line.startswith("check|")]
        for _, name, ok, detail in lines:
            check(name, ok == "1", detail)
        done = "faults done" in log
        check("faults: every check ran", rc == 0 and done and len(lines) == FAULT_CHECKS,
              f"rc {rc}, {len(lines)} checks of {FAULT_CHECKS}, finished {done}")
        if not done:
            print(log[-3000:])
    finally:
        shutil.rmtree(work, ignore_errors=True)


main()
finish("checkpoint")
