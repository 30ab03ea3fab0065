"""eeec-plus as a Controller: the paper's thalamus/amygdala appraisal and fear, driving a gap law.

One tick: the nearest object in the path (the front track, or a walker the corner sonars predict
in the lane when the ego gets there) -> the paper's appraisal (six FIS inputs) -> three FIS outputs
-> fear potential and intensity -> level (downward hysteresis) -> rule iv's learner -> fear's T and
b -> the IDM's acceleration -> the stopping-distance guard -> a Command through the platform's
actuator mapping. No I/O and no clock: time is `t`. docs/eeec-plus.md has the equations.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from eeec.amygdala.agent import expressed_floor
from eeec.amygdala.appraisal import appraise
from eeec.amygdala.config import Config, load_config
from eeec.amygdala.fear import FearComputer
from eeec.amygdala.learning import TrafficPatternLearner
from eeec.amygdala.levels import LevelTracker
from eeec.baselines.actuator import ActuatorParams, load_actuator, to_command
from eeec.controller import Decision, Percept
from eeec.fuzzy import load_model, make_engine

from . import gap_law
from .crossing import CrossingPredictor
from .params import EEECPlusParams, load_plus_params

# what governs the command (ctrl_state): the free-road term, the gap term, braking beyond b, the guard
CRUISE, FOLLOW, BRAKE, GUARD = "cruise", "follow", "brake", "guard"

LOG_COLUMNS = (
    "imp_goal", "ach_goal", "distance_in", "speed_in", "sor", "proximity",
    "undesirability", "likelihood", "ig", "fear_potential", "fear_intensity",
    "level", "level_name", "learned_mode", "switches_in_window",
    "gap_m", "lead_speed_mps", "desired_gap_m", "guard_gap_m", "time_headway_s", "comfort_decel_mps2",
    "accel_cmd_mps2", "ctrl_state", "intrusion_m",
)


def governing(a, b, has, guard):
    """Which term the command comes from (works on arrays: the batch twin's ctrl_state codes)."""
    if not isinstance(guard, np.ndarray):
        return 3 if guard else 0 if not has else 2 if a < -b else 1
    return np.where(guard, 3, np.where(~has, 0, np.where(a < -b, 2, 1)))


STATES = (CRUISE, FOLLOW, BRAKE, GUARD)


class EEECPlus:
    name = "eeec-plus"
    closing_estimator = "tracker"     # the percept's closing speed from the shared Kalman tracker
    params_file = "eeec_plus"         # eeec/baselines/data/eeec_plus.toml (eeec config show names it)
    log_columns = LOG_COLUMNS

    def __init__(self, params: EEECPlusParams | None = None, config: Config | None = None, model=None,
                 actuator: ActuatorParams | None = None) -> None:
        self.params = params if params is not None else load_plus_params()
        self.config = config if config is not None else load_config()
        self.model = model if model is not None else load_model()
        self.actuator = actuator or load_actuator()
        self._fear = FearComputer(make_engine(self.model, "fast"), self.config.fear)
        lv, ln = self.config.levels, self.config.learning
        self._levels = LevelTracker(lv.boundaries, lv.hysteresis)
        self._learner = TrafficPatternLearner(ln.window_s, ln.switch_threshold, ln.hold_s)
        self._crossing = CrossingPredictor(self.params)
        # the bench builds the virtual car's side sonars at the front corners from this
        self.side_sonar_heading_deg = self.params.side_heading_deg
        self.guard = False
        self.headway = self.params.headway_calm_s   # fear's headway, as far as the gap has afforded it

    def reset(self) -> None:
        self._levels.reset()
        self._learner.reset()
        self._crossing.reset()
        self.guard = False
        self.headway = self.params.headway_calm_s

    def step(self, percept: Percept, t: float) -> Decision:
        p = self.params
        ego = percept.ego_speed_mps
        # an unknown own speed: plan with the cruise speed (the daemon holds such a vehicle at creep)
        v = max(0.0, ego) if math.isfinite(ego) else p.desired_speed_mps
        front = percept.front_m
        gap = max(0.0, front) if front is not None and math.isfinite(front) else None
        closing = percept.closing_speed_mps
        closing = closing if math.isfinite(closing) else v        # unknown: it may be standing
        walker = self._crossing.update(t, v, {"left": percept.left_m, "right": percept.right_m},
                                       {"left": percept.left_fresh, "right": percept.right_fresh})
        intrusion = None if walker is None else walker.ahead_m
        seen = percept
        if intrusion is not None and (gap is None or intrusion < gap):
            gap, closing = intrusion, v                              # a walker standing in the path
            seen = dataclasses.replace(percept, front_m=gap, closing_speed_mps=closing)
        has = gap is not None
        v_lead = max(0.0, v - closing) if has else v
        a = appraise(seen, self.config.appraisal)
        f = self._fear.compute(a, expressed_floor(percept.ahead_fear, self.config.expression.likelihood_weight))
        level = self._levels.update(f.fear_intensity)
        learned = self._learner.update(level, t)
        frac = float(gap_law.fear_fraction(int(level), learned.learned, p))
        b = float(gap_law.comfort_decel(frac, p))
        t_h = self.headway = float(gap_law.fear_headway(frac, self.headway, v, gap if has else 0.0, v_lead, has, b, p))
        s_star = float(gap_law.desired_gap(v, v_lead, t_h, b, p)) if has else None
        brake_full = self.actuator.brake_full_mps2
        acc = float(gap_law.gap_accel(v, gap if has else 1.0, has, s_star if has else 0.0, p))
        acc = min(p.max_accel_mps2, max(-brake_full, acc))
        d_guard = float(gap_law.guard_distance(v, v_lead, brake_full, p)) if has else None
        self.guard = bool(gap_law.guard_step(self.guard, v, gap if has else 0.0, has, closing,
                                             d_guard if has else 0.0, p))
        if self.guard:
            acc = -brake_full
        state = STATES[int(governing(acc, b, has, self.guard))]
        details: dict[str, Any] = {
            "imp_goal": a.imp_goal, "ach_goal": a.ach_goal, "distance_in": a.distance, "speed_in": a.speed,
            "sor": a.sense_of_reality, "proximity": a.proximity,
            "undesirability": f.undesirability, "likelihood": f.likelihood, "ig": f.ig,
            "fear_potential": f.fear_potential, "fear_intensity": f.fear_intensity,
            "level": int(level), "level_name": level.label,
            "learned_mode": learned.learned, "switches_in_window": learned.switches_in_window,
            "gap_m": gap, "lead_speed_mps": v_lead if has else None, "desired_gap_m": s_star,
            "guard_gap_m": d_guard, "time_headway_s": t_h, "comfort_decel_mps2": b,
            "accel_cmd_mps2": acc, "ctrl_state": state, "intrusion_m": intrusion,
        }
        return Decision(to_command(acc, v, self.actuator, emergency=self.guard), details)
