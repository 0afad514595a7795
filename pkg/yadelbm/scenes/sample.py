"""Binary sample preparation (paper section 2.2), as functions with SI keyword arguments.

    from yadelbm.scenes import sample
    info = sample.prepare("out/samples/s.yade.gz", n_coarse=10, d_coarse=6e-3, young=5e7,
                          sigma_v=1e5, seed=1)          # or reuses the saved sample
    triax, newton = sample.load("out/samples/s.yade.gz")

prepare() runs the stages in turn; each is a function of its own for other scenes:
  insert_cloud   materials, six walls (zero thickness) around a loose box, two random clouds
                 (SpherePack.makeCloud) of coarse and fine grains at a fraction of their size;
  grow           radius expansion to the target sizes with the walls fixed (growParticles);
  consolidate    isotropic consolidation with all six walls servo-controlled;
  load_vertical  the top wall servo-controlled to sigma_v, lateral and bottom walls rigid;
  settle         removes grains that escaped through the wall edges, resets the rattlers'
                 kinetic energy and runs a little more.
Equilibrium: unbalanced force < `unbalanced` and every controlled stress within `tolerance` of
its goal. Runs inside YADE.
"""
import json
import math
import os
import time

from . import cases, dem, walls
from .. import ConfigError, _runner, checkpoint
from .cli import log as _log


def _yade():
    return _runner.yade("yadelbm.scenes.sample")


def path(folder, scale, sigma_v, seed, size_ratio=None, fines_mass=None, eta=None, gravity=True, permeable=None,
         reloaded=False):
    """The file of a prepared sample:
    folder/sample4_<scale>_sv<kPa>kPa_<path>_seed<seed>.yade.gz, <path> eta<goal> (eta = q/p reached
    by servo-controlled lateral walls, load_anisotropic) or rigid (eta None: the top wall alone,
    rigid lateral walls, load_vertical); _nog after it without gravity; _perm<axis> after that where
    the walls normal to the axis are permeable from the loading on (prepare's permeable_axis), or
    _reload<axis> where they were made permeable after it and the loading run again (reloaded);
    _r<ratio>_fc<percent> before .yade.gz for a grading other than Table 2's (ratio 10, 30%)."""
    tag = ""
    if (size_ratio is not None and size_ratio != cases.TABLE2.size_ratio) or \
            (fines_mass is not None and fines_mass != cases.TABLE2.fines_mass):
        r = cases.TABLE2.size_ratio if size_ratio is None else size_ratio
        fc = cases.TABLE2.fines_mass if fines_mass is None else fines_mass
        tag = f"_r{r:g}_fc{100 * fc:g}"
    route = "rigid" if eta is None else f"eta{eta:.2f}"
    g = "" if gravity else "_nog"
    perm = "" if permeable is None else f"_{'reload' if reloaded else 'perm'}{permeable}"
    return os.path.join(folder, f"sample4_{scale}_sv{int(sigma_v / 1e3)}kPa_{route}{g}{perm}_seed{seed}{tag}.yade.gz")


def consolidated_path(folder, scale, seed, consolidation=1e5, gravity=True):
    """The file of a scale's consolidated sample, before any vertical loading (prepare's
    consolidated_file): folder/sample4_<scale>_iso<kPa>kPa[_nog]_seed<seed>.yade.gz."""
    g = "" if gravity else "_nog"
    return os.path.join(folder, f"sample4_{scale}_iso{int(consolidation / 1e3)}kPa{g}_seed{seed}.yade.gz")


def grain_counts(n_coarse, d_coarse, size_ratio=10.0, fines_mass=0.30):
    """(n_fine, solid volume in m^3): the number of fines of diameter d_coarse / size_ratio that
    make `fines_mass` of the solid mass with n_coarse coarse grains of diameter d_coarse (m)."""
    v_c = math.pi / 6 * d_coarse ** 3
    v_f = v_c / size_ratio ** 3
    n_f = int(round(n_coarse * v_c * fines_mass / (1 - fines_mass) / v_f))
    return n_f, n_coarse * v_c + n_f * v_f


def _check(name, value, ok, what):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not ok(value):
        raise ConfigError(f"{name} = {value!r} is not allowed: {what}")


def insert_cloud(*, n_coarse, d_coarse, young, size_ratio=10.0, fines_mass=0.30, seed=1, solid_fraction=0.42,
                 start_size=0.5, density=2600.0, poisson=0.3, friction=0.5, log=_log):
    """O.reset(), then materials "grains" (FrictMat, friction angle atan(friction)) and "walls"
    (frictionless), six walls around a cube sized for `solid_fraction`, and the coarse
    (diameter d_coarse, m) and fine (d_coarse / size_ratio) grains as two random clouds at
    start_size times their diameters (seeds seed and seed + 1). young in Pa, density in kg/m^3.
    Returns the material ids (grains, walls) and the box edge (m)."""
    _check("n_coarse", n_coarse, lambda v: int(v) == v and v >= 1, "an integer >= 1")
    _check("d_coarse", d_coarse, lambda v: 0 < v < 10, "a diameter in m, > 0")
    _check("young", young, lambda v: v > 0, "Young's modulus in Pa, > 0")
    _check("size_ratio", size_ratio, lambda v: v >= 2, "d_coarse / d_fine, >= 2 (fines: radius < 0.3 d_coarse)")
    _check("fines_mass", fines_mass, lambda v: 0 < v < 1, "the fines content by mass, in (0, 1)")
    _check("solid_fraction", solid_fraction, lambda v: 0.05 <= v <= 0.6, "in [0.05, 0.6] (a loose cloud)")
    _check("start_size", start_size, lambda v: 0.1 <= v <= 1, "in [0.1, 1] (fraction of the final size)")
    _check("seed", seed, lambda v: int(v) == v and v >= 0, "an integer >= 0")
    y = _yade()
    from yade import pack, utils
    O = y.O
    O.reset()
    mat = O.materials.append(y.FrictMat(young=young, poisson=poisson, density=density,
                                        frictionAngle=math.atan(friction), label="grains"))
    wmat = O.materials.append(y.FrictMat(young=young, poisson=poisson, density=0,
                                         frictionAngle=0.0, label="walls"))
    d_c, n_c = d_coarse, n_coarse
    d_f = d_c / size_ratio
    n_f, v_solid = grain_counts(n_c, d_c, size_ratio, fines_mass)
    L0 = (v_solid / solid_fraction) ** (1.0 / 3.0)
    O.bodies.append(utils.aabbWalls([(0, 0, 0), (L0, L0, L0)], thickness=0, material=wmat))
    sp = pack.SpherePack()
    half = start_size
    sp.makeCloud((0, 0, 0), (L0, L0, L0), rMean=half * d_c / 2, rRelFuzz=0.0, num=n_c, seed=seed)
    sp.makeCloud((0, 0, 0), (L0, L0, L0), rMean=half * d_f / 2, rRelFuzz=0.0, num=n_f, seed=seed + 1)
    sp.toSimulation(material=mat)
    spheres = dem.spheres()
    placed_c = sum(1 for b in spheres if b.shape.radius > half * d_c / 4)
    log(f"preparation: {placed_c} coarse + {len(spheres) - placed_c} fine grains (asked {n_c} + {n_f}), "
        f"box {L0 * 1e3:.1f} mm")
    return mat, wmat, L0


def set_walls(triax, active):
    """Activates (servo) the walls named in `active` (of left, right, front, back, top, bottom)
    and fixes the others."""
    for a in ("left", "right", "front", "back", "top", "bottom"):
        setattr(triax, f"wall_{a}_activated", a in active)


def grow(triax, start_size=0.5, increments=10, steps=300, dt_factor=0.5, cool=False, log=None):
    """Radius expansion from start_size to the target sizes with the walls fixed: `increments`
    growth factors (masses updated), each followed by `steps` DEM steps at dt_factor times the
    P-wave time step (cool: every grain set at rest after each). With `log`, a line per increment
    with the time left."""
    y = _yade()
    from yade import utils
    triax.wall_left_activated = triax.wall_right_activated = False
    triax.wall_front_activated = triax.wall_back_activated = False
    triax.wall_top_activated = triax.wall_bottom_activated = False
    factor = (1.0 / start_size) ** (1.0 / increments)
    t0 = time.time()
    for k in range(increments):
        utils.growParticles(factor, updateMass=True, dynamicOnly=True)
        y.O.dt = dt_factor * utils.PWaveTimeStep()
        y.O.run(steps, True)
        if cool:
            dem.at_rest()
        if log is not None:
            took = time.time() - t0
            log(f"  radius expansion {k + 1}/{increments}: {(k + 1) * steps} steps in {took:.0f} s "
                f"(about {took / (k + 1) * (increments - k - 1):.0f} s more)")


def _status(triax):
    """The progress text of the servo stages: unbalanced force and wall stresses."""
    from yade import utils
    s = dem.stresses(triax)
    return f"unbalanced force {utils.unbalancedForce():.3g}, stresses {tuple(round(x / 1e3, 1) for x in s)} kPa"


class Equilibrium:
    """The end of a servo stage, checked once per chunk of DEM steps: the stresses at their goals
    and the unbalanced force below `unbalanced`, or, where it stalls above (rattling fines keep it
    there in stiff samples: most fines of the paper-scale sample have no contact), a plateau: at
    least 3 * window chunks run and the smallest unbalanced force of the last `window` chunks no
    more than 10% below the smallest before them. `how` says which ended the stage."""

    def __init__(self, unbalanced, window=10):
        self.unbalanced, self.window, self.history, self.how = unbalanced, window, [], "not reached"
        self.ok = False  # set by the stage: reached before its step limit

    def __bool__(self):
        return self.ok

    def reached(self, unbalanced_force, stresses_ok):
        h, w = self.history, self.window
        h.append(unbalanced_force)
        if not stresses_ok:
            return False
        if unbalanced_force < self.unbalanced:
            self.how = f"unbalanced force {unbalanced_force:.3g} < {self.unbalanced:g}"
            return True
        if len(h) >= 3 * w and min(h[-w:]) > 0.9 * min(h[:-w]):
            self.how = (f"unbalanced force on a plateau at {unbalanced_force:.3g} (no 10% drop in {w} chunks; "
                        f"goal {self.unbalanced:g})")
            return True
        return False


def _servo_to(triax, walls, goals, what, tolerance, unbalanced, chunk, max_steps, window, log, each_chunk=None):
    """The walls named in `walls` servo-controlled (the others fixed) to the compressive goals
    (x, vertical, z) in Pa, None for an axis left alone, until equilibrium: the unbalanced force
    below `unbalanced` and every goal's stress within `tolerance` (relative), or a plateau
    (Equilibrium over `window` chunks). each_chunk: called before each chunk's check (e.g. to
    set the DEM step). Returns the Equilibrium, with ok set (false after max_steps)."""
    from yade import utils
    set_walls(triax, walls)
    triax.stressMask = sum(1 << k for k, g in enumerate(goals) if g is not None)
    for k, g in enumerate(goals):
        if g is not None:
            setattr(triax, f"goal{k + 1}", -g)
    eq = Equilibrium(unbalanced, window)

    def done():
        if each_chunk is not None:
            each_chunk()
        s = dem.stresses(triax)
        return eq.reached(utils.unbalancedForce(),
                          all(abs(x - g) < tolerance * g for x, g in zip(s, goals) if g is not None))

    eq.ok = dem.run_until(done, chunk, max_steps, what, log, status=lambda: _status(triax))
    return eq


def consolidate(triax, stress=1e5, tolerance=0.01, unbalanced=0.01, chunk=500, max_steps=200000, window=10,
                log=_log):
    """Isotropic consolidation at `stress` (Pa, compressive) with all six walls servo-controlled,
    until the unbalanced force < `unbalanced` and every wall stress within `tolerance` (relative) of
    the goal, or the unbalanced force on a plateau (Equilibrium, over `window` chunks). Returns the
    Equilibrium, true when reached (false after max_steps), with `how` it ended."""
    _check("stress", stress, lambda v: v > 0, "a compressive stress in Pa, > 0")
    eq = _servo_to(triax, ("left", "right", "front", "back", "top", "bottom"), (stress, stress, stress),
                   "isotropic consolidation", tolerance, unbalanced, chunk, max_steps, window, log)
    log(f"isotropic {stress / 1e3:g} kPa: stresses {tuple(round(x / 1e3, 1) for x in dem.stresses(triax))} kPa, "
        f"porosity {dem.porosity():.3f}, {_yade().O.iter} steps, {eq.how}")
    return eq


def load_vertical(triax, sigma_v, tolerance=0.01, unbalanced=0.01, chunk=500, max_steps=300000, window=10,
                  log=_log, each_chunk=None):
    """The top wall servo-controlled to sigma_v (Pa, compressive) along YADE's y; lateral and bottom
    walls rigid. Runs to equilibrium (as consolidate, which see for the result)."""
    _check("sigma_v", sigma_v, lambda v: v > 0, "a compressive stress in Pa, > 0")
    return _servo_to(triax, ("top",), (None, sigma_v, None), "vertical loading", tolerance, unbalanced, chunk,
                     max_steps, window, log, each_chunk)


def lateral_stress(sigma_v, eta):
    """sigma_h (Pa) of the axisymmetric state sigma_v, sigma_h = sigma_h with q/p = eta:
    q = sigma_v - sigma_h, p = (sigma_v + 2 sigma_h) / 3, so sigma_h = sigma_v (3 - eta) / (3 + 2 eta)."""
    return sigma_v * (3.0 - eta) / (3.0 + 2.0 * eta)


def load_anisotropic(triax, sigma_v, eta, tolerance=0.01, unbalanced=0.01, chunk=500, max_steps=300000, window=10,
                     eta_tolerance=0.02, hold_steps=2000, hold_chunks=1, steady=0.005, attempts=8, log=_log,
                     each_chunk=None, factor=1.0):
    """Table 1's stress state: the top wall servo-controlled to sigma_v (Pa, compressive, along
    YADE's y) and the four lateral walls to a goal f sigma_h, sigma_h = lateral_stress(sigma_v,
    eta), the bottom wall fixed, until equilibrium (as consolidate, which see for the result); then
    the lateral walls are held rigid where they stand and the top wall alone keeps sigma_v (the
    suffusion stage's boundary conditions), the grains set at rest first, in chunks of `hold_steps`
    steps until eta moves by less than `steady` over a chunk (at most `hold_chunks` chunks; the
    default, 1, measures eta after one chunk). At 25 GPa eta does not settle in a longer hold: on
    the paper scale's samples it swung 0.25, 0.10, 0.22 over three chunks at 100 kPa (goal 0.7)
    and fell 0.87, 0.61, 0.56 ... 0.53 over six at 500 kPa (goal 1.1), so the eta reached is
    what the first chunk holds; summary.json gives the eta at the end of the suffusion stage too.
    Held walls let the lateral stresses move (on the paper scale's sample stiffened to 25 GPa, to
    64.9 and 71.5 kPa from a goal of 52.3 kPa), so while the held eta is more than eta_tolerance
    from the goal the round is run again (at most `attempts` rounds) with f from the held stress
    (f - (held sigma_h - sigma_h) / sigma_h, in [0.3, 1.5]), bisected between the rounds that gave
    an eta below and above the goal (eta falls as f rises); the first round's f is `factor` (in
    [0.3, 1.5]; e.g. the f an earlier loading of the same sample ended with). Each round starts again from the state
    the function was called in (O.saveTmp / O.loadTmp): continued from the round before, the
    rounds' eta depended on the sample's history more than on f (at 25 GPa and 100 kPa, goal 0.7:
    0.25, 0.63, 1.04, 1.16, 1.29 ... 1.21 over 8 rounds of nearly the same f). eta = q/p in [0, 1.5).
    Where no round comes within eta_tolerance, the state of the round nearest the goal is kept
    (O.saveTmp / loadTmp: at 25 GPa the held eta jumped between 0.59 and 0.82 for lateral goals
    1% apart). The Equilibrium returned has `eta` (that round's), `attempts` (rounds run),
    `factor` (that round's f) and `triax` (the scene's TriaxialStressController after the last round: the caller's
    is stale once a round reloaded the scene)."""
    _check("sigma_v", sigma_v, lambda v: v > 0, "a compressive stress in Pa, > 0")
    _check("eta", eta, lambda v: 0 <= v < 1.5, "the stress ratio q/p, in [0, 1.5) (1.5: sigma_h = 0)")
    O = _yade().O
    sh = lateral_stress(sigma_v, eta)
    log(f"stress path: sigma_v {sigma_v / 1e3:g} kPa, sigma_h {sh / 1e3:.1f} kPa (eta = q/p = {eta:g}), lateral "
        "walls servo-controlled")
    eq = None
    _check("factor", factor, lambda v: 0.3 <= v <= 1.5, "the first round's factor on sigma_h, in [0.3, 1.5]")
    f, f_low_eta, f_high_eta = float(factor), None, None  # f_low_eta: the smallest f with eta below the goal
    O.saveTmp("load_anisotropic")  # every round starts from this state
    best = None  # (|eta - goal|, round, its Equilibrium) of the round nearest the goal, saved as "load_anisotropic_best"
    for attempt in range(1, attempts + 1):
        if attempt > 1:
            O.loadTmp("load_anisotropic")
            triax = dem.find("TriaxialStressController")
        eq = _servo_to(triax, ("left", "right", "front", "back", "top"), (f * sh, sigma_v, f * sh),
                       f"loading to eta = {eta:g}", tolerance, unbalanced, chunk, max_steps, window, log, each_chunk)
        hold_lateral(triax, sigma_v)
        dem.at_rest()
        held, last, t_hold = 0, None, time.time()
        for k in range(hold_chunks):
            O.run(hold_steps, True)
            held += hold_steps
            st = dem.stress_state(triax)
            moved = None if last is None else abs(st["eta"] - last)
            if k + 1 < hold_chunks and (moved is None or moved >= steady):
                log(f"  round {attempt}: held {held} steps, eta = q/p = {st['eta']:.3f}"
                    + ("" if moved is None else f" (moved {moved:.4f}; steady below {steady:g})")
                    + f", {time.time() - t_hold:.0f} s (at most {(hold_chunks - k - 1) * (time.time() - t_hold) / (k + 1):.0f} s more)")
            if moved is not None and moved < steady:
                break
            last = st["eta"]
        eq.eta, eq.attempts, eq.factor = st["eta"], attempt, f
        log(f"eta {eta:g}, round {attempt}: lateral goals {f * sh / 1e3:.1f} kPa, held {held} steps: stresses "
            f"{tuple(round(x / 1e3, 1) for x in dem.stresses(triax))} kPa, eta = q/p = {st['eta']:.3f}, "
            f"unbalanced force {unbalanced_force():.3g}; loading: {eq.how}")
        eq.triax = triax  # the controller of the scene as it is now (a later round reloads the scene)
        if best is None or abs(st["eta"] - eta) < best[0]:
            best = (abs(st["eta"] - eta), attempt, eq)
            if attempt < attempts and abs(st["eta"] - eta) > eta_tolerance and eq.ok:
                O.saveTmp("load_anisotropic_best")
        if not eq.ok or abs(st["eta"] - eta) <= eta_tolerance:
            break
        if st["eta"] < eta:
            f_low_eta = f if f_low_eta is None else min(f_low_eta, f)
        else:
            f_high_eta = f if f_high_eta is None else max(f_high_eta, f)
        f = min(1.5, max(0.3, f - (st["sh"] - sh) / sh))
        if f_low_eta is not None and f_high_eta is not None and not f_high_eta < f < f_low_eta:
            f = 0.5 * (f_low_eta + f_high_eta)
    if best is not None and best[2] is not eq:  # an earlier round came nearer the goal: its state is kept
        O.loadTmp("load_anisotropic_best")
        eq = best[2]
        eq.triax = dem.find("TriaxialStressController")
        _measured(eq.triax)
        log(f"eta {eta:g}: round {best[1]} of {attempt} came nearest the goal (eta = q/p = {eq.eta:.3f}); its state is kept")
        eq.attempts = attempt
    return eq


def _measured(triax, most=50):
    """Runs single DEM steps (at most `most`) until the controller has measured the top wall's
    stress: a scene just loaded (O.load, O.loadTmp) reads 0 until it has."""
    O = _yade().O
    n = 0
    while dem.stresses(triax)[1] == 0 and n < most:
        O.run(1, True)
        n += 1
    return n


def unbalanced_force():
    """YADE's unbalanced force (utils.unbalancedForce)."""
    from yade import utils
    return utils.unbalancedForce()


def hold_lateral(triax, sigma_v):
    """The lateral and bottom walls rigid where they stand, the top wall servo-controlled to sigma_v
    (Pa, compressive)."""
    set_walls(triax, ("top",))
    triax.stressMask = 2  # y: the vertical axis
    triax.goal2 = -sigma_v


def settle(steps=2000, fines_only=False, keep_velocities=False):
    """Erases the grains outside the walls' inner faces (escaped through the wall edges during
    radius expansion; with fines_only, the fines alone: those a permeable wall let through), sets
    every grain at rest unless keep_velocities (the rattlers keep no kinetic energy) and runs
    `steps` DEM steps. Returns the number of grains erased."""
    import numpy as np
    O = _yade().O
    lo, hi = dem.box_bounds()
    escaped = [b.id for b in dem.spheres()
               if (np.any(np.array(b.state.pos) < lo) or np.any(np.array(b.state.pos) > hi))
               and not (fines_only and b.mask != walls.MASK_FINE)]
    for i in escaped:
        O.bodies.erase(i)
    if not keep_velocities:
        dem.at_rest()
    if steps > 0:
        O.run(steps, True)
    return len(escaped)


def describe(triax, d_coarse, size_ratio=10.0, fine_limit=None):
    """The sample's state: stresses (x, vertical, z), eta = q/p, K0, porosity, unbalanced force,
    fines content by mass and the grain counts. Fines: radius < fine_limit (m; default
    0.3 d_coarse, between the two radii for any size ratio >= 1.7)."""
    from yade import utils
    lim = 0.3 * d_coarse if fine_limit is None else fine_limit
    spheres = dem.spheres()
    st = dem.stress_state(triax)
    return {"stresses_pa_x_vertical_z": [st["sx"], st["sv"], st["sz"]],
            "stress_ratio_eta_q_over_p": st["eta"], "k0_sigma_h_over_sigma_v": st["k0"],
            "porosity": dem.porosity(), "unbalanced_force": utils.unbalancedForce(),
            "fines_mass_fraction": sum(b.state.mass for b in spheres if b.shape.radius < lim)
            / sum(b.state.mass for b in spheres),
            "n_coarse": sum(1 for b in spheres if b.shape.radius > lim),
            "n_fine": sum(1 for b in spheres if b.shape.radius < lim),
            "d_coarse_m": d_coarse, "d_fine_m": d_coarse / size_ratio}


def scale_modulus(factor, d_fine, stress=1e5):
    """Every material's Young's modulus times `factor`, and the contacts made stiffer to match: a
    Hertz-Mindlin contact's kno and kso are proportional to the modulus (the materials share one
    Poisson ratio), so they are scaled with it, and the rolling stiffness, an absolute value
    (dem.rolling_stiffness at the new modulus for fines of diameter d_fine, m), is set on the
    functor and on every contact, as the twisting stiffness (dem.set_twist_stiffness). Returns the new modulus of the grains (Pa)."""
    y = _yade()
    O = y.O
    for m in O.materials:
        m.young *= factor
    grains = O.materials[dem.grain_material()]
    krot = dem.rolling_stiffness(grains.young, grains.poisson, d_fine, stress)
    for f in dem.find("InteractionLoop").physDispatcher.functors:
        if isinstance(f, y.Ip2_FrictMat_FrictMat_MindlinPhys):
            f.krot = f.ktwist = krot
    for i in O.interactions:
        if i.isReal and isinstance(i.phys, y.MindlinPhys):
            i.phys.kno *= factor
            i.phys.kso *= factor
            i.phys.kr = i.phys.ktw = krot
    return grains.young


def contact_step(safety=0.5):
    """safety x the contacts' critical step (erosion.critical_step), at least half the P-wave step
    (which it is where no body has a contact): the DEM step of the stages run at a stiff modulus,
    where the P-wave step, which assumes contacts as stiff as the material, is several times
    shorter."""
    from yade import utils
    from .erosion import critical_step
    bound, _ = critical_step()
    pwave = 0.5 * utils.PWaveTimeStep()
    return pwave if bound is None else max(pwave, safety * bound)


def stiffen(triax, young, d_fine, stress=1e5, ratio=1.25, chunk=500, tolerance=0.01, unbalanced=0.01,
            max_steps=200000, window=3, log=_log):
    """From the grains' current Young's modulus up to `young` (Pa) while all six walls are
    servo-controlled to the isotropic `stress` (Pa): the modulus times `ratio` (scale_modulus,
    fines of diameter d_fine, m) after each chunk of DEM steps, with the DEM step set to
    contact_step() each time; then the consolidation run to equilibrium at `young` (as consolidate,
    which see for the result; its DEM step follows the contacts too). A sample grown and
    consolidated at a low modulus keeps its density and fabric; grown at a high one, stiff grains
    leave the growth as a granular gas."""
    _check("young", young, lambda v: v > 0, "Young's modulus in Pa, > 0")
    _check("ratio", ratio, lambda v: 1 < v <= 10, "the factor per chunk, in (1, 10]")
    O = _yade().O
    walls = ("left", "right", "front", "back", "top", "bottom")
    set_walls(triax, walls)
    triax.stressMask = 7
    triax.goal1 = triax.goal2 = triax.goal3 = -stress
    e0 = O.materials[dem.grain_material()].young
    n = max(0, math.ceil(math.log(young / e0) / math.log(ratio) - 1e-9)) if young > e0 else 0
    t0 = time.time()
    log(f"stiffening: Young's modulus {e0 / 1e6:g} MPa to {young / 1e6:g} MPa in {n} chunks of {chunk} steps "
        f"(x{ratio:g} each), all walls servo-controlled to {stress / 1e3:g} kPa")
    for k in range(n):
        e = O.materials[dem.grain_material()].young
        scale_modulus(min(ratio, young / e), d_fine, stress)
        O.dt = contact_step()
        O.run(chunk, True)
        took = time.time() - t0
        if (k + 1) % 5 == 0 or k + 1 == n:
            log(f"  stiffening {k + 1}/{n}: E = {O.materials[dem.grain_material()].young / 1e6:.4g} MPa, DEM step "
                f"{O.dt:.3g} s, {_status(triax)}, {took:.0f} s (about {took / (k + 1) * (n - k - 1):.0f} s more)")
    eq = _servo_to(triax, walls, (stress, stress, stress), "consolidation at the stiff modulus", tolerance,
                   unbalanced, chunk, max_steps, window, log, each_chunk=lambda: setattr(O, "dt", contact_step()))
    log(f"stiffened to {young / 1e6:g} MPa: stresses {tuple(round(x / 1e3, 1) for x in dem.stresses(triax))} kPa, "
        f"porosity {dem.porosity():.3f}, DEM step {O.dt:.3g} s, {O.iter} steps, {eq.how}")
    return eq


def set_friction(mu):
    """The sliding friction coefficient of the grains' material and of every existing contact."""
    import math
    O = _yade().O
    for m in O.materials:
        if m.label == "grains":
            m.frictionAngle = math.atan(mu)
    for i in O.interactions:
        if i.isReal and hasattr(i.phys, "tangensOfFrictionAngle"):
            b1, b2 = O.bodies[i.id1], O.bodies[i.id2]
            if b1.material.label == "grains" and b2.material.label == "grains":
                i.phys.tangensOfFrictionAngle = mu


def prepare(file, *, n_coarse, d_coarse, young, sigma_v, seed=1, size_ratio=10.0, fines_mass=0.30,
            consolidation=1e5, compaction_friction=None, cloud_fraction=0.42, cool_growth=False, plateau_window=10,
            restitution=None, eta=None, gravity=0.0, prep_young=None, consolidated_file=None, info=None, reuse=True,
            permeable_axis=None, permeable_reload=False, loaded_file=None, reload_tolerance=0.05, log=_log):
    """Prepares a binary sample and saves it (O.save) to `file` with its state in file's .json; if
    both exist (and reuse), returns the saved state without running anything. The saved file is
    read back (checkpoint.scene_problem): a 0-byte or cut file (a full disk) is removed and refused
    at once, and refused when found at reuse (ConfigError naming the file and what is wrong).

    n_coarse coarse grains of diameter d_coarse (m), fines of d_coarse / size_ratio making
    fines_mass of the solid mass, Young's modulus young (Pa), Table 2's other parameters; isotropic
    consolidation at `consolidation` (Pa), then the vertical stress sigma_v (Pa). compaction_friction:
    the sliding friction coefficient during radius expansion and consolidation (None: Table 2's
    0.5 throughout); Table 2's is set on the material and the contacts before the vertical loading.
    cloud_fraction: the solid fraction of the box the grains grow in (insert_cloud); cool_growth: the
    grains are set at rest after each growth increment (grow); plateau_window: the chunks over which
    a servo stage's unbalanced force must drop by 10% not to count as a plateau (Equilibrium);
    restitution: the contacts' coefficient of restitution (viscous damping, dem.engines; None: none),
    kept in the saved scene, so for the suffusion stage too. eta: after the consolidation, the stress
    state sigma_v with q/p = eta by servo-controlled lateral walls (load_anisotropic), which are then
    held rigid; None: the top wall alone to sigma_v with rigid lateral walls (load_vertical, the
    paper's text). gravity: m/s^2 along -y (cases.submerged_gravity for a saturated sample), 0
    for none. prep_young: the Young's modulus (Pa) the grains are grown and consolidated at, then
    stiffened to `young` under the consolidation stress (stiffen; the stages after it take their
    DEM step from the contacts, contact_step); None: `young` throughout. consolidated_file: where
    the consolidated (and stiffened) sample is saved, with its state in its .json, and reused by a
    later call (another stress path or sigma_v from the same consolidation; a killed preparation
    goes on from there). permeable_axis ("x", "y", "z" or None): the two walls normal to it are
    made permeable to the fines (walls.make_permeable with release_held) after the consolidation,
    before Table 1's loading, so that the loading reaches its stresses with the boundary of the
    suffusion stage: those walls then bear on the coarse grains alone, and the fines that cross
    them are erased (counted in fines_out_at_permeable_walls). With permeable_reload, those walls
    are made permeable after Table 1's loading instead, the fines they held let go, and the loading
    is run again (from the first loading's last lateral factor) with the fines that cross them
    erased: the sample then carries Table 1's stresses
    on its coarse grains at the permeable faces, as the suffusion stage needs it without local
    damping (doc/design/2026-12-25-reloaded-faces.md). Where letting the held fines go leaves eta
    within reload_tolerance of the goal after a hold of 2000 steps (at 25 GPa they carry little),
    the loading is not run again. loaded_file: the sample of the same loading with rigid walls
    (prepare_case gives it); with permeable_reload, when it exists, it is the first loading (its
    growth, consolidation and loading are not run again). `info`: entries
    put first in the returned dict (e.g. {"scale": "quick"}). Returns the dict saved as JSON:
    the target, describe()'s state, equilibrium_reached, escaped_and_removed, dem_dt_s, steps, wall_s."""
    info_file = file.replace(".yade.gz", ".json")
    if reuse and os.path.exists(file) and os.path.exists(info_file):
        problem = checkpoint.scene_problem(file)
        try:
            with open(info_file) as f:
                saved = json.load(f)
        except ValueError as e:
            problem = problem or f"its state {info_file} is not readable JSON ({e})"
        if problem:
            raise ConfigError(f"prepared sample {file}: {problem}; remove it and {os.path.basename(info_file)} "
                              "to prepare it again")
        log(f"reusing prepared sample {file}")
        return saved
    t2 = cases.TABLE2
    y = _yade()
    from yade import utils
    O = y.O
    t0 = time.time()
    mu0 = t2.friction if compaction_friction is None else compaction_friction
    d_f = d_coarse / size_ratio
    _check("gravity", gravity, lambda v: 0 <= v <= 100, "m/s^2 along -y, in [0, 100]")
    if eta is not None:
        _check("eta", eta, lambda v: 0 <= v < 1.5, "the stress ratio q/p, in [0, 1.5) (1.5: sigma_h = 0)")
    if prep_young is not None:
        _check("prep_young", prep_young, lambda v: 0 < v <= young, f"Young's modulus in Pa, in (0, young = {young:g}]")
    e_prep = young if prep_young is None else prep_young
    iso_info = consolidated_file.replace(".yade.gz", ".json") if consolidated_file else None
    stiff_step = None
    loaded_info = loaded_file.replace(".yade.gz", ".json") if loaded_file and permeable_reload else None
    first_state = None
    if loaded_info and os.path.exists(loaded_file) and os.path.exists(loaded_info):
        triax, _ = load(loaded_file)
        _measured(triax)
        with open(loaded_info) as f:
            first_state = json.load(f)
        iso = Equilibrium(0.01)
        iso.ok, iso.how = first_state["equilibrium_reached"], first_state["equilibrium"]["isotropic"]
        log(f"reusing the loaded sample {loaded_file} as the first loading (eta = q/p = "
            f"{first_state['stress_ratio_eta_q_over_p']:.3f})")
    elif iso_info and os.path.exists(consolidated_file) and os.path.exists(iso_info):
        triax, _ = load(consolidated_file)
        with open(iso_info) as f:
            iso_state = json.load(f)
        iso = Equilibrium(0.01)
        iso.ok, iso.how = iso_state["ok"], iso_state["how"]
        log(f"reusing the consolidated sample {consolidated_file} ({iso.how})")
    else:
        insert_cloud(n_coarse=n_coarse, d_coarse=d_coarse, young=e_prep, size_ratio=size_ratio,
                     fines_mass=fines_mass, seed=seed, density=t2.rho_s, poisson=t2.poisson, friction=mu0,
                     solid_fraction=cloud_fraction, log=log)
        O.engines = dem.engines(dem.rolling_stiffness(e_prep, t2.poisson, d_f), t2.rolling,
                                restitution=restitution, gravity=gravity)
        triax = O.engines[3]
        O.dt = 0.5 * utils.PWaveTimeStep()
        grow(triax, cool=cool_growth, log=log)
        iso = consolidate(triax, consolidation, window=plateau_window, log=log)
        if e_prep < young:
            iso = stiffen(triax, young, d_f, consolidation, window=plateau_window, log=log)
        if consolidated_file:
            _save(consolidated_file, {"ok": bool(iso), "how": iso.how, "young_pa": young, "prep_young_pa": e_prep,
                                      "steps": O.iter, "wall_s": time.time() - t0})
    if e_prep < young:
        def stiff_step():
            O.dt = contact_step()
    if mu0 != t2.friction:
        set_friction(t2.friction)
        log(f"  friction {mu0:g} during radius expansion and consolidation, {t2.friction:g} (Table 2) from here on")
    n_fines0 = None

    def make_permeable():
        nonlocal triax
        fines, coarse = walls.split(0.3 * d_coarse)
        walls.set_masks(fines, coarse)
        permeable = walls.make_permeable(dem.wall_ids(triax), permeable_axis, fines, release_held=True)
        triax = dem.find("TriaxialStressController")  # the scene was reloaded
        log(f"  walls normal to {permeable_axis} permeable to the fines from here on "
            f"({walls.held_fines(permeable, fines)} fines held by them)")
        return len(fines)

    def erase_crossed():  # the fines a permeable wall let through
        if stiff_step is not None:
            stiff_step()
        settle(steps=0, fines_only=True, keep_velocities=True)

    def loading(each_chunk, factor=1.0):
        if eta is None:
            return triax, load_vertical(triax, sigma_v, window=plateau_window, log=log, each_chunk=each_chunk)
        v = load_anisotropic(triax, sigma_v, eta, window=plateau_window, log=log, each_chunk=each_chunk,
                             factor=factor)
        return getattr(v, "triax", triax), v

    if permeable_axis is not None and not permeable_reload:
        n_fines0 = make_permeable()
    if first_state is None:
        triax, vert = loading(stiff_step if n_fines0 is None else erase_crossed)
    else:  # the loaded sample's first loading
        vert = Equilibrium(0.01)
        vert.ok, vert.how = first_state["equilibrium_reached"], first_state["equilibrium"]["vertical"]
        vert.attempts = first_state["equilibrium"].get("eta_rounds")
        vert.factor = first_state.get("lateral_factor") or 1.0
        if stiff_step is not None:
            stiff_step()
    first_loading = None
    if permeable_axis is not None and permeable_reload:
        first_loading = {"stresses_pa_x_vertical_z": [float(x) for x in dem.stresses(triax)],
                         "stress_ratio_eta_q_over_p": float(dem.stress_state(triax)["eta"]), "how": vert.how,
                         "eta_rounds": getattr(vert, "attempts", None),
                         "file": os.path.basename(loaded_file) if first_state is not None else None}
        n_fines0 = make_permeable()
        _measured(triax)
        st = dem.stress_state(triax)
        first_loading["after_release"] = {"stresses_pa_x_vertical_z": [float(st[k]) for k in ("sx", "sv", "sz")],
                                          "stress_ratio_eta_q_over_p": float(st["eta"])}
        again = True
        if eta is not None and abs(st["eta"] - eta) <= reload_tolerance:
            # the held fines carried little: hold (the lateral walls rigid, the top servo) and look again
            hold_lateral(triax, sigma_v)
            dem.at_rest()
            for _ in range(4):
                O.run(500, True)
                erase_crossed()
            st = dem.stress_state(triax)
            again = abs(st["eta"] - eta) > reload_tolerance
            first_loading["after_hold"] = {"stresses_pa_x_vertical_z": [float(st[k]) for k in ("sx", "sv", "sz")],
                                           "stress_ratio_eta_q_over_p": float(st["eta"])}
        log(f"  the held fines let go: stresses {tuple(round(x / 1e3, 1) for x in (st['sx'], st['sv'], st['sz']))} "
            f"kPa, eta = q/p = {st['eta']:.3f}; "
            + ("the loading again" if again else f"within {reload_tolerance:g} of {eta:g}: not loaded again"))
        first_loading["loaded_again"] = again
        if again:
            triax, vert = loading(erase_crossed, getattr(vert, "factor", 1.0))  # from the first loading's last f
    ok = bool(vert)
    # (the anisotropic state is reached with the grains at rest; settling once more would move it)
    escaped = settle() if eta is None else settle(steps=0)
    out = dict(info or {})
    out["sigma_v_target_pa"] = sigma_v
    out["eta_goal"] = eta
    out["stress_path"] = "rigid lateral walls, top servo" if eta is None else \
        "lateral walls servo-controlled to eta, then held rigid; top servo"
    state = describe(triax, d_coarse, size_ratio)
    out.update({k: state[k] for k in ("stresses_pa_x_vertical_z", "stress_ratio_eta_q_over_p",
                                      "k0_sigma_h_over_sigma_v", "porosity", "unbalanced_force")})
    out["lateral_factor"] = getattr(vert, "factor", None)
    out["permeable_axis"] = permeable_axis
    if permeable_axis is not None:
        out["permeable_reload"] = bool(permeable_reload)
        out["fines_before_permeable"] = n_fines0
        out["fines_out_at_permeable_walls"] = n_fines0 - len(walls.split(0.3 * d_coarse)[0])
        if first_loading is not None:
            out["first_loading"] = first_loading
    out.update({"equilibrium_reached": ok, "escaped_and_removed": escaped,
                "equilibrium": {"isotropic": iso.how, "vertical": vert.how,
                                "eta_rounds": getattr(vert, "attempts", None)}})
    out.update({k: state[k] for k in ("fines_mass_fraction", "n_coarse", "n_fine", "d_coarse_m", "d_fine_m")})
    out.update({"young_pa": young, "prep_young_pa": e_prep, "compaction_friction": mu0, "cloud_fraction": cloud_fraction,
                "cool_growth": cool_growth, "plateau_window": plateau_window,
                "restitution": restitution, "gravity_m_s2": gravity, "dem_dt_s": O.dt, "steps": O.iter,
                "wall_s": time.time() - t0})
    if size_ratio != t2.size_ratio or fines_mass != t2.fines_mass:
        out.update({"size_ratio": size_ratio, "fines_mass_target": fines_mass})
    sx, sv, sz = out["stresses_pa_x_vertical_z"]
    log(f"prepared: sigma (x, vertical, z) = {tuple(round(x / 1e3, 1) for x in (sx, sv, sz))} kPa, eta = q/p = "
        f"{out['stress_ratio_eta_q_over_p']:.3f}, porosity {out['porosity']:.3f} ({out['wall_s']:.0f} s)")
    _save(file, out)
    return out


def _save(file, state):
    """O.save(file), read back, and `state` in file's .json (written whole or not at all)."""
    os.makedirs(os.path.dirname(os.path.abspath(file)), exist_ok=True)
    _yade().O.save(file)
    problem = checkpoint.scene_problem(file)  # read back: O.save on a full disk leaves a 0-byte file
    if problem:
        os.remove(file)
        raise ConfigError(f"prepared sample {file}: O.save wrote a bad file ({problem}); removed, nothing reused")
    info_file = file.replace(".yade.gz", ".json")
    tmp = info_file + ".tmp"
    with open(tmp, "w") as f:
        json.dump(state, f, indent=2)
    os.replace(tmp, info_file)


def prepare_case(folder, scale_name, scale, case, seed=1, stress_path="eta", info=None, permeable_from=None,
                 log=_log):
    """prepare() of the sample of Table 1's `case` at the scale `scale` (cases.Scale, named
    scale_name in the file name) in `folder`: sigma_v of the case, and eta = q/p of the case
    (stress_path "eta") or the top wall alone with rigid lateral walls ("rigid"). permeable_from
    (None: the scale's, scale.permeable_from) "stage" (the paper's text): the walls stay rigid until the suffusion stage makes them
    permeable; "loading": the walls normal to a flow case's direction are permeable to the fines
    from Table 1's loading on (prepare's permeable_axis; the file name says which axis),
    doc/design/2026-12-24-permeable-faces.md; "reload": they are made permeable after the loading,
    the fines they held let go, and the loading run again (prepare's permeable_reload),
    doc/design/2026-12-25-reloaded-faces.md. Returns (file, the sample's
    dict). A scale with prep_young keeps its consolidated sample (consolidated_path) for the other
    cases and for a preparation killed after it."""
    if permeable_from is None:
        permeable_from = getattr(scale, "permeable_from", "stage")
    if permeable_from not in PERMEABLE_FROM:
        raise ConfigError(f"permeable_from = {permeable_from!r} is not allowed: choose "
                          + " or ".join(repr(k) for k in PERMEABLE_FROM))
    if stress_path not in cases.STRESS_PATHS:
        raise ConfigError(f"stress_path = {stress_path!r} is not allowed: choose "
                          + " or ".join(repr(k) for k in cases.STRESS_PATHS))
    eta = case.stress_ratio if stress_path == "eta" else None
    axis = None
    if permeable_from in ("loading", "reload") and case.direction is not None:
        from . import erosion
        axis = "xyz"[erosion.flow_axis(case.direction)]  # Table 1's vertical is YADE's y
    reload = permeable_from == "reload"
    f = path(folder, scale_name, case.sigma_v, seed, eta=eta, gravity=scale.gravity, permeable=axis,
             reloaded=reload)
    loaded = path(folder, scale_name, case.sigma_v, seed, eta=eta, gravity=scale.gravity) if reload else None
    # a scale grown at a low modulus keeps its stiffened consolidated sample for its other cases
    iso = consolidated_path(folder, scale_name, seed, gravity=scale.gravity) if scale.prep_young else None
    out = prepare(f, **cases.preparation(scale), sigma_v=case.sigma_v, eta=eta, seed=seed, consolidated_file=iso,
                  size_ratio=cases.TABLE2.size_ratio, fines_mass=cases.TABLE2.fines_mass,
                  info={"scale": scale_name} if info is None else info, permeable_axis=axis,
                  permeable_reload=reload, loaded_file=loaded, log=log)
    return f, out


PERMEABLE_FROM = ("loading", "stage", "reload")
PERMEABLE_FROM_TEXT = ("\"\" (the scale's), \"stage\" (the walls normal to the flow permeable to the fines from the "
                       "suffusion stage on, the paper's text), \"loading\" (from Table 1's loading on) or \"reload\" "
                       "(after it, the held fines let go and the loading run again)")


def permeable_from_ok(value):
    """A script's permeable_from: one of PERMEABLE_FROM, or "" for the scale's (PERMEABLE_FROM_TEXT)."""
    return isinstance(value, str) and value in PERMEABLE_FROM + ("",)


def load(file):
    """O.load(file) of a prepared sample; returns its (TriaxialStressController, NewtonIntegrator)."""
    y = _yade()
    if not os.path.exists(file):
        raise ConfigError(f"file = {file!r} is not allowed: no prepared sample there (sample.prepare writes one)")
    problem = checkpoint.scene_problem(file)
    if problem:
        raise ConfigError(f"file = {file!r} is not allowed: {problem}")
    y.O.load(file)
    return dem.find("TriaxialStressController"), dem.find("NewtonIntegrator")
