"""Detachment analyzers: an engine for O.engines that records, for every candidate grain (the
fines), its position, the fluid force on it and its contact indices (CR, Delta, CN, and the signs
of the sliding index P of its contacts) at a set period during the suffusion stage, keeps the
history of each grain until it is known whether it erodes, and writes the paper's figures.

    rec = yadelbm.DetachmentRecorder(ids=fine_ids, lbm=lbm, iterPeriod=310, label="detach")
    O.engines = O.engines + [rec]     # after NewtonIntegrator
    ...
    rec.eroded(body_id, face)         # call before erasing a grain that left through a face
    ...
    rec.save("out/run")               # detachment.npz, eroded_critical.csv, figures, report

The indices come from the C++ core (yadelbm._analysis.particle_indices): see doc/detachment.md
for the conventions. The contact forces are read from YADE's interactions (Hertz-Mindlin:
MindlinPhys on ScGeom); normalForce and shearForce act on id2, geom.normal points from id1 to
id2. Only sphere-sphere and wall-sphere contacts with a MindlinPhys (or any phys with kn, ks,
tangensOfFrictionAngle, normalForce, shearForce) are used.

Critical time of an eroded grain: the time of the last record at which it still had a loaded
contact (CN > 0), given that it had none in any later record before it left. A grain that still
had contacts at its last record before leaving gets that record. A grain that never had a
contact in any record has no critical time (it was free from the start of the recording).
"""
import csv
import math
import numbers
import os
import time
import warnings

import numpy as np

from . import _analysis, _core, _lazy, _runner
from .engine_settings import refuse_unknown

# The recorder's own keywords.
KEYWORDS = ("ids", "lbm", "iterPeriod", "fn_min", "max_records", "verbose")


def _bad(name, value, allowed):
    raise _core.ConfigError(f"{name} = {value!r} is not allowed: {allowed}")


def _whole(value):
    """value as an int if it is a whole number (not a bool), else None."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return None
    try:
        return int(value) if int(value) == value else None
    except (TypeError, ValueError, OverflowError):
        return None


def _listed(ids):
    return ", ".join(str(i) for i in ids[:10]) + (", ..." if len(ids) > 10 else "")


def make_recorder_class():
    yade = _runner.yade("yadelbm.DetachmentRecorder")
    PyRunner = yade.PyRunner
    O = yade.O

    class DetachmentRecorder(PyRunner):
        """Records detachment indicators of candidate grains every iterPeriod DEM steps.

        Keywords:
          ids: body ids of the candidate grains (the fines), a non-empty list of spheres.
          lbm: the LBMEngine that gives the fluid force on each grain (required).
          iterPeriod: DEM steps between records (integer >= 1; default 500).
          fn_min: contacts with a normal force <= fn_min (N) are unloaded (default 0).
          max_records: refuse to grow the history beyond this many records (default 100000).
          verbose: print warnings (default True).
          label and YADE's other PyRunner attributes (not command); any other keyword is refused
          with the nearest valid name.

        Each candidate must be an existing sphere, once, and coupled by lbm when it is an
        LBMEngine with ids or mask (ConfigError at construction otherwise). A candidate erased
        without eroded() or forget() is dropped from the candidates at the next record, with a
        warning naming it (rec.dropped: (id, time)); it is recorded as absent from then on and is
        not counted as eroded.
        """

        def __init__(self, ids=None, lbm=None, iterPeriod=500, fn_min=0.0, max_records=100000,
                     verbose=True, **kw):
            PyRunner.__init__(self)
            yade_attributes = tuple(a for a in dir(PyRunner) if not a.startswith("_") and a != "command")
            refuse_unknown("DetachmentRecorder", kw, KEYWORDS, yade_attributes,
                           "and YADE's PyRunner attributes (label, dead, ...; command is the recorder's own)")
            if ids is None:
                _bad("ids", ids, "give the body ids of the candidate grains (a non-empty list)")
            if isinstance(ids, (str, bytes)) or not hasattr(ids, "__iter__"):
                _bad("ids", ids, "a list of integer body ids")
            ids = list(ids)
            for i in ids:
                if _whole(i) is None:
                    _bad("ids", ids if len(ids) <= 10 else "[...]", f"a list of integer body ids ({i!r} is not one)")
            ids = [int(i) for i in ids]
            if not ids:
                _bad("ids", ids, "a non-empty list of body ids")
            negative = [i for i in ids if i < 0]
            if negative:
                raise _core.ConfigError(f"ids: body {negative[0]} is not allowed: body ids are >= 0")
            seen, repeated = set(), []
            for i in ids:
                if i in seen and i not in repeated:
                    repeated.append(i)
                seen.add(i)
            if repeated:
                raise _core.ConfigError(f"ids: bodies {_listed(repeated)} given more than once; each body id once")
            Sphere = yade.Sphere
            nb = len(O.bodies)
            for i in ids:
                b = O.bodies[i] if i < nb else None
                if b is None:
                    held = f"ids 0 to {nb - 1}" if nb else "no body"
                    raise _core.ConfigError(f"ids: body {i} is not allowed: no body has id {i} (O.bodies holds "
                                            f"{held}, erased ones excepted); ids of existing spherical bodies")
                if not isinstance(b.shape, Sphere):
                    raise _core.ConfigError(f"ids: body {i} is not allowed: it is a {type(b.shape).__name__}, not a "
                                            "sphere; ids of existing spherical bodies")
            if lbm is None or not hasattr(lbm, "fluid_forces_by_id"):
                _bad("lbm", lbm, "the yadelbm.LBMEngine of the scene (it gives the fluid forces)")
            self._check_coupled(ids, lbm)
            period = _whole(iterPeriod)
            if period is None or period < 1:
                _bad("iterPeriod", iterPeriod, "an integer >= 1 (DEM steps between records)")
            if isinstance(fn_min, (bool, np.bool_)) or not (isinstance(fn_min, numbers.Real) and math.isfinite(fn_min)
                                                            and fn_min >= 0):
                _bad("fn_min", fn_min, "a finite force >= 0 in N")
            records = _whole(max_records)
            if records is None or records < 1:
                _bad("max_records", max_records, "an integer >= 1")
            if not isinstance(verbose, (bool, np.bool_)):
                _bad("verbose", verbose, "True or False")
            for k, v in kw.items():
                setattr(self, k, v)  # label and the other PyRunner attributes
            iterPeriod, max_records = period, records
            self.ids = np.array(ids, dtype=np.int64)
            self.n = len(ids)
            self.row = {int(i): k for k, i in enumerate(ids)}
            self.lbm = lbm
            self.fn_min = float(fn_min)
            self.max_records = int(max_records)
            self.verbose = bool(verbose)
            self.iterPeriod = int(iterPeriod)
            self.alive = np.ones(self.n, dtype=bool)
            self.times = []
            self.pos, self.ffluid, self.cr, self.delta, self.cn = [], [], [], [], []
            self.p_neg, self.p_pos, self.sliding = [], [], []
            self.eroded_rows = []  # (row, time, face, record index at erosion)
            self.dropped = []  # (id, time): candidates found erased without eroded() or forget()
            self.record_s = 0.0
            self._t0 = None
            self._subdomain = yade.Subdomain()
            _runner.register(self)

        @staticmethod
        def _check_coupled(ids, lbm):
            """With an LBMEngine that couples only some spheres (ids or mask), every candidate must
            be one of them: a candidate the fluid does not couple would be recorded without its
            fluid force."""
            s = getattr(lbm, "settings", None)
            if s is None:
                return
            if s.ids is not None:
                coupled = set(s.ids)
                out = [i for i in ids if i not in coupled]
                why = "not in its ids"
            elif s.mask is not None:
                out = [i for i in ids if not (O.bodies[i].mask & s.mask)]
                why = f"Body.mask & {s.mask} == 0"
            else:
                return
            if out:
                raise _core.ConfigError(
                    f"ids: bodies {_listed(out)} are not allowed: the LBMEngine {getattr(lbm, 'label', '')!r} does "
                    f"not couple them ({why}), so they would be recorded without their fluid force; give "
                    "candidates the fluid couples")

        def _drop_erased(self, rows):
            """Candidates of rows whose body is gone (erased without eroded() or forget()) are
            dropped from the candidates, with a warning naming them; returns the rows left."""
            nb = len(O.bodies)
            bodies = O.bodies
            ids = self.ids[rows]
            gone = [k for k, i in zip(rows.tolist(), ids.tolist()) if i >= nb or bodies[i] is None]
            if not gone:
                return rows
            t = float(O.time)
            gone_ids = [int(self.ids[k]) for k in gone]
            self.alive[gone] = False
            self.dropped.extend((i, t) for i in gone_ids)
            msg = (f"DetachmentRecorder {getattr(self, 'label', '')!r}: candidate bodies {_listed(gone_ids)} were erased "
                   f"without eroded() or forget() (found at DEM step O.iter = {O.iter}); they are dropped from the "
                   "candidates (not counted as eroded; rec.dropped lists them). Call rec.eroded(id, face) or "
                   "rec.forget(id) before O.bodies.erase(id)")
            warnings.warn(msg, stacklevel=2)
            if self.verbose:
                print("DetachmentRecorder warning:", msg)
            return np.flatnonzero(self.alive)

        # ------------------------------------------------------------------ recording
        def eroded(self, body_id, face):
            """Marks grain body_id as eroded through face ("+x", "-z", ...) now; call it before
            the grain is erased. Grains that are not candidates are ignored."""
            k = self.row.get(int(body_id))
            if k is None or not self.alive[k]:
                return
            self.alive[k] = False
            self.eroded_rows.append((k, float(O.time), str(face), len(self.times)))

        def forget(self, body_id):
            """Drops a candidate that is erased without having eroded (e.g. released before the flow)."""
            k = self.row.get(int(body_id))
            if k is not None:
                self.alive[k] = False

        def contacts(self, rows):
            """The contacts of the candidates in rows (alive ones), seen from the candidate
            (doc/detachment.md): returns (owner, fn_on_p, ft_on_p, normal_p_to_q, kn, kt,
            tanphi) with owner the index into rows, sorted by owner. For p = id2: fn = +normalForce,
            ft = +shearForce, n_p->q = -geom.normal; for p = id1 the opposite signs."""
            n = self.n
            row_of = self.row
            alive = self.alive
            local = np.full(n, -1, dtype=np.int64)
            local[rows] = np.arange(len(rows))
            owner, sgn, vecs, scal = [], [], [], []
            for it in O.interactions:
                if not it.isReal:
                    continue
                a = row_of.get(it.id2)
                b = row_of.get(it.id1)
                a = a if a is not None and alive[a] and local[a] >= 0 else None
                b = b if b is not None and alive[b] and local[b] >= 0 else None
                if a is None and b is None:
                    continue
                ph = it.phys
                fn, fs, nn = ph.normalForce, ph.shearForce, it.geom.normal
                v9 = (fn[0], fn[1], fn[2], fs[0], fs[1], fs[2], nn[0], nn[1], nn[2])
                k3 = (ph.kn, ph.ks, ph.tangensOfFrictionAngle)
                for r, sg in ((a, 1.0), (b, -1.0)):
                    if r is not None:
                        owner.append(local[r])
                        sgn.append(sg)
                        vecs.append(v9)
                        scal.append(k3)
            if not owner:
                z = np.zeros((0, 3))
                return np.zeros(0, dtype=np.int64), z, z, z, np.zeros(0), np.zeros(0), np.zeros(0)
            own = np.array(owner, dtype=np.int64)
            order = np.argsort(own, kind="stable")
            own = own[order]
            v = np.array(vecs, dtype=float)[order]
            sg = np.array(sgn)[order, None]
            sc = np.array(scal, dtype=float)[order]
            # A frictionless contact (a wall with friction 0) cannot resist any tangential load:
            # it gets a vanishing tan(phi), hence P < 0 (towards sliding).
            return (own, sg * v[:, 0:3], sg * v[:, 3:6], -sg * v[:, 6:9], sc[:, 0], sc[:, 1],
                    np.maximum(sc[:, 2], 1e-12))

        def _run(self):
            t0 = time.perf_counter()
            if self._t0 is None:
                self._t0 = t0
            if len(self.times) >= self.max_records:
                raise RuntimeError(f"DetachmentRecorder: max_records = {self.max_records} reached; raise it "
                                   "or the iterPeriod")
            rows = self._drop_erased(np.flatnonzero(self.alive))
            ids = self.ids[rows]
            n = self.n
            pos = np.full((n, 3), np.nan, dtype=np.float32)
            ff = np.full((n, 3), np.nan, dtype=np.float32)
            cr = np.full(n, np.nan, dtype=np.float32)
            delta = np.zeros(n, dtype=np.int16)
            cn = np.full(n, -1, dtype=np.int16)  # -1: not present
            p_neg = np.zeros(n, dtype=np.int16)
            p_pos = np.zeros(n, dtype=np.int16)
            sliding = np.zeros(n, dtype=np.int16)
            if len(rows):
                state = np.array(self._subdomain.getStateValuesFromIds(ids.tolist()), dtype=float).reshape(-1, 13)
                pos[rows] = state[:, 0:3]
                f_fluid = self.lbm.fluid_forces_by_id(ids)
                ff[rows] = f_fluid
                own, fn_p, ft_p, n_pq, kn, kt, tanphi = self.contacts(rows)
                offsets = np.zeros(len(rows) + 1, dtype=np.int64)
                np.cumsum(np.bincount(own, minlength=len(rows)), out=offsets[1:])
                res = _analysis.particle_indices(offsets, fn_p, ft_p, n_pq, kn, kt, tanphi, f_fluid,
                                                 fn_min=self.fn_min)
                cr[rows] = res["cr"]
                delta[rows] = res["delta"]
                cn[rows] = res["cn"]
                sliding[rows] = res["sliding"]
                loaded = (res["state"] & _analysis.UNLOADED) == 0
                p = res["p"]
                p_neg[rows] = np.bincount(own[loaded & (p < 0)], minlength=len(rows))
                p_pos[rows] = np.bincount(own[loaded & (p > 0)], minlength=len(rows))
            self.times.append(float(O.time))
            self.pos.append(pos)
            self.ffluid.append(ff)
            self.cr.append(cr)
            self.delta.append(delta)
            self.cn.append(cn)
            self.p_neg.append(p_neg)
            self.p_pos.append(p_pos)
            self.sliding.append(sliding)
            self.record_s += time.perf_counter() - t0

        # ------------------------------------------------------------------ checkpoints
        def checkpoint_state(self):
            """The history as numpy arrays for yadelbm.checkpoint."""
            a = self.arrays()
            er = self.eroded_rows
            return {**{k: v for k, v in a.items() if k != "ids"}, "ids": self.ids, "alive": self.alive,
                    "eroded_row": np.array([e[0] for e in er], dtype=np.int64),
                    "eroded_time": np.array([e[1] for e in er], dtype=float),
                    "eroded_face": [str(e[2]) for e in er],  # stored whole (checkpoint strings)
                    "eroded_record": np.array([e[3] for e in er], dtype=np.int64),
                    "record_s": np.array(self.record_s),
                    "dropped_id": np.array([d[0] for d in self.dropped], dtype=np.int64),
                    "dropped_time": np.array([d[1] for d in self.dropped], dtype=float)}

        def restore_state(self, st):
            if not np.array_equal(np.asarray(st["ids"]), self.ids):
                raise _core.ConfigError("checkpoint: the recorder's candidate ids differ from the checkpoint's")
            self.alive = np.array(st["alive"], dtype=bool)
            self.times = [float(t) for t in st["t"]]
            self.pos = list(st["pos"])
            self.ffluid = list(st["fluid_force"])
            for name in ("cr", "delta", "cn", "p_neg", "p_pos", "sliding"):
                setattr(self, name, list(st[name]))
            self.eroded_rows = [(int(r), float(t), str(f), int(k)) for r, t, f, k in
                                zip(st["eroded_row"], st["eroded_time"], st["eroded_face"], st["eroded_record"])]
            self.record_s = float(st["record_s"])
            if "dropped_id" in st:
                self.dropped = [(int(i), float(t)) for i, t in zip(st["dropped_id"], st["dropped_time"])]

        # ------------------------------------------------------------------ results
        def records(self):
            return len(self.times)

        def cost(self):
            """Recording time in s and as a share of the wall time since the first record."""
            total = (time.perf_counter() - self._t0) if self._t0 else 0.0
            return {"record_s": self.record_s, "wall_s": total, "records": len(self.times),
                    "share": self.record_s / total if total > 0 else 0.0}

        def arrays(self):
            """The history as numpy arrays: t (R,), pos and fluid_force (R, n, 3), cr, delta, cn,
            p_neg, p_pos, sliding (R, n); cn = -1 where the grain was no longer in the scene."""
            st = (lambda a: np.stack(a) if a else np.zeros((0, self.n)))
            return {"t": np.array(self.times), "ids": self.ids,
                    "pos": np.stack(self.pos) if self.pos else np.zeros((0, self.n, 3), np.float32),
                    "fluid_force": np.stack(self.ffluid) if self.ffluid else np.zeros((0, self.n, 3), np.float32),
                    "cr": st(self.cr), "delta": st(self.delta), "cn": st(self.cn),
                    "p_neg": st(self.p_neg), "p_pos": st(self.p_pos), "sliding": st(self.sliding)}

        def critical(self):
            """One entry per eroded grain: id, erosion time and face, index and time of its
            critical record (None if it never had a contact), and the indices there."""
            cn = self.cn
            out = []
            for k, t_er, face, r_er in self.eroded_rows:
                crit = None
                for r in range(min(r_er, len(cn)) - 1, -1, -1):
                    if cn[r][k] > 0:
                        crit = r
                        break
                e = {"id": int(self.ids[k]), "row": k, "eroded_time": t_er, "face": face,
                     "records_before_erosion": r_er, "critical_record": crit,
                     "critical_time": None if crit is None else self.times[crit]}
                if crit is not None:
                    e.update(cn=int(cn[crit][k]), delta=int(self.delta[crit][k]), cr=float(self.cr[crit][k]),
                             p_neg=int(self.p_neg[crit][k]), p_pos=int(self.p_pos[crit][k]),
                             fluid_force=float(np.linalg.norm(self.ffluid[crit][k])))
                out.append(e)
            return out

        def save(self, folder, t0=0.0, title="", flow_direction=None, subsets=None):
            """Writes detachment.npz, detachment_grains.csv, the figures and a text report into
            folder; returns the report's figures as a dict. t0: the time the flow started.
            subsets: {name: ids}, the findings also over the eroded grains among those ids
            (e.g. the ones that start in the paper's central volume), under "findings_of"."""
            from . import detachment_report
            os.makedirs(folder, exist_ok=True)
            arr = self.arrays()
            crit = self.critical()
            np.savez_compressed(os.path.join(folder, "detachment.npz"), t0=t0, **arr,
                                eroded_ids=np.array([c["id"] for c in crit], dtype=np.int64),
                                eroded_time=np.array([c["eroded_time"] for c in crit]),
                                critical_record=np.array([-1 if c["critical_record"] is None else c["critical_record"]
                                                          for c in crit], dtype=np.int64))
            with open(os.path.join(folder, "detachment_grains.csv"), "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(["id", "eroded_time_s", "exit_face", "critical_time_s", "cn", "delta", "cr",
                            "contacts_p_negative", "contacts_p_positive", "fluid_force_n"])
                for c in crit:
                    ct = c["critical_time"]
                    w.writerow([c["id"], c["eroded_time"] - t0, c["face"], "" if ct is None else ct - t0,
                                c.get("cn", ""), c.get("delta", ""), c.get("cr", ""), c.get("p_neg", ""),
                                c.get("p_pos", ""), c.get("fluid_force", "")])
            return detachment_report.write(folder, arr, crit, t0=t0, title=title,
                                           flow_direction=flow_direction, cost=self.cost(), subsets=subsets)

    return DetachmentRecorder


__getattr__ = _lazy.class_getattr(__name__, "DetachmentRecorder", make_recorder_class)
