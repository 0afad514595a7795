"""Table 1's cases, Table 2's parameters and the scales of the suffusion scenes, as data.

Pure Python: imports outside YADE.

    from yadelbm.scenes import cases
    c = cases.case(3)                    # Case(number=3, sigma_v=5e5, stress_ratio=1.1, gradient=1.0, direction='x')
    s = cases.scale("quick")             # Scale(n_coarse=10, d_coarse=0.006, young=5e7, ...)
    c, s = cases.resolve(3, "quick", gradient=2.0, viscosity_factor=0, tau_excess=0, duration=0)

A case or scale that Table 1 or SCALES do not hold, or an override out of range, raises
yadelbm.ConfigError (a ValueError) naming the parameter, its value and what is allowed.
"""
import math
from dataclasses import dataclass, replace

from .. import ConfigError


@dataclass(frozen=True)
class Case:
    """One row of Table 1. sigma_v: vertical stress (Pa); stress_ratio: the paper's eta = q/p after
    preparation (the goal of the default stress path, sample.load_anisotropic; the scene reports the
    eta it measures); gradient: hydraulic gradient I
    (None: no flow); direction: "x" (horizontal) or "z" (vertical, downwards; YADE's y axis), or
    None."""
    number: int
    sigma_v: float
    stress_ratio: float
    gradient: object
    direction: object

    @property
    def flow(self):
        return self.direction is not None


CASES = {
    1: Case(1, 0.1e6, 0.7, 1.0, "x"),
    2: Case(2, 0.5e6, 1.1, 0.1, "x"),
    3: Case(3, 0.5e6, 1.1, 1.0, "x"),
    4: Case(4, 0.5e6, 1.1, 1.0, "z"),
    5: Case(5, 0.1e6, 0.7, None, None),
    6: Case(6, 0.5e6, 1.1, None, None),
}


@dataclass(frozen=True)
class Scale:
    """The size of a scene. n_coarse: coarse grains; d_coarse: coarse diameter (m); young: Young's
    modulus (Pa); cells_per_fine: lattice cells per fine diameter; duration: default seconds of
    suffusion; viscosity_factor: fluid viscosity over water's; tau_excess: tau - 1/2 of the stable
    lattice step (doc/suffusion_stages.md, "Time steps"). The dissipation while the fluid acts is the
    grain contacts' viscous damping of coefficient of restitution `restitution` (normal and
    tangential; the walls' contacts stay elastic) and the fluid's drag; `flow_damping` adds
    Cundall's local damping. The preparation is damped by Cundall's local damping (0.3) and, with
    `prep_restitution`, by the contacts. permeable_from: when the walls normal to the flow become
    permeable to the fines (sample.PERMEABLE_FROM; "reload": after Table 1's loading, which is then
    run again on the coarse grains, doc/design/2026-12-25-reloaded-faces.md)."""
    name: str
    n_coarse: int
    d_coarse: float
    young: float
    cells_per_fine: int
    duration: float
    viscosity_factor: float
    tau_excess: float
    compaction_friction: object = None  # friction during radius expansion and consolidation (None: Table 2's)
    cloud_fraction: float = 0.42        # solid fraction of the box the grains grow in
    cool_growth: bool = False           # grains set at rest after each growth increment
    plateau_window: int = 10            # chunks of 500 DEM steps without a 10% drop: a plateau (sample.Equilibrium)
    prep_restitution: object = None     # grain contacts' coefficient of restitution in the preparation (None: elastic)
    restitution: object = None          # grain contacts' coefficient of restitution in the suffusion stage (None: elastic)
    gravity: bool = True                # gravity and buoyancy (submerged weight in the preparation)
    flow_damping: float = 0.2           # Cundall's local damping while the fluid acts
    prep_young: object = None           # Young's modulus of the growth and consolidation, then stiffened to `young` (None: `young`)
    permeable_from: str = "stage"       # when the walls normal to the flow become permeable (sample.PERMEABLE_FROM)
    smagorinsky: float = 0.0            # the lattice's Smagorinsky constant (0: no subgrid model)


SCALES = {
    # 10 coarse (6 mm) and ~4300 fine (0.6 mm) grains in a 14 mm cube; stiffness 500 x lower so
    # the DEM step is 22 x longer; fines resolved with 3 cells per diameter; 3 x water's viscosity
    # at tau - 1/2 = 0.015 (the lattice step of 10 x at 0.05): its erosion is within the seeds'
    # spread of water's, 10 x water's erodes less than half (doc/suffusion.md, "Which
    # simplifications change the answer"). While the fluid acts, no local damping: the grain
    # contacts' restitution 0.5 and the fluid dissipate; the permeable faces reloaded after
    # Table 1's loading, so that the coarse grains carry the lateral stress there (undamped on
    # elastic contacts, or on the walls made permeable at the stage, the sample heats up:
    # doc/design/2026-12-25-reloaded-faces.md).
    "quick": Scale("quick", n_coarse=10, d_coarse=6e-3, young=5e7, cells_per_fine=3, duration=0.04,
                   viscosity_factor=3.0, tau_excess=0.015, flow_damping=0.0, restitution=0.5,
                   permeable_from="reload"),
    # For the tests: 2 coarse and ~860 fines in a ~9 mm cube, otherwise as "quick" but with 10 x
    # water's viscosity (tau - 1/2 = 0.05), which the tests' figures were set with.
    "tiny": Scale("tiny", n_coarse=2, d_coarse=6e-3, young=5e7, cells_per_fine=3, duration=0.004,
                  viscosity_factor=10.0, tau_excess=0.05),
    # about 62 coarse (26 mm) and 26,700 fine (2.6 mm) grains in a 0.11 m cube (doc/suffusion.md),
    # with the paper's stiffness; fines with 4 cells per diameter (0.65 mm cells, ~4.9 M cells).
    # Grown and consolidated as the quick scale at its 50 MPa, then stiffened to 25 GPa under the
    # 100 kPa consolidation (sample.stiffen) before Table 1's loading: grown at 25 GPa, the stiff
    # grains leave the growth as a granular gas that the servo walls keep hot. While the fluid
    # acts: water's viscosity (tau - 1/2 = 1e-4), no local damping, the contacts' restitution 0.5,
    # and the lattice's Smagorinsky subgrid model (C = 0.17), without which the unresolved shear
    # between the grains stops the lattice within 17-22 ms (doc/paper_scale.md).
    "paper": Scale("paper", n_coarse=62, d_coarse=26e-3, young=25e9, cells_per_fine=4, duration=0.02,
                   viscosity_factor=1.0, tau_excess=1e-4, plateau_window=3, flow_damping=0.0, restitution=0.5,
                   prep_young=5e7, smagorinsky=0.17),
}


@dataclass(frozen=True)
class Material:
    """Table 2 (grains, water) and the binary grading of section 2.2."""
    size_ratio: float = 10.0          # d_coarse / d_fine
    fines_mass: float = 0.30          # fines content by mass
    rho_s: float = 2600.0             # grain density, kg/m^3
    young_paper: float = 25e9         # Pa (the scales set their own)
    poisson: float = 0.3
    friction: float = 0.5             # sliding friction coefficient (friction angle atan 0.5)
    rolling: float = 0.1              # rolling friction (YADE's Mindlin eta)
    rho_f: float = 1000.0             # water, kg/m^3
    nu_f: float = 1.01e-6             # water, m^2/s
    g: float = 9.81                   # m/s^2
    n_total_paper: int = 26788
    dt_dem_paper: float = 4.45e-8     # s
    dt_lbm_paper: float = 4.45e-7     # s


TABLE2 = Material()
TIMESTEPS = ("stable", "paper")


def preparation(s):
    """The keyword arguments of sample.prepare for the scale s (grain counts and sizes, stiffness and
    the preparation's compaction settings)."""
    return {"n_coarse": s.n_coarse, "d_coarse": s.d_coarse, "young": s.young,
            "compaction_friction": s.compaction_friction, "cloud_fraction": s.cloud_fraction,
            "cool_growth": s.cool_growth, "plateau_window": s.plateau_window, "restitution": s.prep_restitution,
            "prep_young": s.prep_young,
            "gravity": submerged_gravity() if s.gravity else 0.0}


def submerged_gravity(t=None):
    """g (1 - rho_f / rho_s) (m/s^2): the preparation's gravity, so that the saturated sample's
    contact forces are those of gravity and buoyancy in water at rest."""
    t = TABLE2 if t is None else t
    return t.g * (1.0 - t.rho_f / t.rho_s)


STRESS_PATHS = ("eta", "rigid")


def simplifications(s, t=None):
    """What the scale s changes from the paper's experiment (Tables 1 and 2), one short text each
    (empty for none): the summary's and the log's account of what a run is not."""
    t = TABLE2 if t is None else t
    out = []
    n_paper = 62
    if s.n_coarse < n_paper:
        out.append(f"{s.n_coarse} coarse grains (paper: ~{n_paper}; a sample of a few coarse diameters)")
    if s.young != t.young_paper:
        out.append(f"Young's modulus {s.young / 1e6:g} MPa (Table 2: {t.young_paper / 1e9:g} GPa, "
                   f"{t.young_paper / s.young:.0f}x softer)")
    if s.viscosity_factor != 1.0:
        out.append(f"viscosity {s.viscosity_factor:g}x water's")
    if s.cells_per_fine < 4:
        out.append(f"{s.cells_per_fine} cells per fine diameter (paper scale: 4)")
    if s.flow_damping > 0:
        out.append(f"Cundall local damping {s.flow_damping:g} while the fluid acts")
    if s.smagorinsky > 0:
        out.append(f"Smagorinsky subgrid model C = {s.smagorinsky:g}: an eddy viscosity where the lattice does not "
                   "resolve the shear between grains (the fluid's own viscosity where it does)")
    if not s.gravity:
        out.append("no gravity or buoyancy")
    if s.permeable_from == "reload":
        out.append("walls normal to the flow made permeable after Table 1's loading, which is run again on the "
                   "coarse grains (paper: permeable from the suffusion stage on)")
    elif s.permeable_from == "loading":
        out.append("walls normal to the flow permeable from Table 1's loading on (paper: from the suffusion stage on)")
    return out


def case(number):
    """Table 1's case `number` (1-6)."""
    c = CASES.get(number) if isinstance(number, int) and not isinstance(number, bool) else None
    if c is None:
        raise ConfigError(f"case = {number!r} is not allowed: Table 1 has cases "
                          f"{min(CASES)}-{max(CASES)}")
    return c


def scale(name):
    """The scale `name` ("quick", "paper" or "tiny")."""
    s = SCALES.get(name) if isinstance(name, str) else None
    if s is None:
        raise ConfigError(f"scale = {name!r} is not allowed: choose one of "
                          + ", ".join(repr(k) for k in SCALES) + " ('tiny' is for the tests)")
    return s


def _number(name, value, lo, hi, what):
    """value when a finite number (not a boolean: True == 1 in Python; not NaN or inf) in [lo, hi]."""
    ok = not isinstance(value, bool) and isinstance(value, (int, float))
    if ok and isinstance(value, float):
        ok = math.isfinite(value)
    if not ok or not lo <= value <= hi:
        raise ConfigError(f"{name} = {value!r} is not allowed: {what} in [{lo:g}, {hi:g}]")
    return value


MAX_DURATION = 10.0  # s of suffusion: 250 times the quick scale's default


def resolve(number, scale_name, gradient=0.0, viscosity_factor=0.0, tau_excess=0.0, duration=0.0):
    """(Case, Scale) of a run, with the overrides applied: gradient (I in [0, 20]; 0 = Table 1's
    value, ignored by the cases without flow), viscosity_factor ([0, 100]), tau_excess ([0, 1])
    and duration (s of suffusion, [0, MAX_DURATION]), 0 = the scale's value. A boolean, NaN or an
    infinite value is refused like one out of range (ConfigError naming it and the range)."""
    c, s = case(number), scale(scale_name)
    _number("gradient", gradient, 0, 20, "hydraulic gradient I (0 = Table 1's value)")
    _number("viscosity_factor", viscosity_factor, 0, 100, "a number (0 = the scale's value)")
    _number("tau_excess", tau_excess, 0, 1, "a number (0 = the scale's value)")
    _number("duration", duration, 0, MAX_DURATION, "seconds of suffusion (0 = the scale's default)")
    if gradient and c.gradient is not None:
        c = replace(c, gradient=float(gradient))
    if viscosity_factor:
        s = replace(s, viscosity_factor=float(viscosity_factor))
    if tau_excess:
        s = replace(s, tau_excess=float(tau_excess))
    if duration:
        s = replace(s, duration=float(duration))
    return c, s
