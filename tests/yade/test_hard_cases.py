"""Hard numerical cases for the LBMEngine inside YADE: each either runs stably with a sane result
or stops with a clear error before anything wrong is written. Run headless:
yade -n -x tests/yade/test_hard_cases.py (exit code 0 when all pass).
"""
import math
import os
import sys
import warnings

import numpy as np
from yade import O, utils, ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, NewtonIntegrator, FrictMat
import yadelbm

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))  # yade_checks, next to this script
from yade_checks import run_all  # noqa: E402

failures = []


def ok(name, cond, detail):
    print(f"  {name:62s} {detail}  {'PASS' if cond else 'FAIL'}", flush=True)
    if not cond:
        failures.append(name)


def scene(lbm, gravity=(0, 0, 0)):
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]), lbm,
                 NewtonIntegrator(gravity=gravity, damping=0.0)]


def mat():
    return O.materials.append(FrictMat(density=2600, young=1e7, poisson=0.3, frictionAngle=0.5))


def engine(**kw):
    base = dict(box=((0, 0, 0), (0.016, 0.016, 0.016)), dx=1e-3, nu=1e-5, rho=1000.0, tau=0.8,
                boundary=("periodic",) * 3, buoyancy=False, label="lbm", report_at_exit=False, verbose=False)
    base.update(kw)
    return yadelbm.LBMEngine(**base)


def no_bodies():
    O.reset()
    O.dt = 1e-4
    lbm = engine()
    scene(lbm)
    O.run(2000, True)
    d = lbm.lattice.diagnostics()
    ok("no bodies: the fluid runs, mass kept", abs(d["mass"] - 16 ** 3) < 1e-9 * 16 ** 3,
       f"mass {d['mass']:.12g}, {lbm.lattice_steps} lattice steps")


def tiny_and_shared():
    O.reset()
    O.dt = 1e-4
    m = mat()
    # A sphere smaller than a cell, and six spheres sharing cells around one point.
    O.bodies.append(utils.sphere((0.004, 0.004, 0.004), 0.0003, material=m, fixed=True))
    for k in range(6):
        O.bodies.append(utils.sphere((0.010 + 0.0002 * k, 0.010, 0.010 + 0.0001 * k), 0.0004, material=m,
                                     fixed=True))
    lbm = engine(drive="body_force", flow_axis="x", pressure_drop=0.05)
    scene(lbm)
    O.run(200, True)
    st = lbm.lattice.coupling_stats()
    f = lbm.fluid_forces_by_id(list(range(7)))
    ok("sphere below a cell and spheres sharing cells: finite forces",
       np.isfinite(f).all() and (np.abs(f[:, 0]) > 0).all(),
       f"forces x {f[:, 0].min():.3e}..{f[:, 0].max():.3e} N, overflow cells {st['overflow_cells']}")


def fast_particle_refused():
    """The lattice refuses a sphere moving a cell or more per lattice step; the engine's error
    names the YADE body, its speed in m/s and in cells per step, dx, dt and the remedies."""
    O.reset()
    O.dt = 1e-4
    m = mat()
    # Body 0 is not coupled (mask): the fast sphere is body 1 and the lattice's particle 0.
    O.bodies.append(utils.sphere((0.004, 0.004, 0.004), 0.001, material=m, fixed=True, mask=1))
    b = O.bodies.append(utils.sphere((0.008, 0.008, 0.008), 0.002, material=m, mask=2))
    O.bodies[b].state.vel = (50.0, 0, 0)  # dt = 0.01 s: 500 cells per lattice step
    lbm = engine(mask=2)
    scene(lbm)
    try:
        O.run(2, True)
        ok("particle faster than a cell per step: refused", False, "ran")
    except Exception as e:
        msg = str(e)
        words = [f"body {b}: speed 50 m/s", "500 cells per lattice step", "dx = 0.001 m", "dt = 0.01 s",
                 "smaller lattice time step", "fast_particles='clamp'"]
        missing = [w for w in words if w not in msg]
        ok("particle faster than a cell per step: refused, body named", not missing,
           (f"missing {missing}: " if missing else "") + (msg.splitlines()[-1][:110] if msg else ""))


def fast_particle_clamped():
    O.reset()
    O.dt = 1e-4
    m = mat()
    b = O.bodies.append(utils.sphere((0.008, 0.008, 0.008), 0.002, material=m))
    O.bodies[b].state.vel = (50.0, 0, 0)
    O.bodies[b].state.blockedDOFs = "xyzXYZ"
    lbm = engine(fast_particles="clamp", clamp_speed=0.1)
    scene(lbm)
    O.run(50, True)
    d = lbm.lattice.diagnostics()
    ok("particle faster than a cell per step, clamp: stable", math.isfinite(d["max_mach"]) and d["max_mach"] < 0.5,
       f"max Mach {d['max_mach']:.3f}, clamped {lbm.clamped_particles}")


def crossing_faces():
    """Spheres crossing the periodic faces of a body-force-driven channel."""
    O.reset()
    O.dt = 1e-4
    m = mat()
    ids = [O.bodies.append(utils.sphere((x, 0.008, 0.008), 0.0015, material=m)) for x in (0.0005, 0.0155)]
    for i in ids:
        O.bodies[i].state.vel = (0.01, 0, 0)  # 0.1 cell per lattice step
        O.bodies[i].state.blockedDOFs = "xyzXYZ"
    lbm = engine(drive="body_force", flow_axis="x", pressure_drop=0.05)
    scene(lbm)
    O.run(3000, True)
    d = lbm.lattice.diagnostics()
    ok("spheres crossing the inlet/outlet faces: stable, mass kept",
       math.isfinite(d["max_mach"]) and abs(d["mass"] / 16 ** 3 - 1) < 1e-6,
       f"mass change {d['mass'] / 16 ** 3 - 1:.2e}, max Mach {d['max_mach']:.3f}")


def paper_tau(collision):
    """tau - 1/2 = 1e-5 (the paper's parameters): warned at start; the run either stays finite or
    stops with InstabilityError naming the step and the cell."""
    O.reset()
    O.dt = 4.45e-8
    m = mat()
    O.bodies.append(utils.sphere((0.0015, 0.0015, 0.0015), 0.0006, material=m, fixed=True))
    lbm = yadelbm.LBMEngine(box=((0, 0, 0), (0.003, 0.003, 0.003)), dx=3e-4, nu=1.01e-6, rho=1000.0,
                            dt=4.45e-7, collision=collision, flow_axis="x", drive="body_force",
                            hydraulic_gradient=1.0, gravity=(0, 0, -9.81), boundary=("wall", "wall", "wall"),
                            buoyancy=False, label="lbm", report_at_exit=False, verbose=False)
    scene(lbm)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        try:
            O.run(2000, True)
            d = lbm.lattice.diagnostics()
            outcome = f"ran {lbm.lattice_steps} lattice steps, max Mach {d['max_mach']:.2e}"
            good = math.isfinite(d["max_mach"])
        except Exception as e:
            outcome = "stopped: " + str(e).splitlines()[-1][:90]
            good = "lattice step" in str(e) and "cell" in str(e)
    warned = any("tau" in str(x.message) for x in w)
    ok(f"tau - 1/2 = {lbm.conv.tau - 0.5:.1e}, {collision.upper()}, I = 1: warned, stable or stopped", warned and good,
       outcome)


def high_mach():
    """A forcing far beyond what the lattice models: the detector stops within the step."""
    O.reset()
    O.dt = 1e-3
    lbm = engine(tau=0.51, drive="body_force", flow_axis="x", pressure_drop=60.0,
                 boundary=("periodic", "wall", "wall"))
    scene(lbm)
    try:
        O.run(3000, True)
        d = lbm.lattice.diagnostics()
        ok("lattice Mach number beyond 0.3: stopped", False, f"ran, max Mach {d['max_mach']:.3f}")
    except Exception as e:
        msg = str(e)
        ok("lattice Mach number beyond 0.3: stopped", "lattice step" in msg and "Mach" in msg,
           msg.splitlines()[-1][:110])
    f = lbm.lattice.populations()
    ok("after the stop the last good state is kept (finite)", np.isfinite(f).all(), f"{f.size} finite values")


def all_eroded():
    """Every candidate leaves: the recorder reports them all and its figures still come out."""
    import tempfile
    O.reset()
    O.dt = 1e-4
    m = mat()
    ids = [O.bodies.append(utils.sphere((0.004 * (k + 1), 0.008, 0.008), 0.001, material=m)) for k in range(3)]
    lbm = engine()
    rec = yadelbm.DetachmentRecorder(ids=ids, lbm=lbm, iterPeriod=5, verbose=False)
    scene(lbm)
    O.engines = O.engines + [rec]
    O.run(20, True)
    for i in ids:
        rec.eroded(i, "+x")
        O.bodies.erase(i)
    O.run(20, True)
    with tempfile.TemporaryDirectory() as d:
        s = rec.save(d, flow_direction="x")
    ok("all candidates eroded: recorded, report written", s["eroded_grains"] == 3 and lbm.lattice_steps > 0,
       f"{s['eroded_grains']} eroded, {s['records']} records")


def paper_geometry_gradient_one():
    """I = 1 over the paper's 0.11 m cube at its resolution (0.65 mm cells, 169^3) with a layer of
    fixed fines, at the paper's time steps (tau - 1/2 = 3e-6, TRT): warned, and the first lattice
    steps stay finite at low Mach."""
    O.reset()
    O.dt = 4.45e-8
    m = mat()
    rng = np.random.default_rng(1)
    for k in range(400):
        O.bodies.append(utils.sphere(tuple(rng.uniform(0.01, 0.10, size=3)), 0.0013, material=m, fixed=True))
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        lbm = yadelbm.LBMEngine(box=((0, 0, 0), (0.11, 0.11, 0.11)), dx=0.65e-3, nu=1.01e-6, rho=1000.0,
                                dt=4.45e-7, collision="trt", precision="float", flow_axis="x",
                                drive="body_force", hydraulic_gradient=1.0, gravity=(0, 0, -9.81),
                                boundary=("wall", "wall", "wall"), buoyancy=False, label="lbm",
                                report_at_exit=False, verbose=False)
        scene(lbm)
        O.run(50, True)  # 10 DEM steps per lattice step: 5 lattice steps
    d = lbm.lattice.diagnostics()
    warned = any("tau" in str(x.message) for x in w)
    ok("paper geometry (169^3), I = 1, paper time steps: warned, finite",
       warned and math.isfinite(d["max_mach"]) and d["max_mach"] < 0.3,
       f"shape {lbm.shape}, tau - 1/2 = {lbm.conv.tau - 0.5:.1e}, {lbm.lattice_steps} steps, max Mach {d['max_mach']:.2e}")


run_all((paper_geometry_gradient_one, no_bodies, tiny_and_shared, fast_particle_refused, fast_particle_clamped,
         crossing_faces, lambda: paper_tau("bgk"), lambda: paper_tau("trt"), high_mach, all_eroded),
        failures, "hard cases")
