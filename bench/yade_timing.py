"""YADE's timing of every engine for the benches that run a suffusion stage (coupled_step.py,
suffusion_profile.py): start() zeroes it and the fluid engine's parts, engines() reads it back;
and best(), the best wall time of repeated calls (exchange_floor.py, signature_cost.py)."""
import time

from yade import O


def best(f, reps=5):
    """The shortest wall time (s) of reps calls of f."""
    t = []
    for _ in range(reps):
        t0 = time.perf_counter()
        f()
        t.append(time.perf_counter() - t0)
    return min(t)


def start(lbm):
    """Turns YADE's engine timing on with every engine's time and count at zero, and zeroes the
    fluid engine's own parts (lbm.timing_s)."""
    O.timingEnabled = True
    for e in O.engines:
        e.execTime = 0
        e.execCount = 0
    for k in lbm.timing_s:
        lbm.timing_s[k] = 0.0


def engines(key="seconds", per=1.0):
    """One dict per engine of O.engines: "engine" (class and label), `key` (its time in s over
    `per`), "calls" and "percent" (of the summed engine time)."""
    rows = [{"engine": type(e).__name__ + (f" ({e.label})" if e.label else ""), key: e.execTime * 1e-9 / per,
             "calls": int(e.execCount)} for e in O.engines]
    summed = sum(r[key] for r in rows)
    for r in rows:
        r["percent"] = 100.0 * r[key] / summed if summed else 0.0
    return rows
