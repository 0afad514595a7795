"""The DEM side of the suffusion scenes: engine list, rolling stiffness, stress measures on the
walls, box bounds, porosity and run_until. Runs inside YADE (the functions import it on call).

The vertical axis is YADE's y: the axis of the TriaxialStressController's top wall.
"""
import math

from .. import _runner


def _yade():
    return _runner.yade("yadelbm.scenes.dem")


def rolling_stiffness(young, poisson, d_fine, stress=1e5):
    """Rolling stiffness (N m/rad) for YADE's Mindlin moment law.

    `Ip2_FrictMat_FrictMat_MindlinPhys.krot` is an absolute stiffness given to every contact, not
    a factor on ks R^2. Left at 1 N m/rad it is ~10^4 times the tangential stiffness of a fine
    contact times r^2, and the rotation of the fines is then integrated at ~15 times its critical
    time step: they spin up to surface speeds of tens of m/s and the fluid sees that. This gives
    the value ks r_f^2 of a fine-fine Hertz-Mindlin contact carrying the mean contact force of the
    consolidation stress (F = stress d_f^2, stress in Pa): the fines, which matter for erosion,
    get krot ~ 1 in the usual relative sense; coarse contacts a smaller relative stiffness, whose
    rolling moment reaches the same plastic limit eta |Fn| R_mean. young in Pa, d_fine in m."""
    nu, r = poisson, d_fine / 2
    e_star = young / (2 * (1 - nu * nu))
    r_star = r / 2
    force = stress * d_fine * d_fine
    delta = (3 * force / (4 * e_star * math.sqrt(r_star))) ** (2.0 / 3.0)
    g_star = young / (2 * (1 + nu)) / (2 * (2 - nu))
    ks = 8 * g_star * math.sqrt(r_star * delta)
    return ks * r * r


def engines(krot, eta, damping=0.3, restitution=None, gravity=0.0):
    """[ForceResetter, collider, InteractionLoop (Hertz-Mindlin with rolling resistance: YADE's
    moment law, plastic limit eta |Fn| R_mean, rolling and twisting stiffness krot in N m/rad
    (set_twist_stiffness says why the twist); with
    `restitution`, the contacts' viscous damping of that normal and tangential coefficient of
    restitution, else none), TriaxialStressController (label "triax", walls of zero thickness, all
    six servo-controlled), NewtonIntegrator (label "newton", Cundall damping `damping`, gravity
    `gravity` m/s^2 along -y, the vertical axis)]."""
    y = _yade()
    ip = y.Ip2_FrictMat_FrictMat_MindlinPhys(krot=krot, ktwist=krot, eta=eta)
    if restitution is not None:
        ip.en, ip.es = restitution_makers(restitution)
    return [y.ForceResetter(),
            y.InsertionSortCollider([y.Bo1_Sphere_Aabb(), y.Bo1_Box_Aabb()]),
            y.InteractionLoop([y.Ig2_Sphere_Sphere_ScGeom(), y.Ig2_Box_Sphere_ScGeom()],
                              [ip],
                              [y.Law2_ScGeom_MindlinPhys_Mindlin(includeMoment=True)]),
            y.TriaxialStressController(label="triax", thickness=0.0, stressMask=7, internalCompaction=False,
                                       max_vel=1.0, stressDamping=0.25),
            y.NewtonIntegrator(damping=damping, gravity=(0, -float(gravity), 0), label="newton")]


def grain_material():
    """The id of the material labelled "grains" (sample.insert_cloud); LookupError if none."""
    O = _yade().O
    for k, m in enumerate(O.materials):
        if m.label == "grains":
            return k
    raise LookupError('no material labelled "grains" in O.materials')


def restitution_makers(e):
    """(en, es) MatchMakers of Ip2_FrictMat_FrictMat_MindlinPhys: coefficient of restitution e
    between two grains, 1 (no viscous damping) against the walls, whose servo would otherwise
    read the dashpots' force as stress."""
    y = _yade()
    g = grain_material()
    return tuple(y.MatchMaker(matches=[(g, g, float(e))], algo="val", val=1.0) for _ in range(2))


def damping_ratios(e):
    """(betan, betas): the damping ratios YADE's Hertz-Mindlin law gives a grain contact of
    coefficient of restitution e, as Ip2_FrictMat_FrictMat_MindlinPhys computes them (measured on
    a pair of spheres in a second scene, O.switchScene; the current scene is left as it was)."""
    y = _yade()
    O = y.O
    from yade import utils
    O.switchScene()
    try:
        m = O.materials.append(y.FrictMat(young=1e7, poisson=0.3, density=1000, frictionAngle=0.4))
        O.bodies.append([utils.sphere((0, 0, 0), 1e-3, material=m), utils.sphere((1.999e-3, 0, 0), 1e-3, material=m)])
        ip = y.Ip2_FrictMat_FrictMat_MindlinPhys(en=y.MatchMaker(algo="val", val=float(e)),
                                                 es=y.MatchMaker(algo="val", val=float(e)))
        O.engines = [y.ForceResetter(), y.InsertionSortCollider([y.Bo1_Sphere_Aabb()]),
                     y.InteractionLoop([y.Ig2_Sphere_Sphere_ScGeom()], [ip], [y.Law2_ScGeom_MindlinPhys_Mindlin()]),
                     y.NewtonIntegrator()]
        O.dt = 1e-9
        O.step()
        i = O.interactions[0, 1]
        return float(i.phys.betan), float(i.phys.betas)
    finally:
        O.interactions.clear()
        O.bodies.clear()
        O.engines = []
        O.switchScene()


def set_restitution(e):
    """Coefficient of restitution e between grains from now on: the Hertz-Mindlin functor's en and
    es (restitution_makers) for new contacts, and the damping ratios (damping_ratios) of every
    existing grain-grain contact. Returns the number of contacts changed."""
    y = _yade()
    O = y.O
    bn, bs = damping_ratios(e)
    loop = find("InteractionLoop")
    for f in loop.physDispatcher.functors:
        if isinstance(f, y.Ip2_FrictMat_FrictMat_MindlinPhys):
            f.en, f.es = restitution_makers(e)
    g = grain_material()
    n = 0
    for i in O.interactions:
        if not i.isReal or not isinstance(i.phys, y.MindlinPhys):
            continue
        if O.bodies[i.id1].material.id == g and O.bodies[i.id2].material.id == g:
            i.phys.betan, i.phys.betas = bn, bs
            n += 1
    return n


def set_twist_stiffness():
    """The twisting stiffness of YADE's Mindlin moment law equal to the rolling one, on the
    functor (ktwist = krot) and on every existing contact (ktw = kr); returns the number of
    contacts changed. Without it (YADE's default ktwist = 0) nothing resists a grain's spin about
    a contact normal, and a fine held between two loaded contacts was driven up to rim speeds of
    10 m/s within a millisecond at 500 kPa (doc/design/2026-12-24-twisting-stiffness.md)."""
    y = _yade()
    O = y.O
    for f in find("InteractionLoop").physDispatcher.functors:
        if isinstance(f, y.Ip2_FrictMat_FrictMat_MindlinPhys):
            f.ktwist = f.krot
    n = 0
    for i in O.interactions:
        if i.isReal and isinstance(i.phys, y.MindlinPhys):
            i.phys.ktw = i.phys.kr
            n += 1
    return n


def find(kind):
    """The first engine of O.engines that is an instance of `kind` (a class or a YADE class name);
    LookupError if none."""
    y = _yade()
    cls = getattr(y, kind) if isinstance(kind, str) else kind
    for e in y.O.engines:
        if isinstance(e, cls):
            return e
    raise LookupError(f"no {getattr(cls, '__name__', cls)} in O.engines")


def insert_before(engine, kind="NewtonIntegrator"):
    """Puts `engine` into O.engines just before the first engine of `kind` (the fluid engine goes
    before the integrator, which then moves the grains with the fluid forces)."""
    y = _yade()
    cls = getattr(y, kind) if isinstance(kind, str) else kind
    eng = list(y.O.engines)
    k = [i for i, e in enumerate(eng) if isinstance(e, cls)][0]
    y.O.engines = eng[:k] + [engine] + eng[k:]


def wall_ids(triax):
    """The six wall ids of the controller: left, right (x), bottom, top (y), back, front (z)."""
    return [triax.wall_left_id, triax.wall_right_id, triax.wall_bottom_id, triax.wall_top_id,
            triax.wall_back_id, triax.wall_front_id]


def stresses(triax):
    """Compressive stresses on the walls (Pa): (horizontal x, vertical, horizontal z)."""
    sx = abs(triax.stress(triax.wall_right_id)[0])
    sv = abs(triax.stress(triax.wall_top_id)[1])
    sz = abs(triax.stress(triax.wall_front_id)[2])
    return sx, sv, sz


def stress_state(triax):
    """dict of the wall stresses and the invariants: sigma (x, vertical, z) in Pa, sigma_h (mean
    lateral), p = (sigma_v + 2 sigma_h)/3, q = sigma_v - sigma_h, eta = q/p, K0 = sigma_h/sigma_v."""
    sx, sv, sz = stresses(triax)
    sh = 0.5 * (sx + sz)
    p = (sv + 2 * sh) / 3
    return {"sx": sx, "sv": sv, "sz": sz, "sh": sh, "p": p, "q": sv - sh, "eta": (sv - sh) / p, "k0": sh / sv}


def spheres():
    """The spherical bodies of the scene."""
    y = _yade()
    return [b for b in y.O.bodies if isinstance(b.shape, y.Sphere)]


def box_bounds():
    """Inner faces of the walls (boxes of zero extent along their normal): (lo, hi) numpy arrays."""
    import numpy as np
    y = _yade()
    walls = [b for b in y.O.bodies if not isinstance(b.shape, y.Sphere)]
    lo = np.array([min(b.state.pos[k] for b in walls if b.shape.extents[k] == 0) for k in range(3)])
    hi = np.array([max(b.state.pos[k] for b in walls if b.shape.extents[k] == 0) for k in range(3)])
    return lo, hi


def porosity():
    """1 - volume of the spheres / volume of the box between the walls' inner faces."""
    import numpy as np
    lo, hi = box_bounds()
    vs = sum(4 / 3 * math.pi * b.shape.radius ** 3 for b in spheres())
    return 1.0 - vs / float(np.prod(hi - lo))


def run_until(cond, chunk, max_steps, what, log=print, status=None, every_s=30.0):
    """Runs O.run(chunk) until cond() holds; gives up (logging it, returning False) after more than
    max_steps DEM steps. True when cond() held. Every `every_s` seconds of wall time it logs a
    progress line: the steps so far, the wall time, the time left at this rate should it need all
    max_steps (an upper bound: the criterion usually holds sooner) and status() (a short text of
    the state, e.g. the unbalanced force and the stresses)."""
    import time
    O = _yade().O
    start = O.iter
    t0 = t_log = time.time()
    while not cond():
        if O.iter - start > max_steps:
            log(f"{what}: stopped after {max_steps} steps without reaching the criterion")
            return False
        O.run(chunk, True)
        now = time.time()
        if now - t_log >= every_s:
            t_log = now
            done = O.iter - start
            left = (max_steps - done) * (now - t0) / max(1, done)
            state = f", {status()}" if status is not None else ""
            log(f"  {what}: {done} steps in {now - t0:.0f} s{state} (at most {left / 60:.0f} min more)")
    return True


def at_rest(ids=None):
    """Sets the velocity and angular velocity of the spheres (or of the bodies `ids`) to zero."""
    y = _yade()
    bodies = spheres() if ids is None else [y.O.bodies[i] for i in ids]
    for b in bodies:
        b.state.vel = (0, 0, 0)
        b.state.angVel = (0, 0, 0)
