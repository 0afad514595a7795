"""The erosion tracker: a YADE engine that records the fines leaving the sample and erases them.

    tracker = yadelbm.scenes.ErosionTracker(fines=fine_ids, coarse=coarse_ids, lo=lo, hi=hi,
                                            iterPeriod=200, label="tracker")
    O.engines = O.engines + [tracker]
    ...
    tracker.records        # [(id, time_s, mass_kg, exit_face), ...] in the order of erosion
    tracker.eroded_mass()  # kg

Every iterPeriod DEM steps, a fine whose centre lies beyond a face of the box [lo, hi] has left
the sample (the fluid no longer acts on it): it is recorded with the time, its mass and the face
it crossed ("+x", "-y", ...; the last axis beyond which it lies), passed to the `recorder`
(a DetachmentRecorder's eroded(id, face)) if one is set, and erased. A coarse grain beyond a face
is only counted (`coarse_outside`): the permeable walls must hold every one.

The state (records, the fines still tracked, the coarse grains seen outside) goes with a
checkpoint: give the tracker a label and pass it to yadelbm.CheckpointEngine(engines=[...]) and
yadelbm.checkpoint.restore(..., engines=[...]) (checkpoint_state / restore_state).
"""
import numpy as np

from .. import ConfigError, _lazy, _runner

FACES = ("+x", "-x", "+y", "-y", "+z", "-z")


def make_tracker_class():
    yade = _runner.yade("yadelbm.scenes.ErosionTracker")
    PyRunner = yade.PyRunner
    O = yade.O

    class ErosionTracker(PyRunner):
        """Records (id, time, mass, exit face) of the fines beyond the faces of the box [lo, hi] and
        erases them, every iterPeriod DEM steps.

        Keywords:
          fines: body ids of the fines to track (spheres; erased ones are dropped).
          coarse: body ids of the coarse grains to watch (counted when outside, never erased).
          lo, hi: the box's lower and upper corners (m), e.g. the walls' inner faces.
          iterPeriod: DEM steps between checks (integer >= 1; default 200).
          recorder: an object with eroded(id, face), told before a grain is erased (optional;
            may be set later as tracker.recorder).
          label: YADE label (needed to checkpoint it).
        """

        def __init__(self, fines=(), coarse=(), lo=None, hi=None, iterPeriod=200, recorder=None, **kw):
            PyRunner.__init__(self)
            for k, v in kw.items():
                setattr(self, k, v)
            try:
                box = [np.array([float(v) for v in c], dtype=float) for c in (lo, hi)]
            except (TypeError, ValueError):
                box = None
            if box is None or any(c.shape != (3,) for c in box) or not np.all(box[1] > box[0]):
                raise ConfigError(f"lo, hi = {lo!r}, {hi!r} is not allowed: the box's corners in m, "
                                  "three numbers each, hi > lo")
            if isinstance(iterPeriod, bool) or int(iterPeriod) != iterPeriod or int(iterPeriod) < 1:
                raise ConfigError(f"iterPeriod = {iterPeriod!r} is not allowed: an integer >= 1 "
                                  "(DEM steps between checks)")
            for name, ids in (("fines", fines), ("coarse", coarse)):
                try:
                    ok = [int(i) == i for i in ids]
                except (TypeError, ValueError):
                    ok = [False]
                if not all(ok):
                    raise ConfigError(f"{name} = {ids!r} is not allowed: a list of integer body ids")
                for i in ids:
                    if i < 0 or i >= len(O.bodies) or O.bodies[int(i)] is None \
                            or not isinstance(O.bodies[int(i)].shape, yade.Sphere):
                        raise ConfigError(f"{name}: id {i!r} is not allowed: ids of existing spheres")
            self.lo, self.hi = box
            self.iterPeriod = int(iterPeriod)
            # Body ids only: a Python Body of an erased body must not be touched again.
            self.fines = [int(i) for i in fines]
            self.coarse = [int(i) for i in coarse]
            self.coarse_passed = set()
            self.records = []
            self.recorder = recorder
            _runner.register(self)

        def _run(self):
            out_lo, out_hi = self.lo, self.hi
            for i in self.fines:
                b = O.bodies[i]
                if b is None:
                    continue
                x = b.state.pos
                face = None
                for k in range(3):
                    if x[k] > out_hi[k]:
                        face = "+" + "xyz"[k]
                    elif x[k] < out_lo[k]:
                        face = "-" + "xyz"[k]
                if face:
                    self.records.append((i, O.time, b.state.mass, face))
                    if self.recorder is not None:
                        self.recorder.eroded(i, face)
                    O.bodies.erase(i)
            self.fines[:] = [i for i in self.fines if O.bodies[i] is not None]
            for i in self.coarse:
                x = O.bodies[i].state.pos
                if any(x[k] > out_hi[k] or x[k] < out_lo[k] for k in range(3)):
                    self.coarse_passed.add(i)

        # ------------------------------------------------------------------ results
        def take(self):
            """Returns the records so far and starts a new list (e.g. fines released before the
            flow, counted apart from those eroded by it)."""
            taken, self.records = self.records, []
            return taken

        def eroded_mass(self):
            """Mass of the recorded fines (kg)."""
            return sum(r[2] for r in self.records)

        @property
        def coarse_outside(self):
            """Number of coarse grains seen outside the box."""
            return len(self.coarse_passed)

        def faces(self):
            """{face: number of recorded fines}, faces sorted."""
            return {f: sum(1 for r in self.records if r[3] == f) for f in sorted(set(r[3] for r in self.records))}

        # ------------------------------------------------------------------ checkpoint
        def checkpoint_state(self):
            r = self.records
            return {"fines": np.array(self.fines, dtype=np.int64),
                    "coarse_passed": np.array(sorted(self.coarse_passed), dtype=np.int64),
                    "record_ids": np.array([x[0] for x in r], dtype=np.int64),
                    "record_times": np.array([x[1] for x in r], dtype=float),
                    "record_masses": np.array([x[2] for x in r], dtype=float),
                    "record_faces": [str(x[3]) for x in r],  # strings: stored whole by yadelbm.checkpoint
                    "box": np.array([self.lo, self.hi])}

        def restore_state(self, st):
            self.fines = [int(i) for i in st["fines"]]
            self.coarse_passed = set(int(i) for i in st["coarse_passed"])
            self.records = [(int(i), float(t), float(m), str(f)) for i, t, m, f in
                            zip(st["record_ids"], st["record_times"], st["record_masses"], st["record_faces"])]
            self.lo, self.hi = np.array(st["box"][0]), np.array(st["box"][1])

    return ErosionTracker


__getattr__ = _lazy.class_getattr(__name__, "ErosionTracker", make_tracker_class)
