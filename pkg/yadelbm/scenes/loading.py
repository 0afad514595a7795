"""Cyclic loading of the top wall: an engine that drives the servo-controlled wall's stress goal
along a sine, and records the stress the wall measures.

    load = yadelbm.scenes.CyclicLoad(triax=triax, mean=1e5, amplitude=3e4, period=2e-3, label="cyclic")
    O.engines = O.engines + [load]
    O.run(int(3 * 2e-3 / O.dt), True)
    load.cycles()     # per cycle: the largest and smallest measured sigma_v, strain range, modulus

The goal is sigma_v(t) = mean + amplitude sin(2 pi (t - t_start) / period) (compressive, Pa) along
YADE's y (the TriaxialStressController's top wall, stressMask 2); it starts at the mean, so a
sample at rest under `mean` is loaded without a jump. Runs inside YADE.
"""
import math

import numpy as np

from .. import ConfigError, _lazy, _runner


def make_cyclic_class():
    yade = _runner.yade("yadelbm.scenes.CyclicLoad")
    PyRunner = yade.PyRunner
    O = yade.O

    class CyclicLoad(PyRunner):
        """Sets the servo's vertical goal to mean + amplitude sin(2 pi t / period) every iterPeriod
        DEM steps and records (time, goal, measured sigma_v, top wall height).

        Keywords: triax (the TriaxialStressController), mean and amplitude (Pa, compressive;
        0 < amplitude < mean), period (s), iterPeriod (DEM steps, default 1), label."""

        def __init__(self, triax=None, mean=None, amplitude=None, period=None, iterPeriod=1, **kw):
            PyRunner.__init__(self)
            for k, v in kw.items():
                setattr(self, k, v)
            if triax is None or not isinstance(triax, yade.TriaxialStressController):
                raise ConfigError(f"triax = {triax!r} is not allowed: the scene's TriaxialStressController")
            for name, v in (("mean", mean), ("amplitude", amplitude), ("period", period)):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                    raise ConfigError(f"{name} = {v!r} is not allowed: a finite number > 0 "
                                      f"({'s' if name == 'period' else 'Pa, compressive'})")
            if amplitude >= mean:
                raise ConfigError(f"amplitude = {amplitude!r} is not allowed: below mean = {mean!r} "
                                  "(the wall only pushes)")
            if isinstance(iterPeriod, bool) or int(iterPeriod) != iterPeriod or iterPeriod < 1:
                raise ConfigError(f"iterPeriod = {iterPeriod!r} is not allowed: an integer >= 1")
            self.triax, self.mean, self.amplitude, self.period = triax, float(mean), float(amplitude), float(period)
            self.iterPeriod = int(iterPeriod)
            self.t_start = float(O.time)
            self.history = []  # (time since start, goal, measured sigma_v, top wall y)
            for a in ("left", "right", "front", "back", "bottom"):
                setattr(triax, f"wall_{a}_activated", False)
            triax.wall_top_activated = True
            triax.stressMask = 2
            triax.goal2 = -self.mean
            _runner.register(self)

        def goal(self, t):
            """The compressive goal (Pa) at t s after the start."""
            return self.mean + self.amplitude * math.sin(2 * math.pi * t / self.period)

        def _run(self):
            t = O.time - self.t_start
            tr = self.triax
            self.history.append((t, -tr.goal2, abs(tr.stress(tr.wall_top_id)[1]),
                                 O.bodies[tr.wall_top_id].state.pos[1]))
            tr.goal2 = -self.goal(t + O.dt)

        def cycles(self):
            """Per completed cycle: {"cycle", "sigma_max_pa", "sigma_min_pa" (measured), "strain_range"
            (between the two), "secant_modulus_pa" (their ratio), "strain_at_peak",
            "strain_at_trough"}; strains are the top wall's displacement since the start over the
            sample's height then (compression positive)."""
            if not self.history:
                return []
            h = np.array(self.history)
            y0 = h[0, 3]
            height = y0 - O.bodies[self.triax.wall_bottom_id].state.pos[1]
            strain = (y0 - h[:, 3]) / height
            out = []
            n = int((h[-1, 0] + O.dt) / self.period + 1e-9)  # records at t = 0, dt, ...
            for c in range(n):
                sel = (h[:, 0] >= c * self.period) & (h[:, 0] < (c + 1) * self.period)
                if not np.any(sel):
                    continue
                s, e = h[sel, 2], strain[sel]
                k_hi, k_lo = int(np.argmax(s)), int(np.argmin(s))
                de = e[k_hi] - e[k_lo]
                out.append({"cycle": c + 1, "sigma_max_pa": float(s[k_hi]), "sigma_min_pa": float(s[k_lo]),
                            "strain_range": float(de),
                            "secant_modulus_pa": float((s[k_hi] - s[k_lo]) / de) if de > 0 else None,
                            "strain_at_peak": float(e[k_hi]), "strain_at_trough": float(e[k_lo])})
            return out

    return CyclicLoad


__getattr__ = _lazy.class_getattr(__name__, "CyclicLoad", make_cyclic_class)
