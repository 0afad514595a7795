"""Suffusion of a binary sample (paper section 2.2, Tables 1 and 2), headless in YADE.

Run one case:   yade -n -x scripts/suffusion.py                (case 1, quick scale)
                yade -n -x scripts/suffusion.py --help
Batch (Table 1): yade-batch scripts/suffusion_cases.table scripts/suffusion.py
Parameters come from readParamsFromTable (or key=value arguments): case (1-6), scale ("quick",
"paper" or "tiny"), timesteps ("stable" or "paper"), duration (s of suffusion, 0 = the scale's
default), seed, out, gradient (hydraulic gradient I; 0 = Table 1's value for the case),
viscosity_factor (fluid viscosity / water's) and tau_excess (tau - 1/2 of the stable lattice
step), both 0 = the scale's value.

Stages:
 1. Sample preparation (saved and reused, one per scale and vertical stress): a binary mixture,
    size ratio 10, 30% fines by mass, inserted as a loose cloud at half size, radii grown to the
    target sizes between fixed walls, isotropic consolidation at 100 kPa with servo-controlled
    walls, then the top wall servo-controlled to sigma_v with rigid lateral and bottom walls.
    Equilibrium: unbalanced force < 0.01 and |sigma - goal| < 1% of the goal.
 2. Suffusion: the fluid engine over the sample with the pressure drop dp = rho g h I along x
    (horizontal) or z (vertical, downwards); the other faces are no-slip walls. The walls normal
    to the flow become permeable: their mask lets coarse grains interact with them and fines pass
    (YADE interaction masks). The servo keeps sigma_v. Fines beyond the outlet (or back through
    the inlet) are recorded (id, time, mass, exit face) and erased.
Outputs in out/suffusion/case<N>_<scale>/: eroded.csv, eroded.png, eroded_grains.csv,
particles_before.vtu/after (VTK), fluid.vti, summary.json, progress on stdout.
"""
import csv
import json
import math
import os
import sys
import time

if "--help" in sys.argv:
    print(__doc__)
    sys.exit(0)

import numpy as np
from yade import O, pack, utils, export
from yade import (ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Box_Aabb, InteractionLoop,
                  Ig2_Sphere_Sphere_ScGeom, Ig2_Box_Sphere_ScGeom, Ip2_FrictMat_FrictMat_MindlinPhys,
                  Law2_ScGeom_MindlinPhys_Mindlin, NewtonIntegrator, FrictMat, TriaxialStressController,
                  PyRunner, Sphere)
from yade.utils import readParamsFromTable

DEFAULTS = dict(case=1, scale="quick", timesteps="stable", duration=0.0, seed=1, out="out/suffusion",
                gradient=0.0, viscosity_factor=0.0, tau_excess=0.0)
# Without a batch table, parameters can be given on the command line as key=value
# (e.g. `yade -n -x scripts/suffusion.py case=5 duration=0.01`).
for arg in sys.argv[1:]:
    key, sep, value = arg.partition("=")
    if not sep or key not in DEFAULTS:
        print(f"suffusion: argument {arg!r}: expected key=value with key in {sorted(DEFAULTS)}", file=sys.stderr)
        sys.exit(2)
    import ast
    try:
        DEFAULTS[key] = ast.literal_eval(value)
    except (ValueError, SyntaxError):
        DEFAULTS[key] = value
readParamsFromTable(noTableOk=True, **DEFAULTS)
from yade.params import table as P  # noqa: E402

import yadelbm  # noqa: E402

# Table 1: vertical stress (Pa), hydraulic gradient, flow direction.
CASES = {1: (0.1e6, 1.0, "x"), 2: (0.5e6, 0.1, "x"), 3: (0.5e6, 1.0, "x"), 4: (0.5e6, 1.0, "z"),
         5: (0.1e6, None, None), 6: (0.5e6, None, None)}

# Scales. Table 2's materials: rho = 2600 kg/m^3, E = 25 GPa, nu = 0.3, friction 0.5, rolling
# friction 0.1; water rho = 1000 kg/m^3, nu = 1.01e-6 m^2/s.
SCALES = {
    # 10 coarse (6 mm) and ~4300 fine (0.6 mm) grains in a 14 mm cube; stiffness 500 x lower so
    # the DEM step is 22 x longer; fines resolved with 3 cells per diameter.
    "quick": dict(n_coarse=10, d_coarse=6e-3, young=5e7, cells_per_fine=3, duration=0.04,
                  viscosity_factor=10.0, tau_excess=0.05),
    # about 62 coarse (26 mm) and 26,700 fine (2.6 mm) grains in a 0.11 m cube (see doc), with
    # the paper's stiffness; fines with 4 cells per diameter (0.65 mm cells, 4.8 M cells).
    # For the tests: 2 coarse and ~860 fines in a ~9 mm cube, otherwise as "quick".
    "tiny": dict(n_coarse=2, d_coarse=6e-3, young=5e7, cells_per_fine=3, duration=0.004,
                 viscosity_factor=10.0, tau_excess=0.05),
    "paper": dict(n_coarse=62, d_coarse=26e-3, young=25e9, cells_per_fine=4, duration=0.02,
                  viscosity_factor=1.0, tau_excess=1e-4),
}
RATIO, FINES_MASS = 10.0, 0.30
RHO_S, POISSON, FRICTION, ROLLING = 2600.0, 0.3, 0.5, 0.1
RHO_F, NU_F, G = 1000.0, 1.01e-6, 9.81
MASK_FINE, MASK_COARSE, MASK_WALL, MASK_PERMEABLE = 0b10, 0b11, 0b11, 0b01


def fail(msg):
    print("suffusion: " + msg, file=sys.stderr)
    sys.exit(2)


if P.case not in CASES:
    fail(f"case = {P.case!r}: Table 1 has cases 1-6")
if P.scale not in SCALES:
    fail(f"scale = {P.scale!r}: choose 'quick', 'paper' or 'tiny' (tests)")
if P.timesteps not in ("stable", "paper"):
    fail(f"timesteps = {P.timesteps!r}: choose 'stable' (tau = 0.51, more DEM steps per lattice step) or 'paper' (10)")
if not (isinstance(P.duration, (int, float)) and P.duration >= 0):
    fail(f"duration = {P.duration!r}: seconds of suffusion, >= 0 (0 = the scale's default)")

if not (isinstance(P.seed, int) and P.seed >= 0):
    fail(f"seed = {P.seed!r}: an integer >= 0 (the random insertion of the grains)")
if not (isinstance(P.out, str) and P.out):
    fail(f"out = {P.out!r}: a folder name (quote it in a batch table: 'out/suffusion')")
if not (isinstance(P.gradient, (int, float)) and 0 <= P.gradient <= 20):
    fail(f"gradient = {P.gradient!r}: hydraulic gradient I in [0, 20] (0 = Table 1's value)")
for name, hi in (("viscosity_factor", 100.0), ("tau_excess", 1.0)):
    v = getattr(P, name)
    if not (isinstance(v, (int, float)) and 0 <= v <= hi):
        fail(f"{name} = {v!r}: a number in [0, {hi:g}] (0 = the scale's value)")
S = dict(SCALES[P.scale])
if P.viscosity_factor:
    S["viscosity_factor"] = float(P.viscosity_factor)
if P.tau_excess:
    S["tau_excess"] = float(P.tau_excess)
sigma_v, gradient, direction = CASES[P.case]
if P.gradient and gradient is not None:
    gradient = float(P.gradient)
d_c = S["d_coarse"]
d_f = d_c / RATIO
os.makedirs(P.out, exist_ok=True)
run_dir = os.path.join(P.out, f"case{P.case}_{P.scale}")
os.makedirs(run_dir, exist_ok=True)
sample_dir = os.path.join(P.out, "samples")
os.makedirs(sample_dir, exist_ok=True)
sample_file = os.path.join(sample_dir, f"sample2_{P.scale}_sv{int(sigma_v / 1e3)}kPa_seed{P.seed}.yade.gz")
sample_info = sample_file.replace(".yade.gz", ".json")


def log(msg):
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


def rolling_stiffness():
    """Rolling stiffness for YADE's Mindlin moment law (N m/rad).

    `Ip2_FrictMat_FrictMat_MindlinPhys.krot` is an absolute stiffness given to every contact,
    not a factor on ks R^2. Left at 1 N m/rad it is ~10^4 times the tangential stiffness of a
    fine contact times r^2, and the rotation of the fines is then integrated at ~15 times its
    critical time step: they spin up to surface speeds of tens of m/s and the fluid sees that.
    We give it the value ks r_f^2 of a fine-fine Hertz-Mindlin contact carrying the mean contact
    force of the consolidation stress (F = 100 kPa d_f^2): the fines, which matter for erosion,
    get krot ~ 1 in the usual relative sense; coarse contacts a smaller relative stiffness, whose
    rolling moment reaches the same plastic limit eta |Fn| R_mean."""
    young, nu, r = S["young"], POISSON, d_f / 2
    e_star = young / (2 * (1 - nu * nu))
    r_star = r / 2
    force = 1e5 * d_f * d_f
    delta = (3 * force / (4 * e_star * math.sqrt(r_star))) ** (2.0 / 3.0)
    g_star = young / (2 * (1 + nu)) / (2 * (2 - nu))
    ks = 8 * g_star * math.sqrt(r_star * delta)
    return ks * r * r


def dem_engines():
    return [ForceResetter(),
            InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Box_Aabb()]),
            InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Box_Sphere_ScGeom()],
                            # Rolling resistance: YADE's Mindlin moment law with plastic limit
                            # eta |Fn| R_mean (eta = rolling friction 0.1) and the rolling
                            # stiffness of rolling_stiffness().
                            [Ip2_FrictMat_FrictMat_MindlinPhys(krot=rolling_stiffness(), eta=ROLLING)],
                            [Law2_ScGeom_MindlinPhys_Mindlin(includeMoment=True)]),
            TriaxialStressController(label="triax", thickness=0.0, stressMask=7, internalCompaction=False,
                                     max_vel=1.0, stressDamping=0.25),
            NewtonIntegrator(damping=0.3, label="newton")]


def stresses(triax):
    """Compressive stresses on the walls (Pa): (horizontal x, vertical, horizontal z). The
    vertical axis is YADE's y, the axis of the TriaxialStressController's top wall."""
    sx = abs(triax.stress(triax.wall_right_id)[0])
    sv = abs(triax.stress(triax.wall_top_id)[1])
    sz = abs(triax.stress(triax.wall_front_id)[2])
    return sx, sv, sz


def box_bounds():
    """Inner faces of the six walls (thickness 0: zero extent along their normal)."""
    walls = [b for b in O.bodies if not isinstance(b.shape, Sphere)]
    lo = np.array([min(b.state.pos[k] for b in walls if b.shape.extents[k] == 0) for k in range(3)])
    hi = np.array([max(b.state.pos[k] for b in walls if b.shape.extents[k] == 0) for k in range(3)])
    return lo, hi


def porosity(triax=None):
    lo, hi = box_bounds()
    vs = sum(4 / 3 * math.pi * b.shape.radius ** 3 for b in O.bodies if isinstance(b.shape, Sphere))
    return 1.0 - vs / float(np.prod(hi - lo))


def run_until(cond, chunk, max_steps, what):
    start = O.iter
    while not cond():
        if O.iter - start > max_steps:
            log(f"{what}: stopped after {max_steps} steps without reaching the criterion")
            return False
        O.run(chunk, True)
    return True


def prepare():
    """Builds (or reuses) the prepared sample for this scale and vertical stress."""
    if os.path.exists(sample_file) and os.path.exists(sample_info):
        log(f"reusing prepared sample {sample_file}")
        with open(sample_info) as f:
            return json.load(f)
    t0 = time.time()
    O.reset()
    mat = O.materials.append(FrictMat(young=S["young"], poisson=POISSON, density=RHO_S,
                                      frictionAngle=math.atan(FRICTION), label="grains"))
    wmat = O.materials.append(FrictMat(young=S["young"], poisson=POISSON, density=0,
                                       frictionAngle=0.0, label="walls"))
    v_c = math.pi / 6 * d_c ** 3
    v_f = v_c / RATIO ** 3
    n_c = S["n_coarse"]
    n_f = int(round(n_c * v_c * FINES_MASS / (1 - FINES_MASS) / v_f))
    v_solid = n_c * v_c + n_f * v_f
    L0 = (v_solid / 0.42) ** (1.0 / 3.0)  # loose box; compaction brings it to about 0.62
    walls = utils.aabbWalls([(0, 0, 0), (L0, L0, L0)], thickness=0, material=wmat)
    O.bodies.append(walls)
    sp = pack.SpherePack()
    half = 0.5  # inserted at half size, then grown (radius expansion)
    sp.makeCloud((0, 0, 0), (L0, L0, L0), rMean=half * d_c / 2, rRelFuzz=0.0, num=n_c, seed=P.seed)
    sp.makeCloud((0, 0, 0), (L0, L0, L0), rMean=half * d_f / 2, rRelFuzz=0.0, num=n_f, seed=P.seed + 1)
    sp.toSimulation(material=mat)
    spheres = [b for b in O.bodies if isinstance(b.shape, Sphere)]
    placed_c = sum(1 for b in spheres if b.shape.radius > half * d_c / 4)
    log(f"preparation: {placed_c} coarse + {len(spheres) - placed_c} fine grains (asked {n_c} + {n_f}), box {L0 * 1e3:.1f} mm")
    O.engines = dem_engines()
    triax = O.engines[3]
    O.dt = 0.5 * utils.PWaveTimeStep()
    # Radius expansion to the target sizes with the walls fixed.
    triax.wall_left_activated = triax.wall_right_activated = False
    triax.wall_front_activated = triax.wall_back_activated = False
    triax.wall_top_activated = triax.wall_bottom_activated = False
    steps = 10
    factor = (1.0 / half) ** (1.0 / steps)
    for k in range(steps):
        utils.growParticles(factor, updateMass=True, dynamicOnly=True)
        O.dt = 0.5 * utils.PWaveTimeStep()
        O.run(300, True)
    # Isotropic consolidation at 100 kPa with all walls servo-controlled.
    for a in ("left", "right", "front", "back", "top", "bottom"):
        setattr(triax, f"wall_{a}_activated", True)
    triax.stressMask = 7
    triax.goal1 = triax.goal2 = triax.goal3 = -1e5

    def iso_done():
        s = stresses(triax)
        return utils.unbalancedForce() < 0.01 and all(abs(x - 1e5) < 0.01 * 1e5 for x in s)

    run_until(iso_done, 500, 200000, "isotropic consolidation")
    log(f"isotropic 100 kPa: stresses {tuple(round(x / 1e3, 1) for x in stresses(triax))} kPa, "
        f"porosity {porosity(triax):.3f}, {O.iter} steps")
    # Top wall servo to sigma_v; lateral and bottom walls rigid.
    for a in ("left", "right", "front", "back", "bottom"):
        setattr(triax, f"wall_{a}_activated", False)
    triax.stressMask = 2  # y: the vertical axis
    triax.goal2 = -sigma_v

    def vert_done():
        return utils.unbalancedForce() < 0.01 and abs(stresses(triax)[1] - sigma_v) < 0.01 * sigma_v

    ok = run_until(vert_done, 500, 300000, "vertical loading")
    # Grains that escaped through the wall edges during radius expansion are removed, and the
    # kinetic energy left in rattlers (free grains spinning or drifting in the pores) is reset:
    # the prepared sample starts at rest.
    lo, hi = box_bounds()
    escaped = [b.id for b in O.bodies if isinstance(b.shape, Sphere)
               and (np.any(np.array(b.state.pos) < lo) or np.any(np.array(b.state.pos) > hi))]
    for i in escaped:
        O.bodies.erase(i)
    for b in O.bodies:
        if isinstance(b.shape, Sphere):
            b.state.vel = (0, 0, 0)
            b.state.angVel = (0, 0, 0)
    O.run(2000, True)
    spheres = [b for b in O.bodies if isinstance(b.shape, Sphere)]
    sx, sv, sz = stresses(triax)
    sh = 0.5 * (sx + sz)
    p = (sv + 2 * sh) / 3
    info = {"scale": P.scale, "sigma_v_target_pa": sigma_v, "stresses_pa_x_vertical_z": [sx, sv, sz],
            "stress_ratio_eta_q_over_p": (sv - sh) / p, "k0_sigma_h_over_sigma_v": sh / sv,
            "porosity": porosity(), "unbalanced_force": utils.unbalancedForce(),
            "equilibrium_reached": ok, "escaped_and_removed": len(escaped),
            "fines_mass_fraction": sum(b.state.mass for b in spheres if b.shape.radius < 0.3 * d_c)
            / sum(b.state.mass for b in spheres),
            "n_coarse": sum(1 for b in spheres if b.shape.radius > 0.3 * d_c),
            "n_fine": sum(1 for b in spheres if b.shape.radius < 0.3 * d_c),
            "d_coarse_m": d_c, "d_fine_m": d_f, "young_pa": S["young"], "dem_dt_s": O.dt,
            "steps": O.iter, "wall_s": time.time() - t0}
    log(f"prepared: sigma (x, vertical, z) = {tuple(round(x / 1e3, 1) for x in (sx, sv, sz))} kPa, eta = q/p = "
        f"{info['stress_ratio_eta_q_over_p']:.3f}, porosity {porosity():.3f} ({info['wall_s']:.0f} s)")
    O.save(sample_file)
    with open(sample_info, "w") as f:
        json.dump(info, f, indent=2)
    return info


def suffusion(info):
    O.load(sample_file)
    triax = [e for e in O.engines if isinstance(e, TriaxialStressController)][0]
    newton = [e for e in O.engines if isinstance(e, NewtonIntegrator)][0]
    wall_ids = [triax.wall_left_id, triax.wall_right_id, triax.wall_bottom_id, triax.wall_top_id,
                triax.wall_back_id, triax.wall_front_id]
    fines = [b for b in O.bodies if isinstance(b.shape, Sphere) and b.shape.radius < 0.3 * d_c]
    for b in O.bodies:
        if isinstance(b.shape, Sphere):
            b.mask = MASK_FINE if b.shape.radius < 0.3 * d_c else MASK_COARSE
        else:
            b.mask = MASK_WALL
    # Horizontal flow along x; vertical flow along YADE's y (the servo axis), downwards.
    axis = {"x": 0, "z": 1}.get(direction)
    flow_axis = "xyz"[axis] if axis is not None else None
    lo, hi = box_bounds()
    permeable = []
    if axis is not None:
        for i in wall_ids:
            if O.bodies[i].shape.extents[axis] == 0:
                O.bodies[i].mask = MASK_PERMEABLE
                permeable.append(i)
        fine_set = set(b.id for b in fines)
        for it in list(O.interactions):
            if (it.id1 in permeable and it.id2 in fine_set) or (it.id2 in permeable and it.id1 in fine_set):
                O.interactions.erase(it.id1, it.id2)
    export.VTKExporter(os.path.join(run_dir, "particles_before")).exportSpheres(what=dict(radius="b.shape.radius"))
    m_fines = sum(b.state.mass for b in fines)
    eroded = []
    # A fine has left the sample when its centre crosses a face (the fluid no longer acts on it).
    out_lo = lo.copy()
    out_hi = hi.copy()

    # Body ids only: a Python Body of an erased body must not be touched again.
    fine_ids = [b.id for b in fines]
    coarse_ids = [b.id for b in O.bodies if isinstance(b.shape, Sphere) and b.shape.radius >= 0.3 * d_c]
    coarse_passed = set()
    n_fines0 = len(fine_ids)
    del fines[:]

    recorder = []  # the detachment recorder, once the flow starts

    def track():
        for i in fine_ids:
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
                eroded.append((i, O.time, b.state.mass, face))
                if recorder:
                    recorder[0].eroded(i, face)
                O.bodies.erase(i)
        fine_ids[:] = [i for i in fine_ids if O.bodies[i] is not None]
        for i in coarse_ids:  # the permeable walls must hold every coarse grain
            x = O.bodies[i].state.pos
            if any(x[k] > out_hi[k] or x[k] < out_lo[k] for k in range(3)):
                coarse_passed.add(i)

    O.engines = O.engines + [PyRunner(command="__import__('__main__').track()", iterPeriod=200, label="tracker")]
    sys.modules["__main__"].track = track
    # Making the walls permeable releases the fines that were pressed against them: relax the
    # sample without fluid (damped) until the released fines have left, then start at rest.
    # These fines are counted apart ("released"), not as eroded by the flow.
    if axis is not None:
        newton.damping = 0.3
        O.run(3000, True)
        released = list(eroded)
        eroded.clear()
        for i in fine_ids:
            O.bodies[i].state.vel = (0, 0, 0)
            O.bodies[i].state.angVel = (0, 0, 0)
        log(f"permeable walls: {len(released)} fines released by the walls and removed before the flow")
    else:
        released = []
    # Cundall's local damping stays on (0.2): the soft quick-scale grains otherwise keep
    # rattlers bouncing at metres per second, faster than the lattice can follow; the servo
    # wall's speed is limited to 1 cm/s so that it cannot pump energy into the sample.
    newton.damping = 0.2
    triax.max_vel = 0.01
    lbm = None
    dt_dem = O.dt
    if axis is not None:
        dx = d_f / S["cells_per_fine"]
        nu = NU_F * S["viscosity_factor"]
        h = float(hi[axis] - lo[axis])
        dp = RHO_F * G * h * gradient  # dp = rho g h I
        sign = 1.0 if direction == "x" else -1.0  # vertical flow goes downwards
        if P.timesteps == "paper":
            substeps = 10
        else:
            # Stable: the lattice step of tau = 1/2 + tau_excess. At I = 1 water runs at
            # ~1 m/s through the pores of the coarse skeleton once the fines have left them
            # (Darcy: k dp/(h mu) with k ~ d_c^2 n^3 / (180 (1 - n)^2)); tau_excess is chosen
            # per scale to keep the lattice Mach number of that flow low. The pressure drop is
            # imposed as the equivalent body force (drive="body_force"), so the lattice density
            # stays uniform and no compressibility limit caps the step.
            dt_lbm = S["tau_excess"] * dx * dx / (3 * nu)
            substeps = max(1, int(round(dt_lbm / dt_dem)))
        # The lattice covers the sample with whole cells, up to one cell beyond its upper
        # faces, so that no grain inside the sample is left out of the fluid.
        hi_lattice = lo + np.ceil((hi - lo) / dx - 1e-6) * dx
        lbm = yadelbm.LBMEngine(box=(tuple(lo), tuple(hi_lattice)), dx=dx, nu=nu, rho=RHO_F,
                                dt=substeps * dt_dem, substeps=substeps, collision="trt",
                                precision="float", boundary=("wall", "wall", "wall"), flow_axis=flow_axis,
                                pressure_drop=sign * dp, drive="body_force", buoyancy=False,
                                gravity=(0, -G, 0), label="lbm", report_at_exit=False,
                                fast_particles="clamp", clamp_speed=0.1)
        k = [i for i, e in enumerate(O.engines) if isinstance(e, NewtonIntegrator)][0]
        O.engines = O.engines[:k] + [lbm] + O.engines[k:]
        # Detachment analyzers (doc/detachment.md), every 5 lattice steps, on the fines that
        # start in the central cube (the paper analyses the central 0.10 m of its 0.11 m
        # sample: the same 10/11 of the edge, away from the walls at every scale).
        centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * (10.0 / 11.0)
        candidates = [i for i in fine_ids
                      if all(abs(O.bodies[i].state.pos[k] - centre[k]) <= half[k] for k in range(3))]
        rec = yadelbm.DetachmentRecorder(ids=candidates, lbm=lbm, iterPeriod=5 * substeps, label="detach")
        log(f"detachment analyzers: {len(candidates)} of {len(fine_ids)} fines start in the central cube "
            f"(edge 10/11 of the sample's), recorded every {5 * substeps} DEM steps")
        O.engines = O.engines + [rec]
        recorder.append(rec)
        log(f"suffusion case {P.case}: I = {gradient}, dp = {dp:.4g} Pa over {h * 1e3:.2f} mm along "
            f"{direction}{' downwards' if direction == 'z' else ''}, {substeps} DEM steps per lattice step "
            f"({P.timesteps} time steps)")
    else:
        log(f"case {P.case}: no flow (reference case), servo at {sigma_v / 1e3:.0f} kPa")
    duration = P.duration or S["duration"]
    n_steps = int(round(duration / dt_dem))
    t0, time0 = time.time(), O.time
    rows = []
    chunk = max(200, n_steps // 40)
    if lbm is not None:
        chunk = max(substeps, chunk // substeps * substeps)
    step0 = O.iter
    while O.iter - step0 < n_steps:
        O.run(chunk, True)
        frac = sum(e[2] for e in eroded) / m_fines
        sz = stresses(triax)[1]
        rows.append((O.time - time0, frac, len(eroded)))
        mach = lbm.lattice.diagnostics()["max_mach"] if lbm is not None else 0.0
        vmax = max((O.bodies[i].state.vel.norm() for i in fine_ids), default=0.0)
        log(f"  t = {(O.time - time0) * 1e3:7.2f} ms of {duration * 1e3:.1f}: eroded {frac:.4%} of fines "
            f"({len(eroded)} grains), sigma_v {sz / 1e3:.1f} kPa, Mach {mach:.3g}, fastest fine {vmax:.3g} m/s, "
            f"{time.time() - t0:.0f} s")
    wall = time.time() - t0
    # Outputs.
    with open(os.path.join(run_dir, "eroded.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time_s", "eroded_mass_fraction", "eroded_grains"])
        w.writerows(rows)
    with open(os.path.join(run_dir, "eroded_grains.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["id", "time_s", "mass_kg", "exit_face"])
        w.writerows([(i, t - time0, m, face) for i, t, m, face in eroded])
    export.VTKExporter(os.path.join(run_dir, "particles_after")).exportSpheres(what=dict(radius="b.shape.radius"))
    detachment = None
    if lbm is not None:
        lbm.write_vti(os.path.join(run_dir, "fluid.vti"))
        detachment = recorder[0].save(run_dir, t0=time0, title=f"(case {P.case}, {P.scale} scale)",
                                      flow_direction=direction)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([r[0] * 1e3 for r in rows], [100 * r[1] for r in rows], "-o", ms=3)
    ax.set_xlabel("time of suffusion (ms)")
    ax.set_ylabel("eroded fines (% of fines mass)")
    ax.set_title(f"case {P.case} ({P.scale} scale): sigma_v = {sigma_v / 1e6:.1f} MPa, I = {gradient}, "
                 f"flow {direction or 'none'}")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(run_dir, "eroded.png"), dpi=120)
    summary = {"case": P.case, "scale": P.scale, "timesteps": P.timesteps, "sigma_v_pa": sigma_v,
               "hydraulic_gradient": gradient, "flow_direction": direction, "sample": info,
               "duration_s": O.time - time0, "eroded_mass_fraction": rows[-1][1] if rows else 0.0,
               "eroded_grains": len(eroded), "fines_initial": n_fines0,
               "fines_released_by_permeable_walls_before_flow": len(released),
               "coarse_grains_outside_sample": len(coarse_passed),
               "eroded_faces": {f: sum(1 for e in eroded if e[3] == f) for f in sorted(set(e[3] for e in eroded))},
               "wall_s": wall, "dem_dt_s": dt_dem,
               "lbm": None if lbm is None else {"shape": lbm.shape, "dx_m": lbm.dx, "dt_s": lbm.conv.dt,
                                                "tau": lbm.conv.tau, "substeps": lbm.substeps,
                                                "timing": lbm.timing()},
               "detachment": detachment,
               "files": ["eroded.csv", "eroded.png", "eroded_grains.csv", "particles_before", "particles_after",
                         "fluid.vti", "summary.json"] + (detachment["files"] if detachment else [])}
    with open(os.path.join(run_dir, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2, default=str)
    log(f"case {P.case}: eroded {summary['eroded_mass_fraction']:.4%} of the fines ({len(eroded)} grains) "
        f"in {summary['duration_s'] * 1e3:.1f} ms; outputs in {run_dir}")
    if lbm is not None:
        log(lbm.report())
        with open(os.path.join(run_dir, "detachment_report.txt")) as f:
            log(f.read().rstrip())


info = prepare()
suffusion(info)
