"""Bad inputs and faults of yadelbm.checkpoint, run by tests/yade/checkpoint_scene.py in mode "faults"
(inside YADE, on its scene of 40 spheres in the fluid). Prints "check|NAME|1 or 0|DETAIL" per check;
tests/yade/test_checkpoint.py turns the lines into PASS / FAIL.

  save      a 0-byte scene file (what O.save leaves on a full disk) and a cut one are refused, LATEST
            and the previous checkpoint kept, nothing half-written left; a folder holding other
            files, or another run's checkpoints, is refused (also by CheckpointEngine at
            construction) unless overwrite=True, which leaves the other files as they are;
  restore   a cut file, a missing file, a changed byte (same size), a missing or cut meta.json and
            a checkpoint without the fluid's state are refused naming the checkpoint and the file,
            with O.iter, the bodies, the lattice and O.engines unchanged; the good one restores, and
            so does one written before the checksums (unless a file of it is cut);
  latest    LATEST empty, missing, or naming a checkpoint with a cut file or no meta.json: the
            newest complete one, with a CheckpointWarning naming what was skipped; none complete:
            CheckpointError;
  strings   long, non-ASCII, empty, 2-D and object-array strings come back whole; an object
            array of other things is refused at save.
"""
import hashlib
import os
import shutil
import warnings

import numpy as np
from yade import O, PyRunner
import yadelbm
import yadelbm.checkpoint as ckpt


def report(name, ok, detail):
    detail = " ".join(str(detail).split())
    print(f"check|{name}|{int(bool(ok))}|{detail[:400]}", flush=True)


class Named(PyRunner):
    """An engine with strings in its state (and a number), saved and restored by label."""

    def __init__(self, state=None, label="named"):
        PyRunner.__init__(self)
        self.command = ""
        self.iterPeriod = 10 ** 9
        self.label = label
        self.state = state or {}
        self.restored = None

    def checkpoint_state(self):
        return self.state

    def restore_state(self, st):
        self.restored = dict(st)


def main(folder, ids, lbm, rec, ck, eng):
    O.engines = eng
    O.run(100, True)
    good = ckpt.save(os.path.join(folder, "good"), engines=[lbm, rec])
    steps_at_good = lbm.lattice_steps
    O.run(60, True)  # the checkpoint engine has saved iteration 150 into folder/ckpt
    ck_folder = os.path.join(folder, "ckpt")

    def snapshot():
        return (O.iter, len(O.bodies), tuple(O.bodies[ids[0]].state.pos), tuple(O.bodies[ids[-1]].state.vel),
                hashlib.sha256(lbm.lattice.state().tobytes()).hexdigest(), lbm.lattice_steps, len(rec.times),
                tuple((type(e).__name__, e.label) for e in O.engines), any(e is lbm for e in O.engines))

    def refused(name, call, words):
        before = snapshot()
        try:
            call()
        except yadelbm.ConfigError as e:
            msg = str(e)
            same = snapshot() == before
            missing = [w for w in words if w not in msg]
            report(name, not missing and same,
                   f"refused ({type(e).__name__}), scene unchanged: {same}, missing words {missing}: {msg}")
            return msg
        report(name, False, "accepted")
        return ""

    def latest_name():
        with open(os.path.join(ck_folder, "LATEST")) as f:
            return f.read().strip()

    # -- save: what YADE's O.save leaves on a full disk --------------------------------------
    real_save = ckpt._save_scene
    before = latest_name()
    try:
        ckpt._save_scene = lambda p: open(p, "wb").close()
        refused("save: a 0-byte scene file (full disk) is refused",
                lambda: ckpt.save(ck_folder, engines=[lbm, rec]), ["ckpt-000000000160", "scene.yade.gz", "0 bytes"])

        def cut(p):
            real_save(p)
            with open(p, "rb+") as f:
                f.truncate(os.path.getsize(p) // 2)

        ckpt._save_scene = cut
        refused("save: a cut scene file is refused", lambda: ckpt.save(ck_folder, engines=[lbm, rec]),
                ["ckpt-000000000160", "scene.yade.gz", "not a whole gzip file"])
    finally:
        ckpt._save_scene = real_save
    left = sorted(os.listdir(ck_folder))
    report("save refused: LATEST and the checkpoints as they were, nothing half-written",
           latest_name() == before == "ckpt-000000000150" and left == ["LATEST", "ckpt-000000000150"],
           f"LATEST {latest_name()}, folder {left}")

    # -- save: results are not replaced without a word ----------------------------------------
    results = os.path.join(folder, "results")
    os.makedirs(results)
    with open(os.path.join(results, "summary.json"), "w") as f:
        f.write("{}\n")
    refused("save: a folder with other files is refused", lambda: ckpt.save(results, engines=[lbm, rec]),
            [results, "summary.json", "overwrite=True"])
    report("... and nothing written there", os.listdir(results) == ["summary.json"], f"{os.listdir(results)}")
    p = ckpt.save(results, engines=[lbm, rec], overwrite=True)
    report("save: overwrite=True writes next to them, leaves them",
           os.path.isfile(os.path.join(p, "meta.json")) and os.path.isfile(os.path.join(results, "summary.json")),
           f"{sorted(os.listdir(results))}")
    results2 = os.path.join(folder, "results2")
    os.makedirs(os.path.join(results2, "figs"))
    refused("CheckpointEngine: such a folder refused at construction",
            lambda: yadelbm.CheckpointEngine(folder=results2, engines=[lbm, rec], iterPeriod=10),
            [results2, "figs", "overwrite=True"])
    other = os.path.join(folder, "other_run")
    shutil.copytree(os.path.join(folder, "good"), other)
    refused("save: another run's checkpoints are refused", lambda: ckpt.save(other, engines=[lbm, rec]),
            [other, "another run", "ckpt-000000000100", "overwrite=True"])

    # -- restore: all or nothing ----------------------------------------------------------------
    def damaged(tag, change):
        p = os.path.join(folder, f"bad_{tag}", os.path.basename(good))
        shutil.copytree(good, p)
        change(p)
        return p

    def truncate(name):
        def f(p):
            q = os.path.join(p, name)
            with open(q, "rb+") as fh:
                fh.truncate(os.path.getsize(q) // 2)
        return f

    def flip(name):
        def f(p):
            q = os.path.join(p, name)
            with open(q, "rb+") as fh:
                fh.seek(os.path.getsize(q) // 2)
                b = fh.read(1)
                fh.seek(-1, 1)
                fh.write(bytes([b[0] ^ 0xFF]))
        return f

    def remove(name):
        return lambda p: os.remove(os.path.join(p, name))

    full = [lbm, rec, ck]
    for tag, change, words in (
            ("cut_npz", truncate("lbm.npz"), ["lbm.npz", "bytes", "cut"]),
            ("missing_npz", remove("detach.npz"), ["detach.npz", "missing"]),
            ("checksum", flip("scene.yade.gz"), ["scene.yade.gz", "SHA-256"]),
            ("checksum_npz", flip("lbm.npz"), ["lbm.npz", "SHA-256"]),
            ("cut_scene", truncate("scene.yade.gz"), ["scene.yade.gz", "bytes"]),
            ("no_meta", remove("meta.json"), ["meta.json", "missing"]),
            ("cut_meta", truncate("meta.json"), ["meta.json", "not readable JSON"])):
        p = damaged(tag, change)
        refused(f"restore: {tag} refused, scene unchanged", lambda: ckpt.restore(p, engines=full), [p] + words)
    only_rec = ckpt.save(os.path.join(folder, "no_fluid"), engines=[rec])
    refused("restore: a checkpoint without the fluid's state refused", lambda: ckpt.restore(only_rec, engines=full),
            [only_rec, "no state for engine 'lbm'"])
    refused("restore: a package engine left out refused before O.load",
            lambda: ckpt.restore(good, engines=[lbm, ck]), [good, "detach", "not in engines"])
    # A checkpoint written before the checksums (meta.json with iter, time, engines only).
    import json

    def legacy(p):
        with open(os.path.join(p, "meta.json")) as f:
            m = json.load(f)
        with open(os.path.join(p, "meta.json"), "w") as f:
            json.dump({k: m[k] for k in ("iter", "time", "engines")}, f)

    old = damaged("legacy_cut", lambda p: (legacy(p), truncate("lbm.npz")(p)))
    refused("restore: an older checkpoint (no checksums) with a cut file refused", lambda: ckpt.restore(old, engines=full),
            [old, "lbm.npz", "not a readable .npz"])
    old = damaged("legacy", legacy)
    meta = ckpt.restore(old, engines=full)
    report("restore: an older checkpoint (no checksums) still restores", O.iter == 100 == meta["iter"]
           and lbm.lattice_steps == steps_at_good, f"O.iter {O.iter}, lattice steps {lbm.lattice_steps}")
    O.run(60, True)
    meta = ckpt.restore(good, engines=full)
    report("restore: the good checkpoint restores", O.iter == 100 == meta["iter"] and lbm.lattice_steps == steps_at_good
           and O.engines[0] is ck, f"O.iter {O.iter}, lattice steps {lbm.lattice_steps} (saved {steps_at_good})")

    # -- latest(): the newest complete checkpoint -------------------------------------------------
    lat = os.path.join(folder, "latest")
    a, b = os.path.join(lat, "ckpt-000000000100"), os.path.join(lat, "ckpt-000000000200")
    shutil.copytree(good, a)
    shutil.copytree(good, b)

    def set_latest(text):
        with open(os.path.join(lat, "LATEST"), "w") as f:
            f.write(text)

    def latest(name, expect, words):
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            try:
                got = ckpt.latest(lat)
            except yadelbm.ConfigError as e:
                got = f"error: {e}"
        said = " ".join(str(x.message) for x in w if issubclass(x.category, ckpt.CheckpointWarning))
        text = said if expect else got
        ok = (got == expect if expect else str(got).startswith("error:")) and all(x in text for x in words) \
            and (bool(said) == bool(words) or not expect)
        report(name, ok, f"got {got}; warning: {said or 'none'}")

    set_latest("ckpt-000000000200\n")
    latest("latest: LATEST's checkpoint, no warning", b, [])
    set_latest("")
    latest("latest: LATEST empty -> the newest, warned", b, ["LATEST is empty", "ckpt-000000000200"])
    os.remove(os.path.join(lat, "LATEST"))
    latest("latest: LATEST missing -> the newest, warned", b, ["LATEST is missing"])
    set_latest("ckpt-000000000200\n")
    truncate("lbm.npz")(b)
    latest("latest: LATEST's checkpoint cut -> the previous, warned", a,
           ["ckpt-000000000200 (named by LATEST)", "lbm.npz", "ckpt-000000000100"])
    remove("meta.json")(b)
    latest("latest: no meta.json -> the previous, warned", a, ["ckpt-000000000200", "meta.json is missing"])
    flip("scene.yade.gz")(a)
    latest("latest: none complete -> CheckpointError naming both", None,
           ["ckpt-000000000200", "ckpt-000000000100", "SHA-256", "no complete checkpoint"])

    # -- strings come back whole ------------------------------------------------------------------
    long = "x" * 5000
    names = ["fluid-" + "\u00e9" * 300, "", "a", "/data/run/" + "sub/" * 100 + "scene.yade.gz"]
    grid = np.array([["a", "bb" * 40], ["", "\u03c3_v"]])
    objs = np.empty(2, dtype=object)
    objs[:] = ["short", "a much longer string " * 20]
    state = {"long": long, "names": names, "grid": grid, "objs": objs, "faces": ["+x", "-z", "+xyz-long"],
             "numbers": np.arange(5.0)}
    named = Named(state)
    O.engines = O.engines + [named]
    p = ckpt.save(os.path.join(folder, "strings"), engines=[lbm, rec, named])
    back = Named(label="named")
    ckpt.restore(p, engines=[lbm, rec, ck, back])
    st = back.restored or {}
    ok = (st and str(st["long"]) == long and [str(v) for v in st["names"]] == names
          and st["grid"].tolist() == grid.tolist() and [str(v) for v in st["objs"]] == list(objs)
          and [str(v) for v in st["faces"]] == state["faces"] and np.array_equal(st["numbers"], state["numbers"]))
    report("strings: long, non-ASCII, empty, 2-D and object arrays come back whole", ok,
           f"lengths {[len(str(v)) for v in st.get('names', [])]} (saved {[len(v) for v in names]}), "
           f"long {len(str(st.get('long', '')))}, grid {st['grid'].tolist() if st else None}")
    bad = np.empty(2, dtype=object)
    bad[:] = [1, None]
    bad_engine = Named({"bad": bad}, label="bad")
    O.engines = [e for e in O.engines if e.label != "named"] + [bad_engine]
    refused("strings: an object array of other things refused at save",
            lambda: ckpt.save(os.path.join(folder, "bad_state"), engines=[lbm, rec, bad_engine]),
            ["bad", "object array", "pickle"])
