"""What stiffening to Table 2's 25 GPa leaves of a sample grown and consolidated at a lower modulus
(doc/paper_scale.md): the quick scale's grains (10 coarse, ~4,300 fines) grown and
consolidated at 100 kPa at each modulus given (Pa), stiffened to 25 GPa under 100 kPa
(sample.stiffen), then loaded to case 1's state (sigma_v 100 kPa, eta = q/p 0.7). Prints and
writes, per preparation modulus, the porosity before and after, the contacts, the fines with a
contact, eta and the DEM steps and wall time.

    PYTHONPATH=build/python yade -j2 -n -x scripts/stiffening_check.py [moduli=5e7,5e8,2.5e9]

Samples and out/stiffening/stiffening.json are written in out/stiffening/ (about 75 s each).
"""
import json
import os
import time

from yade import O

from yadelbm.scenes import cases, cli, dem, sample

P = cli.params(dict(moduli="5e7,5e8,2.5e9", out="out/stiffening"), doc=__doc__, prog="stiffening_check")
try:
    moduli = [float(x) for x in str(P.moduli).split(",")]
except ValueError:
    cli.fail("stiffening_check", f"moduli = {P.moduli!r} is not allowed: comma-separated moduli in Pa, e.g. 5e7,5e8")
for e in moduli:
    if not 1e6 <= e <= 25e9:
        cli.fail("stiffening_check", f"moduli: {e:g} is not allowed: each in [1e6, 25e9] Pa")
S = cases.scale("quick")
rows = []
for e in moduli:
    folder = os.path.join(P.out, f"prep{e:g}")
    iso = sample.consolidated_path(folder, "quick", 1)
    kw = dict(cases.preparation(S), young=25e9, prep_young=e)
    t0 = time.time()
    lines = []
    info = sample.prepare(sample.path(folder, "quick", 1e5, 1, eta=0.7), **kw, sigma_v=1e5, eta=0.7, seed=1,
                          consolidated_file=iso, info={"scale": "quick grains, stiffened"}, log=lines.append)
    soft = [x for x in lines if x.startswith("isotropic 100 kPa")]
    fines = {b.id for b in dem.spheres() if b.shape.radius < 0.3 * S.d_coarse}
    touching, n = set(), 0
    for i in O.interactions:
        if i.isReal:
            n += 1
            touching.update(x for x in (i.id1, i.id2) if x in fines)
    row = {"prep_young_pa": e, "porosity_consolidated_at_prep_modulus": float(soft[0].split("porosity ")[1].split(",")[0])
           if soft else None, "porosity": info["porosity"], "eta": info["stress_ratio_eta_q_over_p"],
           "contacts": n, "fines_with_a_contact": len(touching), "fines": len(fines), "steps": info["steps"],
           "wall_s": time.time() - t0, "equilibrium": info["equilibrium"]}
    rows.append(row)
    cli.log(f"prepared at {e / 1e6:g} MPa, stiffened to 25 GPa: porosity {row['porosity_consolidated_at_prep_modulus']}"
            f" -> {row['porosity']:.3f}, eta {row['eta']:.3f}, {n} contacts, {len(touching)} of {len(fines)} fines "
            f"touching a grain or wall, {row['steps']} steps, {row['wall_s']:.0f} s")
os.makedirs(P.out, exist_ok=True)
with open(os.path.join(P.out, "stiffening.json"), "w") as f:
    json.dump(rows, f, indent=2)
