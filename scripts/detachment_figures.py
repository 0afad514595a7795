"""Fig. 4 of the paper across runs: the distribution of Delta at the critical time by contact
number, one panel per flow direction, from the detachment.npz of several suffusion runs.

    PYTHONPATH=build/python /usr/bin/python3 scripts/detachment_figures.py OUT.png RUN_DIR [RUN_DIR ...]

e.g. after `yade-batch scripts/suffusion_cases.table scripts/suffusion.py`:
    ... scripts/detachment_figures.py out/suffusion/fig4_by_direction.png out/suffusion/case3_quick out/suffusion/case4_quick
Each RUN_DIR holds detachment.npz and summary.json (its flow direction). Prints, per direction,
the fractions of P < 0 and of Delta < 0 at the critical time.
"""
import json
import os
import sys

import numpy as np


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    from yadelbm import detachment_report as dr
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_dir = {}
    for run in argv[2:]:
        if not os.path.exists(os.path.join(run, "detachment.npz")):
            sys.exit(f"detachment_figures: {run}/detachment.npz is missing (a run with flow writes it)")
        with open(os.path.join(run, "summary.json")) as f:
            direction = json.load(f)["flow_direction"]
        arr, crit = dr.load(run)
        by_dir.setdefault(direction, []).append((run, arr, crit))
    fig, axes = plt.subplots(1, len(by_dir), figsize=(6 * len(by_dir), 4), squeeze=False)
    for ax, (direction, runs) in zip(axes[0], sorted(by_dir.items())):
        wc = [e for _, _, crit in runs for e in crit if e["critical_record"] is not None]
        neg = sum(e["p_neg"] for e in wc)
        pos = sum(e["p_pos"] for e in wc)
        d = np.array([e["delta"] for e in wc])
        print(f"flow {direction}: {len(wc)} eroded grains with a critical time from {len(runs)} run(s); "
              f"P < 0: {100 * neg / max(1, neg + pos):.1f}% of {neg + pos} contacts; "
              f"Delta < 0: {100 * (d < 0).mean() if len(d) else float('nan'):.1f}%")
        dr.delta_bars(ax, wc)
        ax.set_title(f"flow {direction} ({', '.join(os.path.basename(r) for r, _, _ in runs)})", fontsize=9)
        ax.set_xlabel("$\\Delta$ at the critical time")
        ax.set_ylabel("eroded grains")
    fig.suptitle("Fig. 4: $\\Delta$ of eroded grains at the critical time, by contact number", fontsize=10)
    fig.tight_layout()
    fig.savefig(argv[1], dpi=120)
    print(f"wrote {argv[1]}")


main(sys.argv)
