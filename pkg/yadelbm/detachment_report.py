"""Figures and text report of the detachment analyzers (paper Figs. 2a, 2b, 3 and 4).

write(folder, arrays, critical, ...) is called by DetachmentRecorder.save; figures() can also be
used on a saved detachment.npz (load(folder)) outside YADE, with /usr/bin/python3.
"""
import json
import os

import numpy as np

from . import _analysis


def load(folder):
    """Reads folder/detachment.npz back into (arrays, critical) as write() takes them."""
    z = np.load(os.path.join(folder, "detachment.npz"))
    arr = {k: z[k] for k in z.files}
    row = {int(i): k for k, i in enumerate(arr["ids"])}
    crit = []
    for i, t_er, r in zip(arr["eroded_ids"], arr["eroded_time"], arr["critical_record"]):
        k = row[int(i)]
        e = {"id": int(i), "row": k, "eroded_time": float(t_er), "face": "",
             "critical_record": None if r < 0 else int(r),
             "critical_time": None if r < 0 else float(arr["t"][r])}
        if r >= 0:
            e.update(cn=int(arr["cn"][r, k]), delta=int(arr["delta"][r, k]), cr=float(arr["cr"][r, k]),
                     p_neg=int(arr["p_neg"][r, k]), p_pos=int(arr["p_pos"][r, k]))
        crit.append(e)
    return arr, crit


def summary(arr, crit):
    """The report's figures: fractions of P < 0 and Delta < 0 at the critical time."""
    with_crit = [c for c in crit if c["critical_record"] is not None]
    neg = sum(c["p_neg"] for c in with_crit)
    pos = sum(c["p_pos"] for c in with_crit)
    d = np.array([c["delta"] for c in with_crit], dtype=int)
    out = {"eroded_grains": len(crit), "with_critical_time": len(with_crit),
           "without_contact_in_any_record": len(crit) - len(with_crit),
           "contacts_at_critical_time": int(neg + pos),
           "fraction_p_negative": (neg / (neg + pos)) if neg + pos else None,
           "fraction_delta_negative": float((d < 0).mean()) if len(d) else None,
           "fraction_delta_zero": float((d == 0).mean()) if len(d) else None,
           "fraction_delta_positive": float((d > 0).mean()) if len(d) else None,
           "records": int(len(arr["t"]))}
    return out


def _eroded_series(arr, crit, n):
    """Up to n eroded grains with the longest recorded histories (and a contact once)."""
    c = [e for e in crit if e["critical_record"] is not None]
    c.sort(key=lambda e: -e["eroded_time"])
    return c[:n]


def tmsd_of_eroded(arr, crit, t0):
    """TMSD (Eq. 13, C++ core) of the eroded grains over the records where all of them are still
    in the scene: the grains that eroded in the later half of the run, from the first record.
    Returns (t - t0, tmsd, number of grains) or None."""
    rec_at_erosion = []
    for e in crit:
        k = e["row"]
        present = np.flatnonzero(arr["cn"][:, k] >= 0)
        if len(present) >= 3:
            rec_at_erosion.append((present[-1] + 1, k))
    if len(rec_at_erosion) < 1:
        return None
    rec_at_erosion.sort()
    half = rec_at_erosion[len(rec_at_erosion) // 2:]
    n_rec = half[0][0]
    rows = [k for _, k in half]
    if n_rec < 3:
        return None
    pos = np.ascontiguousarray(arr["pos"][:n_rec][:, rows, :], dtype=float)
    return arr["t"][:n_rec] - t0, _analysis.tmsd(pos), len(rows)


def findings(arr, crit, t0=0.0, tmsd_slope=None):
    """The paper's four findings as measured (section 3), over the eroded grains with a critical
    time and at least 3 records up to it:
    - fluid_force_rise: per grain, |fluid force| at the critical time over its median in the
      records before it; the median of that ratio and the share above 1 (Fig. 2a: the force rises
      before detachment when the median is > 1);
    - tmsd_start_slope: the log-log slope of the eroded grains' TMSD over its first third of
      records (Fig. 2b: above 4), and the whole run's fitted slope;
    - cr_trend: per grain, the least-squares slope of CR against time (1/s) over its records up to
      the critical time; the median and the share below 0 (Fig. 3: CR trends down when the median
      is < 0);
    - delta_negative: the share of grains with Delta < 0 at the critical time (Fig. 4: mostly
      negative when > 0.5).
    Each entry gives "holds" (True, False, or None where too few grains)."""
    t = np.asarray(arr["t"], dtype=float)
    ratios, slopes = [], []
    for e in crit:
        r = e["critical_record"]
        if r is None or r < 2:
            continue
        k = e["row"]
        f = np.linalg.norm(np.asarray(arr["fluid_force"][: r + 1, k, :], dtype=float), axis=1)
        before = f[:r][np.isfinite(f[:r])]
        if len(before) >= 2 and np.isfinite(f[r]) and np.median(before) > 0:
            ratios.append(float(f[r] / np.median(before)))
        cr = np.asarray(arr["cr"][: r + 1, k], dtype=float)
        ok = np.isfinite(cr)
        if ok.sum() >= 3 and np.ptp(t[: r + 1][ok]) > 0:
            slopes.append(float(np.polyfit(t[: r + 1][ok], cr[ok], 1)[0]))
    start = None
    res = tmsd_of_eroded(arr, crit, t0)
    if res is not None:
        tt, y, _ = res
        ok = (tt > 0) & (y > 0)
        n = int(ok.sum())
        if n >= 4:
            m = max(3, n // 3)
            start = float(_analysis.loglog_slope(tt[ok][:m], y[ok][:m]))
    with_crit = [c for c in crit if c["critical_record"] is not None]
    d = np.array([c["delta"] for c in with_crit], dtype=int)
    med = lambda v: float(np.median(v)) if len(v) else None  # noqa: E731
    share = lambda v, f: float(np.mean([f(x) for x in v])) if len(v) else None  # noqa: E731
    rise, trend = med(ratios), med(slopes)
    dneg = float((d < 0).mean()) if len(d) else None
    return {
        "fluid_force_rise": {"grains": len(ratios), "median_ratio_at_critical_over_before": rise,
                             "share_above_1": share(ratios, lambda x: x > 1),
                             "holds": None if rise is None else bool(rise > 1)},
        "tmsd_start_slope": {"slope_first_third": start, "slope_whole_run": tmsd_slope,
                             "holds": None if start is None else bool(start > 4)},
        "cr_trend": {"grains": len(slopes), "median_slope_per_s": trend,
                     "share_negative": share(slopes, lambda x: x < 0),
                     "holds": None if trend is None else bool(trend < 0)},
        "delta_negative": {"grains": int(len(d)), "share_negative": dneg,
                           "holds": None if dneg is None else bool(dneg > 0.5)}}


def delta_bars(ax, with_critical):
    """Fig. 4's bars on ax: eroded grains by Delta at the critical time, one bar group per CN."""
    if not with_critical:
        return
    cns = sorted(set(e["cn"] for e in with_critical))
    deltas = np.arange(-max(cns), max(cns) + 1)
    width = 0.8 / len(cns)
    for j, c in enumerate(cns):
        d = [e["delta"] for e in with_critical if e["cn"] == c]
        ax.bar(deltas + (j - (len(cns) - 1) / 2) * width, [d.count(v) for v in deltas], width=width,
               label=f"CN = {c}")
    ax.set_xticks(deltas)
    ax.legend(fontsize=7)


def finding_lines(fd, heading):
    """The report's lines for one findings() dict, under a heading."""
    fmt = lambda v: "n/a" if v is None else f"{100 * v:.1f}%"  # noqa: E731
    num = lambda v, f: "n/a" if v is None else f.format(v)  # noqa: E731
    return [heading,
            f"  Fig. 2a fluid force rises before detachment: median |F| at critical / before = "
            f"{num(fd['fluid_force_rise']['median_ratio_at_critical_over_before'], '{:.2f}')} over "
            f"{fd['fluid_force_rise']['grains']} grains, holds {fd['fluid_force_rise']['holds']}",
            f"  Fig. 2b TMSD starts with slope > 4: first third {num(fd['tmsd_start_slope']['slope_first_third'], '{:.2f}')}, "
            f"holds {fd['tmsd_start_slope']['holds']}",
            f"  Fig. 3 CR trends down before the critical time: median slope "
            f"{num(fd['cr_trend']['median_slope_per_s'], '{:.3g}')} /s over {fd['cr_trend']['grains']} grains, "
            f"holds {fd['cr_trend']['holds']}",
            f"  Fig. 4 Delta mostly negative: {fmt(fd['delta_negative']['share_negative'])} of "
            f"{fd['delta_negative']['grains']} grains, holds {fd['delta_negative']['holds']}"]


def write(folder, arr, crit, t0=0.0, title="", flow_direction=None, cost=None, subsets=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = arr["t"]
    files = []
    ms = lambda x: (np.asarray(x) - t0) * 1e3  # noqa: E731
    # Fig. 2a: fluid force of a few eroded grains.
    fig, ax = plt.subplots(figsize=(6, 4))
    for e in _eroded_series(arr, crit, 5):
        k = e["row"]
        f = np.linalg.norm(arr["fluid_force"][:, k, :], axis=1)
        ok = np.isfinite(f)
        line, = ax.plot(ms(t[ok]), f[ok], lw=1, label=f"grain {e['id']}")
        ax.axvline(ms(e["critical_time"]), color=line.get_color(), ls=":", lw=0.8)
    ax.set_xlabel("time of suffusion (ms)")
    ax.set_ylabel("|fluid force| (N)")
    ax.set_title(f"Fig. 2a: fluid force on eroded grains (dotted: critical time) {title}", fontsize=9)
    if ax.lines:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "fig2a_fluid_force.png"), dpi=120)
    plt.close(fig)
    files.append("fig2a_fluid_force.png")
    # Fig. 2b: TMSD of eroded grains, log-log, slopes 2 and 4.
    fig, ax = plt.subplots(figsize=(6, 4))
    res = tmsd_of_eroded(arr, crit, t0)
    slope = None
    if res is not None:
        tt, y, ng = res
        ok = (tt > 0) & (y > 0)
        if ok.sum() >= 2:
            ax.loglog(tt[ok], y[ok], "o-", ms=3, label=f"TMSD, {ng} eroded grains")
            slope = _analysis.loglog_slope(tt[ok], y[ok])
            x0, y0 = tt[ok][0], y[ok][0]
            xs = np.array([x0, tt[ok][-1]])
            ax.loglog(xs, y0 * (xs / x0) ** 2, "k--", lw=0.8, label="slope 2 (constant velocity)")
            ax.loglog(xs, y0 * (xs / x0) ** 4, "k:", lw=0.8, label="slope 4 (constant force)")
            ax.set_ylim(y[ok].min() / 3, y[ok].max() * 3)
            ax.legend(fontsize=7)
    ax.set_xlabel("time of suffusion (s)")
    ax.set_ylabel("TMSD (m$^2$)")
    ax.set_title(f"Fig. 2b: TMSD of eroded grains{'' if slope is None else f' (fitted slope {slope:.2f})'}",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "fig2b_tmsd.png"), dpi=120)
    plt.close(fig)
    files.append("fig2b_tmsd.png")
    # Fig. 3: CR of three typical eroded grains.
    fig, axes = plt.subplots(1, 3, figsize=(10, 3.2), sharey=False)
    for ax, e in zip(axes, _eroded_series(arr, crit, 3)):
        k = e["row"]
        cr = arr["cr"][:, k].astype(float)
        ok = np.isfinite(cr)
        ax.plot(ms(t[ok]), cr[ok], "-", lw=1)
        ax.axvline(ms(e["critical_time"]), color="r", ls=":", lw=0.8)
        ax.set_title(f"grain {e['id']}", fontsize=9)
        ax.set_xlabel("time (ms)")
    axes[0].set_ylabel("CR = mean |contact force| / |fluid force|")
    fig.suptitle("Fig. 3: contact ratio CR of eroded grains (red: critical time)", fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "fig3_cr.png"), dpi=120)
    plt.close(fig)
    files.append("fig3_cr.png")
    # Fig. 4: Delta at the critical time by contact number.
    s = summary(arr, crit)
    fig, ax = plt.subplots(figsize=(6, 4))
    delta_bars(ax, [e for e in crit if e["critical_record"] is not None])
    ax.set_xlabel("$\\Delta$ = #(P > 0) - #(P < 0) at the critical time")
    ax.set_ylabel("eroded grains")
    ax.set_title(f"Fig. 4: $\\Delta$ of eroded grains at the critical time, flow {flow_direction or '?'}", fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "fig4_delta.png"), dpi=120)
    plt.close(fig)
    files.append("fig4_delta.png")
    s["tmsd_loglog_slope"] = slope
    s["findings"] = findings(arr, crit, t0, slope)
    s["findings_of"] = {}
    for name, ids in (subsets or {}).items():
        ids = set(int(i) for i in ids)
        sub = [c for c in crit if c["id"] in ids]
        s["findings_of"][name] = dict(findings(arr, sub, t0), eroded_grains=len(sub))
    if cost is not None:
        s["recording_cost"] = cost
    s["files"] = files + ["detachment.npz", "detachment_grains.csv", "detachment_report.txt"]
    fmt = lambda v: "n/a" if v is None else f"{100 * v:.1f}%"  # noqa: E731
    lines = [f"Detachment report {title}".rstrip(),
             f"records: {s['records']}; eroded grains: {s['eroded_grains']} "
             f"({s['with_critical_time']} with a critical time, {s['without_contact_in_any_record']} without a "
             f"contact in any record)",
             f"contacts of eroded grains at their critical time: {s['contacts_at_critical_time']}; "
             f"P < 0 (towards sliding or opening): {fmt(s['fraction_p_negative'])}",
             f"eroded grains with Delta < 0: {fmt(s['fraction_delta_negative'])}, Delta = 0: "
             f"{fmt(s['fraction_delta_zero'])}, Delta > 0: {fmt(s['fraction_delta_positive'])}",
             f"TMSD log-log slope of eroded grains: {'n/a' if slope is None else f'{slope:.2f}'} "
             "(2: constant velocity, 4: constant force)"]
    lines += finding_lines(s["findings"], "the paper's findings as measured (holds: True/False/None = too few grains):")
    for name, fd in s["findings_of"].items():
        lines += finding_lines(fd, f"the same over the {fd['eroded_grains']} eroded grains of {name}:")
    if cost is not None:
        lines.append(f"recording cost: {cost['record_s']:.2f} s of {cost['wall_s']:.1f} s "
                     f"({100 * cost['share']:.1f}% of the run since the first record)")
    with open(os.path.join(folder, "detachment_report.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(os.path.join(folder, "detachment_summary.json"), "w") as f:
        json.dump(s, f, indent=2)
    return s
