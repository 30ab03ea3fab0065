"""String stability of eeec-plus's gap law, linearised about a platoon's steady state.

At a steady speed v with fear's level fixed (the level's hysteresis holds it there), the gap law
a(s, v, dv) is the IDM with b(level) and the headway fear holds, any T between T_calm and T(level)
(gap_law.fear_headway holds it while the gap shrinks; where it grows with the gap, the law only
matches the leader's speed, f_s = f_v = 0: |G| <= 1 while k tau <= 1/2). Its partial derivatives
at the equilibrium gap s_e(v) give, for a follower whose command acts `delay_s` late, the transfer
function from the leader's position to the follower's

    G(jw) = e^{-jw tau} (f_s + f_dv' jw) / (-w^2 + e^{-jw tau} (f_s + (f_dv' - f_v) jw))

(f_dv' the derivative by the opening speed v_lead - v). The platoon is string-stable when
|G(jw)| <= 1 at every w: a disturbance does not grow down the platoon. With no delay this is the
known condition f_v^2 / 2 - f_dv' f_v - f_s >= 0 (Treiber & Kesting, Traffic Flow Dynamics, ch. 15).
"""
from __future__ import annotations

import math

import numpy as np

from . import gap_law
from .params import EEECPlusParams


def equilibrium_gap(v: float, t_headway: float, p: EEECPlusParams) -> float:
    """s_e(v): where the IDM's acceleration is 0 behind a leader at the same speed."""
    return (p.min_gap_m + v * t_headway) / math.sqrt(1.0 - (v / p.desired_speed_mps) ** p.delta)


def _accel(s: float, v: float, v_lead: float, t_h: float, b: float, p: EEECPlusParams) -> float:
    return gap_law.gap_accel(v, s, True, gap_law.desired_gap(v, v_lead, t_h, b, p), p)


def max_gain(p: EEECPlusParams, v: float, level: int, delay_s: float = 0.0, headway_s: float | None = None) -> float:
    """max over w of |G(jw)| at speed v (0 < v < v0) and fear level `level` (0..4). `headway_s`: the
    headway held (gap_law.fear_headway holds any T between T_calm and the level's T; default the level's)."""
    frac = level / gap_law.LEVELS
    b = gap_law.comfort_decel(frac, p)
    t_h = gap_law.headway(frac, p) if headway_s is None else headway_s
    s = equilibrium_gap(v, t_h, p)
    h = 1e-6
    f_s = (_accel(s + h, v, v, t_h, b, p) - _accel(s - h, v, v, t_h, b, p)) / (2 * h)
    f_open = (_accel(s, v, v + h, t_h, b, p) - _accel(s, v, v - h, t_h, b, p)) / (2 * h)
    # f_v at a fixed opening speed: the leader's speed moves with the follower's
    f_v = (_accel(s, v + h, v + h, t_h, b, p) - _accel(s, v - h, v - h, t_h, b, p)) / (2 * h)
    w = np.logspace(-3, 2, 4000)
    jw = 1j * w
    e = np.exp(-jw * delay_s)
    g = e * (f_s + f_open * jw) / (jw * jw + e * (f_s + (f_open - f_v) * jw))
    return float(np.max(np.abs(g)))
