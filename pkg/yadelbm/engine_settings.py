"""The parameters of ``LBMEngine``: parsing, validation and the unit converter.

``EngineSettings(**keywords)`` takes every keyword of ``LBMEngine`` except YADE's own
``PyRunner`` attributes (``label``, ``dead``, ...), checks each one and refuses a bad value with a
``yadelbm.ConfigError`` that names the parameter, its value and what is allowed. It needs the
compiled core but not YADE, so the checks can be exercised with a plain Python interpreter::

    from yadelbm.engine_settings import EngineSettings
    s = EngineSettings(box=((0, 0, 0), (0.1, 0.1, 0.16)), dx=1e-3, nu=1e-6, rho=1000.0, tau=0.8)
    s.shape                       # (100, 100, 160)
    s.fix_time_step(dem_dt=1e-4)  # substeps and the converter of the lattice step in use

The settings own the one ``yadelbm.UnitConverter`` of the engine (``conv``). Every conversion
between SI and lattice units that the engine makes (time step, relaxation time, lengths,
velocities, forces, torques, pressures) is one of the converter's, or a product with a scale it
gave. Until ``fix_time_step`` the converter is the one of the requested time step (``dt`` or
``tau``); ``fix_time_step`` sets the lattice step to a whole number of DEM steps and replaces it
with the converter of that step.
"""
import difflib
import inspect
import math
import numbers
import os

import numpy as np

from . import _core

AXES = {"x": 0, "y": 1, "z": 2, 0: 0, 1: 1, 2: 2}
BOUNDARIES = ("periodic", "wall", "pressure")
COLLISIONS = ("bgk", "trt")
PRECISIONS = ("double", "float")
WEIGHTINGS = ("nt", "linear")
SOLID_RADII = ("calibrated", "geometric")
DRIVES = ("pressure", "body_force")
FAST_PARTICLES = ("refuse", "clamp")
INNER_FLUID = ("removed", "kept")

# The largest lattice density difference between the pressure faces that keeps the flow weakly
# compressible.
MAX_DENSITY_DIFFERENCE = 0.05

PARAMETERS_DOC = """Parameters (keywords, SI units):
  box: ((x0, y0, z0), (x1, y1, z1)) in m, the fluid domain; its size is rounded to the nearest
    whole number of cells of size dx along each axis.
  dx: lattice spacing in m.
  nu: kinematic viscosity in m^2/s (default 1.0e-6, water). rho: fluid density in kg/m^3
    (default 1000).
  dt or tau: the lattice time step in s, or the relaxation time (exactly one of the two).
  collision: "trt" (default) or "bgk". magic: TRT magic parameter (default 3/16).
  precision: "double" (default) or "float".
  boundary: per axis "periodic", "wall" (no slip) or "pressure", e.g.
    ("pressure", "wall", "wall"); default walls everywhere.
  flow_axis: "x", "y" or "z"; with pressure_drop (Pa, inlet at the low face) or
    hydraulic_gradient I (pressure drop rho g h I over the domain length h along the axis),
    exactly one of the two.
  drive: how the pressure drop is imposed along flow_axis. "pressure" (default): pressure
    faces at both ends (the density differs by 3 dp in lattice units between them, at most
    0.05, which limits dt). "body_force": the fluid is periodic along the axis and driven by the
    uniform force density dp / h, and every coupled sphere receives the matching
    pressure-gradient force V dp / h; the total force on the grains is dp A as with pressure
    faces, but the density stays uniform, so dt is free of that limit.
  gravity: gravity vector in m/s^2 used for the hydraulic gradient and for buoyancy.
  buoyancy: if True (default), each coupled sphere receives the buoyancy -rho V g (the fluid's
    hydrostatic pressure is not simulated, only its effect on the grains).
  ids: list of body ids that take part, or mask: a bit mask matched against Body.mask;
    default: every sphere. Non-spherical bodies (walls, facets) are ignored.
  couple_torques: apply the hydrodynamic torques too (default True).
  substeps: DEM steps per lattice step; default round(dt_lbm / O.dt). The lattice time step is
    then set to substeps * O.dt exactly (and tau follows from it).
  weighting: solid weighting of the partially saturated cells, "nt" (Noble-Torczynski,
    default) or "linear" (B = solid fraction).
  solid_radius: the radius at which grains enter the solid fractions: "calibrated" (default:
    the hydrodynamic radius, the grain's radius plus a calibrated fraction of a cell that makes
    the Noble-Torczynski drag match Stokes flow at low resolution; doc/coupling.md) or
    "geometric" (the grain's own radius).
  overlap_weight_cap: the largest solid weight B in cells that grains overlap in, in (0, 1]
    (default 1: no cap; experimental, see doc/coupling.md "Moving overlapping spheres").
  relax_covered_cells: the solid term also relaxes the even non-equilibrium part of the fluid
    in (nearly) fully covered cells (default True: keeps moving, overlapping and spinning grains
    within the density range; the calibrated radius has its own table for it; doc/coupling.md).
  skip_interior: skip the cells deep inside spheres, covered by one sphere alone (default
    False: the drag changes by up to 17% where a growing sphere first gets interior cells; mass
    is conserved either way; doc/coupling.md).
  in_place: one population array streamed in place instead of two (default False): half the
    population memory, the same flow to round-off (doc/performance.md, "In-place streaming").
  slabs: None (default: one lattice in this process), True or an mpi4py communicator: the lattice
    split into slabs of z planes over the communicator's ranks, YADE on rank 0 and
    `python3 -m yadelbm.slab` on the others (yadelbm.slab; needs the build with -DYADELBM_MPI=ON).
  fast_particles: "refuse" (default: the lattice refuses a sphere moving a cell or more per
    lattice step, and the error names the body) or "clamp": the fluid sees a sphere faster than
    clamp_speed cells per lattice step (centre or rim; 0 < clamp_speed < 1, default 0.1) at that
    speed; counted in clamped_particles.
  fluid_box: ((x0, y0, z0), (x1, y1, z1)) in m, or None (default): the lattice cells whose centres
    lie outside this box are solid (no-slip, not updated), for a lattice that reaches beyond
    rigid walls of the DEM (it covers box with whole cells): without it a grain pressed against
    such a wall leaves a film of fluid less than a cell thick between it and the lattice's face,
    which near tau = 1/2 can run away (doc/paper_scale.md). Each corner may be +-inf on an axis
    that is to stay fluid.
  velocity_filter: the time constant, in lattice steps, of the exponential filter through which
    the fluid sees the grains' velocities and angular velocities (default 3; 0: the velocities
    sampled at the lattice step). A grain that rattles between its contacts faster than the
    lattice resolves (periods of a few lattice steps) is otherwise sampled with alternating
    signs; the fluid near tau = 1/2 barely damps such forcing, and it and the fluid force held
    over the next lattice step build up together until the lattice stops (doc/coupling.md
    "Grains rattling at the lattice step"). Steady motion is passed unchanged; a change of
    velocity reaches the fluid with this delay.
  inner_fluid: "removed" (default) or "kept": what the grains carry of the fictitious fluid in
    their cells. The coupling drives that fluid at the grain's velocity, so a grain that changes
    its velocity by dv in a lattice step also changes the inner fluid's momentum by about
    rho V_h dv (V_h its volume at the hydrodynamic radius), and the fluid force on it holds the
    reaction: the grain accelerates as if it weighed rho V_h more (a settling grain of 1.17 times
    the fluid's density reaches its speed more slowly, doc/method.md "The grains' inner fluid").
    "removed" gives the grain that momentum back each lattice step, rho V_h dv / dt for the
    force and rho (8 pi / 15) R_h^5 dw / dt for the torque, from the velocities the fluid saw
    (after velocity_filter and fast_particles); "kept" leaves the fluid force as the lattice gives it.
  smagorinsky: the constant C of the Smagorinsky subgrid model, in [0, 0.5] (default 0: none).
    Each cell relaxes at tau + 3 C^2 |S| (|S| its strain rate, lattice units): the eddy viscosity
    that keeps a lattice near tau = 1/2 stable where it does not resolve the shear between
    grains, and leaves resolved flow (|S| small) at the fluid's own viscosity (doc/method.md,
    "Subgrid model").
  verbose: print set-up, warnings and progress (default True).
  report_at_exit: print the timing report when the interpreter exits (default True).
"""


def _bad(name, value, allowed):
    raise _core.ConfigError(f"{name} = {value!r} is not allowed: {allowed}")


def _number(name, value, unit, allowed):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise _core.ConfigError(f"{name} = {value!r} is not a number; expected {allowed}") from None
    if not math.isfinite(v):
        unit = f" {unit}" if unit else ""
        raise _core.ConfigError(f"{name} = {value!r}{unit} is not allowed: it must be {allowed}")
    return v


def _positive(name, value, unit):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise _core.ConfigError(f"{name} = {value!r} is not a number; expected a finite value > 0 {unit}") from None
    if not math.isfinite(v) or v <= 0:
        raise _core.ConfigError(f"{name} = {value!r} {unit} is not allowed: it must be finite and > 0")
    return v


def _choice(name, value, choices, meaning=""):
    if isinstance(value, str) and value.lower() in choices:
        return value.lower()
    allowed = " or ".join(repr(c) for c in choices)
    raise _core.ConfigError(f"{name} = {value!r} is not allowed: use {allowed}{meaning}")


def _integer(name, value, minimum, meaning):
    try:
        ok = int(value) == value and int(value) >= minimum
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok or isinstance(value, bool):
        raise _core.ConfigError(f"{name} = {value!r} must be an integer >= {minimum} ({meaning})")
    return int(value)


def _vector3(name, value, unit):
    try:
        v = np.asarray(value, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise _core.ConfigError(f"{name} = {value!r} is not allowed: three numbers (x, y, z) in {unit}") from None
    if not np.isfinite(v).all():
        raise _core.ConfigError(f"{name} = {value!r} must be finite ({unit})")
    return v


def _flag(name, value, meaning):
    """A yes/no parameter: True or False (numpy booleans too); anything else is refused (bool()
    would take the string 'False' for True)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise _core.ConfigError(f"{name} = {value!r} is not allowed: True or False ({meaning})")


def nearest(name, valid):
    """' (did you mean X?)' for the valid name nearest to `name`, or ''."""
    close = difflib.get_close_matches(str(name), list(valid), n=1)
    return f" (did you mean {close[0]}?)" if close else ""


def refuse_unknown(what, kw, keywords, others=(), also=""):
    """Raises ConfigError for the first keyword of `kw` that is neither one of `keywords` nor one
    of `others` (accepted but not listed, e.g. YADE's PyRunner attributes, which `also`
    describes), naming it, its value, the nearest accepted name and the keywords."""
    valid = tuple(keywords) + tuple(others)
    unknown = [k for k in kw if k not in valid]
    if unknown:
        k = unknown[0]
        raise _core.ConfigError(
            f"{what}: unknown keyword {k} = {kw[k]!r}{nearest(k, valid)}; the keywords are "
            f"{', '.join(keywords)}" + (f" {also}" if also else ""))


def physical_memory():
    """This machine's physical memory in bytes (None where it cannot be read)."""
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not on Linux
        return None


# The lattice's own limit on its size (lbm/src/config.cpp).
MAX_CELLS = 4e9
# The largest body force per volume, in lattice units, that the lattice accepts.
MAX_BODY_FORCE = 0.1


class EngineSettings:
    __doc__ = "The validated parameters of an LBMEngine and its unit converter.\n\n" + PARAMETERS_DOC

    def __init__(self, box=None, dx=None, nu=1.0e-6, rho=1000.0, dt=None, tau=None,
                 collision="trt", magic=3.0 / 16.0, precision="double", boundary=None,
                 flow_axis=None, pressure_drop=None, hydraulic_gradient=None,
                 gravity=(0.0, 0.0, -9.81), buoyancy=True, ids=None, mask=None,
                 couple_torques=True, substeps=None, verbose=True, weighting="nt",
                 report_at_exit=True, fast_particles="refuse", clamp_speed=0.1, skip_interior=False,
                 drive="pressure", solid_radius="calibrated", overlap_weight_cap=1.0,
                 relax_covered_cells=True, velocity_filter=3.0, fluid_box=None, smagorinsky=0.0,
                 inner_fluid="removed", in_place=False, slabs=None):
        # -- the domain
        if box is None or dx is None:
            raise _core.ConfigError("LBMEngine needs box=((x0, y0, z0), (x1, y1, z1)) in m and dx in m")
        try:
            lo = np.asarray(box[0], dtype=float).reshape(3)
            hi = np.asarray(box[1], dtype=float).reshape(3)
            if len(box) != 2:
                raise ValueError
        except (TypeError, ValueError, IndexError, KeyError):
            raise _core.ConfigError(f"box = {box!r} must be ((x0, y0, z0), (x1, y1, z1)) in m") from None
        if not (np.isfinite(lo).all() and np.isfinite(hi).all() and (hi > lo).all()):
            raise _core.ConfigError(f"box = {box!r}: corners must be finite with x1 > x0, y1 > y0, z1 > z0")
        self.dx = _positive("dx", dx, "m")
        self.nu = _positive("nu", nu, "m^2/s")
        self.rho = _positive("rho", rho, "kg/m^3")

        # -- the time step: the converter of the requested one
        if (dt is None) == (tau is None):
            raise _core.ConfigError("LBMEngine: give exactly one of dt (lattice time step, s) or tau (relaxation time); "
                                    f"given dt = {dt!r}, tau = {tau!r}")
        if dt is not None:
            self._use(_core.UnitConverter.from_dt(self.dx, self.nu, self.rho, _positive("dt", dt, "s")))
        else:
            tau_v = _number("tau", tau, "", "a finite relaxation time > 0.5")
            self._use(_core.UnitConverter.from_tau(self.dx, self.nu, self.rho, tau_v))
        self.dt_request = None if dt is None else float(dt)
        self.tau_request = None if tau is None else float(tau)
        self.requested_dt = self.conv.dt
        self.substeps_request = None if substeps is None else _integer("substeps", substeps, 1,
                                                                        "DEM steps per lattice step")
        self.substeps = None

        # -- the lattice
        # The nearest whole number of cells (a scene that needs the box covered entirely passes a
        # box of whole cells). A cell larger than the box along an axis is refused (rounding would
        # make it one cell that sticks out of the box).
        size = hi - lo
        cells = self.conv.length_to_lattice(size)
        for k in range(3):
            if cells[k] < 1.0 - 1e-9:
                raise _core.ConfigError(
                    f"box {tuple(float(v) for v in size)} m is smaller than one cell along {'xyz'[k]} "
                    f"({float(size[k]):.6g} m < dx = {self.dx} m): dx = {self.dx} m is not allowed for this box; "
                    "the box must hold at least one cell of size dx along each axis")
        rounded = np.rint(cells)
        n_cells = float(np.prod(rounded))
        if n_cells > MAX_CELLS:
            raise _core.ConfigError(
                f"dx = {self.dx} m gives {rounded[0]:.4g} x {rounded[1]:.4g} x {rounded[2]:.4g} = {n_cells:.3g} cells "
                f"for box {tuple(float(v) for v in size)} m; at most {MAX_CELLS:.0e} cells are supported: use a "
                "larger dx")
        shape = rounded.astype(int)
        self.shape = tuple(int(s) for s in shape)
        self.origin = lo
        self.collision = _choice("collision", collision, COLLISIONS)
        self.magic = _positive("magic", magic, "(TRT magic parameter)")
        self.precision = _choice("precision", precision, PRECISIONS)
        # Two copies of the 19 populations per cell, in the chosen precision: a lattice larger than
        # the machine's memory is refused now rather than at the first step (or by the OOM killer).
        need = 2.0 * 19 * (8 if self.precision == "double" else 4) * n_cells
        ram = physical_memory()
        if ram and need > ram:
            raise _core.ConfigError(
                f"dx = {self.dx} m gives {self.shape[0]} x {self.shape[1]} x {self.shape[2]} cells whose "
                f"populations alone need {need / 1e9:.3g} GB in {self.precision} precision, more than this "
                f"machine's {ram / 1e9:.3g} GB of memory: use a larger dx, a smaller box or precision='float'")
        self.weighting = _choice("weighting", weighting, WEIGHTINGS,
                                 " (Noble-Torczynski or linear solid weighting)")
        self.solid_radius = _choice("solid_radius", solid_radius, SOLID_RADII,
                                    " (hydrodynamic radius or the grains' own)")
        cap = _number("overlap_weight_cap", overlap_weight_cap, "", "in (0, 1]")
        if isinstance(overlap_weight_cap, bool) or not 0.0 < cap <= 1.0:
            _bad("overlap_weight_cap", overlap_weight_cap, "the largest solid weight in cells that grains overlap "
                 "in must be in (0, 1] (1: no cap)")
        self.overlap_weight_cap = cap
        self.relax_covered_cells = _flag("relax_covered_cells", relax_covered_cells,
                                         "relax the even non-equilibrium part of covered cells")
        if boundary is None:
            boundary = ("wall", "wall", "wall")
        if isinstance(boundary, str):
            _bad("boundary", boundary, "give one of periodic/wall/pressure per axis, e.g. ('periodic', 'wall', 'wall')")
        try:
            boundary = tuple(boundary)
        except TypeError:
            boundary = None
        if boundary is None or len(boundary) != 3:
            raise _core.ConfigError(f"boundary = {boundary!r}: give one of periodic/wall/pressure per axis")
        faces = [_choice(f"boundary[{k}] ({'xyz'[k]})", b, BOUNDARIES) for k, b in enumerate(boundary)]
        self.skip_interior = _flag("skip_interior", skip_interior, "skip the cells deep inside spheres")
        self.in_place = _flag("in_place", in_place, "one population array streamed in place")
        if slabs is None or slabs is False:
            self.slabs = None
        elif slabs is True or all(hasattr(slabs, a) for a in ("Get_rank", "Get_size", "py2f")):
            self.slabs = slabs
        else:
            raise _core.ConfigError(f"slabs = {slabs!r} is not allowed: None (one lattice), True (the lattice split "
                                    "over MPI.COMM_WORLD) or an mpi4py communicator")

        # -- forces on the fluid and on the grains
        self.gravity = _vector3("gravity", gravity, "m/s^2")
        self.buoyancy = _flag("buoyancy", buoyancy, "apply -rho V g to each coupled sphere")
        if not (isinstance(drive, str) and drive.lower() in DRIVES):
            where = "" if flow_axis is not None else " (with flow_axis)"
            raise _core.ConfigError(f"drive = {drive!r} is not allowed: use 'pressure' (pressure faces) or "
                                    f"'body_force' (periodic fluid driven by dp / h){where}")
        drive = drive.lower()
        if drive != "pressure" and flow_axis is None:
            raise _core.ConfigError(f"drive = {drive!r} needs flow_axis ('x', 'y' or 'z') and pressure_drop or "
                                    "hydraulic_gradient: without them there is nothing to drive")
        self.flow_axis = None
        self.pressure_drop = 0.0
        if flow_axis is not None:
            if not isinstance(flow_axis, (str, numbers.Integral)) or isinstance(flow_axis, bool) \
                    or flow_axis not in AXES:
                raise _core.ConfigError(f"flow_axis = {flow_axis!r}: use 'x', 'y' or 'z'")
            self.flow_axis = AXES[flow_axis if isinstance(flow_axis, str) else int(flow_axis)]
            faces[self.flow_axis] = "pressure" if drive == "pressure" else "periodic"
            if (pressure_drop is None) == (hydraulic_gradient is None):
                raise _core.ConfigError("flow_axis is set: give exactly one of pressure_drop (Pa) or hydraulic_gradient (-); "
                                        f"given pressure_drop = {pressure_drop!r}, hydraulic_gradient = {hydraulic_gradient!r}")
            length = float(hi[self.flow_axis] - lo[self.flow_axis])
            if hydraulic_gradient is not None:
                I = _number("hydraulic_gradient", hydraulic_gradient, "", "finite and >= 0")
                if I < 0:
                    raise _core.ConfigError(f"hydraulic_gradient = {hydraulic_gradient!r} must be finite and >= 0")
                g = float(np.linalg.norm(self.gravity))
                if I != 0.0 and g == 0.0:
                    raise _core.ConfigError(
                        f"hydraulic_gradient = {hydraulic_gradient!r} with gravity = {tuple(self.gravity)}: the pressure "
                        "drop rho g h I needs a non-zero gravity; give gravity or pressure_drop (Pa)")
                self.pressure_drop = self.rho * g * length * I  # dp = rho g h I
            else:
                self.pressure_drop = _number("pressure_drop", pressure_drop, "Pa", "finite")
        else:
            for name, value in (("pressure_drop", pressure_drop), ("hydraulic_gradient", hydraulic_gradient)):
                if value is not None and _number(name, value, "", "finite") != 0.0:
                    raise _core.ConfigError(f"{name} = {value!r} needs flow_axis ('x', 'y' or 'z'), the axis "
                                            "along which it is imposed")
            if "pressure" in faces:
                raise _core.ConfigError("boundary has pressure faces: set flow_axis and pressure_drop or hydraulic_gradient")
        for k, face in enumerate(faces):
            if face == "pressure" and k != self.flow_axis:
                raise _core.ConfigError(
                    f"boundary[{k}] ({'xyz'[k]}) = 'pressure' is not allowed with flow_axis = "
                    f"{'xyz'[self.flow_axis]!r}: only the flow axis carries pressure faces")
        self.boundary = tuple(faces)
        self.drive = drive if self.flow_axis is not None else None

        # -- which bodies, and how they are coupled
        if ids is not None and mask is not None:
            raise _core.ConfigError("give ids or mask, not both")
        if ids is not None:
            try:
                ids = [_integer("ids", i, 0, "body ids") for i in ids]
            except (TypeError, _core.ConfigError):
                raise _core.ConfigError(f"ids = {ids!r} is not allowed: a list of body ids (integers >= 0)") from None
            if not ids:
                raise _core.ConfigError("ids = [] is not allowed: it couples no body; give the ids of the spheres "
                                        "that take part, or leave ids out to couple every sphere")
            seen, repeated = set(), []
            for i in ids:
                if i in seen and i not in repeated:
                    repeated.append(i)
                seen.add(i)
            if repeated:
                raise _core.ConfigError(
                    f"ids: {', '.join(f'body {i}' for i in repeated[:10])} given more than once; each body "
                    "id once (a sphere coupled twice would receive its fluid force twice)")
        self.ids = ids
        self.mask = None if mask is None else _integer("mask", mask, 0, "a bit mask matched against Body.mask")
        if self.mask == 0:
            raise _core.ConfigError("mask = 0 is not allowed: it matches no body (a body takes part when "
                                    "Body.mask & mask != 0); give a non-zero bit mask or leave mask out")
        self.couple_torques = _flag("couple_torques", couple_torques, "apply the hydrodynamic torques")
        self.fast_particles = _choice(
            "fast_particles", fast_particles, FAST_PARTICLES,
            " ('refuse': error when a sphere moves one cell or more per lattice step; 'clamp': the fluid "
            "sees a sphere faster than clamp_speed cells per step at that speed; counted in clamped_particles)")
        self.clamp_speed = _positive("clamp_speed", clamp_speed, "cells per lattice step")
        if self.clamp_speed >= 1.0:
            _bad("clamp_speed", clamp_speed, "a speed in cells per lattice step, > 0 and < 1 (a sphere may "
                 "move less than one cell per step; 0.1 keeps the lattice Mach number low)")
        self.velocity_filter = _number("velocity_filter", velocity_filter, "lattice steps",
                                       "a time constant in lattice steps, >= 0 and at most 1000 (0: no filter)")
        if isinstance(velocity_filter, bool) or not 0.0 <= self.velocity_filter <= 1000.0:
            _bad("velocity_filter", velocity_filter, "a time constant in lattice steps, >= 0 and at most 1000 "
                 "(0: the fluid sees the velocities sampled at the lattice step)")
        self.smagorinsky = _number("smagorinsky", smagorinsky, "", "the Smagorinsky constant, in [0, 0.5] (0: no model)")
        if isinstance(smagorinsky, bool) or not 0.0 <= self.smagorinsky <= 0.5:
            _bad("smagorinsky", smagorinsky, "the Smagorinsky constant must lie in [0, 0.5] (0: no subgrid model; "
                 "0.1-0.2 is usual)")
        self.inner_fluid = _choice(
            "inner_fluid", inner_fluid, INNER_FLUID,
            " ('removed': the grains get back the momentum that the fluid in their cells takes when "
            "they change velocity; 'kept': the fluid force as the lattice gives it)")
        self.fluid_box = None
        if fluid_box is not None:
            try:
                fb = np.asarray(fluid_box, dtype=float)
                if fb.shape != (2, 3) or np.isnan(fb).any() or not (fb[1] > fb[0]).all():
                    raise ValueError
            except (TypeError, ValueError):
                _bad("fluid_box", fluid_box, "((x0, y0, z0), (x1, y1, z1)) in m with x1 > x0, y1 > y0, z1 > z0 "
                     "(+-inf allowed), or None")
            self.fluid_box = fb
        self.verbose = _flag("verbose", verbose, "print set-up, warnings and progress")
        self.report_at_exit = _flag("report_at_exit", report_at_exit, "print the timing report at exit")

        # A bad pressure drop is refused now, with the requested time step (the DEM step may
        # round it at the first run, where it is checked again).
        self._check_pressure_drop(self.conv)
        self._check_body_force(self.conv)
        self.gradient_force = np.zeros(3)
        self.body_force = (0.0, 0.0, 0.0)
        self.density_difference = 0.0

    # ------------------------------------------------------------------ the time step
    def _use(self, conv):
        self.conv = conv
        self._force_scale = conv.force_to_si(1.0)
        self._torque_scale = conv.torque_to_si(1.0)

    def _check_pressure_drop(self, conv):
        if self.drive == "body_force":
            return
        drho = 3.0 * conv.pressure_to_lattice(self.pressure_drop)
        if abs(drho) > MAX_DENSITY_DIFFERENCE:
            dp_max = conv.pressure_to_si(MAX_DENSITY_DIFFERENCE / 3.0)
            raise _core.ConfigError(
                f"pressure_drop = {self.pressure_drop:.6g} Pa is {drho:.3g} in lattice density "
                f"difference with dx = {self.dx} m and dt = {conv.dt:.4g} s; at most "
                f"{MAX_DENSITY_DIFFERENCE} keeps the flow weakly compressible, i.e. |pressure_drop| <= "
                f"{dp_max:.4g} Pa here. Lower the hydraulic gradient, or the lattice time step dt (the "
                "allowed drop grows like 1/dt^2).")

    def _check_body_force(self, conv):
        if self.drive != "body_force":
            return
        n_ax = self.shape[self.flow_axis]
        f_lat = conv.pressure_to_lattice(self.pressure_drop) / n_ax
        if abs(f_lat) > MAX_BODY_FORCE:
            f_max = conv.pressure_to_si(MAX_BODY_FORCE) * n_ax
            raise _core.ConfigError(
                f"pressure_drop = {self.pressure_drop:.6g} Pa over {n_ax} cells is a body force of {f_lat:.3g} "
                f"per cell in lattice units with dx = {self.dx} m and dt = {conv.dt:.4g} s; at most "
                f"{MAX_BODY_FORCE} keeps the flow at low Mach, i.e. |pressure_drop| <= {f_max:.4g} Pa here. "
                "Lower the hydraulic gradient, or the lattice time step dt.")

    def fix_time_step(self, dem_dt):
        """Sets the lattice time step to substeps DEM steps of dem_dt (s): substeps as given, or
        the nearest whole number of DEM steps to the requested time step. Replaces the converter
        with the one of that step, checks the pressure drop with it and derives the forcing.
        Returns the converter's stability warnings (a list of str)."""
        dem_dt = float(dem_dt)
        if not (dem_dt > 0 and math.isfinite(dem_dt)):
            raise _core.ConfigError(f"O.dt = {dem_dt}: set the DEM time step before running the LBMEngine")
        n = self.substeps_request or max(1, int(round(self.requested_dt / dem_dt)))
        conv = _core.UnitConverter.from_dt(self.dx, self.nu, self.rho, n * dem_dt)
        self._check_pressure_drop(conv)
        self._check_body_force(conv)
        self._use(conv)
        self.substeps = n
        dp_lat = conv.pressure_to_lattice(self.pressure_drop)
        drho = 3.0 * dp_lat
        body = [0.0, 0.0, 0.0]
        self.gradient_force = np.zeros(3)  # pressure-gradient force per solid volume, N/m^3
        if self.drive == "body_force":
            n_ax = self.shape[self.flow_axis]
            body[self.flow_axis] = dp_lat / n_ax  # lattice force density dp / h
            self.gradient_force[self.flow_axis] = self.pressure_drop / (n_ax * self.dx)
            drho = 0.0
        self.body_force = tuple(body)
        self.density_difference = drho
        return list(conv.stability_warnings(self.collision))

    def lattice_arguments(self):
        """The keywords of yadelbm.Lattice for these settings (after fix_time_step)."""
        drho = self.density_difference
        return dict(shape=self.shape, tau=self.conv.tau, collision=self.collision, magic=self.magic,
                    precision=self.precision, boundary=self.boundary,
                    rho_low=1.0 + 0.5 * drho, rho_high=1.0 - 0.5 * drho, weighting=self.weighting,
                    solid_radius=self.solid_radius, overlap_weight_cap=self.overlap_weight_cap,
                    relax_covered_cells=self.relax_covered_cells, skip_interior=self.skip_interior, body_force=self.body_force,
                    smagorinsky=self.smagorinsky, in_place=self.in_place)

    # ------------------------------------------------------------------ conversions
    def positions_to_lattice(self, pos):
        """SI positions (m), array (n, 3), to lattice coordinates from the box's low corner."""
        return self.conv.length_to_lattice(pos - self.origin)

    def lengths_to_lattice(self, x):
        return self.conv.length_to_lattice(x)

    def velocities_to_lattice(self, v):
        return self.conv.velocity_to_lattice(v)

    def angular_velocities_to_lattice(self, w):
        """rad/s to rad per lattice step."""
        return w * self.conv.dt

    def forces_to_si(self, f_lat):
        """Lattice forces, array, to N: times the converter's force scale."""
        return f_lat * self._force_scale

    def torques_to_si(self, t_lat):
        """Lattice torques, array, to N m: times the converter's torque scale."""
        return t_lat * self._torque_scale


KEYWORDS = tuple(p for p in inspect.signature(EngineSettings.__init__).parameters if p != "self")
