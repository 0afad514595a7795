"""Checkpoint and restart of a coupled run: YADE's scene (O.save) together with the fluid state and
the analyzers' histories, written atomically.

    ck = yadelbm.CheckpointEngine(folder="out/run/ckpt", engines=[lbm, rec], iterPeriod=5000)
    O.engines = [ck] + O.engines          # first: it saves the state between two DEM steps

    # in a new process, after building the same engines with the same parameters:
    path = yadelbm.checkpoint.latest("out/run/ckpt")
    if path:
        yadelbm.checkpoint.restore(path, engines=[lbm, rec, ck])   # O.load + fluid + histories

Layout: folder/ckpt-<iteration>/ holds scene.yade.gz, <label>.npz per engine and meta.json;
folder/LATEST names the newest complete one. A checkpoint is written into
ckpt-<iteration>.partial/, flushed to disk, then renamed; LATEST is replaced atomically after it.
A crash while writing leaves the previous checkpoint and LATEST intact (a stale .partial folder is
removed by the next save). The `keep` newest checkpoints are kept.

The engines to save must carry a YADE label (it names their file and finds them again in the
loaded scene). YADE saves PyRunner subclasses as plain PyRunners with their command strings, and
such a command calls the engine through the registry of the process that wrote it
(yadelbm._runner). restore() therefore puts the live engines passed to it in place of those
PyRunners, with their iteration counters, so the run continues on the same schedule, and refuses
a saved scene with a package engine that was not passed to it. In double precision a resumed run
continues bit for bit like an uninterrupted one (tests/yade/test_checkpoint.py).
"""
import json
import os
import re
import shutil

import numpy as np

from . import _core, _lazy, _runner

# The command of a package engine saved by YADE as a plain PyRunner: it only works again once
# restore() has put the live engine in its place.
_PACKAGE_COMMAND = re.compile(r"__import__\('yadelbm[.\w]*'\)")


def _O():
    return _runner.yade("yadelbm.checkpoint").O


def _whole(value, minimum=1):
    try:
        return not isinstance(value, bool) and int(value) == value and int(value) >= minimum
    except (TypeError, ValueError, OverflowError):
        return False


def _fsync_dir(path):
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_file(path):
    with open(path, "rb+") as f:
        os.fsync(f.fileno())


def _check_engines(engines, saving=True):
    """The engines' labels; each engine needs one (distinct), and checkpoint_state() when saved."""
    labels = []
    for e in engines:
        label = getattr(e, "label", "")
        if not label:
            raise _core.ConfigError(f"engines: {type(e).__name__} has no label; give every saved engine a "
                                    "YADE label (label='lbm')")
        if saving and not hasattr(e, "checkpoint_state"):
            raise _core.ConfigError(f"engines: {label} ({type(e).__name__}) has no checkpoint_state()")
        labels.append(label)
    if len(set(labels)) != len(labels):
        raise _core.ConfigError(f"engines: labels {labels} must be distinct")
    return labels


def save(folder, engines=(), keep=2):
    """Writes a checkpoint of the scene and of the given engines into folder; returns its path."""
    O = _O()
    labels = _check_engines(engines)
    if not _whole(keep):
        raise _core.ConfigError(f"keep = {keep!r} is not allowed: an integer >= 1 (checkpoints kept)")
    os.makedirs(folder, exist_ok=True)
    final = os.path.join(folder, f"ckpt-{O.iter:012d}")
    tmp = final + ".partial"
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    scene = os.path.join(tmp, "scene.yade.gz")
    O.save(scene)
    files = [scene]
    for e, label in zip(engines, labels):
        p = os.path.join(tmp, f"{label}.npz")
        with open(p, "wb") as f:
            np.savez(f, **e.checkpoint_state())
        files.append(p)
    meta = os.path.join(tmp, "meta.json")
    with open(meta, "w") as f:
        json.dump({"iter": int(O.iter), "time": float(O.time), "engines": labels}, f)
    files.append(meta)
    for p in files:
        _fsync_file(p)
    _fsync_dir(tmp)
    if os.path.exists(final):
        shutil.rmtree(final)
    os.rename(tmp, final)
    _fsync_dir(folder)
    latest_tmp = os.path.join(folder, "LATEST.tmp")
    with open(latest_tmp, "w") as f:
        f.write(os.path.basename(final) + "\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(latest_tmp, os.path.join(folder, "LATEST"))
    _fsync_dir(folder)
    done = sorted(d for d in os.listdir(folder) if d.startswith("ckpt-") and not d.endswith(".partial"))
    for d in done[:-int(keep)]:
        shutil.rmtree(os.path.join(folder, d), ignore_errors=True)
    for d in os.listdir(folder):
        if d.endswith(".partial"):
            shutil.rmtree(os.path.join(folder, d), ignore_errors=True)
    return final


def latest(folder):
    """The newest complete checkpoint in folder, or None."""
    p = os.path.join(folder, "LATEST")
    if not os.path.exists(p):
        return None
    with open(p) as f:
        name = f.read().strip()
    path = os.path.join(folder, name)
    return path if os.path.exists(os.path.join(path, "meta.json")) else None


def restore(path, engines=()):
    """Loads the checkpoint at path: O.load of its scene, then each engine's state from
    <label>.npz, and puts the engines in place of the plain PyRunners YADE saved for them in
    O.engines (found by label). Every package engine of the saved scene must be among `engines`:
    its saved command only runs the engine it was built for in the process that wrote it. An
    engine without restore_state() (or without a saved state) is only put in place."""
    O = _O()
    labels = _check_engines(engines, saving=False)
    meta_p = os.path.join(path, "meta.json")
    if not os.path.exists(meta_p):
        raise _core.ConfigError(f"path = {path!r} is not a complete checkpoint (no meta.json)")
    with open(meta_p) as f:
        meta = json.load(f)
    O.load(os.path.join(path, "scene.yade.gz"))
    eng = list(O.engines)
    saved_at = {getattr(e, "label", ""): k for k, e in enumerate(eng)}
    replaced = set()
    for e, label in zip(engines, labels):
        k = saved_at.get(label)
        if k is None:
            raise _core.ConfigError(f"checkpoint {path}: no engine labelled {label!r} in the saved scene")
        old = eng[k]
        for attr in ("iterLast", "nDone", "virtLast", "realLast", "iterPeriod"):
            if hasattr(old, attr):
                setattr(e, attr, getattr(old, attr))
        e.initRun = False
        eng[k] = e
        replaced.add(k)
    for k, old in enumerate(eng):
        if k not in replaced and _PACKAGE_COMMAND.search(getattr(old, "command", "") or ""):
            label = getattr(old, "label", "") or "(no label)"
            raise _core.ConfigError(
                f"checkpoint {path}: the saved scene's engine {k}, label {label}, is a yadelbm engine "
                f"(command {old.command!r}) that is not in engines = {labels}: build it again and pass it "
                "to restore() with the same label")
    O.engines = eng
    for e, label in zip(engines, labels):
        p = os.path.join(path, f"{label}.npz")
        if os.path.exists(p) and hasattr(e, "restore_state"):
            with np.load(p) as st:
                e.restore_state({k: st[k] for k in st.files})
    return meta


def make_checkpoint_class():
    PyRunner = _runner.yade("yadelbm.CheckpointEngine").PyRunner

    class CheckpointEngine(PyRunner):
        """Saves a checkpoint every iterPeriod DEM steps. Put it FIRST in O.engines: it then saves
        the state between two steps (iteration N about to start, nothing of it done yet), which is
        what O.load resumes from; placed later it would save a half-done step N that the resumed
        run would do again.

        Keywords: folder (str), engines (the labelled engines to save with the scene),
        iterPeriod (DEM steps, integer >= 1), keep (checkpoints kept, default 2), label."""

        def __init__(self, folder=None, engines=(), iterPeriod=None, keep=2, label="checkpoint", **kw):
            PyRunner.__init__(self)
            if not folder or not isinstance(folder, str):
                raise _core.ConfigError(f"folder = {folder!r} is not allowed: a folder name for the checkpoints")
            if not _whole(iterPeriod):
                raise _core.ConfigError(f"iterPeriod = {iterPeriod!r} is not allowed: an integer >= 1 (DEM steps "
                                        "between checkpoints)")
            if not _whole(keep):
                raise _core.ConfigError(f"keep = {keep!r} is not allowed: an integer >= 1 (checkpoints kept)")
            _check_engines(engines)
            for k, v in kw.items():
                setattr(self, k, v)
            self.folder = folder
            self.engines = list(engines)
            self.keep = int(keep)
            self.iterPeriod = int(iterPeriod)
            self.label = label
            self.initRun = False
            self.saved = []
            _runner.register(self)

        def checkpoint_state(self):
            return {"saved": np.array(len(self.saved))}

        def restore_state(self, st):
            pass

        def _run(self):
            self.saved.append(save(self.folder, self.engines, self.keep))

    return CheckpointEngine


__getattr__ = _lazy.class_getattr(__name__, "CheckpointEngine", make_checkpoint_class)
