"""Bad input and faults of the engines inside YADE: each is refused or reported where it enters,
with the error kind and a message naming the parameter or the body; none crashes the process.
Run headless: yade -n -x tests/yade/test_faults.py  (exit code 0 when all pass).

An error raised by an engine while YADE runs it (O.run) reaches the script as YADE's
RuntimeError("PyRunner error. ... ERROR:\n<the engine's message> ..."); the checks call the
engine's _run() directly where they check the exception's own kind, and O.run where they check
what a script sees.
"""
import math
import os
import sys
import warnings

import numpy as np
from yade import O, utils, ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Box_Aabb, NewtonIntegrator
from yade import FrictMat
import yadelbm

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))  # yade_checks, next to this script
from yade_checks import run_all  # noqa: E402

failures = []


def ok(name, cond, detail=""):
    print(f"  {name:64s} {detail[:150]}  {'PASS' if cond else 'FAIL'}", flush=True)
    if not cond:
        failures.append(name)


def raises(name, kind, words, fn):
    """fn() must raise exactly `kind` (or a subclass) with every one of `words` in its message;
    returns the message."""
    try:
        fn()
    except Exception as e:  # the kind is checked here
        msg = str(e)
        missing = [w for w in words if w not in msg]
        good = isinstance(e, kind) and not missing
        ok(name, good, f"{type(e).__name__}{' missing ' + repr(missing) if missing else ''}: "
                       f"{msg.splitlines()[-1] if msg else ''}")
        return msg
    ok(name, False, "accepted")
    return ""


def in_run(name, kind, words, steps=1):
    """O.run must stop with YADE's RuntimeError whose message holds the engine's error of `kind`
    (its class name in the stack trace) and `words`; returns the message."""
    try:
        O.run(steps, True)
    except RuntimeError as e:
        msg = str(e)
        missing = [w for w in words + [kind.__name__] if w not in msg]
        ok(name, not missing, f"{'missing ' + repr(missing) + ': ' if missing else ''}"
                              f"{msg.split('ERROR:')[-1].strip().splitlines()[0] if 'ERROR:' in msg else msg[:100]}")
        return msg
    ok(name, False, "ran")
    return ""


def mat():
    return O.materials.append(FrictMat(density=2600, young=1e7, poisson=0.3, frictionAngle=0.5))


def fluid(**kw):
    base = dict(box=((0, 0, 0), (0.016, 0.016, 0.016)), dx=1e-3, nu=1e-5, rho=1000.0, tau=0.8,
                boundary=("periodic",) * 3, buoyancy=False, label="lbm", report_at_exit=False, verbose=False)
    base.update(kw)
    return yadelbm.LBMEngine(**base)


def scene(*fluids, gravity=(0, 0, 0)):
    O.engines = ([ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Box_Aabb()])] + list(fluids)
                 + [NewtonIntegrator(gravity=gravity, damping=0.0)])


def spheres(n=3, fixed=True):
    """A wall (body 0) and n spheres in the box; returns the spheres' ids."""
    O.reset()
    O.dt = 1e-3
    m = mat()
    O.bodies.append(utils.box((0.008, 0.008, -0.001), (0.008, 0.008, 0.0005), fixed=True, material=m))
    return [O.bodies.append(utils.sphere((0.004 * (k + 1), 0.008, 0.008), 0.0012, material=m, fixed=fixed))
            for k in range(n)]


class Forces:
    """A stand-in fluid for the recorder (it only asks for fluid_forces_by_id)."""

    def fluid_forces_by_id(self, ids):
        return np.full((len(ids), 3), 1e-4)


# ---------------------------------------------------------------------------------------- keywords
def keywords():
    ids = spheres()
    raises("LBMEngine: unknown keyword, nearest name", yadelbm.ConfigError,
           ["unknown keyword substep = 5", "did you mean substeps?"], lambda: fluid(substep=5))
    raises("LBMEngine: misspelt PyRunner attribute, nearest name", yadelbm.ConfigError,
           ["unknown keyword lable = 'x'", "did you mean label?"], lambda: fluid(lable="x"))
    raises("LBMEngine: iterPeriod (the engine's own schedule) refused", yadelbm.ConfigError,
           ["iterPeriod = 10", "sets iterPeriod itself"], lambda: fluid(iterPeriod=10))
    raises("LBMEngine: buoyancy = 'no' refused (bool('no') is True)", yadelbm.ConfigError,
           ["buoyancy = 'no'", "True or False"], lambda: fluid(buoyancy="no"))
    e = fluid(label="fluid", dead=True, initRun=True)
    ok("LBMEngine: label, dead and initRun=True accepted", e.label == "fluid" and e.dead, f"label {e.label!r}")
    raises("DetachmentRecorder: unknown keyword, nearest name", yadelbm.ConfigError,
           ["unknown keyword iterPeriode = 5", "did you mean iterPeriod?"],
           lambda: yadelbm.DetachmentRecorder(ids=ids, lbm=Forces(), iterPeriode=5))
    raises("DetachmentRecorder: fn_mim, nearest name", yadelbm.ConfigError, ["fn_mim", "did you mean fn_min?"],
           lambda: yadelbm.DetachmentRecorder(ids=ids, lbm=Forces(), fn_mim=0.0))
    raises("DetachmentRecorder: command refused", yadelbm.ConfigError, ["unknown keyword command"],
           lambda: yadelbm.DetachmentRecorder(ids=ids, lbm=Forces(), command="print(1)"))
    raises("DetachmentRecorder: iterPeriod = 'abc' refused", yadelbm.ConfigError, ["iterPeriod = 'abc'"],
           lambda: yadelbm.DetachmentRecorder(ids=ids, lbm=Forces(), iterPeriod="abc"))
    raises("DetachmentRecorder: ids = [1.5] refused", yadelbm.ConfigError, ["ids", "1.5"],
           lambda: yadelbm.DetachmentRecorder(ids=[1.5], lbm=Forces()))
    r = yadelbm.DetachmentRecorder(ids=ids, lbm=Forces(), label="detach", dead=True, iterPeriod=7, verbose=False)
    ok("DetachmentRecorder: label, dead, iterPeriod accepted", r.label == "detach" and r.dead and r.iterPeriod == 7,
       f"label {r.label!r}, iterPeriod {r.iterPeriod}")


# ---------------------------------------------------------------------------------------- bodies
def bodies_at_construction():
    ids = spheres()
    raises("LBMEngine: ids naming no body", yadelbm.ConfigError, ["ids: body 99", "no body has id 99"],
           lambda: fluid(ids=[ids[0], 99]))
    raises("LBMEngine: ids naming a wall", yadelbm.ConfigError, ["ids: body 0", "Box, not a sphere"],
           lambda: fluid(ids=[0]))
    raises("LBMEngine: negative id", yadelbm.ConfigError, ["ids", "-1"], lambda: fluid(ids=[-1]))
    raises("LBMEngine: repeated id (a sphere coupled twice)", yadelbm.ConfigError,
           [f"body {ids[1]} given more than once"], lambda: fluid(ids=[ids[1], ids[0], ids[1]]))
    for b in ids:
        O.bodies[b].mask = 1
    raises("LBMEngine: mask that matches no sphere", yadelbm.ConfigError, ["mask = 4", "matches no sphere"],
           lambda: fluid(mask=4))
    raises("LBMEngine: cell (dx) larger than the box", yadelbm.ConfigError, ["smaller than one cell along z", "dx"],
           lambda: fluid(box=((0, 0, 0), (0.016, 0.016, 0.0008))))
    raises("DetachmentRecorder: id naming no body", yadelbm.ConfigError, ["ids: body 99"],
           lambda: yadelbm.DetachmentRecorder(ids=[99], lbm=Forces()))
    raises("DetachmentRecorder: negative id", yadelbm.ConfigError, ["ids: body -3"],
           lambda: yadelbm.DetachmentRecorder(ids=[-3], lbm=Forces()))
    raises("DetachmentRecorder: repeated id", yadelbm.ConfigError, [f"bodies {ids[0]} given more than once"],
           lambda: yadelbm.DetachmentRecorder(ids=[ids[0], ids[0]], lbm=Forces()))
    lbm = fluid(ids=ids[:2])
    raises("DetachmentRecorder: candidate the fluid does not couple", yadelbm.ConfigError,
           [f"ids: bodies {ids[2]}", "does not couple them"],
           lambda: yadelbm.DetachmentRecorder(ids=ids, lbm=lbm))


def bodies_at_first_step():
    """Built before the bodies exist: the same checks at the first run, with the same message."""
    O.reset()
    O.dt = 1e-3
    late = fluid(ids=[1, 7])
    masked = fluid(mask=4, label="masked")
    ok("LBMEngine with ids and mask built before the bodies", late.lattice is None and masked.lattice is None)
    m = mat()
    for k in range(3):
        O.bodies.append(utils.sphere((0.004 * (k + 1), 0.008, 0.008), 0.0012, material=m, fixed=True, mask=1))
    expected = raises("  (the message at construction, now that the bodies exist)", yadelbm.ConfigError,
                      ["ids: body 7"], lambda: fluid(ids=[1, 7]))
    got = raises("LBMEngine: id naming no body, at the first run", yadelbm.ConfigError, ["ids: body 7"], late._run)
    ok("  same message at construction and at the first run", got == expected and bool(got), got)
    scene(late)
    msg = in_run("  the same through O.run (YADE's RuntimeError around it)", yadelbm.ConfigError, [expected])
    ok("  the lattice was not set up", late.lattice is None and late.lattice_steps == 0)
    expected = raises("  (mask message at construction)", yadelbm.ConfigError, ["mask = 4"], lambda: fluid(mask=4))
    got = raises("LBMEngine: mask matching no sphere, at the first run", yadelbm.ConfigError, ["mask = 4"], masked._run)
    ok("  same message at construction and at the first run", got == expected, got)
    del msg


# ---------------------------------------------------------------------------------------- erased
def recorder_erased_body():
    """A candidate erased without telling the recorder: dropped with a warning naming it; the
    process goes on and the results are saved (before: the process aborted inside YADE)."""
    import tempfile
    ids = spheres(4, fixed=False)
    lbm = fluid()
    rec = yadelbm.DetachmentRecorder(ids=ids, lbm=lbm, iterPeriod=2, verbose=False, label="detach")
    scene(lbm)
    O.engines = O.engines + [rec]
    O.run(4, True)
    rec.eroded(ids[0], "+x")
    O.bodies.erase(ids[0])
    O.bodies.erase(ids[2])  # not told
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        O.run(6, True)
    text = " ".join(str(x.message) for x in w if "DetachmentRecorder" in str(x.message))
    ok("recorder: erased without eroded(): run goes on, warning names the body",
       f"bodies {ids[2]} were erased" in text and f"{ids[0]}" not in text.split("were erased")[0].split("bodies")[-1],
       text[:150])
    ok("  warned once (one record of the drop)", len([x for x in w if "DetachmentRecorder" in str(x.message)]) == 1,
       f"{len(w)} warnings")
    ok("  dropped from the candidates, not counted as eroded",
       [i for i, _ in rec.dropped] == [ids[2]] and [c["id"] for c in rec.critical()] == [ids[0]],
       f"dropped {rec.dropped}, eroded {[c['id'] for c in rec.critical()]}")
    a = rec.arrays()
    ok("  recorded as absent from the next record on", int(a["cn"][-1, 2]) == -1 and int(a["cn"][-1, 1]) >= 0,
       f"cn of the last record {a['cn'][-1].tolist()}")
    with tempfile.TemporaryDirectory() as d:
        s = rec.save(d, flow_direction="x")
    ok("  results saved", s["records"] == rec.records(), f"{s['records']} records")


def engine_erased_body():
    ids = spheres(3)
    lbm = fluid(ids=ids, verbose=False)
    scene(lbm)
    O.run(20, True)
    O.bodies.erase(ids[1])
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        O.run(20, True)
        O.bodies.erase(ids[2])
        O.run(20, True)
    mine = [str(x.message) for x in w if "LBMEngine" in str(x.message)]
    ok("LBMEngine: an erased coupled body leaves the coupling, said once",
       len(mine) == 1 and f"coupled bodies {ids[1]} were erased" in mine[0], mine[0][:150] if mine else "no warning")
    ok("  erased_bodies lists both, forces held only for the one left",
       lbm.erased_bodies == [ids[1], ids[2]] and sorted(lbm.last_forces) == [ids[0]],
       f"erased {lbm.erased_bodies}, forces for {sorted(lbm.last_forces)}")


# ---------------------------------------------------------------------------------------- O.dt
def lattice_times(lbm, steps):
    """Runs `steps` DEM steps one by one; returns O.time at each DEM step where the lattice stepped."""
    out = []
    for _ in range(steps):
        n, t = lbm.lattice_steps, O.time
        O.run(1, True)
        if lbm.lattice_steps > n:
            out.append(t)
    return out


def changing_dt():
    """The lattice step stays substeps x the first O.dt; the lattice steps when O.time reaches the
    next lattice time (the DEM step nearest to it) however O.dt changes."""
    ids = spheres(2)
    O.dt = 1e-4
    lbm = fluid(tau=None, dt=1e-3, substeps=10)
    scene(lbm)
    times = lattice_times(lbm, 25)  # constant O.dt: iterations 0, 10, 20
    L = lbm.conv.dt
    ok("constant O.dt: a lattice step every substeps DEM steps", len(times) == 3 and abs(L - 1e-3) < 1e-15,
       f"lattice steps at t = {times}, L = {L}")
    worst, count, prev = 0.0, 3, O.dt
    for dt, n in ((0.5e-4, 60), (0.3e-4, 100), (0.7e-4, 50), (2e-4, 20), (1e-3, 5)):
        O.dt = dt
        t = lattice_times(lbm, n)
        count += len(t)
        # at a change, the step may lie half of the previous O.dt past its lattice time
        for k, ti in enumerate(t):
            worst = max(worst, abs(ti - round(ti / L) * L) / (max(dt, prev) if k == 0 else dt))
        prev = dt
    expected = len([k for k in range(0, 1000) if k * L <= O.time - 0.5 * O.dt + 1e-15])
    ok("O.dt halved, 0.3x, 0.7x, 2x, = L: each lattice step at the DEM step nearest its lattice time",
       worst <= 0.5 + 1e-6, f"worst |t - k L| = {worst:.3f} DEM steps")
    ok("  as many lattice steps as lattice times passed", lbm.lattice_steps == count == expected,
       f"{lbm.lattice_steps} lattice steps, {expected} lattice times by O.time = {O.time:.6g} s")
    O.dt = 2.5e-3
    raises("O.dt longer than the lattice step: refused", yadelbm.ConfigError,
           ["O.dt = 0.0025 s is not allowed", "lattice time step 0.001 s"], lbm._run)
    in_run("  the same through O.run", yadelbm.ConfigError, ["O.dt = 0.0025 s is not allowed"])
    O.dt = 1e-4
    n = lbm.lattice_steps
    O.run(20, True)
    ok("  back to a shorter O.dt: it goes on", lbm.lattice_steps - n == 2, f"{lbm.lattice_steps - n} lattice steps")


# ---------------------------------------------------------------------------------------- non-finite
class BadForces:
    """The lattice, with non-finite particle forces."""

    def __init__(self, lattice):
        self._lattice = lattice

    def __getattr__(self, name):
        return getattr(self._lattice, name)

    def particle_forces(self):
        f = np.array(self._lattice.particle_forces())
        f[-1, 0] = np.nan
        return f


def non_finite():
    ids = spheres(3, fixed=False)
    lbm = fluid(substeps=5, tau=None, dt=5e-3)
    scene(lbm)
    O.run(5, True)  # lattice steps at iterations 0 and ... the next at 5
    pop = np.array(lbm.lattice.populations())
    n = lbm.lattice_steps
    O.bodies[ids[1]].state.vel = (float("nan"), 0.0, 0.0)
    in_run("NaN velocity: stopped, body, O.iter and quantity named", yadelbm.InstabilityError,
           [f"body {ids[1]}: velocity (nan, 0, 0) m/s is not finite", "O.iter = 5"])
    ok("  nothing reached the lattice", lbm.lattice_steps == n and np.array_equal(pop, lbm.lattice.populations()),
       f"lattice steps {lbm.lattice_steps}")
    O.bodies[ids[1]].state.vel = (0.0, 0.0, 0.0)
    O.bodies[ids[2]].state.angVel = (0.0, float("inf"), 0.0)
    raises("inf angular velocity: InstabilityError naming the body", yadelbm.InstabilityError,
           [f"body {ids[2]}: angular velocity (0, inf, 0) rad/s", "O.iter = "], lbm._run)
    O.bodies[ids[2]].state.angVel = (0.0, 0.0, 0.0)
    O.bodies[ids[0]].state.pos = (float("nan"), 0.008, 0.008)
    raises("NaN position: InstabilityError naming the body (not dropped out of the box)", yadelbm.InstabilityError,
           [f"body {ids[0]}: position (nan, 0.008, 0.008) m"], lbm._run)
    O.bodies[ids[0]].state.pos = (0.004, 0.008, 0.008)
    O.run(5, True)
    held = tuple(O.forces.permF(ids[2]))
    lbm.lattice = BadForces(lbm.lattice)
    raises("non-finite fluid force: InstabilityError, not applied", yadelbm.InstabilityError,
           [f"body {ids[2]}: the fluid force (nan", "did not apply them"], lbm._run)
    ok("  the body keeps the force of the previous lattice step", tuple(O.forces.permF(ids[2])) == held,
       f"{tuple(O.forces.permF(ids[2]))}")


# ---------------------------------------------------------------------------------------- duplicates
def duplicate_engines():
    ids = spheres(4)
    a, b = fluid(label="fluidA"), fluid(label="fluidB")
    scene(a, b)
    in_run("two LBMEngines over the same spheres: the second refused, both named", yadelbm.ConfigError,
           ["LBMEngine 'fluidB'", "LBMEngine 'fluidA'", "overwrite each other"])
    ok("  the first ran, the second did not set up", a.lattice_steps == 1 and b.lattice is None,
       f"{a.lattice_steps}, {b.lattice}")
    spheres(4)
    a, b = fluid(ids=[1, 2], label="fluidA"), fluid(ids=[3, 4], label="fluidB")
    scene(a, b)
    O.run(10, True)
    ok("two LBMEngines over disjoint ids: both run", a.lattice_steps > 0 and b.lattice_steps > 0,
       f"{a.lattice_steps}, {b.lattice_steps} lattice steps")
    spheres(2)
    a = fluid(label="once")
    scene(a, a)
    in_run("the same LBMEngine twice in O.engines: refused", yadelbm.ConfigError, ["'once' is in O.engines 2 times"])


run_all((keywords, bodies_at_construction, bodies_at_first_step, recorder_erased_body, engine_erased_body,
         changing_dt, non_finite, duplicate_engines), failures, "fault checks")
