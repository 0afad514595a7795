"""Suffusion of a binary sample (paper section 2.2, Tables 1 and 2), headless in YADE.

Run one case:   yade -n -x scripts/suffusion.py                (case 1, quick scale)
                yade -n -x scripts/suffusion.py --help
Batch (Table 1): yade-batch scripts/suffusion_cases.table scripts/suffusion.py
Parameters come from readParamsFromTable (or key=value arguments): case (1-6), scale ("quick",
"paper" or "tiny"), timesteps ("stable" or "paper"), duration (s of suffusion, 0 = the scale's
default), seed, out, gradient (hydraulic gradient I; 0 = Table 1's value for the case),
permeable_from (when the walls normal to the flow become permeable to the fines; "stage": when
the suffusion stage starts, the paper's text, the paper scale's default; "reload": after Table 1's
loading, the fines they held let go and the loading run again, so that the coarse grains carry
the lateral stress at those faces, the quick scale's default; "loading": from Table 1's loading
on; "" = the scale's; each has its own sample file),
seepage (1: the pressure drop of the gradient, the default; 0: the fluid at rest, I = 0, with
the same permeable walls, gravity and buoyancy: the control run that measures the fines lost
without seepage, doc/suffusion.md, "Fines lost without seepage"),
viscosity_factor (fluid viscosity / water's) and tau_excess (tau - 1/2 of the stable lattice
step), both 0 = the scale's value, dem_dt ("stiffness": 0.9 x a lower bound of the critical
step of the loaded sample's contacts, then fixed; "pwave": 0.5 x the P-wave step),
stress_path ("eta": Table 1's eta = q/p by servo-controlled lateral walls, then held rigid;
"rigid": the top wall alone with rigid lateral walls, the paper's text), gravity (1: gravity and
buoyancy, the submerged weight in the preparation; 0: none), local_damping (Cundall's local
damping while the fluid acts; -1 = the scale's), restitution (the grain contacts' coefficient
of restitution during the suffusion stage; -1 = the scale's), young (the grains' Young's modulus,
Pa; 0 = the scale's; above it the sample is grown and consolidated at the scale's and stiffened
to it, sample.stiffen, in sample files of its own, <scale>-E<MPa>MPa), cells_per_fine (lattice cells per
fine diameter, 2-8; 0 = the scale's), solid_radius ("calibrated": the grains enter the lattice at
their hydrodynamic radius, the default; "geometric": at their own), overlap_weight_cap (the
largest solid weight in lattice cells that grains overlap in, in (0, 1]; 1 = no cap, the
default; experimental), relax_covered_cells (1: the solid term relaxes the even non-equilibrium
part of the fluid in covered cells, the default; 0: not), velocity_filter (the time constant, in
lattice steps, of the exponential filter through which the fluid sees the grains' velocities,
LBMEngine's velocity_filter; default 3; 0: none), smagorinsky (the constant of the lattice's
Smagorinsky subgrid model, in [0, 0.5], 0: none; -1, the default: the scale's, 0.17 at the paper
scale, where it keeps water's viscosity stable, none at the others; doc/paper_scale.md), inner_fluid
("removed", the default: the grains get back the momentum the fluid in their cells takes when they
change velocity; "kept": not; LBMEngine's inner_fluid), in_place (1: one population array
streamed in place, half the lattice's population memory; 0, the default: two; LBMEngine's
in_place), clamp_speed (the speed, cells per
lattice step, above which the fluid sees a grain at that speed; 0 = the scenes' default,
yadelbm.scenes.erosion.CLAMP_SPEED), record (the fines the detachment analyzers follow: "central",
the ones that start in the paper's central volume, the default; "all": every fine, with the
findings of the central volume's also given apart), checkpoint_minutes (wall-clock minutes between checkpoints
of the suffusion stage in <run folder>/checkpoints; 0: none), resume (1: continue the run whose
checkpoints the run folder holds, with the same parameters), stop_at (s of suffusion after which
the script stops as a killed run would; 0: never; for the tests) and overwrite (0 or 1).
Every parameter is checked before anything runs: a boolean, NaN or an infinite value where a number is expected, or one out of its range, stops the script with
"suffusion: NAME = VALUE is not allowed: ..." (exit status 2).
Results are never replaced without a word: a run folder out/case<N>_<scale> that already holds
files (an earlier run's) is refused, naming it and what it holds; give another out, or
overwrite=1 to remove its contents first. Under yade-batch each line of the table writes its own
run folder (case<N>_<scale>), and the prepared samples (out/samples) are shared and reused.

Stages (built from yadelbm.scenes, doc/suffusion.md):
 1. Sample preparation (saved and reused, one per scale and vertical stress): a binary mixture,
    size ratio 10, 30% fines by mass, inserted as a loose cloud at half size, radii grown to the
    target sizes between fixed walls, isotropic consolidation at 100 kPa with servo-controlled
    walls, then Table 1's state: the top wall servo-controlled to sigma_v and the lateral walls
    to sigma_h = sigma_v (3 - eta) / (3 + 2 eta), the bottom wall fixed, then the lateral walls
    held rigid (stress_path="rigid": the top wall alone, lateral walls rigid); the submerged
    weight acts. Equilibrium: unbalanced force < 0.01 and |sigma - goal| < 1% of the goal.
 2. Suffusion: the fluid engine over the sample with the pressure drop dp = rho g h I along x
    (horizontal) or z (vertical, downwards); the other faces are no-slip walls. The walls normal
    to the flow become permeable: their mask lets coarse grains interact with them and fines pass
    (YADE interaction masks). The servo keeps sigma_v; gravity acts with the fluid's buoyancy;
    the contacts are damped by their restitution; Cundall's local damping is the scale's (0.2 at
    every scale, doc/scene_choices.md). Fines beyond the outlet (or back through the inlet) are recorded (id, time, mass, exit
    face) and erased. The stage checkpoints itself (checkpoint_minutes) and resume=1 continues it.
Outputs in out/suffusion/case<N>_<scale>/ (case<N>_<scale>_no_seepage with seepage=0): eroded.csv, eroded.png, eroded_grains.csv,
particles_before.vtu/after (VTK), fluid.vti, summary.json, progress on stdout.
"""
import os
import sys
from dataclasses import replace

from yadelbm.scenes import cases, cli

PROG = "suffusion"
P = cli.params(dict(case=1, scale="quick", timesteps="stable", duration=0.0, seed=1, out="out/suffusion",
                    gradient=0.0, viscosity_factor=0.0, tau_excess=0.0, dem_dt="stiffness", stress_path="eta",
                    gravity=1, seepage=1, local_damping=-1.0, restitution=-1.0, young=0.0, cells_per_fine=0, solid_radius="calibrated", overlap_weight_cap=1.0,
                    relax_covered_cells=1, velocity_filter=3.0, smagorinsky=-1.0, inner_fluid="removed", in_place=0, clamp_speed=0.0, permeable_from="", record="central", checkpoint_minutes=5.0,
                    resume=0, stop_at=0.0, overwrite=0),
              doc=__doc__, prog=PROG)

from yadelbm.scenes import erosion, outputs, sample  # noqa: E402
from yade import O  # noqa: E402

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
cli.check(PROG, "stress_path", P.stress_path, lambda v: v in cases.STRESS_PATHS,
          "choose 'eta' (Table 1's eta = q/p by servo-controlled lateral walls, then held rigid) or 'rigid' "
          "(the top wall alone, rigid lateral walls)")
cli.check(PROG, "seepage", P.seepage, lambda v: v in (0, 1),
          "1 (the pressure drop of the hydraulic gradient) or 0 (the fluid at rest: the control run)", allow_bool=True)
if not P.seepage and not case.flow:
    cli.fail(PROG, f"seepage = 0 is not allowed with case {P.case}: it has no flow, hence no permeable walls to "
             "control for; use a flow case, 1-4")
if not P.seepage:
    case = replace(case, gradient=0.0)
cli.check(PROG, "gravity", P.gravity, lambda v: v in (0, 1), "1 (gravity and buoyancy) or 0 (none)", allow_bool=True)
cli.check(PROG, "local_damping", P.local_damping, lambda v: v == -1 or 0 <= v < 1,
          "Cundall's local damping while the fluid acts, in [0, 1), or -1 for the scale's")
cli.check(PROG, "restitution", P.restitution, lambda v: v == -1 or 0 < v <= 1,
          "the grain contacts' coefficient of restitution in the suffusion stage, in (0, 1], or -1 for the scale's")
cli.check(PROG, "solid_radius", P.solid_radius, lambda v: isinstance(v, str) and v in ("calibrated", "geometric"),
          "\"calibrated\" (the hydrodynamic radius) or \"geometric\"")
cli.check(PROG, "overlap_weight_cap", P.overlap_weight_cap, lambda v: 0 < v <= 1,
          "the largest solid weight in cells that grains overlap in, in (0, 1] (1: no cap)")
cli.check(PROG, "relax_covered_cells", P.relax_covered_cells, lambda v: v in (0, 1),
          "1 (covered cells relax their even non-equilibrium part, the default) or 0", allow_bool=True)
cli.check(PROG, "velocity_filter", P.velocity_filter, lambda v: 0 <= v <= 1000,
          "the filter's time constant in lattice steps, in [0, 1000] (0: no filter)")
cli.check(PROG, "smagorinsky", P.smagorinsky, lambda v: v == -1 or 0 <= v <= 0.5,
          "the Smagorinsky constant of the lattice's subgrid model, in [0, 0.5] (0: none), or -1 for the scale's")
cli.check(PROG, "inner_fluid", P.inner_fluid, lambda v: v in ("removed", "kept"),
          "'removed' (the grains get back their inner fluid's momentum, the default) or 'kept'")
cli.check(PROG, "in_place", P.in_place, lambda v: v in (0, 1),
          "1 (one population array streamed in place) or 0 (two, the default)")
cli.check(PROG, "clamp_speed", P.clamp_speed, lambda v: v == 0 or 0 < v < 1,
          "the speed (cells per lattice step) above which the fluid sees a grain at that speed, in (0, 1), "
          "or 0 for the scenes' default")
cli.check(PROG, "permeable_from", P.permeable_from, sample.permeable_from_ok, sample.PERMEABLE_FROM_TEXT)
cli.check(PROG, "record", P.record, lambda v: isinstance(v, str) and v in erosion.RECORD_REGIONS,
          "\"central\" (the fines that start in the paper's central volume) or \"all\" (every fine)")
if P.young != 0:
    cli.number(PROG, "young", P.young, 1e6, 1e11, "the grains' Young's modulus in Pa (0 = the scale's)")
cli.number(PROG, "cells_per_fine", P.cells_per_fine, 0, 8, "lattice cells per fine diameter (0 = the scale's)",
           integer=True)
if 0 < P.cells_per_fine < 2:
    cli.fail(PROG, f"cells_per_fine = {P.cells_per_fine!r} is not allowed: 2 to 8 cells per fine diameter, or 0 for "
             "the scale's")
cli.number(PROG, "checkpoint_minutes", P.checkpoint_minutes, 0, 1440, "wall-clock minutes between checkpoints (0: none)")
cli.check(PROG, "resume", P.resume, lambda v: v in (0, 1), "0 (a new run) or 1 (continue the run folder's)", allow_bool=True)
cli.number(PROG, "stop_at", P.stop_at, 0, cases.MAX_DURATION, "s of suffusion after which to stop (0: never)")
if P.resume and P.overwrite:
    cli.fail(PROG, "resume = 1 with overwrite = 1 is not allowed: overwrite removes the checkpoints resume continues from")
cli.number(PROG, "seed", P.seed, 0, 2 ** 31 - 2, "the random insertion of the grains", integer=True)
cli.check(PROG, "out", P.out, lambda v: isinstance(v, str) and v,
          "a folder name (quote it in a batch table: 'out/suffusion')")
cli.check(PROG, "overwrite", P.overwrite, lambda v: v in (0, 1),
          "0 (refuse an output folder that holds an earlier run's results) or 1 (replace them)", allow_bool=True)
T2, log = cases.TABLE2, cli.log
RUN_NAME = f"case{P.case}_{P.scale}" + ("" if P.seepage else "_no_seepage")
d_c = S.d_coarse
d_f = d_c / T2.size_ratio
try:
    if P.resume:
        run_dir, removed = outputs.run_folder(P.out, RUN_NAME), []
    else:
        run_dir, removed = outputs.results_folder(P.out, RUN_NAME, overwrite=bool(P.overwrite))
    samples_dir = outputs.run_folder(P.out, "samples")
except ValueError as e:
    cli.fail(PROG, str(e))
if removed:
    log(f"overwrite=1: removed the earlier results in {run_dir} ({len(removed)} entries)")
S = replace(S, gravity=bool(P.gravity))
if P.cells_per_fine:
    S = replace(S, cells_per_fine=int(P.cells_per_fine))
SAMPLE_SCALE = P.scale  # the scale's name in the sample files
if P.young and P.young != S.young:
    grown = S.prep_young or S.young
    S = replace(S, young=float(P.young), prep_young=grown if P.young > grown else None)
    SAMPLE_SCALE = f"{P.scale}-E{P.young / 1e6:g}MPa"
if P.local_damping != -1:
    S = replace(S, flow_damping=float(P.local_damping))
if P.restitution != -1:
    S = replace(S, restitution=float(P.restitution))
if P.permeable_from:
    S = replace(S, permeable_from=P.permeable_from)
if P.smagorinsky != -1:
    S = replace(S, smagorinsky=float(P.smagorinsky))

# 1. Preparation (or the saved sample).
sample_file, info = sample.prepare_case(samples_dir, SAMPLE_SCALE, S, case, P.seed, P.stress_path,
                                       permeable_from=S.permeable_from)

# 2. Suffusion on the loaded sample.
triax, newton = sample.load(sample_file)
stage = erosion.Stage(triax, newton, direction=case.direction, fine_limit=0.3 * d_c)
ckpt = os.path.join(run_dir, "checkpoints") if P.checkpoint_minutes > 0 else None
saved = None
if P.resume:
    try:
        _, saved = erosion.saved_stage(os.path.join(run_dir, "checkpoints"))
    except ValueError as e:
        cli.fail(PROG, str(e))
    ckpt = os.path.join(run_dir, "checkpoints")
    stage.dt_dem = O.dt = saved["dem_dt"]  # the saved run's step and sub-cycling, not measured again
    dt_info, stage.restitution, stage.dem_dt_mode = saved["dt_info"], S.restitution, P.dem_dt
else:
    outputs.export_particles(os.path.join(run_dir, "particles_before"))
    if case.flow:
        stage.release()
    stage.set_physics(S, flow=case.flow)  # local damping, restitution, gravity (with the fluid's buoyancy)
    dt_info = stage.set_dem_time_step(P.dem_dt)
log(f"DEM step {dt_info['dt_s']:.4g} s ({P.dem_dt}: {dt_info['over_pwave_half']:.2f} x half the P-wave step)")
if case.flow:
    lbm = stage.add_fluid(gradient=case.gradient, d_fine=d_f, cells_per_fine=S.cells_per_fine,
                          viscosity=T2.nu_f * S.viscosity_factor, tau_excess=S.tau_excess, timesteps=P.timesteps,
                          solid_radius=P.solid_radius, overlap_weight_cap=P.overlap_weight_cap,
                          relax_covered_cells=bool(P.relax_covered_cells), velocity_filter=P.velocity_filter,
                          clamp_speed=P.clamp_speed or None, smagorinsky=S.smagorinsky,
                          inner_fluid=P.inner_fluid, in_place=bool(P.in_place))
    stage.add_recorder(ids=None if saved is None else saved["recorder_ids"], region=P.record,
                       central_ids=None if saved is None else saved.get("central_ids"))
    log(f"suffusion case {P.case}: {stage.describe_flow()}")
else:
    lbm = None
    log(f"case {P.case}: no flow (reference case), servo at {case.sigma_v / 1e3:.0f} kPa")
if saved is not None:
    stage.resume(ckpt)
stage.run(S.duration, checkpoint=ckpt, checkpoint_s=60.0 * P.checkpoint_minutes, stop_at=P.stop_at or None)
if P.stop_at and O.time - stage.time0 < S.duration - 0.5 * O.dt:
    sys.exit(0)

# Outputs.
tracker = stage.tracker
outputs.write_history(os.path.join(run_dir, "eroded.csv"), stage.rows)
outputs.write_eroded_grains(os.path.join(run_dir, "eroded_grains.csv"), tracker.records, stage.time0)
outputs.export_particles(os.path.join(run_dir, "particles_after"))
detachment = None
if lbm is not None:
    lbm.write_vti(os.path.join(run_dir, "fluid.vti"))
    detachment = stage.recorder.save(run_dir, t0=stage.time0, title=f"(case {P.case}, {P.scale} scale)",
                                     flow_direction=case.direction,
                                     subsets={"the central volume": stage.central_ids} if P.record == "all" else None)
outputs.plot_history(os.path.join(run_dir, "eroded.png"), stage.rows,
                     f"case {P.case} ({P.scale} scale): sigma_v = {case.sigma_v / 1e6:.1f} MPa, I = {case.gradient}, "
                     f"flow {case.direction or 'none'}")
summary = {"case": P.case, "scale": P.scale, "timesteps": P.timesteps, "sigma_v_pa": case.sigma_v,
           "hydraulic_gradient": case.gradient, "seepage": bool(P.seepage), "flow_direction": case.direction,
           "eta_goal": case.stress_ratio, "stress_path": P.stress_path,
           "stress_ratio_eta_q_over_p": info["stress_ratio_eta_q_over_p"],
           "young_pa": S.young, "viscosity_factor": S.viscosity_factor, "restitution": S.restitution,
           "permeable_from": S.permeable_from, "cells_per_fine": S.cells_per_fine, "solid_radius": P.solid_radius,
           "overlap_weight_cap": P.overlap_weight_cap, "relax_covered_cells": bool(P.relax_covered_cells),
           "velocity_filter": P.velocity_filter, "smagorinsky": S.smagorinsky, "inner_fluid": P.inner_fluid,
           "in_place": bool(P.in_place), "clamp_speed": lbm.clamp_speed if lbm is not None else None, "sample": info, "dem_time_step": dt_info}
summary.update(stage.summary())
summary["detachment"] = detachment
summary["findings"] = None if detachment is None else detachment.get("findings")
summary["recorded_fines"] = P.record if lbm is not None else None
summary["findings_central_volume"] = (None if detachment is None else
                                      detachment["findings_of"].get("the central volume", summary["findings"]))
summary["simplifications"] = cases.simplifications(S)
summary["subgrid_eddy_viscosity"] = sg = lbm.subgrid_report() if lbm is not None else None
if sg and sg.get("cells"):
    log(f"subgrid model C = {S.smagorinsky:g} at the end: eddy viscosity above the fluid's in "
        f"{100 * sg['share_above_nu']:.2f}% of the {sg['cells']} grain-free cells (above a tenth of it in "
        f"{100 * sg['share_above_tenth_nu']:.2f}%), total / fluid's viscosity {sg['mean_nu_total_over_nu']:.3g} on average, "
        f"{sg['p99_nu_total_over_nu']:.3g} at the 99th percentile, {sg['max_nu_total_over_nu']:.3g} at most")
fc = info.get("fines_mass_fraction")
if fc is not None and abs(fc - T2.fines_mass) > 0.01:  # e.g. the fines a reload erased at the permeable faces
    summary["simplifications"].append(f"fines content {fc:.3f} by mass when the flow starts (Table 2: "
                                      f"{T2.fines_mass:g}; {info.get('fines_out_at_permeable_walls', 0)} fines "
                                      "erased at the permeable faces in the preparation)")
summary["files"] = (["eroded.csv", "eroded.png", "eroded_grains.csv", "particles_before", "particles_after",
                     "fluid.vti", "summary.json"] + (detachment["files"] if detachment else []))
outputs.write_json(os.path.join(run_dir, "summary.json"), summary)
log(f"case {P.case}: eta = q/p = {summary['stress_ratio_eta_q_over_p']:.3f} (Table 1: {case.stress_ratio}); "
    + "; ".join(summary["simplifications"]))
log(f"case {P.case}: eroded {summary['eroded_mass_fraction']:.4%} of the fines ({len(tracker.records)} grains) "
    f"in {summary['duration_s'] * 1e3:.1f} ms; outputs in {run_dir}")
if lbm is not None:
    log(lbm.report())
    with open(os.path.join(run_dir, "detachment_report.txt")) as f:
        log(f.read().rstrip())
