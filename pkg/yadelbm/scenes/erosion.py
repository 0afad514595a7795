"""The suffusion stage on a prepared sample: permeable walls, the erosion tracker, the release of
the fines pressed against the walls, the seepage flow (LBMEngine), the detachment analyzers and
the run with its eroded-mass history. Runs inside YADE.

    triax, newton = sample.load(file)
    stage = erosion.Stage(triax, newton, direction="x", fine_limit=0.3 * d_coarse)
    stage.release()                          # damped, no fluid: fines pressed on the walls leave
    stage.set_physics(cases.scale("quick"))  # local damping, contacts, gravity; servo at most 1 cm/s
    stage.set_dem_time_step("stiffness")     # from the contacts' stiffness, then fixed
    stage.add_fluid(gradient=1.0, d_fine=d_f, cells_per_fine=3, viscosity=1.01e-5, tau_excess=0.05)
    stage.add_recorder()                     # DetachmentRecorder on the fines of the central cube
    stage.run(0.04, checkpoint="out/x/checkpoints")  # s; stage.rows: (time, eroded fraction, count)
    # a killed run: build the same stage in a new process, then stage.resume("out/x/checkpoints")

Directions are Table 1's: "x" horizontal, "z" vertical, which is YADE's y (the servo axis), with
the flow downwards; None: no flow (the stage then only tracks).
"""
import math
import resource
import time

from . import cases, dem, walls
from .. import ConfigError, _runner
from .cli import log as _log

# Table 1's flow directions -> YADE axis; the vertical flow runs along y, downwards.
FLOW_AXES = {"x": 0, "z": 1}
FLOW_SIGNS = {"x": 1.0, "z": -1.0}
# The speed (cells per lattice step, centre or rim) above which the fluid sees a grain at that
# speed (LBMEngine fast_particles="clamp"): the hard cases of scripts/psc_hard_cases.py hold up
# to it with the default coupling (doc/coupling.md).
CLAMP_SPEED = 0.1
# The DEM time step of the stage: a fraction of a lower bound of the critical step from the
# contacts' stiffness (critical_step), found on the loaded sample and then fixed, or the
# preparation's fixed 0.5 x the P-wave step.
DEM_TIME_STEPS = ("stiffness", "pwave")
STIFFNESS_SAFETY = 0.9
MAX_OVER_PWAVE = 4.0


def _yade():
    return _runner.yade("yadelbm.scenes.erosion")


def _cpu_s():
    """CPU time of this process so far (s): user + system, all its threads."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def flow_axis(direction):
    """YADE axis index of Table 1's direction ("x" -> 0, "z" -> 1), None for None."""
    if direction is None:
        return None
    if direction not in FLOW_AXES:
        raise ConfigError(f"direction = {direction!r} is not allowed: 'x' (horizontal), 'z' (vertical) or None")
    return FLOW_AXES[direction]


def lattice_substeps(timesteps, d_fine, cells_per_fine, viscosity, tau_excess, dt_dem):
    """DEM steps per lattice step: 10 for timesteps="paper" (Table 2's ratio); for "stable", the
    lattice step of tau = 1/2 + tau_excess, dt = tau_excess dx^2 / (3 nu), over dt_dem (s)."""
    if timesteps not in cases.TIMESTEPS:
        raise ConfigError(f"timesteps = {timesteps!r} is not allowed: choose 'stable' or 'paper'")
    if timesteps == "paper":
        return 10
    dx = d_fine / cells_per_fine
    dt_lbm = tau_excess * dx * dx / (3 * viscosity)
    return max(1, int(round(dt_lbm / dt_dem)))


def buffer_cells(cells_per_fine):
    """Cells of clear fluid the seepage lattice adds along the flow axis (seepage_engine): two fine
    diameters and two cells, so that a fine passing the outlet face and one at the inlet face stay
    more than their hydrodynamic diameters apart through the periodic wrap."""
    return 2 * int(cells_per_fine) + 2


def seepage_engine(lo, hi, *, direction, gradient, d_fine, cells_per_fine, viscosity, substeps, dt_dem,
                   solid_radius="calibrated", overlap_weight_cap=1.0, relax_covered_cells=True,
                   velocity_filter=3.0, clamp_speed=CLAMP_SPEED, rho=cases.TABLE2.rho_f, g=cases.TABLE2.g, buoyancy=False, label="lbm",
                   buffer=None, smagorinsky=0.0, inner_fluid="removed", in_place=False):
    """The LBMEngine of the seepage flow over the box [lo, hi] (m): cells of d_fine / cells_per_fine,
    viscosity (m^2/s), the pressure drop dp = rho g h I along Table 1's direction imposed as the
    equivalent body force, no-slip walls elsewhere, TRT in single precision, the lattice step
    substeps * dt_dem, with buoyancy (-rho V g on each coupled grain, g along -y) or not, and the
    Smagorinsky subgrid model of constant smagorinsky (0: none), and the grains' inner fluid
    removed or kept (LBMEngine's inner_fluid), one population array streamed in place or two
    (LBMEngine's in_place). The
    lattice covers the box with whole cells, up to one cell beyond its upper faces, so that no grain
    inside is left out of the fluid, and along the flow axis by buffer_cells more (None:
    buffer_cells(cells_per_fine)), half beyond each permeable face: the fluid is periodic along
    that axis, and without the buffer the grains at the outlet face and those at the inlet face
    would meet through the wrap in the lattice while they are a sample's length apart in the DEM.
    On the other axes the cells whose centres lie beyond the box's walls are solid (LBMEngine's
    fluid_box).
    The body force is the pressure drop over the lattice's length (h plus the buffer): the buffer's
    clear fluid adds the rest of dp as a pressure gradient across the sample (its own resistance
    is small: the seepage_buffer check of tests/yade/test_scenes.py measures it).
    Returns (engine, dp in Pa, h in m)."""
    import numpy as np
    import yadelbm
    axis = flow_axis(direction)
    if axis is None:
        raise ConfigError("direction = None is not allowed for a seepage flow: 'x' or 'z'")
    dx = d_fine / cells_per_fine
    h = float(hi[axis] - lo[axis])
    dp = rho * g * h * gradient  # dp = rho g h I
    n = np.ceil((hi - lo) / dx - 1e-6)
    nb = buffer_cells(cells_per_fine) if buffer is None else int(buffer)
    lo_lattice = np.array(lo, dtype=float)
    lo_lattice[axis] -= (nb // 2) * dx
    n[axis] += nb
    hi_lattice = lo_lattice + n * dx
    # The cells beyond the box's walls (the lattice reaches up to a cell beyond its upper faces)
    # are solid, along the axes other than the flow's: a grain pressed against a wall would leave a
    # film of fluid thinner than a cell there (doc/paper_scale.md).
    fluid_box = np.array([lo, hi], dtype=float)
    fluid_box[:, axis] = (-np.inf, np.inf)
    lbm = yadelbm.LBMEngine(box=(tuple(lo_lattice), tuple(hi_lattice)), dx=dx, nu=viscosity, rho=rho,
                            dt=substeps * dt_dem, substeps=substeps, collision="trt",
                            precision="float", boundary=("wall", "wall", "wall"), flow_axis="xyz"[axis],
                            pressure_drop=FLOW_SIGNS[direction] * dp, drive="body_force", buoyancy=bool(buoyancy),
                            gravity=(0, -g, 0), label=label, report_at_exit=False,
                            fast_particles="clamp", clamp_speed=clamp_speed, solid_radius=solid_radius,
                            overlap_weight_cap=overlap_weight_cap, relax_covered_cells=relax_covered_cells,
                            velocity_filter=velocity_filter, fluid_box=fluid_box, smagorinsky=smagorinsky,
                            inner_fluid=inner_fluid, in_place=in_place)
    return lbm, dp, h


RECORD_REGIONS = ("central", "all")  # the fines the detachment analyzers follow (Stage.add_recorder)


def central(ids, lo, hi, fraction=10.0 / 11.0):
    """The ids whose centre lies in the central box of edge `fraction` times the box [lo, hi]'s
    (the paper analyses the central 0.10 m of its 0.11 m sample)."""
    O = _yade().O
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * fraction
    return [i for i in ids if all(abs(O.bodies[i].state.pos[k] - centre[k]) <= half[k] for k in range(3))]


def damped_step_factor(beta):
    """The leapfrog's critical step of an oscillator of damping ratio beta over the undamped one,
    sqrt(1 + beta^2) - beta (the dashpot's velocity lags half a step: a viscously damped contact
    is unstable at a step the undamped one takes, e.g. 0.65 times it for beta = 0.45, the damping
    ratio of a restitution of 0.3)."""
    return math.sqrt(1.0 + beta * beta) - beta


def critical_step():
    """A lower bound of the critical time step of the scene's contacts (s) and the body that sets
    it. A real contact couples the translations and rotations of its two bodies a, b through its
    normal and tangential stiffness kn, ks (the tangential one at the levers r_a, r_b, the bodies'
    contact radii: a sphere's tangential mode moves and turns it together) and the rolling and
    twisting stiffness of YADE's Mindlin moment law (kr below: the larger of kr and ktw). By the block Gershgorin bound on M^-1/2 K M^-1/2
    (3 x 3 blocks, their spectral norms), the largest squared angular frequency of the linearised
    system is at most the largest, over the free bodies, of the row sums
      translation: sum over contacts of max(kn, ks) (1/m_a + 1/sqrt(m_a m_b))
                   + ks (r_a / sqrt(m_a I_a) + r_b / sqrt(m_a I_b)),
      rotation:    sum over contacts of (ks r_a^2 + kr) / I_a + (ks r_a r_b + kr) / sqrt(I_a I_b)
                   + ks r_a (1 / sqrt(I_a m_a) + 1 / sqrt(I_a m_b)),
    a fixed body's terms (walls) left out; the leapfrog's step 2 / omega_max, for each body from its
    own rows, times damped_step_factor of the largest damping ratio of its contacts (MindlinPhys
    betan, betas). Two equal spheres in one contact: rotation row 8.2 ks/m, above the exact 7 ks/m
    of their tangential mode. (None, None) when no free body has a contact."""
    import numpy as np
    O = _yade().O
    n = len(O.bodies)
    m, inertia, free = np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool)
    for b in O.bodies:
        if b is None:
            continue
        m[b.id], inertia[b.id] = b.state.mass, min(b.state.inertia)
        free[b.id] = b.state.blockedDOFs != "xyzXYZ" and b.state.mass > 0 and min(b.state.inertia) > 0
    rows_t, rows_r, beta = np.zeros(n), np.zeros(n), np.zeros(n)
    for i in O.interactions:
        if not i.isReal:
            continue
        p, g = i.phys, i.geom
        k_n, k_s = float(p.kn), float(p.ks)
        k_r = max(float(getattr(p, "kr", 0.0)), float(getattr(p, "ktw", 0.0)))
        bt = max(float(getattr(p, "betan", 0.0)), float(getattr(p, "betas", 0.0)))
        ends = ((i.id1, getattr(g, "refR1", 0.0), i.id2, getattr(g, "refR2", 0.0)),
                (i.id2, getattr(g, "refR2", 0.0), i.id1, getattr(g, "refR1", 0.0)))
        for a, ra, b, rb in ends:
            if not free[a]:
                continue
            ma, ia = m[a], inertia[a]
            t = max(k_n, k_s) / ma + k_s * ra / math.sqrt(ma * ia)
            r = (k_s * ra * ra + k_r) / ia + k_s * ra / math.sqrt(ia * ma)
            if free[b]:
                mb, ib = m[b], inertia[b]
                t += max(k_n, k_s) / math.sqrt(ma * mb) + k_s * rb / math.sqrt(ma * ib)
                r += (k_s * ra * rb + k_r) / math.sqrt(ia * ib) + k_s * ra / math.sqrt(ia * mb)
            rows_t[a] += t
            rows_r[a] += r
            beta[a] = max(beta[a], bt)
    w2 = np.maximum(rows_t, rows_r)
    ok = free & (w2 > 0)
    if not ok.any():
        return None, None
    step = np.full(n, np.inf)
    factors = np.sqrt(1.0 + beta[ok] ** 2) - beta[ok]  # damped_step_factor, per body
    step[ok] = 2.0 / np.sqrt(w2[ok]) * factors
    body = int(np.argmin(step))
    return float(step[body]), body


def saved_stage(checkpoint):
    """(checkpoint path, the stage's saved state) of the newest checkpoint that verifies in the
    folder `checkpoint` (Stage.run(checkpoint=...)); ConfigError when there is none."""
    import json
    import os
    from .. import checkpoint as ck
    path = ck.latest(checkpoint) if os.path.isdir(checkpoint) else None
    if path is None:
        raise ConfigError(f"resume: no checkpoint in {checkpoint}; run without resume=1 first")
    state_file = os.path.join(checkpoint, f"stage-{os.path.basename(path)}.json")
    if not os.path.exists(state_file):
        raise ConfigError(f"resume: checkpoint {path} has no stage state {state_file}; nothing restored")
    with open(state_file) as f:
        return path, json.load(f)


class Stage:
    """The suffusion stage on the loaded sample (triax, newton: its TriaxialStressController and
    NewtonIntegrator). The constructor classifies the grains (fines: radius < fine_limit, m), gives
    them their masks, makes the two walls normal to the flow permeable (walls.make_permeable), and
    appends an ErosionTracker (every tracker_period DEM steps) to O.engines.

    Attributes: triax, newton, tracker, direction, axis, lo, hi (the walls' inner faces), fines and
    coarse (ids at the start), n_fines0, m_fines (kg), permeable (wall ids), released (the
    tracker's records of the release), lbm, recorder, substeps, dp, h, dt_dem, rows, time0, wall_s."""

    def __init__(self, triax, newton, *, direction, fine_limit, tracker_period=200, label="tracker"):
        import yadelbm.scenes as scenes
        O = _yade().O
        self.triax, self.newton, self.direction = triax, newton, direction
        self.axis = flow_axis(direction)
        self.fines, self.coarse = walls.split(fine_limit)
        walls.set_masks(self.fines, self.coarse)
        self.lo, self.hi = dem.box_bounds()
        self.permeable = []
        if self.axis is not None:
            self.permeable = walls.make_permeable(dem.wall_ids(triax), self.axis, self.fines)
        self.m_fines = sum(O.bodies[i].state.mass for i in self.fines)
        self.n_fines0 = len(self.fines)
        # A fine has left the sample when its centre crosses a face (the fluid no longer acts on it).
        self.tracker = scenes.ErosionTracker(fines=self.fines, coarse=self.coarse, lo=self.lo.copy(),
                                             hi=self.hi.copy(), iterPeriod=tracker_period, label=label)
        O.engines = O.engines + [self.tracker]
        self.released, self.lbm, self.recorder, self.central_ids = [], None, None, None
        self.substeps, self.dp, self.h, self.dt_dem = 1, 0.0, 0.0, O.dt
        self.dem_dt_mode = "pwave"  # the preparation's step until set_dem_time_step
        self.gravity = any(float(x) != 0.0 for x in newton.gravity)
        self.restitution = None  # as prepared, until set_physics
        self.dt_info = None
        self.rows, self.time0, self.wall_s, self.cpu_s = [], O.time, 0.0, 0.0

    def release(self, steps=3000, damping=0.3, log=_log):
        """Making the walls permeable releases the fines pressed against them: runs `steps` damped
        DEM steps without fluid, takes the tracker's records so far as `released` (counted apart
        from the fines eroded by the flow) and sets the remaining fines at rest."""
        O = _yade().O
        self.newton.damping = damping
        O.run(steps, True)
        self.released = self.tracker.take()
        dem.at_rest(self.tracker.fines)
        log(f"permeable walls: {len(self.released)} fines released by the walls and removed before the flow")
        return self.released

    def calm(self, damping=0.0, servo_speed=0.01):
        """Cundall's local damping for the run (0: none, the dissipation is then the contacts'
        viscous damping, from their coefficient of restitution, and the fluid's drag) and the servo
        wall's largest speed (m/s), so that it cannot pump energy into the sample."""
        if isinstance(damping, bool) or not isinstance(damping, (int, float)) or not 0 <= damping < 1:
            raise ConfigError(f"damping = {damping!r} is not allowed: Cundall's local damping, in [0, 1)")
        self.newton.damping = float(damping)
        self.triax.max_vel = servo_speed

    def set_physics(self, scale, flow=True, log=_log):
        """The scale's physics of the run (cases.Scale): Cundall's local damping
        scale.flow_damping (calm), the twisting stiffness of the contacts
        (dem.set_twist_stiffness), the grain contacts' coefficient of restitution
        scale.restitution (dem.set_restitution; None: as prepared) and, where scale.gravity,
        gravity: g with the fluid (which adds the buoyancy), the submerged weight without it (flow
        False: the sample saturated, the water at rest). Call it before set_dem_time_step: the
        contacts' damping shortens the critical step."""
        self.calm(scale.flow_damping)
        self.twisted_contacts = dem.set_twist_stiffness()  # also on samples saved without it
        self.restitution = scale.restitution
        if scale.restitution is not None:
            n = dem.set_restitution(scale.restitution)
            log(f"suffusion stage: local damping {scale.flow_damping:g}, grain contacts' restitution "
                f"{scale.restitution:g} ({n} contacts), gravity {'on' if scale.gravity else 'off'}")
        return self.set_gravity(scale.gravity, cases.TABLE2.g if flow else cases.submerged_gravity())

    def set_gravity(self, on, g=cases.TABLE2.g):
        """Gravity on the grains during the run: g along -y (the fluid engine adds the buoyancy,
        add_fluid) or none. Returns the gravity vector (m/s^2)."""
        self.gravity = bool(on)
        self.newton.gravity = (0.0, -float(g) if on else 0.0, 0.0)
        return tuple(self.newton.gravity)

    def set_dem_time_step(self, mode="stiffness", safety=STIFFNESS_SAFETY):
        """The DEM time step of the run, fixed. "stiffness": `safety` times the lower bound of the
        critical step of the loaded sample's contacts (critical_step); "pwave": 0.5 x
        utils.PWaveTimeStep(). Returns a dict of the mode, the step before and after (s), its
        ratio to 0.5 x the P-wave step and, for "stiffness", the bound and the body that sets it."""
        y = _yade()
        from yade import utils
        O = y.O
        if mode not in DEM_TIME_STEPS:
            raise ConfigError(f"dem_dt = {mode!r} is not allowed: choose " + " or ".join(repr(k) for k in DEM_TIME_STEPS))
        if not (isinstance(safety, (int, float)) and not isinstance(safety, bool) and 0 < safety <= 1):
            raise ConfigError(f"safety = {safety!r} is not allowed: a factor on the critical step in (0, 1]")
        before = float(O.dt)
        pwave = 0.5 * utils.PWaveTimeStep()
        out = {"mode": mode, "dt_before_s": before, "pwave_half_s": pwave}
        if mode == "stiffness":
            bound, body = critical_step()
            if bound is None:
                raise ConfigError("dem_dt = 'stiffness' is not allowed here: no body has a contact to take a "
                                  "stiffness from; use dem_dt = 'pwave'")
            # at most MAX_OVER_PWAVE P-wave steps: a sample with few contacts says little of the
            # contacts grains flying free will make
            O.dt = min(safety * bound, MAX_OVER_PWAVE * utils.PWaveTimeStep())
            out.update({"safety": safety, "critical_bound_s": bound, "limiting_body": body})
        else:
            O.dt = pwave
        self.dt_dem = float(O.dt)
        self.dem_dt_mode = mode
        out.update({"dt_s": self.dt_dem, "over_pwave_half": self.dt_dem / pwave})
        self.dt_info = out
        return out

    def add_fluid(self, *, gradient, d_fine, cells_per_fine, viscosity, tau_excess, timesteps="stable",
                  rho=cases.TABLE2.rho_f, g=cases.TABLE2.g, label="lbm", solid_radius="calibrated",
                  overlap_weight_cap=1.0, relax_covered_cells=True, velocity_filter=3.0, clamp_speed=None,
                  smagorinsky=0.0, inner_fluid="removed", in_place=False, log=_log):
        """Adds the seepage flow (seepage_engine) before the integrator, with buoyancy where the
        stage has gravity (set_gravity); returns the LBMEngine."""
        O = _yade().O
        self.dt_dem = O.dt
        self.substeps = lattice_substeps(timesteps, d_fine, cells_per_fine, viscosity, tau_excess, self.dt_dem)
        self.lbm, self.dp, self.h = seepage_engine(
            self.lo, self.hi, direction=self.direction, gradient=gradient, d_fine=d_fine,
            cells_per_fine=cells_per_fine, viscosity=viscosity, substeps=self.substeps, dt_dem=self.dt_dem,
            rho=rho, g=g, buoyancy=self.gravity, label=label, solid_radius=solid_radius,
            overlap_weight_cap=overlap_weight_cap, relax_covered_cells=relax_covered_cells,
            velocity_filter=velocity_filter, clamp_speed=CLAMP_SPEED if clamp_speed is None else clamp_speed,
            smagorinsky=smagorinsky, inner_fluid=inner_fluid, in_place=in_place)
        self.solid_radius = solid_radius
        dem.insert_before(self.lbm, "NewtonIntegrator")
        self.gradient = gradient
        self.timesteps = timesteps
        return self.lbm

    def add_recorder(self, fraction=10.0 / 11.0, lattice_steps=5, label="detach", ids=None, region="central",
                     central_ids=None, log=_log):
        """Adds a DetachmentRecorder (doc/detachment.md), every lattice_steps lattice steps, on the
        fines that start in the central box (central(); region="central", the paper's analysed
        volume) or on all fines (region="all"), or on `ids` (a resumed run's), and tells the tracker
        to report eroded fines to it. self.central_ids keeps the central box's fines (`central_ids`
        on resume), whose findings the report gives apart. Returns the recorder."""
        import yadelbm
        O = _yade().O
        if region not in RECORD_REGIONS:
            raise ValueError(f"region = {region!r} is not allowed: one of {', '.join(RECORD_REGIONS)}")
        fines = self.tracker.fines
        self.central_ids = (central(fines, self.lo, self.hi, fraction) if central_ids is None
                            else [int(i) for i in central_ids])
        if ids is not None:
            candidates = list(ids)
        else:
            candidates = self.central_ids if region == "central" else list(fines)
        self.recorder = yadelbm.DetachmentRecorder(ids=candidates, lbm=self.lbm,
                                                   iterPeriod=lattice_steps * self.substeps, label=label)
        where = ("start in the central cube (edge 10/11 of the sample's)" if len(candidates) == len(self.central_ids)
                 else f"are recorded (all fines; {len(self.central_ids)} start in the central cube)")
        log(f"detachment analyzers: {len(candidates)} of {len(fines)} fines {where}, recorded every "
            f"{lattice_steps * self.substeps} DEM steps")
        O.engines = O.engines + [self.recorder]
        self.tracker.recorder = self.recorder
        return self.recorder

    def describe_flow(self):
        """One line: gradient, pressure drop, length and direction, sub-cycling."""
        if self.lbm is None:
            return "no flow"
        return (f"I = {self.gradient}, dp = {self.dp:.4g} Pa over {self.h * 1e3:.2f} mm along "
                f"{self.direction}{' downwards' if self.direction == 'z' else ''}, {self.substeps} DEM steps per "
                f"lattice step ({self.timesteps} time steps)")

    def eroded_fraction(self):
        """Eroded fines mass over the initial fines mass."""
        return self.tracker.eroded_mass() / self.m_fines

    def run(self, duration, chunks=40, checkpoint=None, checkpoint_s=300.0, stop_at=None, log=_log):
        """Runs until `duration` s of suffusion in about `chunks` chunks (whole lattice steps, >= 200
        DEM steps), appending (time, eroded mass fraction, eroded count) to rows after each and
        logging progress with the time left. checkpoint: a folder; every `checkpoint_s` s of wall
        time (and at the end) the scene, the stage's engines (fluid, recorder, tracker) and the
        stage's own state (rows, start time, wall and CPU time so far) are saved there
        (yadelbm.checkpoint.save; resume() continues from it). stop_at: stop after that many s of
        suffusion (as a killed run would, for the tests); returns the rows."""
        import json
        import os
        from .. import checkpoint as ck
        O = _yade().O
        t0, c0 = time.time() - self.wall_s, _cpu_s() - self.cpu_s
        if not self.rows:
            self.time0 = O.time
        time0 = self.time0
        tr = self.tracker
        engines = [e for e in (self.lbm, self.recorder, tr) if e is not None]
        last_save = time.time()

        def save():
            self.wall_s, self.cpu_s = time.time() - t0, _cpu_s() - c0
            state = {"time0": self.time0, "rows": self.rows, "wall_s": self.wall_s, "cpu_s": self.cpu_s,
                     "released": self.released, "duration": duration, "dem_dt": self.dt_dem,
                     "dt_info": self.dt_info, "substeps": self.substeps,
                     "recorder_ids": None if self.recorder is None else [int(i) for i in self.recorder.ids],
                     "central_ids": self.central_ids}
            # written before the checkpoint it belongs to (ckpt-<iteration>), so that LATEST never
            # names a checkpoint without its stage state
            os.makedirs(checkpoint, exist_ok=True)
            final = os.path.join(checkpoint, f"stage-ckpt-{O.iter:012d}.json")
            with open(final + ".tmp", "w") as f:
                json.dump(state, f)
            os.replace(final + ".tmp", final)
            path = ck.save(checkpoint, engines, overwrite=True)
            if os.path.basename(path) != os.path.basename(final)[len("stage-"):-len(".json")]:
                raise ConfigError(f"checkpoint {path}: its stage state was written as {final}")
            for name in os.listdir(checkpoint):  # the states of checkpoints rotated out
                if name.startswith("stage-") and name.endswith(".json") and \
                        not os.path.isdir(os.path.join(checkpoint, name[len("stage-"):-len(".json")])):
                    os.remove(os.path.join(checkpoint, name))
            log(f"  checkpoint {path} ({len(self.rows)} rows)")

        # chunks of whole lattice steps at the current O.dt; the run ends at the first chunk's end
        # past `duration` of O.time
        chunk = max(200, int(round(duration / O.dt)) // chunks)
        if self.lbm is not None:
            chunk = max(self.substeps, chunk // self.substeps * self.substeps)
        while O.time - time0 < duration - 0.5 * O.dt:
            if stop_at is not None and O.time - time0 >= stop_at:
                log(f"  stopped at {(O.time - time0) * 1e3:.2f} ms (stop_at), as a killed run")
                return self.rows
            O.run(chunk, True)
            frac = self.eroded_fraction()
            sz = dem.stresses(self.triax)[1]
            done = O.time - time0
            self.rows.append((done, frac, len(tr.records)))
            mach = self.lbm.lattice.diagnostics()["max_mach"] if self.lbm is not None else 0.0
            vmax = max((O.bodies[i].state.vel.norm() for i in tr.fines), default=0.0)
            el = time.time() - t0
            left = el * max(0.0, duration - done) / done if done > 0 else 0.0
            log(f"  t = {done * 1e3:7.2f} ms of {duration * 1e3:.1f}: eroded {frac:.4%} of fines "
                f"({len(tr.records)} grains), sigma_v {sz / 1e3:.1f} kPa, Mach {mach:.3g}, fastest fine {vmax:.3g} m/s, "
                f"{el:.0f} s (about {left:.0f} s left)")
            if checkpoint is not None and time.time() - last_save >= checkpoint_s:
                save()
                last_save = time.time()
        self.wall_s = time.time() - t0
        self.cpu_s = _cpu_s() - c0
        if checkpoint is not None:
            save()
        return self.rows

    def resume(self, checkpoint, log=_log):
        """Continues a run saved by run(checkpoint=...): the newest checkpoint that verifies in the
        folder (yadelbm.checkpoint.latest) is loaded into this stage, built as the saved run built
        its own (same sample, same engines and parameters), and the stage's rows, start time and
        times so far come back. Returns the checkpoint's meta; ConfigError when the folder holds
        no checkpoint."""
        import json
        import os
        from .. import checkpoint as ck
        path, state = saved_stage(checkpoint)
        engines = [e for e in (self.lbm, self.recorder, self.tracker) if e is not None]
        meta = ck.restore(path, engines=engines)
        # O.load made new controller and integrator objects
        self.triax, self.newton = dem.find("TriaxialStressController"), dem.find("NewtonIntegrator")
        self.time0, self.wall_s, self.cpu_s = state["time0"], state["wall_s"], state["cpu_s"]
        self.rows = [tuple(r) for r in state["rows"]]
        self.released = state.get("released", self.released)
        O = _yade().O
        log(f"resumed from {path}: t = {(O.time - self.time0) * 1e3:.2f} ms of suffusion, {len(self.rows)} rows, "
            f"{len(self.tracker.records)} fines eroded so far")
        return meta

    def summary(self):
        """The run's entries of summary.json (duration_s ... lbm)."""
        O = _yade().O
        tr, lbm = self.tracker, self.lbm
        end = dem.stress_state(self.triax)
        return {"duration_s": O.time - self.time0,
                "stresses_pa_x_vertical_z_at_end": [end["sx"], end["sv"], end["sz"]],
                "stress_ratio_eta_at_end": end["eta"], "eroded_mass_fraction": self.rows[-1][1] if self.rows else 0.0,
                "eroded_grains": len(tr.records), "fines_initial": self.n_fines0,
                "fines_released_by_permeable_walls_before_flow": len(self.released),
                "coarse_grains_outside_sample": tr.coarse_outside,
                "eroded_faces": tr.faces(), "wall_s": self.wall_s, "cpu_s": self.cpu_s, "dem_dt_s": self.dt_dem,
                "dem_dt_mode": self.dem_dt_mode, "local_damping_during_flow": float(self.newton.damping),
                "restitution": self.restitution,
                "gravity": self.gravity, "gravity_m_s2": [float(x) for x in self.newton.gravity],
                "buoyancy": bool(lbm is not None and self.gravity),
                "lbm": None if lbm is None else {"shape": lbm.shape, "dx_m": lbm.dx, "dt_s": lbm.conv.dt,
                                                 "tau": lbm.conv.tau, "substeps": lbm.substeps,
                                                 "timing": lbm.timing()}}
