"""Appraisal: a Percept -> the six dimensionless FIS inputs of OCC prospect-based fear.

The yardstick is the stopping sight distance of the paper's eq. 2 in SI units,
SSD = v*t_r + v^2/(2a), plus a standstill margin: the *required gap*
G = margin + SSD is the gap the agent needs to stop and keep its margin.
With g the front gap, v the approach speed and D the horizon:

    ImpGoal        = min(1, G / g)                    safety matters more as g shrinks toward G
    AchGoal        = clip((g - G) / (ach_span * G))   0 when it cannot stop in time, 1 when well clear
    Distance       = min(1, g / D)                    spatial gap on the horizon scale
    Speed          = min(1, v / v_ref)
    SenseOfReality = sor_floor + (1 - sor_floor) * confidence
    Proximity      = 1 - clip((g - G) / D)            1 = "about to" (inside G), 0 = a horizon beyond G

v = max(ego speed, closing speed, 0): the SSD's brick-wall assumption (the
obstacle may stop at once), kept when the obstacle approaches faster than we do.
No echo (front None, NaN or infinite) means nothing in range: g = infinity, so
ImpGoal = 0, AchGoal = 1, Distance = 1, Proximity = 0. See docs/appraisal.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..controller import Percept
from .config import AppraisalConfig

__all__ = ["Appraisal", "appraise", "stopping_sight_distance"]


@dataclass(frozen=True, slots=True)
class Appraisal:
    gap_m: float | None           # front gap used (None = nothing in range)
    ego_speed_mps: float          # own speed used (>= 0; NaN/inf read as v_ref)
    approach_speed_mps: float     # v of the SSD
    ssd_m: float                  # stopping sight distance at v
    required_gap_m: float         # margin + SSD
    imp_goal: float
    ach_goal: float
    distance: float
    speed: float
    sense_of_reality: float
    proximity: float


_V_CAP = 1.0e6  # m/s; keeps v^2 finite for absurd inputs (inputs saturate long before)


def stopping_sight_distance(v_mps: float, reaction_time_s: float, decel_mps2: float) -> float:
    """Eq. 2 in SI units: distance covered during the reaction time plus braking to a stop."""
    return v_mps * reaction_time_s + v_mps * v_mps / (2.0 * decel_mps2)


def _finite_or(x: float | None, default: float) -> float:
    return x if x is not None and math.isfinite(x) else default


def appraise(percept: Percept, cfg: AppraisalConfig) -> Appraisal:
    """The six FIS inputs (each in [0, 1]) for one percept; never NaN."""
    front = percept.front_m
    gap = front if front is not None and math.isfinite(front) else None
    if gap is not None and gap < 0.0:
        gap = 0.0
    # A NaN or infinite speed means the encoder reading is lost: assume the worst (v_ref).
    ego = min(max(_finite_or(percept.ego_speed_mps, cfg.v_ref_mps), 0.0), _V_CAP)
    v = min(max(ego, _finite_or(percept.closing_speed_mps, 0.0)), _V_CAP)
    conf = percept.confidence
    conf = 0.0 if conf != conf else min(1.0, max(0.0, conf))

    ssd = stopping_sight_distance(v, cfg.reaction_time_s, cfg.decel_mps2)
    need = cfg.margin_m + ssd
    horizon = cfg.horizon_m
    if gap is None:
        imp, ach, dist, prox = 0.0, 1.0, 1.0, 0.0
    else:
        imp = 1.0 if gap <= need else need / gap
        ach = min(1.0, max(0.0, (gap - need) / (cfg.ach_span * need)))
        dist = min(1.0, gap / horizon)
        prox = 1.0 - min(1.0, max(0.0, (gap - need) / horizon))
    return Appraisal(
        gap_m=gap,
        ego_speed_mps=ego,
        approach_speed_mps=v,
        ssd_m=ssd,
        required_gap_m=need,
        imp_goal=imp,
        ach_goal=ach,
        distance=dist,
        speed=min(1.0, v / cfg.v_ref_mps),
        sense_of_reality=cfg.sor_floor + (1.0 - cfg.sor_floor) * conf,
        proximity=prox,
    )
