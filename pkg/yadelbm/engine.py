"""The lattice Boltzmann fluid as a YADE engine.

``LBMEngine`` is a YADE ``PyRunner`` that owns a D3Q19 lattice (``yadelbm.Lattice``) and
exchanges forces with YADE's spheres. Put it in ``O.engines`` after the interaction loop and
before ``NewtonIntegrator``::

    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]),
                 InteractionLoop([...], [...], [...]),
                 LBMEngine(box=((0, 0, 0), (0.1, 0.1, 0.16)), dx=1e-3, nu=1e-6, rho=1000.0,
                           tau=0.8, label="lbm"),
                 NewtonIntegrator(gravity=(0, 0, -9.81))]

Every parameter is in SI units. The engine runs one lattice step every ``substeps`` DEM steps
(derived from the lattice and DEM time steps when not given); the hydrodynamic force and
torque of the last lattice step are held on the bodies in between as YADE permanent forces
(they survive ``ForceResetter``). The velocity the fluid sees at a lattice step is the body's
current one.
"""
import atexit
import gc
import itertools
import math
import sys
import time
import warnings

import numpy as np

from . import _lazy

from . import _core

_ENGINES = {}
_KEYS = itertools.count(1)

_AXES = {"x": 0, "y": 1, "z": 2, 0: 0, 1: 1, 2: 2}


def _run_engine(key):
    _ENGINES[key]._run()


def _yade():
    try:
        import yade  # noqa: F401
        from yade import O, PyRunner  # noqa: F401
    except ImportError as e:  # pragma: no cover - only outside YADE
        raise ImportError("yadelbm.LBMEngine needs YADE: run the script with `yade -n -x script.py`") from e
    return sys.modules["yade"]


def _check_positive(name, value, unit, allow_none=False):
    if value is None and allow_none:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise _core.ConfigError(f"{name} = {value!r} is not a number; expected a finite value > 0 {unit}")
    if not math.isfinite(v) or v <= 0:
        raise _core.ConfigError(f"{name} = {value!r} {unit} is not allowed: it must be finite and > 0")
    return v


def make_engine_class():
    """Builds the engine class on YADE's PyRunner (YADE must be importable)."""
    yade = _yade()
    PyRunner = yade.PyRunner
    O = yade.O

    class LBMEngine(PyRunner):
        """Lattice Boltzmann fluid engine (D3Q19, partially saturated cells), SI units.

        Parameters (keywords):
          box: ((x0, y0, z0), (x1, y1, z1)) in m, the fluid domain; its size is rounded to whole
            cells of size dx.
          dx: lattice spacing in m.
          nu: kinematic viscosity in m^2/s (water: 1.0e-6). rho: fluid density in kg/m^3.
          dt or tau: the lattice time step in s, or the relaxation time (one of the two).
          collision: "trt" (default) or "bgk". magic: TRT magic parameter (default 3/16).
          precision: "double" (default) or "float".
          boundary: per axis "periodic", "wall" (no slip) or "pressure", e.g.
            ("pressure", "wall", "wall"); default walls everywhere.
          flow_axis: "x", "y" or "z" with pressure faces; set with pressure_drop (Pa, inlet at
            the low face) or hydraulic_gradient I (pressure drop rho g h I over the domain
            length h along the axis).
          drive: how the pressure drop is imposed along flow_axis. "pressure" (default):
            pressure faces at both ends (the density differs by 3 dp in lattice units between
            them, which limits dt). "body_force": the fluid is periodic along the axis and driven
            by the uniform force density dp / h, and every coupled sphere receives the matching
            pressure-gradient force V dp / h; the total force on the grains is dp A as with
            pressure faces, but the density stays uniform, so dt is free of that limit.
          gravity: gravity vector in m/s^2 used for the hydraulic gradient and for buoyancy.
          buoyancy: if True (default), each coupled sphere receives the buoyancy -rho V g (the
            fluid's hydrostatic pressure is not simulated, only its effect on the grains).
          ids: list of body ids that take part, or mask: a bit mask matched against
            Body.mask; default: every sphere. Non-spherical bodies (walls, facets) are ignored.
          couple_torques: apply the hydrodynamic torques too (default True).
          substeps: DEM steps per lattice step; default round(dt_lbm / O.dt). The lattice time
            step is then set to substeps * O.dt exactly (and tau follows from it).
          verbose: print set-up, warnings and progress (default True).
          skip_interior: skip the cells deep inside spheres (default False). Safe for spheres
            surrounded by fluid; in dense packings of moving grains the fully covered pockets
            between touching grains have no fluid to refill them and lose mass, so it is off.
          fast_particles: "refuse" (default) or "clamp" a sphere moving a cell or more per step.
          label: YADE label to find the engine again.
        """

        def __init__(self, box=None, dx=None, nu=1.0e-6, rho=1000.0, dt=None, tau=None,
                     collision="trt", magic=3.0 / 16.0, precision="double", boundary=None,
                     flow_axis=None, pressure_drop=None, hydraulic_gradient=None,
                     gravity=(0.0, 0.0, -9.81), buoyancy=True, ids=None, mask=None,
                     couple_torques=True, substeps=None, verbose=True, weighting="nt",
                     report_at_exit=True, fast_particles="refuse", clamp_speed=0.1, skip_interior=False,
                     drive="pressure", **kw):
            PyRunner.__init__(self)
            for k, v in kw.items():
                setattr(self, k, v)  # label and any PyRunner attribute
            if box is None or dx is None:
                raise _core.ConfigError("LBMEngine needs box=((x0, y0, z0), (x1, y1, z1)) in m and dx in m")
            try:
                lo = np.asarray(box[0], dtype=float).reshape(3)
                hi = np.asarray(box[1], dtype=float).reshape(3)
            except (TypeError, ValueError, IndexError):
                raise _core.ConfigError(f"box = {box!r} must be ((x0, y0, z0), (x1, y1, z1)) in m")
            if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (hi > lo).all()):
                raise _core.ConfigError(f"box = {box!r}: corners must be finite with x1 > x0, y1 > y0, z1 > z0")
            self.dx = _check_positive("dx", dx, "m")
            self.nu = _check_positive("nu", nu, "m^2/s")
            self.rho = _check_positive("rho", rho, "kg/m^3")
            if (dt is None) == (tau is None):
                raise _core.ConfigError("LBMEngine: give exactly one of dt (lattice time step, s) or tau (relaxation time)")
            self._dt_request = _check_positive("dt", dt, "s", allow_none=True)
            self._tau_request = tau
            if tau is not None:
                _core.UnitConverter.from_tau(self.dx, self.nu, self.rho, float(tau))  # validates
            # The nearest whole number of cells (a scene that needs the box covered entirely
            # passes a box of whole cells, as scripts/suffusion.py does).
            shape = np.rint((hi - lo) / self.dx).astype(int)
            if (shape < 1).any():
                raise _core.ConfigError(f"box {tuple(hi - lo)} m is smaller than one cell dx = {dx} m along an axis")
            self.shape = tuple(int(s) for s in shape)
            self.origin = lo
            self.collision = str(collision).lower()
            if self.collision not in ("bgk", "trt"):
                raise _core.ConfigError(f"collision = {collision!r}: use 'bgk' or 'trt'")
            self.magic = float(magic)
            self.precision = str(precision).lower()
            self.weighting = weighting
            boundary = tuple(boundary) if boundary is not None else ("wall", "wall", "wall")
            if len(boundary) != 3:
                raise _core.ConfigError(f"boundary = {boundary!r}: give one of periodic/wall/pressure per axis")
            self.boundary = [str(b).lower() for b in boundary]
            self.gravity = np.asarray(gravity, dtype=float).reshape(3)
            if not np.isfinite(self.gravity).all():
                raise _core.ConfigError(f"gravity = {gravity!r} must be finite (m/s^2)")
            self.buoyancy = bool(buoyancy)
            self.flow_axis = None
            self.pressure_drop = 0.0
            if flow_axis is not None:
                if flow_axis not in _AXES:
                    raise _core.ConfigError(f"flow_axis = {flow_axis!r}: use 'x', 'y' or 'z'")
                self.flow_axis = _AXES[flow_axis]
                if drive not in ("pressure", "body_force"):
                    raise _core.ConfigError(f"drive = {drive!r}: use 'pressure' (pressure faces) or 'body_force' "
                                            "(periodic fluid driven by dp / h)")
                self.boundary[self.flow_axis] = "pressure" if drive == "pressure" else "periodic"
                if (pressure_drop is None) == (hydraulic_gradient is None):
                    raise _core.ConfigError("flow_axis is set: give exactly one of pressure_drop (Pa) or hydraulic_gradient (-)")
                length = float(hi[self.flow_axis] - lo[self.flow_axis])
                if hydraulic_gradient is not None:
                    I = float(hydraulic_gradient)
                    if not math.isfinite(I) or I < 0:
                        raise _core.ConfigError(f"hydraulic_gradient = {hydraulic_gradient!r} must be finite and >= 0")
                    g = float(np.linalg.norm(self.gravity))
                    self.pressure_drop = self.rho * g * length * I  # dp = rho g h I
                else:
                    self.pressure_drop = float(pressure_drop)
                    if not math.isfinite(self.pressure_drop):
                        raise _core.ConfigError(f"pressure_drop = {pressure_drop!r} Pa must be finite")
            elif drive not in ("pressure", "body_force"):
                raise _core.ConfigError(f"drive = {drive!r}: use 'pressure' or 'body_force' (with flow_axis)")
            elif "pressure" in self.boundary:
                raise _core.ConfigError("boundary has pressure faces: set flow_axis and pressure_drop or hydraulic_gradient")
            if ids is not None and mask is not None:
                raise _core.ConfigError("give ids or mask, not both")
            self.drive = drive if self.flow_axis is not None else None
            self.ids = None if ids is None else [int(i) for i in ids]
            self.mask = None if mask is None else int(mask)
            self.couple_torques = bool(couple_torques)
            if fast_particles not in ("refuse", "clamp"):
                raise _core.ConfigError(f"fast_particles = {fast_particles!r}: use 'refuse' (error when a sphere moves "
                                        "one cell or more per lattice step) or 'clamp' (the fluid sees a sphere faster "
                                        "than clamp_speed cells per step at that speed; counted in clamped_particles)")
            self.fast_particles = fast_particles
            self.clamp_speed = _check_positive("clamp_speed", clamp_speed, "cells per lattice step")
            self.skip_interior = bool(skip_interior)
            self.clamped_particles = 0
            if substeps is not None:
                if int(substeps) != substeps or int(substeps) < 1:
                    raise _core.ConfigError(f"substeps = {substeps!r} must be an integer >= 1")
                substeps = int(substeps)
            self._substeps_request = substeps
            # The lattice time step as requested (the DEM step may round it at the first run):
            # check the pressure drop now, so that a bad value is refused at construction.
            dt_req = self._dt_request or (float(tau) - 0.5) * self.dx ** 2 / (3.0 * self.nu)
            self._check_pressure_drop(_core.UnitConverter.from_dt(self.dx, self.nu, self.rho, dt_req))
            self.verbose = bool(verbose)
            self.lattice = None
            self.conv = None
            self.substeps = None
            self.timing_s = {"lattice": 0.0, "geometry": 0.0, "exchange": 0.0}
            self.lattice_steps = 0
            self._held = set()  # bodies that currently hold a permanent fluid force
            self._t_start = None
            self._iter_start = None
            self._key = next(_KEYS)
            _ENGINES[self._key] = self
            self.command = f"__import__('yadelbm.engine').engine._run_engine({self._key})"
            self.iterPeriod = 1
            self.initRun = True
            if report_at_exit:
                atexit.register(self._report_at_exit)

        # ------------------------------------------------------------------ set-up
        def _check_pressure_drop(self, conv):
            if self.drive == "body_force":
                return
            drho = 3.0 * conv.pressure_to_lattice(self.pressure_drop)
            if abs(drho) > 0.05:
                dp_max = conv.pressure_to_si(0.05 / 3.0)
                raise _core.ConfigError(
                    f"pressure_drop = {self.pressure_drop:.6g} Pa is {drho:.3g} in lattice density "
                    f"difference with dx = {self.dx} m and dt = {conv.dt:.4g} s; at most 0.05 keeps the "
                    f"flow weakly compressible, i.e. |pressure_drop| <= {dp_max:.4g} Pa here. Lower the "
                    f"hydraulic gradient, or the lattice time step dt (the allowed drop grows like 1/dt^2).")

        def _setup(self):
            dem_dt = float(O.dt)
            if not (dem_dt > 0 and math.isfinite(dem_dt)):
                raise _core.ConfigError(f"O.dt = {dem_dt}: set the DEM time step before running the LBMEngine")
            if self._dt_request is not None:
                dt_lbm = self._dt_request
            else:
                dt_lbm = (float(self._tau_request) - 0.5) * self.dx ** 2 / (3.0 * self.nu)
            n = self._substeps_request or max(1, int(round(dt_lbm / dem_dt)))
            self.substeps = n
            self.conv = _core.UnitConverter.from_dt(self.dx, self.nu, self.rho, n * dem_dt)
            warn = list(self.conv.stability_warnings(self.collision))
            self._check_pressure_drop(self.conv)
            dp_lat = self.conv.pressure_to_lattice(self.pressure_drop)
            drho = 3.0 * dp_lat
            body = [0.0, 0.0, 0.0]
            self.gradient_force = np.zeros(3)  # pressure-gradient force per solid volume, N/m^3
            if self.drive == "body_force":
                n_ax = self.shape[self.flow_axis]
                body[self.flow_axis] = dp_lat / n_ax  # lattice force density dp / h
                self.gradient_force[self.flow_axis] = self.pressure_drop / (n_ax * self.dx)
                drho = 0.0
            self.lattice = _core.Lattice(
                shape=self.shape, tau=self.conv.tau, collision=self.collision, magic=self.magic,
                precision=self.precision, boundary=tuple(self.boundary),
                rho_low=1.0 + 0.5 * drho, rho_high=1.0 - 0.5 * drho, weighting=self.weighting,
                skip_interior=self.skip_interior, body_force=tuple(body))
            self.iterPeriod = n
            if self.verbose:
                print(f"LBMEngine: {self.shape[0]}x{self.shape[1]}x{self.shape[2]} cells, {self.conv.describe()}")
                print(f"LBMEngine: {n} DEM steps of {dem_dt:.4g} s per lattice step of {n * dem_dt:.4g} s, "
                      f"{self.collision.upper()}, {self.precision}, boundaries {tuple(self.boundary)}")
                if self.drive == "pressure":
                    print(f"LBMEngine: pressure drop {self.pressure_drop:.6g} Pa along {'xyz'[self.flow_axis]} "
                          f"(lattice density difference {drho:.3g})")
                elif self.drive == "body_force":
                    print(f"LBMEngine: pressure drop {self.pressure_drop:.6g} Pa along {'xyz'[self.flow_axis]} as the "
                          f"body force {self.gradient_force[self.flow_axis]:.6g} N/m^3 (lattice "
                          f"{body[self.flow_axis]:.3g}) on the fluid and V dp/h on each grain, periodic fluid")
            for w in warn:
                warnings.warn(w, stacklevel=2)
                if self.verbose:
                    print("LBMEngine warning:", w)
            self._subdomain = sys.modules["yade"].Subdomain()
            self._t_start = time.perf_counter()
            self._iter_start = O.iter

        # ------------------------------------------------------------------ exchange
        def _coupled_bodies(self):
            """Ids and radii of the coupled spheres, in one pass over the bodies (each Python
            access to a body or its shape costs; see ARCHITECTURE.md)."""
            Sphere = sys.modules["yade"].Sphere
            ids, radii = [], []
            if self.ids is not None:
                nb = len(O.bodies)
                candidates = (O.bodies[i] if i < nb else None for i in self.ids)
            else:
                candidates = O.bodies
            mask = self.mask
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
            # The exchange makes some 100 000 small Python objects per lattice step (lists of
            # ids, forces and torques) and no reference cycles; with the collector on, they
            # set off collections of every object of the interpreter, 10 to 60 ms each time in
            # a paper-scale run. It is paused for the exchange and put back as it was.
            collecting = gc.isenabled()
            gc.disable()
            try:
                self._exchange_and_step()
            finally:
                if collecting:
                    gc.enable()

        def _exchange_and_step(self):
            t0 = time.perf_counter()
            ids_list, radii = self._coupled_bodies()
            n = len(ids_list)
            ids = np.array(ids_list, dtype=np.int64)
            # One bulk call for pos, vel, angVel (and orientation): 13 numbers per body
            # (np.fromiter reads the list about twice as fast as np.array).
            flat = self._subdomain.getStateValuesFromIds(ids_list)
            state = np.fromiter(flat, dtype=float, count=13 * n).reshape(n, 13)
            pos, vel, angvel = state[:, 0:3], state[:, 3:6], state[:, 6:9]
            radius = np.array(radii, dtype=float)
            # Only spheres whose centre lies in the fluid box take part.
            rel = (pos - self.origin) / self.dx
            inside = np.all((rel >= 0) & (rel < np.asarray(self.shape)), axis=1) if n else np.zeros(0, bool)
            c = self.conv
            dt = c.dt
            t_read = time.perf_counter()
            v_lat = vel[inside] * dt / self.dx
            w_lat = angvel[inside] * dt
            if self.fast_particles == "refuse" and len(v_lat):
                speed = np.sqrt((v_lat ** 2).sum(axis=1))
                k = int(np.argmax(speed))
                if speed[k] >= 1.0:
                    bid = int(ids[inside][k])
                    raise _core.ConfigError(
                        f"body {bid}: speed {speed[k] * self.dx / dt:.4g} m/s is {speed[k]:.3g} cells per lattice "
                        f"step (dx = {self.dx} m, dt = {dt:.4g} s); a sphere may move less than one cell per step. "
                        "Use a smaller lattice time step, or fast_particles='clamp' to let the fluid see it at "
                        "clamp_speed cells per step")
            if self.fast_particles == "clamp" and len(v_lat):
                speed = np.sqrt((v_lat ** 2).sum(axis=1))
                cap = self.clamp_speed
                fast = speed > cap
                if fast.any():
                    v_lat[fast] *= (cap / speed[fast])[:, None]
                    self.clamped_particles += int(fast.sum())
                rim = np.abs(w_lat).max(axis=1) * (radius[inside] / self.dx)
                spin = rim > cap
                if spin.any():
                    w_lat[spin] *= (cap / rim[spin])[:, None]
                    self.clamped_particles += int(spin.sum())
            self.lattice.set_particles(rel[inside], radius[inside] / self.dx, v_lat, w_lat)
            t1 = time.perf_counter()
            self.lattice.step(1)
            t2 = time.perf_counter()
            f_si = self.lattice.particle_forces() * (c.rho * self.dx ** 4 / dt ** 2)
            t_si = self.lattice.particle_torques() * (c.rho * self.dx ** 5 / dt ** 2)
            if self.buoyancy or self.drive == "body_force":
                vol = 4.0 / 3.0 * math.pi * radius[inside] ** 3
                if self.buoyancy:
                    f_si = f_si - self.rho * vol[:, None] * self.gravity[None, :]
                if self.drive == "body_force":
                    f_si = f_si + vol[:, None] * self.gradient_force[None, :]
            forces = O.forces
            in_ids = ids[inside].tolist()
            f_list = f_si.tolist()
            t_list = t_si.tolist()
            # map over bound methods: the cheapest bulk form of YADE's per-body setters
            list(map(forces.setPermF, in_ids, f_list))
            if self.couple_torques:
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
            self._last_ids = ids[inside]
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
            return self.lattice.velocity() * (self.dx / self.conv.dt)

        def fluid_pressure(self):
            """Pressure deviation from the reference in Pa, numpy (nx, ny, nz)."""
            return self.conv.pressure_to_si(self.lattice.pressure())

        def write_vti(self, path):
            """Writes the fluid (lattice-unit fields, SI spacing and origin) for ParaView."""
            o = self.origin + 0.5 * self.dx
            self.lattice.write_vti(str(path), spacing=self.dx, origin=tuple(o))

    return LBMEngine


__getattr__ = _lazy.class_getattr(__name__, "LBMEngine", make_engine_class)
