"""Prepares (or finds) the binary sample that scripts/suffusion.py uses for a case and a scale, and
nothing else: the long first stage of a paper-scale run, on its own.

Run: yade -j2 -n -x scripts/prepare_sample.py scale=paper case=1 [seed=1] [stress_path=eta|rigid]
    [out=out/suffusion]
The sample goes to <out>/samples/ (the folder scripts/suffusion.py and bench/coupled_step.py
read), with its state in the .json beside it; an existing one is reused. Progress lines with the
time left come every 30 s.
"""
from yadelbm.scenes import cases, cli

PROG = "prepare_sample"
P = cli.params(dict(case=1, scale="quick", seed=1, stress_path="eta", out="out/suffusion"), doc=__doc__, prog=PROG)
from yadelbm.scenes import outputs, sample  # noqa: E402

cli.number(PROG, "seed", P.seed, 0, 2 ** 31 - 2, "the random insertion of the grains", integer=True)
try:
    case, S = cases.resolve(P.case, P.scale)
    folder = outputs.run_folder(P.out, "samples")
    f, info = sample.prepare_case(folder, P.scale, S, case, P.seed, P.stress_path)
except ValueError as e:  # ConfigError included
    cli.fail(PROG, str(e))
cli.log(f"{PROG}: {f}: {info['n_coarse']} coarse + {info['n_fine']} fine grains, porosity {info['porosity']:.3f}, "
        f"eta = {info['stress_ratio_eta_q_over_p']:.3f}, {info['steps']} DEM steps, {info['wall_s']:.0f} s")
