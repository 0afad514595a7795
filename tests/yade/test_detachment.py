"""Detachment analyzers inside YADE: the sliding index P that DetachmentRecorder computes (C++
core, yadelbm._analysis) from YADE's MindlinPhys and ScGeom matches Eq. 16 evaluated here
directly on the same interactions, and CR, Delta and CN match too. Bad recorder input is refused.
Run headless: yade -n -x tests/yade/test_detachment.py (exit code 0 when all pass).
"""
import math
import os
import sys

import numpy as np
from yade import (O, utils, ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Box_Aabb, InteractionLoop,
                  Ig2_Sphere_Sphere_ScGeom, Ig2_Box_Sphere_ScGeom, Ip2_FrictMat_FrictMat_MindlinPhys,
                  Law2_ScGeom_MindlinPhys_Mindlin, NewtonIntegrator, FrictMat)
import yadelbm
from yadelbm import _analysis

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))  # yade_checks, next to this script
from yade_checks import run_all  # noqa: E402

failures = []


def check(name, measured, reference, tol):
    err = abs(measured - reference)
    ok = err <= tol
    print(f"  {name:55s} measured {measured:.6e}  reference {reference:.6e}  error {err:.3e}  "
          f"tolerance {tol:.1e}  {'PASS' if ok else 'FAIL'}", flush=True)
    if not ok:
        failures.append(name)


class FluidForces:
    """The fluid force input of the recorder for this test: a fixed random force per body (the
    recorder only asks for fluid_forces_by_id)."""

    def __init__(self, seed):
        self.rng = np.random.default_rng(seed)
        self.f = {}

    def fluid_forces_by_id(self, ids):
        return np.array([self.f.setdefault(int(i), self.rng.normal(size=3) * 1e-3) for i in ids])


def eq16(fn_p, ft_p, n_pq, kn, kt, tanphi, m):
    """Eq. 16 straight from its definition (doc/detachment.md)."""
    mi = n_pq / np.linalg.norm(n_pq)
    m = m / np.linalg.norm(m)
    N = -fn_p.dot(mi)
    ft = ft_p - ft_p.dot(mi) * mi
    a = np.linalg.norm(ft)
    if N <= 0:
        return 0.0, False
    if a == 0:
        mt = m - m.dot(mi) * mi
        return -kt * np.linalg.norm(mt) / (tanphi * N), True
    ti = -ft / a
    return (a / N) / tanphi * (kn * m.dot(mi) / N - kt * ti.dot(m) / a), True


def scene():
    O.reset()
    mat = O.materials.append(FrictMat(young=5e7, poisson=0.3, density=2600, frictionAngle=math.atan(0.5)))
    O.bodies.append(utils.aabbWalls([(0, 0, 0), (0.01, 0.01, 0.01)], thickness=0, material=mat))
    rng = np.random.default_rng(3)
    ids = []
    for k in range(400):
        c = rng.uniform(0.0008, 0.0092, size=3)
        ids.append(O.bodies.append(utils.sphere(tuple(c), 0.0006 + 0.0003 * rng.random(), material=mat)))
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Box_Aabb()]),
                 InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Box_Sphere_ScGeom()],
                                 [Ip2_FrictMat_FrictMat_MindlinPhys(krot=1e-6, eta=0.1)],
                                 [Law2_ScGeom_MindlinPhys_Mindlin(includeMoment=True)]),
                 NewtonIntegrator(gravity=(3.0, -9.81, 1.0), damping=0.3)]
    O.dt = 0.3 * utils.PWaveTimeStep()
    O.run(20000, True)
    return ids


def p_against_eq16():
    ids = scene()
    fluid = FluidForces(7)
    rec = yadelbm.DetachmentRecorder(ids=ids, lbm=fluid, iterPeriod=1, verbose=False)
    rows = np.arange(len(ids))
    own, fn_p, ft_p, n_pq, kn, kt, tanphi = rec.contacts(rows)
    ff = fluid.fluid_forces_by_id(ids)
    offsets = np.zeros(len(ids) + 1, dtype=np.int64)
    np.cumsum(np.bincount(own, minlength=len(ids)), out=offsets[1:])
    res = _analysis.particle_indices(offsets, fn_p, ft_p, n_pq, kn, kt, tanphi, ff)
    # The same contacts read again, independently, straight from the interactions.
    row = {i: k for k, i in enumerate(ids)}
    ref = {}
    n_real = 0
    sheared = 0
    for it in O.interactions:
        if not it.isReal:
            continue
        n_real += 1
        ph, g = it.phys, it.geom
        if ph.shearForce.norm() > 0:
            sheared += 1
        for pid, s in ((it.id2, 1.0), (it.id1, -1.0)):
            if pid in row:
                fn = s * np.array(ph.normalForce)
                ft = s * np.array(ph.shearForce)
                n = -s * np.array(g.normal)
                P, loaded = eq16(fn, ft, n, ph.kn, ph.ks, max(ph.tangensOfFrictionAngle, 1e-12), ff[row[pid]])
                ref.setdefault(row[pid], []).append((P, loaded, np.linalg.norm(fn + ft)))
    print(f"  {n_real} real interactions, {sheared} with a shear force, {len(own)} particle-contact pairs")
    if sheared < 20:
        failures.append("too few sheared contacts for the test")
    worst = 0.0
    d_ok = cn_ok = cr_worst = 0
    for k in range(len(ids)):
        mine = sorted(res["p"][offsets[k]:offsets[k + 1]])
        theirs = sorted(P for P, _, _ in ref.get(k, []))
        if len(mine) != len(theirs):
            failures.append(f"contact count of body {ids[k]}")
            continue
        for a, b in zip(mine, theirs):
            worst = max(worst, abs(a - b) / max(1.0, abs(b)))
        loaded = [(P, f) for P, l, f in ref.get(k, []) if l]
        d_ref = sum(1 for P, _ in loaded if P > 0) - sum(1 for P, _ in loaded if P < 0)
        d_ok += int(d_ref == res["delta"][k])
        cn_ok += int(len(loaded) == res["cn"][k])
        if loaded:
            cr_ref = np.mean([f for _, f in loaded]) / np.linalg.norm(ff[k])
            cr_worst = max(cr_worst, abs(res["cr"][k] - cr_ref) / cr_ref)
        elif res["cr"][k] != 0:
            failures.append(f"CR of body {ids[k]} without contact")
    check("P: recorder (C++ core) vs Eq. 16 on YADE's contacts", worst, 0.0, 1e-9)
    check("Delta: bodies that disagree", len(ids) - d_ok, 0, 0)
    check("CN: bodies that disagree", len(ids) - cn_ok, 0, 0)
    check("CR: max relative difference", cr_worst, 0.0, 1e-9)
    # One record through the engine path, and the erosion bookkeeping.
    O.engines = O.engines + [rec]
    O.run(1, True)
    rec.eroded(ids[0], "+x")
    O.bodies.erase(ids[0])
    O.run(1, True)
    crit = rec.critical()
    a = rec.arrays()
    check("records after two steps", rec.records(), 2, 0)
    check("erased grain marked absent in the second record", int(a["cn"][1, 0]), -1, 0)
    had_contact = a["cn"][0, 0] > 0
    check("eroded grain's critical record", -1 if crit[0]["critical_record"] is None else crit[0]["critical_record"],
          0 if had_contact else -1, 0)


def bad_input():
    ids = scene()
    fluid = FluidForces(1)
    cases = [dict(ids=None, lbm=fluid), dict(ids=[], lbm=fluid), dict(ids=[ids[0], ids[0]], lbm=fluid),
             dict(ids=[10 ** 6], lbm=fluid), dict(ids=[0], lbm=fluid),  # body 0 is a wall
             dict(ids=ids, lbm=None), dict(ids=ids, lbm=fluid, iterPeriod=0),
             dict(ids=ids, lbm=fluid, iterPeriod=2.5), dict(ids=ids, lbm=fluid, fn_min=-1.0),
             dict(ids=ids, lbm=fluid, fn_min=float("nan")), dict(ids=ids, lbm=fluid, max_records=0),
             dict(ids="abc", lbm=fluid), dict(ids=[1.5], lbm=fluid), dict(ids=[-1], lbm=fluid),
             dict(ids=ids, lbm=fluid, iterPeriod="abc"), dict(ids=ids, lbm=fluid, iterPeriod=None),
             dict(ids=ids, lbm=fluid, max_records="many"), dict(ids=ids, lbm=fluid, verbose="no"),
             dict(ids=ids, lbm=fluid, iterPriod=5), dict(ids=ids, lbm=fluid, command="print(1)")]
    for kw in cases:
        try:
            yadelbm.DetachmentRecorder(**kw)
            print(f"  bad input {kw if len(str(kw)) < 80 else '...'}: accepted  FAIL")
            failures.append(f"bad input {list(kw)}")
        except yadelbm.ConfigError as e:
            named = [k for k in kw if k != "lbm" or kw["lbm"] is None]
            good = any(k in str(e) for k in named)
            print(f"  bad input: {'PASS' if good else 'FAIL (parameter not named)'}: {e}")
            if not good:
                failures.append(f"bad input message {list(kw)}")


run_all((p_against_eq16, bad_input), failures, "detachment checks")
