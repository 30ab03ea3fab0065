"""EEEC_Agent: the artificial amygdala as a `eeec.controller.Controller`.

One tick: appraise the percept (six FIS inputs) -> three FIS outputs -> fear
potential and intensity -> level (with downward hysteresis) -> traffic-pattern
learner (rule iv) -> driving rule i/ii/iii (a started brake is held while still
moving inside the required gap) -> Command. No I/O and no clock: time
comes only from `t`, so a run is reproducible from its percepts.
"""
from __future__ import annotations

import dataclasses
from typing import Any

from ..controller import Decision, Percept
from ..fuzzy import load_model, make_engine
from .appraisal import appraise
from .config import Config, load_config
from .fear import FearComputer
from .intrusion import IntrusionTracker
from .learning import TrafficPatternLearner
from .levels import LevelTracker
from .rules import Rule, command_for, keep_braking, select_rule

__all__ = ["EEECAgent", "DETAIL_KEYS", "expressed_floor"]

# The stable keys of Decision.details (run logs rely on them), in log order.
DETAIL_KEYS = (
    "imp_goal", "ach_goal", "distance_in", "speed_in", "sor", "proximity",
    "undesirability", "likelihood", "ig", "fear_potential", "fear_intensity",
    "level", "level_name", "rule", "learned_mode", "switches_in_window",
    "gap_m", "approach_speed_mps", "ssd_m", "required_gap_m",
)


def expressed_floor(ahead_fear: float | None, weight: float) -> float:
    """The Likelihood floor the fear expressed ahead gives (0 when none or not a number)."""
    if ahead_fear is None or not ahead_fear == ahead_fear:
        return 0.0
    return weight * min(1.0, max(0.0, ahead_fear))


class EEECAgent:
    name = "eeec"
    # what the run log records of it (its fear internals; eeec.runlog.EEEC_COLUMNS)
    log_columns = DETAIL_KEYS[:DETAIL_KEYS.index("switches_in_window") + 1]

    def __init__(self, config: Config | None = None, model=None, backend: str = "fast") -> None:
        """`model`: an `eeec.fuzzy` Model (None = the shipped default);
        `backend`: "fast" (the control loop) or "skfuzzy" (the slow reference)."""
        self.config = config if config is not None else load_config()
        self.model = model if model is not None else load_model()
        self.backend = backend
        self._fear = FearComputer(make_engine(self.model, backend), self.config.fear)
        lv, ln = self.config.levels, self.config.learning
        self._levels = LevelTracker(lv.boundaries, lv.hysteresis)
        self._learner = TrafficPatternLearner(ln.window_s, ln.switch_threshold, ln.hold_s)
        self._braking = False
        ic = self.config.intrusion
        self._intrusion = IntrusionTracker(ic) if ic.enabled else None
        if ic.enabled:
            # the side sonars' layout the option assumes: the bench builds the virtual car from it
            self.side_sonar_heading_deg = ic.side_heading_deg
            self.log_columns = type(self).log_columns + ("intrusion_m",)

    def reset(self) -> None:
        self._levels.reset()
        self._learner.reset()
        self._braking = False
        if self._intrusion is not None:
            self._intrusion.reset()

    def _with_intrusion(self, percept: Percept, t: float) -> tuple[Percept, float | None]:
        """The percept the appraisal sees: the front gap, or nearer, an object walking into the path."""
        hit = self._intrusion.update(t, percept.ego_speed_mps, {"left": percept.left_m, "right": percept.right_m},
                                     {"left": percept.left_fresh, "right": percept.right_fresh})
        if hit is None or (percept.front_m is not None and percept.front_m <= hit.ahead_m):
            return percept, None if hit is None else hit.ahead_m
        v = percept.ego_speed_mps
        return dataclasses.replace(percept, front_m=hit.ahead_m, closing_speed_mps=v,
                                   confidence=max(percept.confidence, self.config.intrusion.confidence)), hit.ahead_m

    def step(self, percept: Percept, t: float) -> Decision:
        cfg = self.config
        intrusion_m = None
        if self._intrusion is not None:
            percept, intrusion_m = self._with_intrusion(percept, t)
        a = appraise(percept, cfg.appraisal)
        f = self._fear.compute(a, expressed_floor(percept.ahead_fear, cfg.expression.likelihood_weight))
        level = self._levels.update(f.fear_intensity)
        learned = self._learner.update(level, t)
        rule = select_rule(level, learned.learned)
        if self._braking and cfg.rules.hold_brake and keep_braking(a.gap_m, a.ego_speed_mps, a.required_gap_m, cfg.rules,
                                                                 percept.closing_speed_mps):
            rule = Rule.BRAKE
        self._braking = rule == Rule.BRAKE
        command = command_for(rule, level, a.gap_m, a.ego_speed_mps, a.required_gap_m, a.ach_goal, cfg.rules,
                              closing_mps=percept.closing_speed_mps)
        details: dict[str, Any] = {
            "imp_goal": a.imp_goal,
            "ach_goal": a.ach_goal,
            "distance_in": a.distance,
            "speed_in": a.speed,
            "sor": a.sense_of_reality,
            "proximity": a.proximity,
            "undesirability": f.undesirability,
            "likelihood": f.likelihood,
            "ig": f.ig,
            "fear_potential": f.fear_potential,
            "fear_intensity": f.fear_intensity,
            "level": int(level),
            "level_name": level.label,
            "rule": int(rule),
            "learned_mode": learned.learned,
            "switches_in_window": learned.switches_in_window,
            "gap_m": a.gap_m,
            "approach_speed_mps": a.approach_speed_mps,
            "ssd_m": a.ssd_m,
            "required_gap_m": a.required_gap_m,
        }
        if self._intrusion is not None:
            details["intrusion_m"] = intrusion_m
        return Decision(command=command, details=details)
