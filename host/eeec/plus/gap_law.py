"""eeec-plus's gap law and its stopping-distance guard, on floats or numpy arrays alike.

The scalar controller (agent.py) and the batch twin (batch.py) call these same functions, so they
make the same decisions. With f = level / 4 (fear's level on [0, 1]):

    T(f) = T_calm + (T_fear - T_calm) f          b(f) = b_calm + (b_fear - b_calm) f
    T_h  = min(T(f), max(T_h', T_0))     (T_h' last tick's, T_calm at the start; T_0 the longest headway
                                           the gap affords, the IDM braking with it at most a_o;
                                           closing faster than opening_release_mps: T_0 = inf)
    s*   = s0 + max(0, v T_h + v dv / (2 sqrt(a b)))                     (IDM's desired gap)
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


def affordable_headway(v, gap, v_lead, b, p: EEECPlusParams):
    """T_0: the longest headway with which the IDM, at this gap, speed and closing speed, brakes no harder
    than the opening deceleration a_o (headway_rise_decel_mps2):
        s0 + v T_0 + v max(0, dv) / (2 sqrt(a b)) = s sqrt(1 - (v/v0)^delta + a_o / a)
    Closing counts (the gap the ego will have), opening does not: an opening gap affords only its
    steady headway, or a follower slower than its leader would take up a headway its speed cannot
    hold when it catches up. Standing: any (+inf)."""
    c2 = 1.0 - _min(_max(v, 0.0) / p.desired_speed_mps, 1.0) ** p.delta
    room = gap * _sqrt(c2 + p.headway_rise_decel_mps2 / p.max_accel_mps2)
    vm = _max(v, p.stop_speed_mps)
    t0 = (room - p.min_gap_m - v * _max(v - v_lead, 0.0) / (2.0 * _sqrt(p.max_accel_mps2 * b))) / vm
    return _where(v > p.stop_speed_mps, t0, math.inf)


def fear_headway(frac, held, v, gap, v_lead, has, b, p: EEECPlusParams):
    """Fear's headway this tick, from the one held: it falls to T(f) at once when fear falls. It rises
    to T(f) at once while the object closes faster than opening_release_mps (fear brakes for a closing
    danger); on a steady or opening gap only as far as the gap affords (affordable_headway), opening it
    gently, never braking harder than a_o (fear's braking on a steady gap, passed down a platoon, is
    what amplified it). Once taken up it is held while the gap shrinks. Nothing ahead: held."""
    cap = _where(has, affordable_headway(v, _where(has, gap, 0.0), v_lead, b, p), -math.inf)
    cap = _where(has & (v - v_lead > p.opening_release_mps), math.inf, cap)
    return _min(headway(frac, p), _max(held, cap))       # >= T_calm: held starts there, T(f) >= T_calm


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
