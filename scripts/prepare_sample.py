"""Prepares (or finds) the binary sample that scripts/suffusion.py uses for a case and a scale, and
nothing else: the long first stage of a paper-scale run, on its own.

Run: yade -j2 -n -x scripts/prepare_sample.py scale=paper case=1 [seed=1] [out=out/suffusion]
The sample goes to <out>/samples/ (the folder scripts/suffusion.py and bench/coupled_step.py
read), with its state in the .json beside it; an existing one is reused. Progress lines with the
time left come every 30 s.
"""
from yadelbm.scenes import cases, cli

PROG = "prepare_sample"
P = cli.params(dict(case=1, scale="quick", seed=1, out="out/suffusion"), doc=__doc__, prog=PROG)
from yadelbm.scenes import outputs, sample  # noqa: E402

try:
    case, S = cases.resolve(P.case, P.scale)
    folder = outputs.run_folder(P.out, "samples")
except ValueError as e:
    cli.fail(PROG, str(e))
cli.number(PROG, "seed", P.seed, 0, 2 ** 31 - 2, "the random insertion of the grains", integer=True)
f = sample.path(folder, P.scale, case.sigma_v, P.seed)
info = sample.prepare(f, **cases.preparation(S), sigma_v=case.sigma_v,
                      seed=P.seed, size_ratio=cases.TABLE2.size_ratio, fines_mass=cases.TABLE2.fines_mass,
                      info={"scale": P.scale})
cli.log(f"{PROG}: {f}: {info['n_coarse']} coarse + {info['n_fine']} fine grains, porosity {info['porosity']:.3f}, "
        f"eta = {info['stress_ratio_eta_q_over_p']:.3f}, {info['steps']} DEM steps, {info['wall_s']:.0f} s")
