"""The lattice Boltzmann fluid as a YADE engine.

``LBMEngine`` is a YADE ``PyRunner`` that owns a D3Q19 lattice (``yadelbm.Lattice``) and
exchanges forces with YADE's spheres. Put it in ``O.engines`` after the interaction loop and
before ``NewtonIntegrator``::

    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]),
                 InteractionLoop([...], [...], [...]),
                 LBMEngine(box=((0, 0, 0), (0.1, 0.1, 0.16)), dx=1e-3, nu=1e-6, rho=1000.0,
                           tau=0.8, label="lbm"),
                 NewtonIntegrator(gravity=(0, 0, -9.81))]

Every parameter is in SI units; ``yadelbm.engine_settings`` parses and checks them and holds the
unit converter. The lattice time step is fixed at the first run: ``substeps`` DEM steps of the
O.dt of that moment (``substeps`` derived from the lattice and DEM time steps when not given).
The engine steps the lattice at the DEM step whose time (O.time) is nearest to the next lattice
time (within half a DEM step), so it follows a changing O.dt; with a constant O.dt that is every
``substeps`` DEM steps. YADE runs it shortly before each lattice time (its virtPeriod, in O.time),
not at every DEM step. The hydrodynamic force and torque of the last lattice step
are held on the bodies in between as YADE permanent forces (they survive ``ForceResetter``). The
velocity the fluid sees at a lattice step is the body's current one.

Checked where it enters: every keyword (unknown ones with the nearest valid name), the bodies
(ids that name no sphere, a mask that matches none) at construction when O.bodies holds spheres,
else at the first run with the same message; at the first run, another LBMEngine of O.engines
that couples some of the same bodies. At every lattice step: non-finite positions, velocities or
spins of the coupled bodies, and non-finite fluid forces, before anything is passed on; at every
run, an O.dt longer than the lattice step.
"""
import atexit
import gc
import math
import re
import time
import warnings

import numpy as np

from . import _core, _lazy, _runner
from .engine_settings import KEYWORDS, PARAMETERS_DOC, EngineSettings, refuse_unknown

# The particle an error of the lattice's set_particles is about: "particle i: ..." from the
# core, "vel[i] = ..." (and the like) from the binding's own checks.
_PARTICLE = re.compile(r"\bparticle (\d+):|\b(?:pos|vel|omega|radius)\[(\d+)\]")

# The parameters, read from the settings (read-only on the engine).
_SETTINGS_ATTRIBUTES = ("dx", "nu", "rho", "shape", "origin", "collision", "magic", "precision",
                        "weighting", "solid_radius", "overlap_weight_cap", "relax_covered_cells", "boundary", "gravity", "buoyancy", "flow_axis", "pressure_drop",
                        "drive", "ids", "mask", "couple_torques", "fast_particles", "clamp_speed", "velocity_filter", "fluid_box", "smagorinsky",
                        "inner_fluid", "skip_interior", "in_place", "gradient_force", "substeps", "conv")

# YADE's scheduling attributes of a PyRunner, which the engine sets itself, with its values: a
# keyword that asks for another value is refused (it would be overwritten).
_SCHEDULE = {"command": None, "iterPeriod": 1, "initRun": True, "virtPeriod": 0, "realPeriod": 0,
             "nDo": -1, "firstIterRun": 0}

# The quantities of the 13 state values per body that the engine checks (pos, vel, angVel).
_QUANTITIES = (("position", "m", 0), ("velocity", "m/s", 3), ("angular velocity", "rad/s", 6))


# Bodies per call of YADE's bulk state read and per run of its per-body setters: the chunk whose
# Python floats stay in the allocator's free lists (bench/exchange_floor.py: 26,700 bodies read
# 4-5 times faster in chunks of 1000 than in one call, forces set 2 times faster).
EXCHANGE_CHUNK = 1000


def read_states(subdomain, ids):
    """(len(ids), 13) array of pos, vel, angVel, orientation (w, x, y, z) of the bodies ids, by
    YADE's Subdomain.getStateValuesFromIds in chunks of EXCHANGE_CHUNK bodies (each converted
    before the next is read). The ids must name existing bodies (YADE aborts on an erased one)."""
    n = len(ids)
    out = np.empty(13 * n)
    get = subdomain.getStateValuesFromIds
    for a in range(0, n, EXCHANGE_CHUNK):
        flat = get(ids[a:a + EXCHANGE_CHUNK])
        out[13 * a:13 * a + len(flat)] = np.fromiter(flat, dtype=float, count=len(flat))
    return out.reshape(n, 13)


def set_each(setter, ids, values):
    """setter(ids[k], values[k]) for every k (a bound method of O.forces, mapped over the ids list
    and the rows of the (n, 3) array values), in chunks of EXCHANGE_CHUNK."""
    for a in range(0, len(ids), EXCHANGE_CHUNK):
        b = a + EXCHANGE_CHUNK
        list(map(setter, ids[a:b], values[a:b].tolist()))


def match_ids(known, ids):
    """For the body ids, which are among the ids known (hit, a bool array) and, for those, their
    places in known."""
    if len(known) == len(ids) and np.array_equal(known, ids):  # the usual case: the same bodies
        return np.ones(len(ids), bool), np.arange(len(ids))
    order = np.argsort(known, kind="stable")
    k = np.minimum(np.searchsorted(known[order], ids), len(known) - 1)
    hit = known[order[k]] == ids
    return hit, order[k[hit]]


def filter_velocities(state, ids, v_lat, w_lat, time_constant):
    """The engine's velocity_filter: the velocities and angular velocities (lattice units) of the
    bodies ids through an exponential filter of time constant `time_constant` lattice steps,
    f_n = f_{n-1} + a (sample_n - f_{n-1}), a = 1 - exp(-1 / time_constant), for the bodies of
    state = (ids, filtered velocities, filtered angular velocities) of the previous lattice step
    (None: none); a body new to the coupling starts from its sample. v_lat and w_lat are filtered
    in place; returns this step's state."""
    if state is not None and len(state[0]) and len(ids):
        a = 1.0 - math.exp(-1.0 / time_constant)
        hit, j = match_ids(state[0], ids)
        v_lat[hit] = state[1][j] + a * (v_lat[hit] - state[1][j])
        w_lat[hit] = state[2][j] + a * (w_lat[hit] - state[2][j])
    return ids.copy(), v_lat.copy(), w_lat.copy()


def inner_fluid_momentum(state, ids, v_lat, w_lat, r_h):
    """The engine's inner_fluid = "removed" (lattice units): the force and torque that give each
    body of ids back the momentum that the fluid in its cells took when the body's velocity, as
    the fluid saw it, changed from the previous lattice step to this one: the fluid of a sphere
    of hydrodynamic radius r_h, at rest density 1, moving with it, F = (4 pi / 3) r_h^3 dv and
    T = (8 pi / 15) r_h^5 dw per lattice step. state = (ids, velocities, angular velocities) of
    the previous lattice step (None: none); a body new to the coupling gets nothing. Returns F,
    T and this step's state."""
    F, T = np.zeros_like(v_lat), np.zeros_like(w_lat)
    if state is not None and len(state[0]) and len(ids):
        hit, j = match_ids(state[0], ids)
        F[hit] = (4.0 / 3.0 * math.pi * r_h[hit] ** 3)[:, None] * (v_lat[hit] - state[1][j])
        T[hit] = (8.0 / 15.0 * math.pi * r_h[hit] ** 5)[:, None] * (w_lat[hit] - state[2][j])
    return F, T, (ids.copy(), v_lat.copy(), w_lat.copy())


def eddy_viscosity_ratio(u, fraction, c, nu):
    """How much the Smagorinsky model of constant c adds to the viscosity nu (both lattice units)
    in the fluid u (lattice velocity, (nx, ny, nz, 3)): the eddy viscosity c^2 |S| over nu in the
    cells of solid fraction 0 (fraction, (nx, ny, nz)), with the strain rate |S| = sqrt(2 S:S) of
    the velocity field's central differences (one-sided at the lattice's faces). An estimate of
    the resolved field's: the model itself takes |S| from each cell's non-equilibrium stress.
    Returns the cells counted, the shares of them with an eddy viscosity above nu and above
    nu / 10, and the mean, 99th percentile and largest nu_total / nu."""
    u = np.asarray(u, dtype=float)
    fluid = np.asarray(fraction) == 0.0
    s2 = np.zeros(u.shape[:3])
    grads = [np.gradient(u[..., a]) for a in range(3)]  # grads[a][b] = du_a / dx_b
    for a in range(3):
        for b in range(3):
            sab = 0.5 * (grads[a][b] + grads[b][a])
            s2 += sab * sab
    ratio = 1.0 + (c * c * np.sqrt(2.0 * s2) / nu)[fluid]
    if ratio.size == 0:
        return {"cells": 0}
    return {"cells": int(ratio.size), "share_above_nu": float(np.mean(ratio > 2.0)),
            "share_above_tenth_nu": float(np.mean(ratio > 1.1)), "mean_nu_total_over_nu": float(ratio.mean()),
            "p99_nu_total_over_nu": float(np.percentile(ratio, 99)), "max_nu_total_over_nu": float(ratio.max())}


def _label(engine):
    return repr(getattr(engine, "label", "") or "(no label)")


def state_error(body_ids, state, radius, iteration, time_s, label):
    """The InstabilityError for the first coupled body with a non-finite position, velocity,
    angular velocity (state: (n, 13) of pos, vel, angVel, ...) or radius, or None when all are
    finite."""
    bad_rows = ~np.isfinite(state[:, :9]).all(axis=1) | ~np.isfinite(radius)
    if not bad_rows.any():
        return None
    k = int(np.flatnonzero(bad_rows)[0])
    bid = int(body_ids[k])
    what = None
    for name, unit, c in _QUANTITIES:
        v = state[k, c:c + 3]
        if not np.isfinite(v).all():
            what = f"{name} ({v[0]:.6g}, {v[1]:.6g}, {v[2]:.6g}) {unit}"
            break
    if what is None:
        what = f"radius {float(radius[k])!r} m"
    others = int(bad_rows.sum()) - 1
    more = f" ({others} other coupled bodies too)" if others else ""
    return _core.InstabilityError(
        f"body {bid}: {what} is not finite at DEM step O.iter = {iteration} (O.time = {time_s:.6g} s){more}; "
        f"LBMEngine {label} stopped before passing it to the fluid. The DEM state diverged: check O.dt "
        "against the critical time step (utils.PWaveTimeStep()), the contact stiffnesses and what set this "
        "body's state")


def force_error(body_ids, forces, torques, lattice_step, iteration, label):
    """The InstabilityError for the first body whose fluid force or torque (N, N m) is not
    finite, or None when all are finite."""
    bad = ~np.isfinite(forces).all(axis=1) | ~np.isfinite(torques).all(axis=1)
    if not bad.any():
        return None
    k = int(np.flatnonzero(bad)[0])
    f, t = forces[k], torques[k]
    return _core.InstabilityError(
        f"body {int(body_ids[k])}: the fluid force ({f[0]:.6g}, {f[1]:.6g}, {f[2]:.6g}) N and torque "
        f"({t[0]:.6g}, {t[1]:.6g}, {t[2]:.6g}) N m of lattice step {lattice_step} (DEM step O.iter = {iteration}) "
        f"are not finite ({int(bad.sum())} bodies); LBMEngine {label} did not apply them: the bodies keep the "
        "fluid forces of the previous lattice step")


def clamp(v_lat, w_lat, r_lat, cap):
    """The clamp policy: the fluid sees a sphere whose centre or rim moves faster than cap cells
    per lattice step at that speed. v_lat and w_lat (n, 3) are scaled in place (r_lat: radii in
    cells); returns the number of clamped centre speeds and spins."""
    count = 0
    speed = np.sqrt((v_lat ** 2).sum(axis=1))
    fast = speed > cap
    if fast.any():
        v_lat[fast] *= (cap / speed[fast])[:, None]
        count += int(fast.sum())
    rim = np.abs(w_lat).max(axis=1) * r_lat
    spin = rim > cap
    if spin.any():
        w_lat[spin] *= (cap / rim[spin])[:, None]
        count += int(spin.sum())
    return count


def particle_error(error, body_ids, v_lat, settings):
    """The lattice's refusal of particle k (a ConfigError of Lattice.set_particles), restated for
    the YADE body body_ids[k]; for a sphere too fast, with its SI speed, dx, dt and the remedies.
    An error about no particle is returned as it is."""
    msg = str(error)
    m = _PARTICLE.search(msg)
    if m is None:
        return error
    k = int(m.group(1) or m.group(2))
    if k >= len(body_ids):
        return error
    bid = int(body_ids[k])
    if "speed" in msg and "cells per" in msg:
        lat = float(np.sqrt((np.asarray(v_lat[k]) ** 2).sum()))
        remedy = ("Use a smaller lattice time step, or fast_particles='clamp' to let the fluid see it at "
                  "clamp_speed cells per step" if settings.fast_particles == "refuse"
                  else "Use a smaller lattice time step")
        return _core.ConfigError(
            f"body {bid}: speed {float(settings.conv.velocity_to_si(lat)):.4g} m/s is {lat:.3g} cells per "
            f"lattice step (dx = {settings.dx} m, dt = {settings.conv.dt:.4g} s); a sphere may move less "
            f"than one cell per step. {remedy}")
    return _core.ConfigError(f"body {bid} (particle {k} of the lattice): {msg}")


def make_engine_class():
    """Builds the engine class on YADE's PyRunner (YADE must be importable)."""
    yade = _runner.yade("yadelbm.LBMEngine")
    PyRunner = yade.PyRunner
    O = yade.O

    class LBMEngine(PyRunner):
        __doc__ = ("Lattice Boltzmann fluid engine (D3Q19, partially saturated cells), SI units.\n\n"
                   + PARAMETERS_DOC + "  label and the other PyRunner attributes: as for any YADE engine.\n\n"
                   "The parameters are read back as attributes (lbm.dx, lbm.shape, ...; read-only), "
                   "the validated whole as lbm.settings (yadelbm.engine_settings.EngineSettings). "
                   "lbm.conv is its UnitConverter: the one of the requested dt or tau until the "
                   "first lattice step sets the step to lbm.substeps DEM steps (None until then) "
                   "and replaces it with the converter of that step.\n")

        def __init__(self, *args, **kw):
            PyRunner.__init__(self)
            if len(args) > len(KEYWORDS):
                raise _core.ConfigError(f"LBMEngine takes at most {len(KEYWORDS)} positional arguments "
                                        f"({', '.join(KEYWORDS)}); {len(args)} given")
            for name, value in zip(KEYWORDS, args):  # in the order of EngineSettings
                if name in kw:
                    raise _core.ConfigError(f"LBMEngine: {name} given twice, by position and as a keyword")
                kw[name] = value
            yade_attributes = tuple(a for a in dir(PyRunner) if not a.startswith("_"))
            refuse_unknown("LBMEngine", kw, KEYWORDS, yade_attributes,
                           "and YADE's PyRunner attributes (label, dead, ...)")
            for k, own in _SCHEDULE.items():
                same = (k in kw and own is not None and isinstance(kw[k], bool) == isinstance(own, bool)
                        and isinstance(kw[k], (bool, int, float)) and kw[k] == own)
                if k in kw and not same:
                    raise _core.ConfigError(
                        f"LBMEngine: {k} = {kw[k]!r} is not allowed: the engine sets {k} itself (it steps the "
                        "lattice when O.time reaches the next lattice time and plans its own runs); "
                        "choose the lattice time step with dt, tau or substeps")
            for k, v in kw.items():
                if k not in KEYWORDS and k not in _SCHEDULE:
                    setattr(self, k, v)  # label and the other PyRunner attributes
            self.settings = EngineSettings(**{k: v for k, v in kw.items() if k in KEYWORDS})
            self.verbose = self.settings.verbose
            self.lattice = None
            self.clamped_particles = 0
            self.timing_s = {"lattice": 0.0, "geometry": 0.0, "exchange": 0.0}
            self.lattice_steps = 0
            self.erased_bodies = []  # coupled bodies found erased, in the order found
            self._held = set()  # bodies that currently hold a permanent fluid force
            self._t_start = None
            self._iter_start = None
            self._t_last = None  # O.time of the last lattice step
            self._late = 0.0  # how far that step was past its lattice time (s, within half a DEM step)
            self._dem_dt = None  # O.dt at the last run (for the one message when it changes)
            self._siblings = []  # other LBMEngines of O.engines (disjoint bodies)
            self._erased_set = set()
            self._gone = []
            self._dt_told = False
            self._dem_dt0 = None  # O.dt at the first run
            if self._spheres_present():
                self._check_bodies()
            _runner.register(self)
            self.iterPeriod = 1
            self.initRun = True
            if self.settings.report_at_exit:
                atexit.register(self._report_at_exit)

        # ------------------------------------------------------------------ set-up
        def _spheres_present(self):
            Sphere = yade.Sphere
            return any(b is not None and isinstance(b.shape, Sphere) for b in O.bodies)

        def _check_bodies(self):
            """ids that name no body or no sphere, a mask that matches no sphere: ConfigError
            (the same message at construction and at the first run)."""
            Sphere = yade.Sphere
            s = self.settings
            nb = len(O.bodies)
            if s.ids is not None:
                for i in s.ids:
                    b = O.bodies[i] if i < nb else None
                    if b is None:
                        held = f"ids 0 to {nb - 1}" if nb else "no body"
                        raise _core.ConfigError(
                            f"ids: body {i} is not allowed: no body has id {i} (O.bodies holds {held}, erased ones "
                            "excepted); ids must name existing spheres")
                    if not isinstance(b.shape, Sphere):
                        raise _core.ConfigError(
                            f"ids: body {i} is not allowed: it is a {type(b.shape).__name__}, not a sphere; the "
                            "fluid couples spheres only (walls and facets are not coupled)")
            elif s.mask is not None:
                if not any(b is not None and isinstance(b.shape, Sphere) and (b.mask & s.mask) for b in O.bodies):
                    raise _core.ConfigError(
                        f"mask = {s.mask} is not allowed: it matches no sphere of O.bodies (a sphere takes part when "
                        "Body.mask & mask != 0); give the mask of the spheres to couple")

        def _check_siblings(self):
            """Another LBMEngine of O.engines that couples some of the same bodies would overwrite
            this one's fluid forces: ConfigError naming both. The one checked is the engine set up
            second (the other is earlier in O.engines or already running)."""
            engines = list(O.engines)
            key = getattr(self, "_key", None)
            mine = [k for k, e in enumerate(engines) if e is self or getattr(e, "_key", None) == key]
            if len(mine) > 1:
                raise _core.ConfigError(
                    f"LBMEngine {_label(self)} is in O.engines {len(mine)} times (engines {mine}); put it there once")
            here = mine[0] if mine else len(engines)
            siblings = []
            ids = set(self._coupled_bodies()[0])
            for k, e in enumerate(engines):
                if k in mine or not isinstance(e, LBMEngine) or e.dead:
                    continue
                if k > here and e.lattice is None:
                    continue  # set up after this one: it checks this one then
                shared = sorted(ids & set(e._coupled_bodies()[0]))
                if shared:
                    listed = ", ".join(str(i) for i in shared[:10]) + (", ..." if len(shared) > 10 else "")
                    raise _core.ConfigError(
                        f"LBMEngine {_label(self)} (engine {here} of O.engines) couples {len(shared)} bodies that "
                        f"LBMEngine {_label(e)} (engine {k}) couples too (bodies {listed}): two fluid engines over the "
                        "same body overwrite each other's fluid force. Give each engine its own bodies (ids or mask) "
                        "or use one engine")
                siblings.append(e)
            self._siblings = siblings

        def _setup(self, restoring=False, dem_dt=None):
            """Checks the bodies and the other fluid engines, fixes the lattice step to substeps
            DEM steps of dem_dt (default O.dt) and builds the lattice."""
            s = self.settings
            if not restoring:  # a restored run's bodies were checked by the run that saved it
                self._check_bodies()
            self._check_siblings()
            dem_dt = float(O.dt) if dem_dt is None else float(dem_dt)
            warn = s.fix_time_step(dem_dt)
            if s.slabs is None:
                self.lattice = _core.Lattice(**s.lattice_arguments())
            else:  # split over MPI ranks, the other ranks serving (yadelbm.slab)
                from . import slab
                self.lattice = slab.Driver(None if s.slabs is True else s.slabs, **s.lattice_arguments())
            if s.fluid_box is not None:
                self._solid_outside(s.fluid_box)
            self._t_last = None
            self._late = 0.0
            self._dem_dt = self._dem_dt0 = dem_dt
            if self.verbose:
                axis = "xyz"[s.flow_axis] if s.flow_axis is not None else None
                print(f"LBMEngine: {s.shape[0]}x{s.shape[1]}x{s.shape[2]} cells, {s.conv.describe()}")
                print(f"LBMEngine: {s.substeps} DEM steps of {dem_dt:.4g} s per lattice step of {s.conv.dt:.4g} s, "
                      f"{s.collision.upper()}, {s.precision}, boundaries {s.boundary}, grain velocities filtered over "
                      + (f"{s.velocity_filter:g} lattice steps" if s.velocity_filter > 0 else "none (as sampled)")
                      + (f", Smagorinsky subgrid model C = {s.smagorinsky:g}" if s.smagorinsky > 0 else "")
                      + (", the inner fluid's momentum given back to the grains" if s.inner_fluid == "removed"
                         else ", the grains carry their inner fluid's inertia")
                      + (", one population array streamed in place" if s.in_place else ""))
                if s.drive == "pressure":
                    print(f"LBMEngine: pressure drop {s.pressure_drop:.6g} Pa along {axis} "
                          f"(lattice density difference {s.density_difference:.3g})")
                elif s.drive == "body_force":
                    print(f"LBMEngine: pressure drop {s.pressure_drop:.6g} Pa along {axis} as the "
                          f"body force {s.gradient_force[s.flow_axis]:.6g} N/m^3 (lattice "
                          f"{s.body_force[s.flow_axis]:.3g}) on the fluid and V dp/h on each grain, periodic fluid")
            for w in warn:
                warnings.warn(w, stacklevel=2)
                if self.verbose:
                    print("LBMEngine warning:", w)
            self._subdomain = yade.Subdomain()
            self._t_start = time.perf_counter()
            self._iter_start = O.iter

        # ------------------------------------------------------------------ exchange
        def _coupled_bodies(self):
            """Ids and radii of the coupled spheres. The pass over the bodies (each Python access
            to a body or its shape costs: 26,700 bodies take about as long as reading their states)
            is made again only when the scene's signature changes: the number of bodies and the
            sum of pi r^2 over the spheres of the engine's mask (all spheres with ids), which YADE
            sums in C++ (utils.getSpheresVolume2D, the cheapest of its sums over the bodies: 6 ms
            on the paper's 26,639 bodies with YADE on 2 threads, against 12.5 ms for the volume;
            bench/signature_cost.py).
            A body erased or added, a radius or mask changed changes it; so would only a change
            that keeps the sum bitwise equal, which no scene makes by chance. (The engine reads no
            mass.)"""
            from yade import utils
            m = -1 if self.settings.mask is None or self.settings.ids is not None else int(self.settings.mask)
            sig = (len(O.bodies), utils.getSpheresVolume2D(mask=m))
            cached = getattr(self, "_bodies_cache", None)
            if cached is not None and cached[0] == sig:
                self._gone = []
                return cached[1], cached[2]
            ids, radii = self._scan_bodies()
            self._bodies_cache = (sig, ids, radii)
            return ids, radii

        def _scan_bodies(self):
            """Ids and radii of the coupled spheres, in one pass over the bodies."""
            Sphere = yade.Sphere
            ids, radii = [], []
            s = self.settings
            gone = []
            if s.ids is not None:
                nb = len(O.bodies)
                candidates = [O.bodies[i] if i < nb else None for i in s.ids]
                gone = [i for i, b in zip(s.ids, candidates) if b is None]
            else:
                candidates = O.bodies
            mask = s.mask
            for b in candidates:
                if b is None:
                    continue
                sh = b.shape
                if isinstance(sh, Sphere) and (mask is None or (b.mask & mask)):
                    ids.append(b.id)
                    radii.append(sh.radius)
            self._gone = gone
            return ids, radii

        def _erased(self, ids):
            """Notes coupled bodies found erased (ids): they leave the coupling; the first time, a
            warning names them."""
            new = [i for i in ids if i not in self._erased_set]
            if not new:
                return
            first = not self.erased_bodies
            self.erased_bodies.extend(new)
            self._erased_set.update(new)
            if first:
                listed = ", ".join(str(i) for i in new[:10]) + (", ..." if len(new) > 10 else "")
                msg = (f"LBMEngine {_label(self)}: coupled bodies {listed} were erased from the scene at DEM step "
                       f"O.iter = {O.iter}; they leave the coupling (bodies erased later leave it without a "
                       "message; lbm.erased_bodies lists them all)")
                warnings.warn(msg, stacklevel=2)
                if self.verbose:
                    print("LBMEngine warning:", msg)

        def _due(self):
            """Whether the lattice steps now: the DEM clock has reached the next lattice time (the
            last one plus the lattice step, within half a DEM step). Returns None when not, else
            how far O.time is past that lattice time (s; 0 at the first step), which the next
            step's lattice time is counted from. Refuses an O.dt longer than the lattice step."""
            dt = float(O.dt)
            L = self.settings.conv.dt
            if not (dt > 0 and math.isfinite(dt)):
                raise _core.ConfigError(f"O.dt = {dt!r} is not allowed while LBMEngine {_label(self)} runs: the DEM "
                                        "time step must be finite and > 0")
            if dt > L * (1.0 + 1e-9):
                raise _core.ConfigError(
                    f"O.dt = {dt:.6g} s is not allowed: it is longer than the lattice time step {L:.6g} s of LBMEngine "
                    f"{_label(self)} (fixed at its first run, {self.substeps} DEM steps of {self._dem_dt0:.6g} s), and "
                    "the fluid cannot step more than once per DEM step. Keep O.dt <= the lattice step, or build the "
                    "engine with a longer lattice step (dt, tau or substeps)")
            if dt != self._dem_dt:
                if self.verbose and not self._dt_told:
                    print(f"LBMEngine {_label(self)}: O.dt changed from {self._dem_dt:.6g} s to {dt:.6g} s at DEM step "
                          f"{O.iter}; the lattice step stays {L:.6g} s and follows O.time (told once)")
                    self._dt_told = True
                self._dem_dt = dt
            if self._t_last is None:
                return 0.0
            since = (float(O.time) - self._t_last) + self._late  # since the last lattice time
            if since < -0.5 * dt:
                # The DEM clock went back (O.load or O.reset under a running engine): the fluid
                # state is not that of the loaded time; the engine says so and goes on from now.
                msg = (f"LBMEngine {_label(self)}: O.time went back from {self._t_last:.6g} s to {float(O.time):.6g} s "
                       f"(DEM step O.iter = {O.iter}); the fluid keeps its state and steps from now on. To resume a "
                       "saved run with its fluid, use yadelbm.checkpoint.restore")
                warnings.warn(msg, stacklevel=2)
                if self.verbose:
                    print("LBMEngine warning:", msg)
                return 0.0
            if since < L - 0.5 * dt:
                self._since = since
                return None
            late = since - L
            if late >= L + 0.5 * dt:
                # Whole lattice steps missed: the engine did not run (dead, or out of O.engines).
                missed = int((late + 0.5 * dt) // L)
                msg = (f"LBMEngine {_label(self)}: {missed} lattice steps were missed before DEM step O.iter = "
                       f"{O.iter} (the engine did not run: dead or out of O.engines); the fluid goes on from now")
                warnings.warn(msg, stacklevel=2)
                if self.verbose:
                    print("LBMEngine warning:", msg)
                late = 0.0
            return late

        def _run(self):
            if self.lattice is None:
                self._setup()
            late = self._due()
            if late is None:
                self._plan(self._since)
                return
            # The exchange makes many small Python objects per lattice step (lists of ids, forces
            # and torques, several per body) and no reference cycles; with the collector on,
            # they set off collections that walk every object of the interpreter, which in a
            # large scene costs more than the exchange itself. It is paused for the exchange and
            # put back as it was.
            collecting = gc.isenabled()
            gc.disable()
            try:
                self._exchange_and_step()
            finally:
                if collecting:
                    gc.enable()
            self._t_last = float(O.time)
            self._late = late
            self._plan(late)

        def _plan(self, since):
            """When YADE runs the engine next: where the next lattice time is more than 2.5 DEM
            steps away, at the DEM step whose time reaches 2.5 current DEM steps before it (YADE's
            virtPeriod, in O.time, which follows a changing O.dt; iterPeriod, the same count of
            current DEM steps, as a fallback should O.time go back), else at every DEM step. The
            engine decides there whether the lattice steps (_due), so it costs a Python call three
            times per lattice step, not substeps times. An O.dt that grows more than five-fold
            within one lattice step can make that lattice step up to one DEM step late (never
            skipped). since: the time from the last lattice time to now (s)."""
            dt = self._dem_dt
            remaining = self.settings.conv.dt - since - 2.5 * dt
            if remaining > 0:
                self.virtPeriod = remaining
                self.iterPeriod = max(1, int(remaining / dt) + 1)
            else:
                self.virtPeriod = 0.0
                self.iterPeriod = 1

        def _exchange_and_step(self):
            t0 = time.perf_counter()
            s = self.settings
            ids_list, radii = self._coupled_bodies()
            if self._gone:
                self._erased(self._gone)
            n = len(ids_list)
            ids = np.array(ids_list, dtype=np.int64)
            if self._siblings:
                self._check_shared(ids_list)
            state = read_states(self._subdomain, ids_list)
            pos, vel, angvel = state[:, 0:3], state[:, 3:6], state[:, 6:9]
            radius = np.array(radii, dtype=float)
            # A diverged DEM state stops here, before anything reaches the lattice (a NaN
            # position would otherwise only drop the body out of the box).
            if n:
                err = state_error(ids, state, radius, O.iter, float(O.time), _label(self))
                if err is not None:
                    raise err
            # Only spheres whose centre lies in the fluid box take part.
            rel = s.positions_to_lattice(pos)
            inside = np.all((rel >= 0) & (rel < np.asarray(s.shape)), axis=1) if n else np.zeros(0, bool)
            t_read = time.perf_counter()
            in_ids_arr = ids[inside]
            r_lat = s.lengths_to_lattice(radius[inside])
            v_lat = s.velocities_to_lattice(vel[inside])
            w_lat = s.angular_velocities_to_lattice(angvel[inside])
            if s.velocity_filter > 0:
                self._filter_state = filter_velocities(getattr(self, "_filter_state", None), in_ids_arr, v_lat,
                                                       w_lat, s.velocity_filter)
            if s.fast_particles == "clamp" and len(v_lat):
                self.clamped_particles += clamp(v_lat, w_lat, r_lat, s.clamp_speed)
            try:
                self.lattice.set_particles(rel[inside], r_lat, v_lat, w_lat)
            except _core.ConfigError as e:
                raise particle_error(e, in_ids_arr, v_lat, s) from e
            t1 = time.perf_counter()
            self.lattice.step(1)
            t2 = time.perf_counter()
            f_lat, t_lat = self.lattice.particle_forces(), self.lattice.particle_torques()
            # the grains' hydrodynamic radius offsets (cells), for the inner fluid and the drive
            offset = self.lattice.hydrodynamic_radius_offset(r_lat) \
                if s.inner_fluid == "removed" or s.drive == "body_force" else None
            if s.inner_fluid == "removed":
                f_in, t_in, self._inner_state = inner_fluid_momentum(
                    getattr(self, "_inner_state", None), in_ids_arr, v_lat, w_lat, r_lat + offset)
                f_lat, t_lat = f_lat + f_in, t_lat + t_in
            f_si = s.forces_to_si(f_lat)
            t_si = s.torques_to_si(t_lat)
            if s.buoyancy or s.drive == "body_force":
                vol = 4.0 / 3.0 * math.pi * radius[inside] ** 3
                if s.buoyancy:
                    f_si = f_si - s.rho * vol[:, None] * s.gravity[None, :]
                if s.drive == "body_force":
                    # the pressure gradient on the volume the fluid leaves to the grain: its
                    # hydrodynamic radius (the fluid's body force acts on the rest), so that
                    # the grains receive dp A in total
                    r_h = radius[inside] + s.dx * offset
                    f_si = f_si + (4.0 / 3.0 * math.pi * r_h ** 3)[:, None] * s.gradient_force[None, :]
            if len(f_si):
                err = force_error(in_ids_arr, f_si, t_si, self.lattice_steps + 1, O.iter, _label(self))
                if err is not None:
                    self.lattice_steps += 1  # the lattice did step
                    raise err
            forces = O.forces
            in_ids = in_ids_arr.tolist()
            set_each(forces.setPermF, in_ids, f_si)
            if s.couple_torques:
                set_each(forces.setPermT, in_ids, t_si)
            # Bodies that left the fluid box (or the coupling) drop their held fluid force; the
            # erased ones leave the coupling.
            # (the usual case, the same bodies as at the last lattice step: none left, no sets made)
            held_from = getattr(self, "_held_from", None)
            if held_from is None or not np.array_equal(held_from, in_ids_arr):
                now = set(in_ids)
                nb = len(O.bodies)
                erased = []
                for i in self._held - now:
                    if i < nb and O.bodies[i] is not None:
                        forces.setPermF(i, (0.0, 0.0, 0.0))
                        forces.setPermT(i, (0.0, 0.0, 0.0))
                    else:
                        erased.append(i)
                if erased:
                    self._erased(sorted(erased))
                self._held = now
                self._held_from = in_ids_arr
            t3 = time.perf_counter()
            self.timing_s["lattice"] += t2 - t1
            self.timing_s["geometry"] += t1 - t_read
            self.timing_s["exchange"] += (t_read - t0) + (t3 - t2)
            self.lattice_steps += 1
            self._last_ids = in_ids_arr
            self._last_f = f_si

        def _solid_outside(self, box):
            """fluid_box: the cells whose centres lie outside box ((lo), (hi), m) made solid."""
            s = self.settings
            mask = np.zeros(tuple(s.shape), bool)
            for k in range(3):
                c = s.origin[k] + (np.arange(s.shape[k]) + 0.5) * s.dx
                out = (c < box[0][k]) | (c > box[1][k])
                index = [slice(None)] * 3
                index[k] = out
                mask[tuple(index)] = True
            if mask.all():
                raise _core.ConfigError(f"fluid_box = {box.tolist()} holds no cell centre of the lattice")
            self.lattice.set_solid(mask)

        def _check_shared(self, ids_list):
            """At each lattice step, with other LBMEngines in the scene: none of them holds a fluid
            force on a body this one couples (bodies added since the first run included)."""
            mine = set(ids_list)
            for e in self._siblings:
                shared = sorted(mine & e._held)
                if shared:
                    listed = ", ".join(str(i) for i in shared[:10]) + (", ..." if len(shared) > 10 else "")
                    raise _core.ConfigError(
                        f"LBMEngine {_label(self)} couples {len(shared)} bodies that LBMEngine {_label(e)} couples too "
                        f"(bodies {listed}, at DEM step O.iter = {O.iter}): two fluid engines over the same body "
                        "overwrite each other's fluid force. Give each engine its own bodies (ids or mask)")

        # ------------------------------------------------------------------ checkpoints
        def checkpoint_state(self):
            """The engine's state as numpy arrays for yadelbm.checkpoint: the lattice exactly
            (Lattice.state()), the counters and the fluid forces and torques held on the bodies."""
            if self.lattice is None:
                return {"initialised": np.array(False)}
            held = np.array(sorted(self._held), dtype=np.int64)
            forces = np.array([tuple(O.forces.permF(int(i))) for i in held]).reshape(-1, 3)
            torques = np.array([tuple(O.forces.permT(int(i))) for i in held]).reshape(-1, 3)
            # the filtered velocities of the last lattice step (velocity_filter)
            none = (np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)))
            prev = getattr(self, "_filter_state", none)
            # the velocities the fluid saw at the last lattice step (inner_fluid)
            inner = getattr(self, "_inner_state", None) or none
            return {"initialised": np.array(True), "state": self.lattice.state(),
                    "pushed": np.array(self.lattice.pushed),
                    "shape": np.array(self.shape), "substeps": np.array(self.substeps),
                    "dt": np.array(self.conv.dt), "lattice_steps": np.array(self.lattice_steps),
                    "clamped_particles": np.array(self.clamped_particles), "held": held,
                    "held_forces": forces, "held_torques": torques,
                    "last_ids": getattr(self, "_last_ids", np.zeros(0, np.int64)),
                    "last_f": getattr(self, "_last_f", np.zeros((0, 3))),
                    "t_last": np.array(np.nan if self._t_last is None else self._t_last),
                    "late": np.array(self._late), "dem_dt0": np.array(self._dem_dt0),
                    "erased_bodies": np.array(self.erased_bodies, dtype=np.int64),
                    "filter_ids": prev[0], "filter_v": prev[1].reshape(-1, 3), "filter_w": prev[2].reshape(-1, 3),
                    "inner_ids": inner[0], "inner_v": inner[1].reshape(-1, 3), "inner_w": inner[2].reshape(-1, 3),
                    "smagorinsky": np.array(self.settings.smagorinsky),
                    "in_place": np.array(self.settings.in_place)}

        def restore_state(self, st):
            """Restores checkpoint_state() after O.load of the matching scene; the engine must have
            been built with the same parameters (checked: lattice shape, sub-cycling, dt)."""
            if not bool(st["initialised"]):
                return
            # The lattice step of the run that saved (fixed by its first O.dt, which O.dt may since
            # have left).
            self._setup(restoring=True, dem_dt=float(st["dem_dt0"]) if "dem_dt0" in st else None)
            if tuple(int(v) for v in st["shape"]) != tuple(self.shape) or int(st["substeps"]) != self.substeps \
                    or float(st["dt"]) != self.conv.dt:
                raise _core.ConfigError(
                    f"checkpoint: lattice {tuple(int(v) for v in st['shape'])}, substeps {int(st['substeps'])}, "
                    f"dt {float(st['dt'])} do not match this engine's {self.shape}, {self.substeps}, "
                    f"{self.conv.dt}: build the engine with the parameters of the run that wrote the checkpoint")
            if "smagorinsky" in st and float(st["smagorinsky"]) != self.settings.smagorinsky:
                raise _core.ConfigError(
                    f"checkpoint: smagorinsky = {float(st['smagorinsky'])!r} does not match this engine's "
                    f"{self.settings.smagorinsky!r}: build the engine with the parameters of the run that wrote the checkpoint")
            # The state is the canonical form in both schemes; an in-place lattice also takes back
            # the form its array was in, so that it continues bit for bit.
            pushed = bool(st["pushed"]) if "pushed" in st else False
            self.lattice.set_state(st["state"], pushed=pushed and self.settings.in_place)
            self.lattice_steps = int(st["lattice_steps"])
            self.clamped_particles = int(st["clamped_particles"])
            self._held = set(int(i) for i in st["held"])
            self._held_from = None  # _held is not made from a lattice step's ids
            for i, f, t in zip(st["held"], st["held_forces"], st["held_torques"]):
                O.forces.setPermF(int(i), tuple(float(v) for v in f))
                if self.couple_torques:
                    O.forces.setPermT(int(i), tuple(float(v) for v in t))
            self._last_ids = np.asarray(st["last_ids"], dtype=np.int64)
            self._last_f = np.asarray(st["last_f"], dtype=float)
            if "filter_ids" in st:
                self._filter_state = (np.asarray(st["filter_ids"], dtype=np.int64),
                                      np.asarray(st["filter_v"], dtype=float).reshape(-1, 3),
                                      np.asarray(st["filter_w"], dtype=float).reshape(-1, 3))
            if "inner_ids" in st:
                self._inner_state = (np.asarray(st["inner_ids"], dtype=np.int64),
                                     np.asarray(st["inner_v"], dtype=float).reshape(-1, 3),
                                     np.asarray(st["inner_w"], dtype=float).reshape(-1, 3))
            if "t_last" in st:
                t_last = float(st["t_last"])
                self._t_last = None if math.isnan(t_last) else t_last
                self._late = float(st["late"])
                self._dem_dt0 = float(st["dem_dt0"])
                self.erased_bodies = [int(i) for i in st["erased_bodies"]]
                self._erased_set = set(self.erased_bodies)
            else:
                # A checkpoint of the engine that stepped every substeps DEM steps: its last
                # lattice step was at iteration iterLast (restore() copied it onto this engine).
                self._t_last = float(O.time) - (O.iter - int(self.iterLast)) * float(O.dt)
                self._late = 0.0
            self.iterPeriod = 1  # the next run plans the schedule again (_plan)
            self.virtPeriod = 0.0
            self.initRun = False

        @property
        def last_forces(self):
            """Body id -> fluid force (N) held since the last lattice step (built on request)."""
            last = getattr(self, "_last_ids", None)
            if last is None:
                return {}
            return dict(zip(last.tolist(), self._last_f.tolist()))

        def fluid_forces_by_id(self, ids):
            """The fluid force (N) held on each body of ids since the last lattice step, as an
            (len(ids), 3) array; zero for bodies outside the fluid or not coupled."""
            ids = np.asarray(ids, dtype=np.int64)
            out = np.zeros((len(ids), 3))
            last = getattr(self, "_last_ids", None)
            if last is None or not len(last) or not len(ids):
                return out
            hit, j = match_ids(last, ids)
            out[hit] = self._last_f[j]
            return out

        # ------------------------------------------------------------------ reporting
        def timing(self):
            """Seconds and percent of wall time since the engine's first step: the lattice
            update (collision, streaming, solid term), the geometry of the spheres in the
            lattice (solid fractions, coupled cells), the exchange with YADE (reading bodies,
            unit conversion, setting forces) and the rest of the run (DEM, other engines)."""
            if self._t_start is None:
                return {"lattice_s": 0.0, "geometry_s": 0.0, "exchange_s": 0.0, "dem_s": 0.0,
                        "total_s": 0.0}
            total = time.perf_counter() - self._t_start
            lat = self.timing_s["lattice"]
            geo = self.timing_s["geometry"]
            exch = self.timing_s["exchange"]
            dem = max(0.0, total - lat - geo - exch)
            pct = (lambda v: 100.0 * v / total) if total > 0 else (lambda v: 0.0)
            out = {"lattice_s": lat, "geometry_s": geo, "exchange_s": exch, "dem_s": dem,
                   "total_s": total, "lattice_pct": pct(lat), "geometry_pct": pct(geo),
                   "exchange_pct": pct(exch), "dem_pct": pct(dem),
                   "lattice_steps": self.lattice_steps, "dem_steps": O.iter - (self._iter_start or 0),
                   "clamped_particles": self.clamped_particles,
                   "substeps": self.substeps}
            if self.settings.slabs is not None and self.lattice is not None and self.lattice.open:
                # per rank of the slabs: sweep and halo exchange (s), halo bytes sent
                out["ranks"] = self.lattice.rank_timings()
            return out

        def report(self):
            t = self.timing()
            if not t["total_s"]:
                return "LBMEngine: not run yet"
            return (f"LBMEngine timing over {t['lattice_steps']} lattice steps ({t['dem_steps']} DEM steps): "
                    f"lattice {t['lattice_s']:.2f} s ({t['lattice_pct']:.1f}%), "
                    f"sphere geometry {t['geometry_s']:.2f} s ({t['geometry_pct']:.1f}%), "
                    f"exchange with YADE {t['exchange_s']:.2f} s ({t['exchange_pct']:.1f}%), "
                    f"DEM and rest {t['dem_s']:.2f} s ({t['dem_pct']:.1f}%)"
                    + "".join(f"; rank {r}: sweep {x['sweep_s']:.2f} s, exchange {x['exchange_s']:.2f} s, "
                              f"{x['bytes_sent'] / 1e6:.1f} MB sent" for r, x in enumerate(t.get("ranks", []))))

        def _report_at_exit(self):
            if self.verbose and self.lattice_steps:
                print(self.report())

        def fluid_velocity(self):
            """Fluid velocity field in m/s, numpy (nx, ny, nz, 3)."""
            return self.conv.velocity_to_si(self.lattice.velocity())

        def fluid_pressure(self):
            """Pressure deviation from the reference in Pa, numpy (nx, ny, nz)."""
            return self.conv.pressure_to_si(self.lattice.pressure())

        def subgrid_report(self):
            """Where the Smagorinsky model (smagorinsky > 0) raises the viscosity in the fluid now:
            eddy_viscosity_ratio of the lattice's velocity in its cells free of grains; None without
            the model or before the first lattice step."""
            if self.lattice is None or self.settings.smagorinsky <= 0:
                return None
            return eddy_viscosity_ratio(self.lattice.velocity(), self.lattice.solid_fraction(),
                                        self.settings.smagorinsky, (self.conv.tau - 0.5) / 3.0)

        def write_vti(self, path):
            """Writes the fluid (lattice-unit fields, SI spacing and origin) for ParaView."""
            o = self.origin + 0.5 * self.dx
            self.lattice.write_vti(str(path), spacing=self.dx, origin=tuple(o))

    for name in _SETTINGS_ATTRIBUTES:
        setattr(LBMEngine, name, property(lambda self, _n=name: getattr(self.settings, _n),
                                          doc=f"The settings' {name} (read-only)."))
    return LBMEngine


__getattr__ = _lazy.class_getattr(__name__, "LBMEngine", make_engine_class)
