"""eeec-plus for many vehicles in one call (SUMO traffic): BatchEEEC's appraisal, fear, levels and
rule iv (`BatchEEEC.fear_step`), then the same gap law and guard (gap_law.py) on arrays, and the
platform's actuator mapping vectorised. It makes the decisions n `EEECPlus` controllers make on
the same percepts (a test holds it to that on random inputs). No side sonars in traffic: the
crossing prediction is the scalar controller's alone (its percepts here carry no side ranges).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eeec.amygdala.batch import BatchEEEC
from eeec.amygdala.config import Config
from eeec.baselines.actuator import ActuatorParams, load_actuator

from . import gap_law
from .agent import governing
from .params import EEECPlusParams, load_plus_params

__all__ = ["BatchEEECPlus", "BatchPlusDecision"]


@dataclass(frozen=True)
class BatchPlusDecision:
    accel_mps2: np.ndarray
    brake: np.ndarray            # brake level in [0, 1]
    emergency: np.ndarray        # bool: the guard brakes
    fear_intensity: np.ndarray
    level: np.ndarray
    learned: np.ndarray
    desired_gap_m: np.ndarray    # NaN: nothing ahead
    guard_gap_m: np.ndarray      # NaN: nothing ahead
    state: np.ndarray            # 0 cruise, 1 follow, 2 brake, 3 guard (agent.STATES)


class BatchEEECPlus:
    name = "eeec-plus"

    def __init__(self, n: int, params: EEECPlusParams | None = None, config: Config | None = None, model=None,
                 actuator: ActuatorParams | None = None) -> None:
        self.params = params if params is not None else load_plus_params()
        self.actuator = actuator or load_actuator()
        self._fear = BatchEEEC(n, config=config, model=model)
        self.config = self._fear.config
        self.n = n
        self.guard = np.zeros(n, dtype=bool)
        self.headway = np.full(n, self.params.headway_calm_s)   # fear's headway, as far as the gap afforded it

    def reset(self, which: np.ndarray | slice | None = None) -> None:
        self._fear.reset(which)
        if which is None:
            self.guard = np.zeros(self.n, dtype=bool)
            self.headway = np.full(self.n, self.params.headway_calm_s)
        else:
            self.guard[which] = False
            self.headway[which] = self.params.headway_calm_s

    def step(self, gap_m: np.ndarray, ego_mps: np.ndarray, closing_mps: np.ndarray, t: float,
             confidence: np.ndarray | float = 1.0, ahead_fear: np.ndarray | None = None) -> BatchPlusDecision:
        """One tick of all n at time `t`; `gap_m` NaN = nothing ahead, `closing_mps` NaN = unknown."""
        p, act = self.params, self.actuator
        fs = self._fear.fear_step(gap_m, ego_mps, closing_mps, t, confidence, ahead_fear)
        ego_raw = np.asarray(ego_mps, dtype=float)
        v = np.where(np.isfinite(ego_raw), np.maximum(ego_raw, 0.0), p.desired_speed_mps)
        has, gap = fs.has, fs.g
        closing = np.where(np.isfinite(fs.closing), fs.closing, v)
        v_lead = np.where(has, np.maximum(0.0, v - closing), v)
        frac = gap_law.fear_fraction(fs.level, fs.learned, p)
        b = gap_law.comfort_decel(frac, p)
        t_h = self.headway = gap_law.fear_headway(frac, self.headway, v, gap, v_lead, has, b, p)
        s_star = gap_law.desired_gap(v, v_lead, t_h, b, p)
        bf = act.brake_full_mps2
        acc = gap_law.gap_accel(v, gap, has, np.where(has, s_star, 0.0), p)
        acc = np.minimum(p.max_accel_mps2, np.maximum(-bf, acc))
        d_guard = gap_law.guard_distance(v, v_lead, bf, p)
        self.guard = gap_law.guard_step(self.guard, v, gap, has, closing, np.where(has, d_guard, 0.0), p)
        acc = np.where(self.guard, -bf, acc)
        state = governing(acc, b, has, self.guard)
        # the actuator mapping (baselines.actuator.to_command), vectorised
        coast = np.where(v > 0.0, act.rolling_mps2 + act.coast_mps2_per_mps * v, 0.0)
        level = (-acc - coast) / bf
        braking = self.guard | ((acc < -coast) & (level >= act.min_brake_level))
        brake = np.where(self.guard, 1.0, np.where(braking, np.minimum(1.0, level), 0.0))
        return BatchPlusDecision(accel_mps2=acc, brake=brake, emergency=self.guard.copy(),
                                 fear_intensity=fs.inten, level=fs.level, learned=fs.learned,
                                 desired_gap_m=np.where(has, s_star, np.nan),
                                 guard_gap_m=np.where(has, d_guard, np.nan), state=state)
