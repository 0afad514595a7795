"""Suffusion of a binary sample (paper section 2.2, Tables 1 and 2), headless in YADE.

Run one case:   yade -n -x scripts/suffusion.py                (case 1, quick scale)
                yade -n -x scripts/suffusion.py --help
Batch (Table 1): yade-batch scripts/suffusion_cases.table scripts/suffusion.py
Parameters come from readParamsFromTable (or key=value arguments): case (1-6), scale ("quick",
"paper" or "tiny"), timesteps ("stable" or "paper"), duration (s of suffusion, 0 = the scale's
default), seed, out, gradient (hydraulic gradient I; 0 = Table 1's value for the case),
viscosity_factor (fluid viscosity / water's) and tau_excess (tau - 1/2 of the stable lattice
step), both 0 = the scale's value, dem_dt ("stiffness": 0.9 x a lower bound of the critical
step of the loaded sample's contacts, then fixed; "pwave": 0.5 x the P-wave step) and
overwrite (0 or 1). Every parameter is checked before anything runs: a boolean, NaN or an
infinite value where a number is expected, or one out of its range, stops the script with
"suffusion: NAME = VALUE is not allowed: ..." (exit status 2).
Results are never replaced without a word: a run folder out/case<N>_<scale> that already holds
files (an earlier run's) is refused, naming it and what it holds; give another out, or
overwrite=1 to remove its contents first. Under yade-batch each line of the table writes its own
run folder (case<N>_<scale>), and the prepared samples (out/samples) are shared and reused.

Stages (built from yadelbm.scenes, doc/suffusion.md):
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
import os

from yadelbm.scenes import cases, cli

PROG = "suffusion"
P = cli.params(dict(case=1, scale="quick", timesteps="stable", duration=0.0, seed=1, out="out/suffusion",
                    gradient=0.0, viscosity_factor=0.0, tau_excess=0.0, dem_dt="stiffness", overwrite=0),
              doc=__doc__, prog=PROG)

from yadelbm.scenes import erosion, outputs, sample  # noqa: E402

# Every parameter is checked here, before anything is prepared or written.
try:
    case, S = cases.resolve(P.case, P.scale, P.gradient, P.viscosity_factor, P.tau_excess, P.duration)
except ValueError as e:
    cli.fail(PROG, str(e))
cli.check(PROG, "timesteps", P.timesteps, lambda v: v in cases.TIMESTEPS,
          "choose 'stable' (tau = 0.51, more DEM steps per lattice step) or 'paper' (10)")
cli.check(PROG, "dem_dt", P.dem_dt, lambda v: v in erosion.DEM_TIME_STEPS,
          "choose 'stiffness' (0.9 x a lower bound of the critical step of the contacts) or "
          "'pwave' (0.5 x the P-wave step of the preparation)")
cli.number(PROG, "seed", P.seed, 0, 2 ** 31 - 2, "the random insertion of the grains", integer=True)
cli.check(PROG, "out", P.out, lambda v: isinstance(v, str) and v,
          "a folder name (quote it in a batch table: 'out/suffusion')")
cli.check(PROG, "overwrite", P.overwrite, lambda v: v in (0, 1),
          "0 (refuse an output folder that holds an earlier run's results) or 1 (replace them)", allow_bool=True)
T2, log = cases.TABLE2, cli.log
d_c = S.d_coarse
d_f = d_c / T2.size_ratio
try:
    run_dir, removed = outputs.results_folder(P.out, f"case{P.case}_{P.scale}", overwrite=bool(P.overwrite))
    samples_dir = outputs.run_folder(P.out, "samples")
except ValueError as e:
    cli.fail(PROG, str(e))
if removed:
    log(f"overwrite=1: removed the earlier results in {run_dir} ({len(removed)} entries)")
sample_file = sample.path(samples_dir, P.scale, case.sigma_v, P.seed)

# 1. Preparation (or the saved sample).
info = sample.prepare(sample_file, **cases.preparation(S), sigma_v=case.sigma_v,
                      seed=P.seed, size_ratio=T2.size_ratio, fines_mass=T2.fines_mass, info={"scale": P.scale})

# 2. Suffusion on the loaded sample.
triax, newton = sample.load(sample_file)
stage = erosion.Stage(triax, newton, direction=case.direction, fine_limit=0.3 * d_c)
outputs.export_particles(os.path.join(run_dir, "particles_before"))
if case.flow:
    stage.release()
stage.calm()
dt_info = stage.set_dem_time_step(P.dem_dt)
log(f"DEM step {dt_info['dt_s']:.4g} s ({P.dem_dt}: {dt_info['over_pwave_half']:.2f} x half the P-wave step)")
if case.flow:
    lbm = stage.add_fluid(gradient=case.gradient, d_fine=d_f, cells_per_fine=S.cells_per_fine,
                          viscosity=T2.nu_f * S.viscosity_factor, tau_excess=S.tau_excess, timesteps=P.timesteps)
    stage.add_recorder()
    log(f"suffusion case {P.case}: {stage.describe_flow()}")
else:
    lbm = None
    log(f"case {P.case}: no flow (reference case), servo at {case.sigma_v / 1e3:.0f} kPa")
stage.run(S.duration)

# Outputs.
tracker = stage.tracker
outputs.write_history(os.path.join(run_dir, "eroded.csv"), stage.rows)
outputs.write_eroded_grains(os.path.join(run_dir, "eroded_grains.csv"), tracker.records, stage.time0)
outputs.export_particles(os.path.join(run_dir, "particles_after"))
detachment = None
if lbm is not None:
    lbm.write_vti(os.path.join(run_dir, "fluid.vti"))
    detachment = stage.recorder.save(run_dir, t0=stage.time0, title=f"(case {P.case}, {P.scale} scale)",
                                     flow_direction=case.direction)
outputs.plot_history(os.path.join(run_dir, "eroded.png"), stage.rows,
                     f"case {P.case} ({P.scale} scale): sigma_v = {case.sigma_v / 1e6:.1f} MPa, I = {case.gradient}, "
                     f"flow {case.direction or 'none'}")
summary = {"case": P.case, "scale": P.scale, "timesteps": P.timesteps, "sigma_v_pa": case.sigma_v,
           "hydraulic_gradient": case.gradient, "flow_direction": case.direction, "sample": info,
           "dem_time_step": dt_info}
summary.update(stage.summary())
summary["detachment"] = detachment
summary["files"] = (["eroded.csv", "eroded.png", "eroded_grains.csv", "particles_before", "particles_after",
                     "fluid.vti", "summary.json"] + (detachment["files"] if detachment else []))
outputs.write_json(os.path.join(run_dir, "summary.json"), summary)
log(f"case {P.case}: eroded {summary['eroded_mass_fraction']:.4%} of the fines ({len(tracker.records)} grains) "
    f"in {summary['duration_s'] * 1e3:.1f} ms; outputs in {run_dir}")
if lbm is not None:
    log(lbm.report())
    with open(os.path.join(run_dir, "detachment_report.txt")) as f:
        log(f.read().rstrip())
