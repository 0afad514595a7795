"""Checkpoint and restart of a coupled run: YADE's scene (O.save) together with the fluid state and
the analyzers' histories, written atomically and verified.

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

Verified when written: YADE's scene file is read back to its end (a whole gzip stream, CRC and
length checked, holding a boost archive: a 0-byte or cut file from a full disk is caught), each
engine's .npz is opened again (its directory and arrays), and meta.json records the size and
SHA-256 of every file. A checkpoint that fails is removed and CheckpointError names the file;
the previous checkpoint and LATEST stay as they were.
Verified when restored, before anything of the current scene is touched: meta.json whole, every
file present with its recorded size and checksum, a state for every saved engine, the saved
scene's package engines among those passed. All or nothing: an error (CheckpointError, naming
the checkpoint, the file and what is wrong) leaves O.bodies, O.iter and the engines as they were.
latest() uses LATEST when it names a checkpoint that verifies; otherwise it warns
(CheckpointWarning, naming what it skipped and why) and returns the newest one that verifies.

Results are not replaced without a word: save() refuses a folder that holds anything other than
checkpoints, or checkpoints that this process did not write or restore from (another run's),
unless overwrite=True (the other files are then left as they are; another run's checkpoints
count as this run's: replaced at the same iteration, rotated out by `keep`).

Strings in an engine's state (a str, a list of str, a numpy str or object array of str) are
stored as UTF-8 bytes with their lengths and come back whole, as a numpy str array of the width
of the longest (npz cannot hold object arrays without pickle; a fixed-width dtype chosen by the
engine would cut them).

The engines to save must carry a YADE label (it names their file and finds them again in the
loaded scene). YADE saves PyRunner subclasses as plain PyRunners with their command strings, and
such a command calls the engine through the registry of the process that wrote it
(yadelbm._runner). restore() therefore puts the live engines passed to it in place of those
PyRunners, with their iteration counters, so the run continues on the same schedule, and refuses
a saved scene with a package engine that was not passed to it. In double precision a resumed run
continues bit for bit like an uninterrupted one (tests/yade/test_checkpoint.py).
"""
import gzip
import hashlib
import json
import os
import re
import shutil
import warnings
import zipfile
import zlib

import numpy as np

from . import _core, _lazy, _runner

# The command of a package engine saved by YADE as a plain PyRunner: it only works again once
# restore() has put the live engine in its place.
_PACKAGE_COMMAND = re.compile(r"__import__\('yadelbm[.\w]*'\)")
_CKPT = re.compile(r"ckpt-\d{12}")
_OWN_ENTRY = re.compile(r"ckpt-\d{12}(\.partial)?|LATEST(\.tmp)?")
SCENE = "scene.yade.gz"
META = "meta.json"
FORMAT = 2
# The start of a boost binary archive (what YADE's O.save writes inside the gzip stream).
_ARCHIVE_TAG = b"serialization::archive"
# Keys of the encoded strings in an engine's .npz: <key> holds the UTF-8 bytes of all items.
_STR_LEN, _STR_SHAPE = "__strlen__", "__strshape__"

# The folders (real paths) this process saved checkpoints into or restored one from: its own.
_OWNED = set()


class CheckpointError(_core.ConfigError):
    """A checkpoint that cannot be written whole, or one that is incomplete or damaged (a file
    missing, cut or changed): the message names the checkpoint, the file and what is wrong. A
    ConfigError (a ValueError)."""


class CheckpointWarning(UserWarning):
    """latest() skipped a checkpoint (or LATEST) that does not verify; the message says which and why."""


def _O():
    return _runner.yade("yadelbm.checkpoint").O


def _save_scene(path):
    """YADE's O.save (a function of its own so that the tests can make it fail as a full disk would)."""
    _O().save(path)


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


def _digest(path):
    """(size in bytes, SHA-256 hex) of the file as read back."""
    h, n = hashlib.sha256(), 0
    with open(path, "rb") as f:
        while True:
            b = f.read(1 << 20)
            if not b:
                break
            h.update(b)
            n += len(b)
    return n, h.hexdigest()


def _listing(names, most=6):
    shown = ", ".join(names[:most])
    return shown + (f", ... ({len(names)} in all)" if len(names) > most else "")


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


# ---------------------------------------------------------------------- strings in the states
def _strings(value):
    """(list of str, shape) when value is a str, a sequence of str or a numpy str/object array
    of str; None otherwise."""
    if isinstance(value, str):
        return [value], ()
    if isinstance(value, np.ndarray):
        a = value
    elif isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
        a = np.empty(len(value), dtype=object)
        a[:] = list(value)
    else:
        return None
    if a.dtype.kind == "U" or (a.dtype.kind == "O" and all(isinstance(v, str) for v in a.ravel().tolist())):
        return [str(v) for v in a.ravel().tolist()], a.shape
    return None


def _encode(label, state):
    """The arrays to write for an engine's state, and the keys holding strings."""
    out, strings = {}, []
    for k, v in state.items():
        if not isinstance(k, str) or not k or k.startswith("__"):
            raise _core.ConfigError(f"engines: {label}.checkpoint_state() key {k!r} is not allowed: a name not "
                                    "starting with '__'")
        s = _strings(v)
        if s is not None:
            items, shape = s
            raw = [x.encode("utf-8") for x in items]
            out[k] = np.frombuffer(b"".join(raw), dtype=np.uint8).copy()
            out[_STR_LEN + k] = np.array([len(b) for b in raw], dtype=np.int64)
            out[_STR_SHAPE + k] = np.array(shape, dtype=np.int64)
            strings.append(k)
            continue
        a = np.asarray(v)
        if a.dtype.kind == "O":
            raise _core.ConfigError(f"engines: {label}.checkpoint_state()[{k!r}] is an object array "
                                    f"({a.dtype}, shape {a.shape}): a .npz holds it only with pickle; give numbers, "
                                    "strings or lists of strings")
        out[k] = a
    return out, strings


def _decode(z, strings):
    """The state read from an open npz z: the encoded strings back as numpy str arrays."""
    st = {}
    for k in z.files:
        if k.startswith("__"):
            continue
        if k in strings:
            raw, lens = z[k].tobytes(), z[_STR_LEN + k]
            shape = tuple(int(v) for v in z[_STR_SHAPE + k])
            items, pos = [], 0
            for n in lens:
                items.append(raw[pos:pos + int(n)].decode("utf-8"))
                pos += int(n)
            a = np.array(items, dtype=str) if items else np.array([], dtype=str)
            st[k] = a.reshape(shape)
        else:
            st[k] = z[k]
    return st


# ---------------------------------------------------------------------- verification
def scene_problem(path):
    """None when path is a YADE scene file (O.save to .yade.gz) read back whole: a gzip stream to its
    end (CRC and length checked) opening with a boost archive header; otherwise what is wrong
    ("empty (0 bytes)...", "not a whole gzip file...", ...). Also used for the prepared samples."""
    if not os.path.isfile(path):
        return "missing"
    size = os.path.getsize(path)
    if size == 0:
        return "empty (0 bytes): YADE's O.save wrote nothing (disk full?)"
    try:
        with gzip.open(path, "rb") as f:
            head = f.read(64)
            n = len(head)
            while True:
                b = f.read(1 << 20)
                if not b:
                    break
                n += len(b)
    except (OSError, EOFError, zlib.error) as e:
        return f"not a whole gzip file ({size} bytes: {e}; cut by a full disk or a crash?)"
    if _ARCHIVE_TAG not in head:
        return f"no YADE scene inside ({n} bytes unpacked, no '{_ARCHIVE_TAG.decode()}' header)"
    return None


def _npz_problem(path, keys=None):
    """None when path opens as an .npz whose members all read with their CRC (and are the given
    keys, if any); otherwise what is wrong. Reads in chunks: no array is held in memory."""
    if not os.path.isfile(path):
        return "missing"
    try:
        with zipfile.ZipFile(path) as z:
            bad = z.testzip()
            names = [n[:-4] if n.endswith(".npy") else n for n in z.namelist()]
    except (zipfile.BadZipFile, OSError, EOFError, zlib.error, ValueError) as e:
        return f"not a readable .npz ({os.path.getsize(path)} bytes: {e})"
    if bad is not None:
        return f"its array {bad!r} fails its CRC check"
    if keys is not None and set(names) != set(keys):
        return f"holds {sorted(names)}, written {sorted(keys)}"
    return None


def _read_meta(path):
    """(meta, None) or (None, what is wrong) for the checkpoint folder path."""
    p = os.path.join(path, META)
    if not os.path.isdir(path):
        return None, "no such folder"
    if not os.path.isfile(p):
        return None, f"{META} is missing (not a complete checkpoint)"
    try:
        with open(p) as f:
            meta = json.load(f)
    except (OSError, ValueError) as e:
        return None, f"{META} is not readable JSON ({e})"
    if not isinstance(meta, dict) or not isinstance(meta.get("engines"), list) or "iter" not in meta:
        return None, f"{META} lacks iter and engines (not a checkpoint's)"
    return meta, None


def _verify(path):
    """(meta, None) when the checkpoint at path is complete and unchanged; (meta or None, what is
    wrong) otherwise. Checkpoints of format 2 and later: every file of meta["files"] present with
    its size and SHA-256, and a state file for every saved engine. Older ones (no checksums): the
    scene read back whole and every engine's .npz readable."""
    meta, problem = _read_meta(path)
    if problem:
        return meta, problem
    files = meta.get("files")
    if files is None:  # written before the checksums (format 1)
        problem = scene_problem(os.path.join(path, SCENE))
        if problem:
            return meta, f"{SCENE}: {problem}"
        for label in meta["engines"]:
            problem = _npz_problem(os.path.join(path, f"{label}.npz"))
            if problem:
                return meta, f"{label}.npz: {problem}"
        return meta, None
    if not isinstance(files, dict) or SCENE not in files:
        return meta, f"{META}: its list of files lacks {SCENE}"
    for label in meta["engines"]:
        if f"{label}.npz" not in files:
            return meta, f"{META}: no {label}.npz among its files for the saved engine {label!r}"
    for name, rec in sorted(files.items()):
        p = os.path.join(path, name)
        if not os.path.isfile(p):
            return meta, f"{name} is missing"
        size = os.path.getsize(p)
        if size != rec.get("size"):
            return meta, f"{name} has {size} bytes, {rec.get('size')} written (cut or replaced)"
        _, h = _digest(p)
        if h != rec.get("sha256"):
            return meta, f"{name}: SHA-256 {h[:16]}... differs from the {rec.get('sha256', '')[:16]}... written (changed on disk)"
    return meta, None


def verify(path):
    """Checks the checkpoint at path as restore() does before touching the scene; returns its meta
    (a dict) or raises CheckpointError naming the checkpoint, the file and what is wrong."""
    meta, problem = _verify(path)
    if problem:
        raise CheckpointError(f"checkpoint {path}: {problem}")
    return meta


# ---------------------------------------------------------------------- save
def _check_folder(folder, overwrite):
    """Refuses a folder holding other results than this process's checkpoints (unless overwrite)."""
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise CheckpointError(f"folder = {folder!r} is a file, not a folder: give a folder for the checkpoints")
    if overwrite or os.path.realpath(folder) in _OWNED or not os.path.isdir(folder):
        return
    entries = sorted(os.listdir(folder))
    other = [e for e in entries if not _OWN_ENTRY.fullmatch(e)]
    if other:
        raise CheckpointError(
            f"folder = {folder!r} holds {len(other)} entries that are not checkpoints ({_listing(other)}): "
            "choose a new or empty folder for the checkpoints, or pass overwrite=True to write them next to "
            "these (which are left as they are)")
    done = [e for e in entries if _CKPT.fullmatch(e)]
    if done:
        raise CheckpointError(
            f"folder = {folder!r} holds the checkpoints of another run ({_listing(done[::-1])}), not restored "
            "in this process: saving would replace them (same iteration) or delete them (keep). Resume from "
            "them (restore(latest(folder), engines)), choose a new folder, or pass overwrite=True")


def save(folder, engines=(), keep=2, overwrite=False):
    """Writes a checkpoint of the scene and of the given engines into folder and verifies it;
    returns its path. Refuses (CheckpointError) a folder holding anything other than this
    process's checkpoints unless overwrite=True, and a checkpoint that did not write whole (a full
    disk): it is then removed, and the previous one and LATEST stay as they were."""
    O = _O()
    labels = _check_engines(engines)
    if not _whole(keep):
        raise _core.ConfigError(f"keep = {keep!r} is not allowed: an integer >= 1 (checkpoints kept)")
    if not isinstance(overwrite, bool):
        raise _core.ConfigError(f"overwrite = {overwrite!r} is not allowed: True or False")
    _check_folder(folder, overwrite)
    encoded = [_encode(label, e.checkpoint_state()) for e, label in zip(engines, labels)]
    final = os.path.join(folder, f"ckpt-{O.iter:012d}")
    tmp = final + ".partial"
    try:
        os.makedirs(folder, exist_ok=True)
        shutil.rmtree(tmp, ignore_errors=True)
        os.makedirs(tmp)
    except OSError as e:
        raise CheckpointError(f"checkpoint {final}: cannot create {tmp} ({e.strerror or e}); not saved") from e

    def fail(what):
        shutil.rmtree(tmp, ignore_errors=True)
        prev = _read_latest(folder)[0]
        raise CheckpointError(f"checkpoint {final}: {what}; not saved (removed), the latest checkpoint is "
                              f"still {prev or 'none'}")

    scene = os.path.join(tmp, SCENE)
    try:
        _save_scene(scene)
    except Exception as e:
        fail(f"YADE's O.save of {SCENE} failed ({type(e).__name__}: {e})")
    problem = scene_problem(scene)
    if problem:
        fail(f"{SCENE} read back: {problem}")
    names = [SCENE]
    for (arrays, _), label in zip(encoded, labels):
        name = f"{label}.npz"
        p = os.path.join(tmp, name)
        try:
            with open(p, "wb") as f:
                np.savez(f, **arrays)
        except OSError as e:
            fail(f"writing {name}: {e}")
        problem = _npz_problem(p, arrays.keys())
        if problem:
            fail(f"{name} read back: {problem}")
        names.append(name)
    files = {}
    try:
        for name in names:
            p = os.path.join(tmp, name)
            _fsync_file(p)
            size, h = _digest(p)
            files[name] = {"size": size, "sha256": h}
        scene_engines = [{"label": getattr(e, "label", "") or "",
                          "package": bool(_PACKAGE_COMMAND.search(getattr(e, "command", "") or ""))}
                         for e in O.engines]
        meta = {"format": FORMAT, "iter": int(O.iter), "time": float(O.time), "engines": labels,
                "strings": {label: s for (_, s), label in zip(encoded, labels) if s},
                "scene_engines": scene_engines, "files": files}
        meta_p = os.path.join(tmp, META)
        with open(meta_p, "w") as f:
            json.dump(meta, f, indent=1)
            f.flush()
            os.fsync(f.fileno())
    except OSError as e:
        fail(f"{e}")
    back, problem = _read_meta(tmp)
    if problem or back != meta:
        fail(f"{META} read back: {problem or 'differs from what was written'}")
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
    _OWNED.add(os.path.realpath(folder))
    done = sorted(d for d in os.listdir(folder) if _CKPT.fullmatch(d))
    for d in done[:-int(keep)]:
        shutil.rmtree(os.path.join(folder, d), ignore_errors=True)
    for d in os.listdir(folder):
        if d.endswith(".partial") and _OWN_ENTRY.fullmatch(d):
            shutil.rmtree(os.path.join(folder, d), ignore_errors=True)
    return final


# ---------------------------------------------------------------------- latest
def _read_latest(folder):
    """(name in LATEST, None) or (None, what is wrong with LATEST)."""
    p = os.path.join(folder, "LATEST")
    if not os.path.isfile(p):
        return None, "LATEST is missing"
    try:
        with open(p) as f:
            name = f.read().strip()
    except (OSError, UnicodeDecodeError) as e:
        return None, f"LATEST is not readable ({e})"
    if not name:
        return None, "LATEST is empty"
    if not _CKPT.fullmatch(name):
        return None, f"LATEST names {name[:60]!r}, not a checkpoint"
    return name, None


def latest(folder):
    """The newest complete checkpoint in folder (its path), or None when folder holds none.
    LATEST's checkpoint when it verifies; otherwise the newest checkpoint that verifies, with a
    CheckpointWarning naming what was skipped and why. CheckpointError when folder holds
    checkpoints and none verifies."""
    if not os.path.isdir(folder):
        return None
    names = sorted((d for d in os.listdir(folder) if _CKPT.fullmatch(d)), reverse=True)
    name, problem = _read_latest(folder)
    if not names and name is None:
        return None
    skipped = []
    if name is None:
        skipped.append(problem)
    elif not os.path.isdir(os.path.join(folder, name)):
        skipped.append(f"LATEST names {name}, which is missing")
    else:
        _, problem = _verify(os.path.join(folder, name))
        if problem is None:
            return os.path.join(folder, name)
        skipped.append(f"{name} (named by LATEST): {problem}")
    for n in names:
        if n == name:
            continue
        path = os.path.join(folder, n)
        _, problem = _verify(path)
        if problem is None:
            warnings.warn(f"checkpoint.latest({folder!r}): skipped {'; '.join(skipped)}; using {n}, the newest "
                          "complete checkpoint", CheckpointWarning, stacklevel=2)
            return path
        skipped.append(f"{n}: {problem}")
    raise CheckpointError(f"checkpoint.latest({folder!r}): no complete checkpoint: {'; '.join(skipped)}. Move "
                          "the folder away (or remove it) to start the run anew")


# ---------------------------------------------------------------------- restore
def restore(path, engines=()):
    """Loads the checkpoint at path: O.load of its scene, then each engine's state from
    <label>.npz, and puts the engines in place of the plain PyRunners YADE saved for them in
    O.engines (found by label). Every package engine of the saved scene must be among `engines`:
    its saved command only runs the engine it was built for in the process that wrote it; every
    engine passed with a state of its own (restore_state) must have one in the checkpoint.

    All or nothing: the checkpoint is verified first (every file present, with its recorded size
    and SHA-256, the states read, the engines matched); CheckpointError names the checkpoint, the
    file and what is wrong, and the current scene is left as it was. Returns the checkpoint's meta
    (iter, time, engines, ...)."""
    O = _O()
    labels = _check_engines(engines, saving=False)
    meta, problem = _verify(path)
    if problem:
        raise CheckpointError(f"checkpoint {path}: {problem}; nothing restored (the scene is as it was)")
    saved = list(meta["engines"])
    for e, label in zip(engines, labels):
        if label not in saved and hasattr(e, "restore_state") and not getattr(e, "_no_state", False):
            raise CheckpointError(
                f"checkpoint {path}: holds no state for engine {label!r} (saved: {saved}): it would start again "
                "from its initial state; pass it to the CheckpointEngine's engines when saving. Nothing restored")
    scene_engines = meta.get("scene_engines")
    if scene_engines is not None:
        in_scene = [s.get("label", "") for s in scene_engines]
        for label in labels:
            if label not in in_scene:
                raise CheckpointError(f"checkpoint {path}: no engine labelled {label!r} in the saved scene (labels: "
                                      f"{[s for s in in_scene if s]}). Nothing restored")
        for k, s in enumerate(scene_engines):
            if s.get("package") and s.get("label", "") not in labels:
                raise CheckpointError(
                    f"checkpoint {path}: the saved scene's engine {k}, label {s.get('label') or '(no label)'}, is a "
                    f"yadelbm engine that is not in engines = {labels}: build it again and pass it to restore() with "
                    "the same label. Nothing restored")
    states = {}
    strings = meta.get("strings", {})
    for e, label in zip(engines, labels):
        if label in saved and hasattr(e, "restore_state"):
            p = os.path.join(path, f"{label}.npz")
            try:
                with np.load(p) as z:
                    states[label] = _decode(z, strings.get(label, []))
            except Exception as err:
                raise CheckpointError(f"checkpoint {path}: {label}.npz is not readable ({type(err).__name__}: "
                                      f"{err}). Nothing restored") from err
    try:
        O.load(os.path.join(path, SCENE))
    except Exception as err:  # not seen once the checksums match; said plainly if it happens
        raise CheckpointError(f"checkpoint {path}: YADE's O.load of {SCENE} failed ({type(err).__name__}: {err}) "
                              "although the file is as written: the scene may be partly replaced, rebuild it") from err
    eng = list(O.engines)
    saved_at = {getattr(e, "label", ""): k for k, e in enumerate(eng)}
    replaced = set()
    for e, label in zip(engines, labels):
        k = saved_at.get(label)
        if k is None:
            raise CheckpointError(f"checkpoint {path}: no engine labelled {label!r} in the saved scene")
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
            raise CheckpointError(
                f"checkpoint {path}: the saved scene's engine {k}, label {label}, is a yadelbm engine "
                f"(command {old.command!r}) that is not in engines = {labels}: build it again and pass it "
                "to restore() with the same label")
    O.engines = eng
    for e, label in zip(engines, labels):
        if label in states:
            e.restore_state(states[label])
    _OWNED.add(os.path.realpath(os.path.dirname(os.path.normpath(os.path.abspath(path)))))
    return meta


def make_checkpoint_class():
    PyRunner = _runner.yade("yadelbm.CheckpointEngine").PyRunner

    class CheckpointEngine(PyRunner):
        """Saves a checkpoint every iterPeriod DEM steps. Put it FIRST in O.engines: it then saves
        the state between two steps (iteration N about to start, nothing of it done yet), which is
        what O.load resumes from; placed later it would save a half-done step N that the resumed
        run would do again.

        Keywords: folder (str), engines (the labelled engines to save with the scene),
        iterPeriod (DEM steps, integer >= 1), keep (checkpoints kept, default 2), overwrite
        (default False: a folder holding other files than checkpoints is refused here, one with
        another run's checkpoints at the first save unless this process restored from it), label."""

        _no_state = True  # its restore_state() has nothing to restore

        def __init__(self, folder=None, engines=(), iterPeriod=None, keep=2, overwrite=False, label="checkpoint",
                     **kw):
            PyRunner.__init__(self)
            if not folder or not isinstance(folder, str):
                raise _core.ConfigError(f"folder = {folder!r} is not allowed: a folder name for the checkpoints")
            if not _whole(iterPeriod):
                raise _core.ConfigError(f"iterPeriod = {iterPeriod!r} is not allowed: an integer >= 1 (DEM steps "
                                        "between checkpoints)")
            if not _whole(keep):
                raise _core.ConfigError(f"keep = {keep!r} is not allowed: an integer >= 1 (checkpoints kept)")
            if not isinstance(overwrite, bool):
                raise _core.ConfigError(f"overwrite = {overwrite!r} is not allowed: True or False")
            _check_engines(engines)
            if not overwrite and os.path.isdir(folder):
                other = [e for e in sorted(os.listdir(folder)) if not _OWN_ENTRY.fullmatch(e)]
                if other:
                    _check_folder(folder, False)  # refuses, naming them
            elif os.path.exists(folder) and not os.path.isdir(folder):
                _check_folder(folder, overwrite)
            for k, v in kw.items():
                setattr(self, k, v)
            self.folder = folder
            self.engines = list(engines)
            self.keep = int(keep)
            self.overwrite = overwrite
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
            self.saved.append(save(self.folder, self.engines, self.keep, self.overwrite))

    return CheckpointEngine


__getattr__ = _lazy.class_getattr(__name__, "CheckpointEngine", make_checkpoint_class)
