"""LBMEngine inside YADE: fixed bed in pressure-driven flow, erased bodies, a spinning sphere,
and bad input. Run headless: yade -n -x tests/yade/test_engine.py  (exit code 0 when all pass).
Each check prints its measured value next to its tolerance.
"""
import gc
import math
import os
import sys

import numpy as np
from yade import O, utils, ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, NewtonIntegrator, PyRunner
from yade import FrictMat
import yadelbm

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))  # yade_checks, next to this script
from yade_checks import run_all  # noqa: E402

failures = []


def check(name, measured, reference, tol, rel=True):
    err = abs(measured - reference) / (abs(reference) if rel and reference else 1.0)
    ok = err <= tol
    print(f"  {name:55s} measured {measured:.6e}  reference {reference:.6e}  error {err:.3e}  "
          f"tolerance {tol:.1e}  {'PASS' if ok else 'FAIL'}", flush=True)
    if not ok:
        failures.append(name)


def engines(lbm, gravity=(0, 0, 0)):
    return [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]), lbm,
            NewtonIntegrator(gravity=gravity, damping=0.0)]


def fixed_bed(drive="pressure", tau=0.9, tol=0.02):
    """Spheres held fixed, pressure drop along x, periodic sides: at steady state the fluid
    force on the spheres balances dp * A (the lateral faces are periodic, so no wall takes any
    share), and inflow equals outflow. drive="body_force" imposes the same dp as a body force
    on the periodic fluid plus V dp / h on each sphere."""
    print(f"fixed bed, drive = {drive}, tau = {tau}")
    O.reset()
    dx = 1e-3
    L = (0.048, 0.024, 0.024)
    O.dt = 1e-4
    mat = O.materials.append(FrictMat(density=2600, young=1e7, poisson=0.3, frictionAngle=0.5))
    centres = [(0.012, 0.006, 0.006), (0.024, 0.018, 0.012), (0.036, 0.010, 0.018), (0.030, 0.004, 0.020)]
    for c in centres:
        O.bodies.append(utils.sphere(c, 0.004, material=mat, fixed=True))
    dp = 0.1  # Pa: 1.6e-3 in lattice density difference
    lbm = yadelbm.LBMEngine(box=((0, 0, 0), L), dx=dx, nu=1e-4, rho=1000.0, tau=tau,
                            boundary=("pressure", "periodic", "periodic"), flow_axis="x",
                            pressure_drop=dp, buoyancy=False, label="lbm", report_at_exit=False,
                            drive=drive)
    O.engines = engines(lbm)
    O.run(1, True)
    prev = None
    for k in range(600):
        O.run(100 * lbm.substeps, True)
        fx = sum(O.forces.permF(b.id)[0] for b in O.bodies)
        if prev is not None and abs(fx - prev) < 1e-5 * abs(fx):
            break
        prev = fx
    area = L[1] * L[2]
    check(f"fixed bed ({drive}, tau {tau}): fluid force on spheres vs dp A", fx, dp * area, tol)
    u = lbm.lattice.velocity()
    rho = lbm.lattice.density()
    q_in = float((rho[0] * u[0, :, :, 0]).sum())
    q_out = float((rho[-1] * u[-1, :, :, 0]).sum())
    check("fixed bed: outflow vs inflow (mass flux)", q_out, q_in, 1e-4)
    t = lbm.timing()
    print(f"  timing: {lbm.report()}")
    if not (t["lattice_s"] > 0 and t["exchange_s"] > 0):
        failures.append("timing breakdown")


def erase_mid_run():
    """Three settling spheres; one is erased mid-run: the engine goes on and the erased body
    holds no force."""
    O.reset()
    O.dt = 1e-5
    mat = O.materials.append(FrictMat(density=2600, young=1e7, poisson=0.3, frictionAngle=0.5))
    ids = [O.bodies.append(utils.sphere((x, 0.02, 0.03), 0.003, material=mat)) for x in (0.01, 0.02, 0.03)]
    lbm = yadelbm.LBMEngine(box=((0, 0, 0), (0.04, 0.04, 0.04)), dx=1e-3, nu=1e-3, rho=1000.0,
                            tau=0.8, label="lbm", report_at_exit=False)
    O.engines = engines(lbm, gravity=(0, 0, -9.81))
    O.run(1, True)
    O.run(50 * lbm.substeps, True)
    O.bodies.erase(ids[1])
    O.run(50 * lbm.substeps, True)
    alive = [i for i in ids if O.bodies[i] is not None]
    ok = alive == [ids[0], ids[2]] and ids[1] not in lbm.last_forces
    print(f"  erase: bodies alive {alive}, forces held for {sorted(lbm.last_forces)}  {'PASS' if ok else 'FAIL'}")
    if not ok:
        failures.append("erase bodies")
    fz = [O.forces.permF(i)[2] for i in alive]
    print(f"  erase: fluid force z on the remaining spheres {fz} (drag and buoyancy up)")
    if not all(f > 0 for f in fz):
        failures.append("erase: remaining spheres lost their fluid force")
    # The engine pauses Python's garbage collector for its exchange only: the state it found
    # is the state it leaves, on or off.
    states = []
    for on in (True, False):
        (gc.enable if on else gc.disable)()
        O.run(2 * lbm.substeps, True)
        states.append(gc.isenabled())
    gc.enable()
    ok = states == [True, False]
    print(f"  garbage collector on / off before lattice steps: {states} after  {'PASS' if ok else 'FAIL'}")
    if not ok:
        failures.append("engine changed the garbage collector's state")


def scene_changes_seen():
    """The engine keeps the coupled ids and radii between lattice steps while the scene's
    signature holds: a radius changed, a sphere appended, erased or masked out must each reach the
    fluid at the next lattice step (the lattice's sphere count and solid volume against a fresh
    pass over the bodies)."""
    O.reset()
    O.dt = 1e-5
    mat = O.materials.append(FrictMat(density=2600, young=1e7, poisson=0.3, frictionAngle=0.5))
    ids = [O.bodies.append(utils.sphere((x, 0.02, 0.02), 0.003, material=mat, fixed=True))
           for x in (0.01, 0.02, 0.03)]
    for i in ids:
        O.bodies[i].mask = 0b11
    lbm = yadelbm.LBMEngine(box=((0, 0, 0), (0.04, 0.04, 0.04)), dx=1e-3, nu=1e-3, rho=1000.0,
                            tau=0.8, mask=0b10, label="lbm", report_at_exit=False)
    O.engines = engines(lbm)
    O.run(1, True)

    def changed(what, change):
        change()
        O.run(lbm.substeps, True)
        fresh_ids, fresh_r = lbm._scan_bodies()
        st = lbm.lattice.coupling_stats()
        # the spheres at the radius the fluid sees (the hydrodynamic radius)
        vol = sum(4.0 / 3.0 * math.pi * (r / lbm.dx + lbm.lattice.hydrodynamic_radius_offset(r / lbm.dx)) ** 3
                  for r in fresh_r)
        ok = st["particles"] == len(fresh_ids) and abs(st["solid_volume"] - vol) <= 0.02 * vol
        print(f"  {what:40s} spheres in the fluid {st['particles']} (scene {len(fresh_ids)}), solid volume "
              f"{st['solid_volume']:.1f} cells (spheres {vol:.1f}, tolerance 2%)  {'PASS' if ok else 'FAIL'}")
        if not ok:
            failures.append(f"scene change not seen: {what}")

    changed("unchanged", lambda: None)
    changed("radius 3 -> 4 mm", lambda: setattr(O.bodies[ids[0]].shape, "radius", 0.004))
    def append():
        b = utils.sphere((0.02, 0.03, 0.03), 0.003, material=mat, fixed=True)
        b.mask = 0b11
        O.bodies.append(b)

    changed("sphere appended", append)
    changed("sphere erased", lambda: O.bodies.erase(ids[1]))
    changed("mask 0b01 (out of the coupling)", lambda: setattr(O.bodies[ids[2]], "mask", 0b01))


def spinning_sphere():
    """A sphere spun in fluid at rest slows down at the rate set by the torque it receives:
    I d(omega)/dt equals the mean hydrodynamic torque; the decay rate is compared with Stokes'
    8 pi mu a^3 omega for information."""
    O.reset()
    O.dt = 1e-5
    a = 0.004
    mat = O.materials.append(FrictMat(density=20000, young=1e7, poisson=0.3, frictionAngle=0.5))
    sid = O.bodies.append(utils.sphere((0.016, 0.016, 0.016), a, material=mat))
    b = O.bodies[sid]
    b.state.blockedDOFs = "xyz"
    b.state.angVel = (0, 0, 2.0)
    lbm = yadelbm.LBMEngine(box=((0, 0, 0), (0.032, 0.032, 0.032)), dx=0.5e-3, nu=1e-4, rho=1000.0,
                            tau=1.0, boundary=("periodic",) * 3, buoyancy=False, label="lbm",
                            report_at_exit=False)
    O.engines = engines(lbm)
    O.run(1, True)
    O.run(200 * lbm.substeps, True)
    w0, t0 = b.state.angVel[2], O.time
    torques = []
    for k in range(100):
        O.run(lbm.substeps, True)
        torques.append(O.forces.permT(sid)[2])
    w1, t1 = b.state.angVel[2], O.time
    inertia = b.state.inertia[2]
    check("spinning sphere: I d(omega)/dt vs mean torque", inertia * (w1 - w0) / (t1 - t0), float(np.mean(torques)), 0.02)
    mu = 1e-4 * 1000.0
    stokes = -8 * math.pi * mu * a ** 3 * 0.5 * (w0 + w1)
    print(f"  spinning sphere: mean torque {np.mean(torques):.4e} N m, Stokes 8 pi mu a^3 omega {stokes:.4e} N m "
          f"(ratio {np.mean(torques) / stokes:.3f}; periodic box of 4 diameters, 16 cells per diameter)")
    if not w1 < w0:
        failures.append("spinning sphere does not slow down")


def held_sphere(mover, steps, **engine):
    """A sphere of radius 4 mm held in place (its velocity imposed) in a periodic box of 24 mm of
    fluid (1 mm cells, tau 0.55, no buoyancy, 2 DEM steps per lattice step); mover(lbm, body),
    called once the engine is built (before its first run), returns the function that sets the
    sphere's velocity and spin before every DEM step. Returns the fluid force and torque on it after
    each of `steps` lattice steps ((steps, 3) arrays) and the engine."""
    O.reset()
    O.dt = 1e-4
    mat = O.materials.append(FrictMat(density=2600, young=1e7, poisson=0.3, frictionAngle=0.5))
    sid = O.bodies.append(utils.sphere((0.012, 0.012, 0.012), 0.004, material=mat))
    b = O.bodies[sid]
    b.state.blockedDOFs = "xyzXYZ"
    lbm = yadelbm.LBMEngine(box=((0, 0, 0), (0.024, 0.024, 0.024)), dx=1e-3, nu=1e-4, rho=1000.0, tau=0.55,
                            boundary=("periodic",) * 3, buoyancy=False, label="lbm", report_at_exit=False, **engine)
    move = mover(lbm, b)
    globals()["move_held"] = move
    move()
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]),
                 PyRunner(iterPeriod=1, command="move_held()"), lbm, NewtonIntegrator(damping=0.0)]
    forces, torques = [], []
    while lbm.lattice_steps < steps:
        O.run(1, True)
        if lbm.lattice_steps > len(forces):
            forces.append(tuple(O.forces.permF(sid)))
            torques.append(tuple(O.forces.permT(sid)))
    return np.array(forces), np.array(torques), lbm


def rattling_sphere():
    """velocity_filter: a sphere whose velocity and spin flip sign at every lattice step (a grain
    rattling at the lattice step) and one moving steadily. With the default filter (time constant
    3 lattice steps, a = 1 - exp(-1/3)) the fluid sees a / (2 - a) = 0.165 of the rattling
    velocity: its fluid force and torque fall to about that share of what they are without the
    filter; the steady sphere's forces are the same to the bit."""
    def run(filt, rattle, steps=60):
        def mover(lbm, b):
            v0 = 0.05 * lbm.dx / lbm.conv.dt  # 0.05 cells per lattice step
            w0 = 0.05 / 4.0 / lbm.conv.dt  # a rim speed of 0.05 cells per lattice step

            def flip():
                sign = -1.0 if rattle and lbm.lattice_steps % 2 else 1.0
                b.state.vel = (sign * v0, 0.5 * sign * v0, 0.0)
                b.state.angVel = (0.0, 0.0, sign * w0)
            return flip
        forces, torques, _ = held_sphere(mover, steps, velocity_filter=filt)
        return forces, torques

    a = 1.0 - math.exp(-1.0 / 3.0)
    share = a / (2.0 - a)
    f_none, t_none = run(0.0, True)
    f_two, t_two = run(3.0, True)
    rms = lambda v: float(np.sqrt((v[20:] ** 2).sum(axis=1).mean()))
    check("rattling sphere: rms fluid force, filter 3 / none", rms(f_two) / rms(f_none), share, 0.02)
    check("rattling sphere: rms fluid torque, filter 3 / none", rms(t_two) / rms(t_none), share, 0.02)
    f_none, t_none = run(0.0, False, 30)
    f_two, t_two = run(3.0, False, 30)
    check("steady sphere: largest force difference filter 3 - none (N)", float(np.abs(f_two - f_none).max()), 0.0, 0.0,
          rel=False)
    check("steady sphere: largest torque difference filter 3 - none (N m)", float(np.abs(t_two - t_none).max()), 0.0,
          0.0, rel=False)


def inner_fluid():
    """inner_fluid: a sphere held at rest for 5 lattice steps, then moving at v0. The fluid force
    with "removed" minus that with "kept" is rho V_h v0 / dt at the lattice step of the jump (the
    momentum the fluid in its cells takes, V_h its volume at the hydrodynamic radius) and exactly
    0 at the other steps (the fluid is the same in both runs: the sphere's motion is imposed)."""
    def run(mode, steps=10):
        v0 = []

        def mover(lbm, b):
            v0.append(0.03 * lbm.dx / lbm.conv.dt)

            def push():
                b.state.vel = (v0[0], 0.0, 0.0) if lbm.lattice_steps >= 5 else (0.0, 0.0, 0.0)
            return push
        forces, _, lbm = held_sphere(mover, steps, velocity_filter=0.0, inner_fluid=mode)
        r_h = 4.0 + lbm.lattice.hydrodynamic_radius_offset(4.0)  # cells
        return forces[:, 0], 1000.0 * 4.0 / 3.0 * math.pi * (r_h * lbm.dx) ** 3 * v0[0] / lbm.conv.dt

    removed, expected = run("removed")
    kept, _ = run("kept")
    d = removed - kept
    check("inner fluid: removed - kept at the velocity step (N)", float(d[5]), expected, 1e-9)
    check("inner fluid: largest |removed - kept| at the other steps (N)", float(np.abs(np.delete(d, 5)).max()), 0.0,
          0.0, rel=False)


def fluid_box_cells():
    """fluid_box: the cells whose centres lie outside the box are solid, here the last plane in z
    (centres at 23.5 mm beyond 23.2 mm); the x axis at +-inf stays fluid; a sphere beside that
    plane runs 20 lattice steps with finite forces."""
    O.reset()
    O.dt = 1e-4
    mat = O.materials.append(FrictMat(density=2600, young=1e7, poisson=0.3, frictionAngle=0.5))
    O.bodies.append(utils.sphere((0.012, 0.012, 0.018), 0.004, material=mat))
    lbm = yadelbm.LBMEngine(box=((0, 0, 0), (0.024, 0.024, 0.024)), dx=1e-3, nu=1e-4, rho=1000.0, tau=0.8,
                            boundary=("periodic", "wall", "wall"), buoyancy=False, label="lbm", report_at_exit=False,
                            fluid_box=((-np.inf, 0.0, 0.0), (np.inf, 0.024, 0.0232)))
    O.engines = engines(lbm)
    O.run(1, True)
    O.run(20 * lbm.substeps, True)
    solid = lbm.lattice.solid
    check("fluid_box: solid cells (the plane z = 23)", float(solid.sum()), 24.0 * 24.0, 0.0)
    check("fluid_box: the plane z = 23 solid", float(solid[:, :, 23].all()), 1.0, 0.0)
    check("fluid_box: finite fluid force beside the solid plane", float(np.isfinite(O.forces.permF(0)).all()), 1.0, 0.0)


def bad_input():
    """Every bad parameter raises ConfigError naming it; none crashes the interpreter."""
    box = ((0, 0, 0), (0.01, 0.01, 0.01))
    cases = [
        ("dx", dict(box=box, dx=-1e-3, tau=0.8)),
        ("nu", dict(box=box, dx=1e-3, nu=0.0, tau=0.8)),
        ("rho", dict(box=box, dx=1e-3, rho=float("nan"), tau=0.8)),
        ("tau", dict(box=box, dx=1e-3, tau=0.4)),
        ("dt", dict(box=box, dx=1e-3, dt=-1.0)),
        ("one of dt", dict(box=box, dx=1e-3)),
        ("box", dict(box=((0, 0, 0), (-1, 1, 1)), dx=1e-3, tau=0.8)),
        ("box", dict(box="abc", dx=1e-3, tau=0.8)),
        ("collision", dict(box=box, dx=1e-3, tau=0.8, collision="mrt")),
        ("flow_axis", dict(box=box, dx=1e-3, tau=0.8, flow_axis="w", pressure_drop=1.0)),
        ("pressure_drop", dict(box=box, dx=1e-3, tau=0.8, flow_axis="x")),
        ("hydraulic_gradient", dict(box=box, dx=1e-3, tau=0.8, flow_axis="x", hydraulic_gradient=-1)),
        ("substeps", dict(box=box, dx=1e-3, tau=0.8, substeps=0)),
        ("pressure_drop", dict(box=box, dx=1e-3, tau=0.8, flow_axis="x", pressure_drop=1e3)),
        ("ids or mask", dict(box=box, dx=1e-3, tau=0.8, ids=[1], mask=1)),
        ("gravity", dict(box=box, dx=1e-3, tau=0.8, gravity=(0, 0, float("inf")))),
        ("boundary", dict(box=box, dx=1e-3, tau=0.8, boundary=("wall", "wall"))),
        ("clamp_speed", dict(box=box, dx=1e-3, tau=0.8, fast_particles="clamp", clamp_speed=2.0)),
        ("unknown keyword substep = 5 (did you mean substeps?)", dict(box=box, dx=1e-3, tau=0.8, substep=5)),
        ("unknown keyword lable = 'x' (did you mean label?)", dict(box=box, dx=1e-3, tau=0.8, lable="x")),
        ("iterPeriod = 10 is not allowed", dict(box=box, dx=1e-3, tau=0.8, iterPeriod=10)),
        ("smaller than one cell along x", dict(box=((0, 0, 0), (0.0007, 0.01, 0.01)), dx=1e-3, tau=0.8)),
        ("given more than once", dict(box=box, dx=1e-3, tau=0.8, ids=[3, 3])),
        ("mask = 0", dict(box=box, dx=1e-3, tau=0.8, mask=0)),
        ("buoyancy = 'off'", dict(box=box, dx=1e-3, tau=0.8, buoyancy="off")),
        ("drive = 'body_force' needs flow_axis", dict(box=box, dx=1e-3, tau=0.8, drive="body_force")),
    ]
    for word, kw in cases:
        try:
            yadelbm.LBMEngine(report_at_exit=False, **kw)
        except yadelbm.ConfigError as e:
            ok = word in str(e)
            print(f"  bad input {word!r}: {'PASS' if ok else 'FAIL'}: {e}")
            if not ok:
                failures.append(f"bad input message for {word}")
        except Exception as e:  # any other exception is a failure
            print(f"  bad input {word!r}: FAIL, {type(e).__name__}: {e}")
            failures.append(f"bad input {word}")
        else:
            print(f"  bad input {word!r}: FAIL, accepted")
            failures.append(f"bad input {word} accepted")


def settings_read_back():
    """The parameters read back from the engine are the settings' (the engine keeps no copy);
    YADE's own PyRunner attributes pass through."""
    O.reset()
    O.dt = 1e-4
    lbm = yadelbm.LBMEngine(box=((0, 0, 0), (0.01, 0.01, 0.01)), dx=1e-3, tau=0.8, label="lbm", dead=True,
                            report_at_exit=False, verbose=False)
    s = lbm.settings
    same = all(getattr(lbm, k) is getattr(s, k) for k in ("dx", "shape", "boundary", "conv", "gravity"))
    ok = same and lbm.label == "lbm" and lbm.dead and lbm.substeps is None and lbm.shape == (10, 10, 10)
    try:
        lbm.dx = 2e-3
        ok = False
    except AttributeError:
        pass
    positional = yadelbm.LBMEngine(((0, 0, 0), (0.01, 0.01, 0.02)), 1e-3, tau=0.8, report_at_exit=False)
    ok = ok and positional.shape == (10, 10, 20)
    print(f"  settings read back: shape {lbm.shape}, label {lbm.label!r}, dead {lbm.dead}, by position "
          f"{positional.shape}  {'PASS' if ok else 'FAIL'}")
    if not ok:
        failures.append("settings read back")


def paper_parameters_warn():
    """The paper's own parameters: tau is at the stability limit; the engine says so."""
    import warnings
    O.reset()
    O.dt = 4.45e-8
    lbm = yadelbm.LBMEngine(box=((0, 0, 0), (0.003, 0.003, 0.003)), dx=3e-4, nu=1.01e-6, rho=1000.0,
                            dt=4.45e-7, collision="bgk", label="lbm", report_at_exit=False)
    O.engines = engines(lbm)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        O.run(1, True)
    text = " ".join(str(x.message) for x in w)
    ok = "tau" in text and "trt" in text.lower() and lbm.substeps == 10
    print(f"  paper parameters: substeps {lbm.substeps}, tau - 1/2 = {lbm.conv.tau - 0.5:.3e}, warned: {ok}")
    if not ok:
        failures.append("paper parameters not reported as unstable")


def in_place_engine():
    """LBMEngine(in_place=True): two settling spheres in a walled box, 30 lattice steps, give the
    positions and fluid forces of the two-array engine (to round-off), in half the population
    memory; its checkpoint state says which form the array is in."""
    runs = {}
    for in_place in (False, True):
        O.reset()
        O.dt = 1e-4
        mat = O.materials.append(FrictMat(density=3000, young=1e7, poisson=0.3, frictionAngle=0.5))
        for c in ((0.010, 0.012, 0.016), (0.018, 0.011, 0.012)):
            O.bodies.append(utils.sphere(c, 0.003, material=mat))
        lbm = yadelbm.LBMEngine(box=((0, 0, 0), (0.028, 0.024, 0.024)), dx=1e-3, nu=1e-4, rho=1000.0, tau=0.8,
                                label="lbm", report_at_exit=False, in_place=in_place)
        O.engines = engines(lbm, gravity=(0, 0, -9.81))
        O.run(1, True)
        O.run(30 * lbm.substeps, True)
        runs[in_place] = (np.array([tuple(b.state.pos) for b in O.bodies]),
                          np.array([tuple(O.forces.permF(b.id)) for b in O.bodies]),
                          lbm.lattice.memory_bytes[0], lbm.checkpoint_state())
    (p0, f0, m0, _), (p1, f1, m1, st) = runs[False], runs[True]
    check("in place: largest position difference / box", float(np.abs(p1 - p0).max()) / 0.028, 0.0, 1e-12, rel=False)
    check("in place: largest fluid force difference / largest force", float(np.abs(f1 - f0).max() / np.abs(f0).max()),
          0.0, 1e-9, rel=False)
    check("in place: population bytes / two arrays'", m1 / m0, 0.5, 0.0, rel=False)
    ok = "pushed" in st and bool(st["in_place"])
    print(f"  in place: checkpoint state has its form (pushed = {bool(st.get('pushed'))})  {'PASS' if ok else 'FAIL'}")
    if not ok:
        failures.append("in place: checkpoint state without its form")


def fixed_bed_body_force():
    # The fluid takes (1 - eps) F per coupled cell and each sphere V F: the total is exact up to
    # the steady-state convergence (without the (1 - eps) / (1 - B) scaling it is 0.6% and 1.1%).
    fixed_bed("body_force", 0.9, tol=1e-3)
    fixed_bed("body_force", 0.6, tol=1e-3)


run_all((bad_input, settings_read_back, paper_parameters_warn, fixed_bed, fixed_bed_body_force, erase_mid_run,
         scene_changes_seen, spinning_sphere, rattling_sphere, inner_fluid, fluid_box_cells, in_place_engine),
        failures, "engine checks")
