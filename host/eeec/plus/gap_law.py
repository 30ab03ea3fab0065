"""eeec-plus's gap law and its stopping-distance guard, on floats or numpy arrays alike.

The scalar controller (agent.py) and the batch twin (batch.py) call these same functions, so they
make the same decisions. With f = level / 4 (fear's level on [0, 1]):

    T(f) = T_calm + (T_fear - T_calm) f          b(f) = b_calm + (b_fear - b_calm) f
    s*   = s0 + max(0, v T + v dv / (2 sqrt(a b)))                       (IDM's desired gap)
    a_g  = a [1 - (v / v0)^delta - (s* / s)^2]                           (IDM; free road: no s term)
    d_g  = margin + v t_r + v^2 / (2 a_ego) - v_lead^2 / (2 a_lead)      (the guard's distance)

dv = v - v_lead (> 0 closing). The guard brakes at the platform's brake when the gap reaches d_g
while closing: reaction + braking distance + margin, less what the object ahead needs to stop.
"""
from __future__ import annotations

import math

import numpy as np

from .params import EEECPlusParams

LEVELS = 4.0   # Very Low = 0 ... Very High = 4


# one formula for both paths: numpy for arrays (the batch twin), plain floats for the scalar
# controller (numpy's scalar arithmetic costs ~1 us an operation, 30 Hz on the vehicle's host)
def _arr(*xs) -> bool:
    return any(isinstance(x, np.ndarray) for x in xs)


def _max(a, b):
    return np.maximum(a, b) if _arr(a, b) else (a if a >= b else b)


def _min(a, b):
    return np.minimum(a, b) if _arr(a, b) else (a if a <= b else b)


def _where(c, a, b):
    return np.where(c, a, b) if _arr(c, a, b) else (a if c else b)


def _sqrt(x):
    return np.sqrt(x) if _arr(x) else math.sqrt(x)


def _finite(x):
    return np.isfinite(x) if _arr(x) else math.isfinite(x)


def _not(x):
    return ~x if _arr(x) else not x


def fear_fraction(level, learned, p: EEECPlusParams):
    """The level as a share of Very High; rule iv (learned) lifts it to aggressive_min_level."""
    lv = _where(learned, _max(level, p.aggressive_min_level), level)
    return lv / LEVELS


def headway(frac, p: EEECPlusParams):
    return p.headway_calm_s + (p.headway_fear_s - p.headway_calm_s) * frac


def comfort_decel(frac, p: EEECPlusParams):
    return p.comfort_decel_calm_mps2 + (p.comfort_decel_fear_mps2 - p.comfort_decel_calm_mps2) * frac


def desired_gap(v, v_lead, t_headway, b, p: EEECPlusParams):
    """s*(v, dv): the IDM's desired gap with fear's T and b."""
    dyn = v * t_headway + v * (v - v_lead) / (2.0 * _sqrt(p.max_accel_mps2 * b))
    return p.min_gap_m + _max(0.0, dyn)


def gap_accel(v, gap, has, s_star, p: EEECPlusParams):
    """The IDM acceleration (unclipped); `has` False = nothing ahead (free road)."""
    free = 1.0 - (_max(v, 0.0) / p.desired_speed_mps) ** p.delta
    s = _max(_where(has, gap, 1.0), 1e-6)
    return p.max_accel_mps2 * (free - _where(has, (s_star / s) ** 2, 0.0))


def guard_distance(v, v_lead, brake_full_mps2: float, p: EEECPlusParams):
    """Reaction + braking distance + margin, less the object's own stopping distance (never below the margin)."""
    a_ego = p.guard_brake_fraction * brake_full_mps2
    a_lead = p.lead_brake_fraction * brake_full_mps2
    lead = _max(v_lead, 0.0)
    d = v * p.reaction_time_s + v * v / (2.0 * a_ego) - lead * lead / (2.0 * a_lead)
    return p.guard_margin_m + _max(0.0, d)


def guard_step(engaged, v, gap, has, closing, d_guard, p: EEECPlusParams):
    """The guard's state after this tick: it engages when an object in the path is within d_guard and
    closing; it holds until stopped, the gap is guard_release_m beyond d_guard, or the object pulls away.
    An object lost while the guard holds (no echo) does not release it: unknown is not clear."""
    moving = v > p.stop_speed_mps
    closing_ok = _where(_finite(closing), closing, v)           # unknown closing: the brick wall
    engage = has & (gap <= d_guard) & (closing_ok > 0.0) & moving
    opening = -closing_ok > p.opening_release_mps
    released = (has & (gap > d_guard + p.guard_release_m)) | opening | _not(moving)
    return engage | (engaged & _not(released))
