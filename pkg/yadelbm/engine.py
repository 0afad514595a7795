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
unit converter. The engine runs one lattice step every ``substeps`` DEM steps (derived from the
lattice and DEM time steps when not given); the hydrodynamic force and torque of the last lattice
step are held on the bodies in between as YADE permanent forces (they survive
``ForceResetter``). The velocity the fluid sees at a lattice step is the body's current one.
"""
import atexit
import gc
import math
import re
import time
import warnings

import numpy as np

from . import _core, _lazy, _runner
from .engine_settings import KEYWORDS, PARAMETERS_DOC, EngineSettings

# The particle an error of the lattice's set_particles is about: "particle i: ..." from the
# core, "vel[i] = ..." (and the like) from the binding's own checks.
_PARTICLE = re.compile(r"\bparticle (\d+):|\b(?:pos|vel|omega|radius)\[(\d+)\]")

# The parameters, read from the settings (read-only on the engine).
_SETTINGS_ATTRIBUTES = ("dx", "nu", "rho", "shape", "origin", "collision", "magic", "precision",
                        "weighting", "boundary", "gravity", "buoyancy", "flow_axis", "pressure_drop",
                        "drive", "ids", "mask", "couple_torques", "fast_particles", "clamp_speed",
                        "skip_interior", "gradient_force", "substeps", "conv")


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
            unknown = [k for k in kw if k not in KEYWORDS and not hasattr(PyRunner, k)]
            if unknown:
                raise _core.ConfigError(
                    f"LBMEngine: unknown keyword {unknown[0]} = {kw[unknown[0]]!r}; the keywords are "
                    f"{', '.join(KEYWORDS)} and YADE's PyRunner attributes (label, dead, ...)")
            for k, v in kw.items():
                if k not in KEYWORDS:
                    setattr(self, k, v)  # label and any PyRunner attribute
            self.settings = EngineSettings(**{k: v for k, v in kw.items() if k in KEYWORDS})
            self.verbose = self.settings.verbose
            self.lattice = None
            self.clamped_particles = 0
            self.timing_s = {"lattice": 0.0, "geometry": 0.0, "exchange": 0.0}
            self.lattice_steps = 0
            self._held = set()  # bodies that currently hold a permanent fluid force
            self._t_start = None
            self._iter_start = None
            _runner.register(self)
            self.iterPeriod = 1
            self.initRun = True
            if self.settings.report_at_exit:
                atexit.register(self._report_at_exit)

        # ------------------------------------------------------------------ set-up
        def _setup(self):
            s = self.settings
            dem_dt = float(O.dt)
            warn = s.fix_time_step(dem_dt)
            self.lattice = _core.Lattice(**s.lattice_arguments())
            self.iterPeriod = s.substeps
            if self.verbose:
                axis = "xyz"[s.flow_axis] if s.flow_axis is not None else None
                print(f"LBMEngine: {s.shape[0]}x{s.shape[1]}x{s.shape[2]} cells, {s.conv.describe()}")
                print(f"LBMEngine: {s.substeps} DEM steps of {dem_dt:.4g} s per lattice step of {s.conv.dt:.4g} s, "
                      f"{s.collision.upper()}, {s.precision}, boundaries {s.boundary}")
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
            """Ids and radii of the coupled spheres, in one pass over the bodies (each Python
            access to a body or its shape costs)."""
            Sphere = yade.Sphere
            ids, radii = [], []
            s = self.settings
            if s.ids is not None:
                nb = len(O.bodies)
                candidates = (O.bodies[i] if i < nb else None for i in s.ids)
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
            return ids, radii

        def _run(self):
            if self.lattice is None:
                self._setup()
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

        def _exchange_and_step(self):
            t0 = time.perf_counter()
            s = self.settings
            ids_list, radii = self._coupled_bodies()
            n = len(ids_list)
            ids = np.array(ids_list, dtype=np.int64)
            # One bulk call for pos, vel, angVel (and orientation): 13 numbers per body, read
            # with np.fromiter (one pass over the list, no intermediate objects).
            flat = self._subdomain.getStateValuesFromIds(ids_list)
            state = np.fromiter(flat, dtype=float, count=13 * n).reshape(n, 13)
            pos, vel, angvel = state[:, 0:3], state[:, 3:6], state[:, 6:9]
            radius = np.array(radii, dtype=float)
            # Only spheres whose centre lies in the fluid box take part.
            rel = s.positions_to_lattice(pos)
            inside = np.all((rel >= 0) & (rel < np.asarray(s.shape)), axis=1) if n else np.zeros(0, bool)
            t_read = time.perf_counter()
            in_ids_arr = ids[inside]
            r_lat = s.lengths_to_lattice(radius[inside])
            v_lat = s.velocities_to_lattice(vel[inside])
            w_lat = s.angular_velocities_to_lattice(angvel[inside])
            if s.fast_particles == "clamp" and len(v_lat):
                self.clamped_particles += clamp(v_lat, w_lat, r_lat, s.clamp_speed)
            try:
                self.lattice.set_particles(rel[inside], r_lat, v_lat, w_lat)
            except _core.ConfigError as e:
                raise particle_error(e, in_ids_arr, v_lat, s) from e
            t1 = time.perf_counter()
            self.lattice.step(1)
            t2 = time.perf_counter()
            f_si = s.forces_to_si(self.lattice.particle_forces())
            t_si = s.torques_to_si(self.lattice.particle_torques())
            if s.buoyancy or s.drive == "body_force":
                vol = 4.0 / 3.0 * math.pi * radius[inside] ** 3
                if s.buoyancy:
                    f_si = f_si - s.rho * vol[:, None] * s.gravity[None, :]
                if s.drive == "body_force":
                    f_si = f_si + vol[:, None] * s.gradient_force[None, :]
            forces = O.forces
            in_ids = in_ids_arr.tolist()
            f_list = f_si.tolist()
            t_list = t_si.tolist()
            # map over bound methods: the cheapest bulk form of YADE's per-body setters
            list(map(forces.setPermF, in_ids, f_list))
            if s.couple_torques:
                list(map(forces.setPermT, in_ids, t_list))
            # Bodies that left the fluid box (or the coupling) drop their held fluid force.
            now = set(in_ids)
            for i in self._held - now:
                if i < len(O.bodies) and O.bodies[i] is not None:
                    forces.setPermF(i, (0.0, 0.0, 0.0))
                    forces.setPermT(i, (0.0, 0.0, 0.0))
            self._held = now
            t3 = time.perf_counter()
            self.timing_s["lattice"] += t2 - t1
            self.timing_s["geometry"] += t1 - t_read
            self.timing_s["exchange"] += (t_read - t0) + (t3 - t2)
            self.lattice_steps += 1
            self._last_ids = in_ids_arr
            self._last_f = f_si

        # ------------------------------------------------------------------ checkpoints
        def checkpoint_state(self):
            """The engine's state as numpy arrays for yadelbm.checkpoint: the lattice exactly
            (Lattice.state()), the counters and the fluid forces and torques held on the bodies."""
            if self.lattice is None:
                return {"initialised": np.array(False)}
            held = np.array(sorted(self._held), dtype=np.int64)
            forces = np.array([tuple(O.forces.permF(int(i))) for i in held]).reshape(-1, 3)
            torques = np.array([tuple(O.forces.permT(int(i))) for i in held]).reshape(-1, 3)
            return {"initialised": np.array(True), "state": self.lattice.state(),
                    "shape": np.array(self.shape), "substeps": np.array(self.substeps),
                    "dt": np.array(self.conv.dt), "lattice_steps": np.array(self.lattice_steps),
                    "clamped_particles": np.array(self.clamped_particles), "held": held,
                    "held_forces": forces, "held_torques": torques,
                    "last_ids": getattr(self, "_last_ids", np.zeros(0, np.int64)),
                    "last_f": getattr(self, "_last_f", np.zeros((0, 3)))}

        def restore_state(self, st):
            """Restores checkpoint_state() after O.load of the matching scene; the engine must have
            been built with the same parameters (checked: lattice shape, sub-cycling, dt)."""
            if not bool(st["initialised"]):
                return
            self._setup()
            if tuple(int(v) for v in st["shape"]) != tuple(self.shape) or int(st["substeps"]) != self.substeps \
                    or float(st["dt"]) != self.conv.dt:
                raise _core.ConfigError(
                    f"checkpoint: lattice {tuple(int(v) for v in st['shape'])}, substeps {int(st['substeps'])}, "
                    f"dt {float(st['dt'])} do not match this engine's {self.shape}, {self.substeps}, "
                    f"{self.conv.dt}: build the engine with the parameters of the run that wrote the checkpoint")
            self.lattice.set_state(st["state"])
            self.lattice_steps = int(st["lattice_steps"])
            self.clamped_particles = int(st["clamped_particles"])
            self._held = set(int(i) for i in st["held"])
            for i, f, t in zip(st["held"], st["held_forces"], st["held_torques"]):
                O.forces.setPermF(int(i), tuple(float(v) for v in f))
                if self.couple_torques:
                    O.forces.setPermT(int(i), tuple(float(v) for v in t))
            self._last_ids = np.asarray(st["last_ids"], dtype=np.int64)
            self._last_f = np.asarray(st["last_f"], dtype=float)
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
            order = np.argsort(last)
            srt = last[order]
            k = np.clip(np.searchsorted(srt, ids), 0, len(srt) - 1)
            hit = srt[k] == ids
            out[hit] = self._last_f[order[k[hit]]]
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
            return {"lattice_s": lat, "geometry_s": geo, "exchange_s": exch, "dem_s": dem,
                    "total_s": total, "lattice_pct": pct(lat), "geometry_pct": pct(geo),
                    "exchange_pct": pct(exch), "dem_pct": pct(dem),
                    "lattice_steps": self.lattice_steps, "dem_steps": O.iter - (self._iter_start or 0),
                    "clamped_particles": self.clamped_particles,
                    "substeps": self.substeps}

        def report(self):
            t = self.timing()
            if not t["total_s"]:
                return "LBMEngine: not run yet"
            return (f"LBMEngine timing over {t['lattice_steps']} lattice steps ({t['dem_steps']} DEM steps): "
                    f"lattice {t['lattice_s']:.2f} s ({t['lattice_pct']:.1f}%), "
                    f"sphere geometry {t['geometry_s']:.2f} s ({t['geometry_pct']:.1f}%), "
                    f"exchange with YADE {t['exchange_s']:.2f} s ({t['exchange_pct']:.1f}%), "
                    f"DEM and rest {t['dem_s']:.2f} s ({t['dem_pct']:.1f}%)")

        def _report_at_exit(self):
            if self.verbose and self.lattice_steps:
                print(self.report())

        def fluid_velocity(self):
            """Fluid velocity field in m/s, numpy (nx, ny, nz, 3)."""
            return self.conv.velocity_to_si(self.lattice.velocity())

        def fluid_pressure(self):
            """Pressure deviation from the reference in Pa, numpy (nx, ny, nz)."""
            return self.conv.pressure_to_si(self.lattice.pressure())

        def write_vti(self, path):
            """Writes the fluid (lattice-unit fields, SI spacing and origin) for ParaView."""
            o = self.origin + 0.5 * self.dx
            self.lattice.write_vti(str(path), spacing=self.dx, origin=tuple(o))

    for name in _SETTINGS_ATTRIBUTES:
        setattr(LBMEngine, name, property(lambda self, _n=name: getattr(self.settings, _n),
                                          doc=f"The settings' {name} (read-only)."))
    return LBMEngine


__getattr__ = _lazy.class_getattr(__name__, "LBMEngine", make_engine_class)
