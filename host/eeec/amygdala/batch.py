"""Many EEEC agents stepped in one call: the fast backend's batch mode.

`BatchEEEC(n)` holds the state of n independent `EEECAgent`s (level with hysteresis,
traffic-pattern learner, held brake) in arrays and steps all of them at once: the
appraisal, the three fuzzy systems (`FastEngine` array mode), Fear-Potential and
Intensity, levels, rule iv and rules i-iii, vectorised with numpy. It makes the same
decisions as n scalar agents fed the same percepts (a test checks it tick by tick);
that is what lets SUMO traffic with a thousand EEEC vehicles run at 10 Hz on one core.

Not covered: the side-intrusion option (no side sonars in traffic); a config that
enables it is refused.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fuzzy import load_model, make_engine

from .config import Config, ConfigError, load_config
from .fear import SYSTEMS, stretch_range
from .levels import FearLevel

__all__ = ["BatchEEEC", "BatchDecision"]

# switch times kept per vehicle for rule iv's window; the learned decision needs only the
# last `switch_threshold`, the reported count saturates at this
_SWITCH_SLOTS = 32
_V_CAP = 1.0e6


@dataclass(frozen=True)
class BatchDecision:
    """One tick of n agents; each field an array of length n (what Decision.details holds)."""

    accel_mps2: np.ndarray
    brake: np.ndarray            # 0 or 1
    emergency: np.ndarray        # bool
    fear_intensity: np.ndarray
    fear_potential: np.ndarray
    level: np.ndarray            # int 0..4
    rule: np.ndarray             # int 1..3
    learned: np.ndarray          # bool
    switches_in_window: np.ndarray
    undesirability: np.ndarray
    likelihood: np.ndarray
    ig: np.ndarray
    required_gap_m: np.ndarray


@dataclass(frozen=True)
class BatchFear:
    """The appraisal and fear of one tick of n agents (arrays of length n)."""

    has: np.ndarray              # an object ahead
    g: np.ndarray                # its gap (1.0 where none)
    ego: np.ndarray              # own speed used
    closing: np.ndarray          # closing speed as given (NaN kept)
    need: np.ndarray             # required gap (margin + SSD)
    ach: np.ndarray
    u: np.ndarray
    lk: np.ndarray
    ig: np.ndarray
    pot: np.ndarray
    inten: np.ndarray
    level: np.ndarray
    learned: np.ndarray
    in_window: np.ndarray
    imp: np.ndarray
    dist: np.ndarray
    speed: np.ndarray
    sor: np.ndarray
    prox: np.ndarray


class BatchEEEC:
    name = "eeec"

    def __init__(self, n: int, config: Config | None = None, model=None) -> None:
        if n < 0:
            raise ValueError(f"BatchEEEC: n = {n}: must be >= 0")
        self.config = config if config is not None else load_config()
        if self.config.intrusion.enabled:
            raise ConfigError("intrusion.enabled = true: the batch agent has no side sonars (use EEECAgent)")
        self.model = model if model is not None else load_model()
        self.engine = make_engine(self.model, "fast")
        fear = self.config.fear
        systems = [self.model.system(s) for s in SYSTEMS]
        ranges = [stretch_range(s) if fear.stretch_outputs else s.output.universe for s in systems]
        self._stretch = [(lo, 1.0 / (hi - lo)) for lo, hi in ranges]
        self._bounds = np.asarray(self.config.levels.boundaries, dtype=float)
        self.n = n
        self.reset()

    def reset(self, which: np.ndarray | slice | None = None) -> None:
        """Forget the history of all agents, or of those `which` selects."""
        if which is None:
            n = self.n
            self.level = np.zeros(n, dtype=np.int64)
            self.braking = np.zeros(n, dtype=bool)
            self.prev_side = np.full(n, -1, dtype=np.int64)
            self.switch_t = np.full((n, _SWITCH_SLOTS), -np.inf)
            self.switch_next = np.zeros(n, dtype=np.int64)
            self.learned_until = np.full(n, -np.inf)
            self._last_t = None
            return
        self.level[which] = 0
        self.braking[which] = False
        self.prev_side[which] = -1
        self.switch_t[which] = -np.inf
        self.switch_next[which] = 0
        self.learned_until[which] = -np.inf

    def _stretched(self, k: int, y: np.ndarray) -> np.ndarray:
        lo, inv = self._stretch[k]
        return np.clip((y - lo) * inv, 0.0, 1.0)

    def step(self, gap_m: np.ndarray, ego_mps: np.ndarray, closing_mps: np.ndarray, t: float,
             confidence: np.ndarray | float = 1.0, ahead_fear: np.ndarray | None = None) -> BatchDecision:
        """One tick for all n agents at time `t`. `gap_m` NaN = no valid echo (Percept.front_m
        None); `ahead_fear` NaN = nothing expressed ahead (Percept.ahead_fear None)."""
        fs = self.fear_step(gap_m, ego_mps, closing_mps, t, confidence, ahead_fear)
        return self._rules(fs, t)

    def fear_step(self, gap_m: np.ndarray, ego_mps: np.ndarray, closing_mps: np.ndarray, t: float,
                  confidence: np.ndarray | float = 1.0, ahead_fear: np.ndarray | None = None) -> "BatchFear":
        """The appraisal, fear, levels and rule iv of one tick (what eeec-plus's batch twin uses too)."""
        if not np.isfinite(t):
            raise ValueError(f"batch time t = {t!r}: must be finite")
        if self._last_t is not None and t < self._last_t:
            raise ValueError(f"batch time went backwards: t = {t!r} after {self._last_t!r}")
        self._last_t = t
        cfg = self.config
        ac, rc = cfg.appraisal, cfg.rules
        n = self.n
        gap = np.asarray(gap_m, dtype=float)
        has = np.isfinite(gap)
        g = np.where(has, np.maximum(gap, 0.0), 1.0)          # 1.0: a placeholder where nothing is seen
        ego = np.asarray(ego_mps, dtype=float)
        ego = np.clip(np.where(np.isfinite(ego), ego, ac.v_ref_mps), 0.0, _V_CAP)
        closing = np.asarray(closing_mps, dtype=float)
        v = np.minimum(np.maximum(ego, np.where(np.isfinite(closing), closing, 0.0)), _V_CAP)
        conf = np.broadcast_to(np.asarray(confidence, dtype=float), (n,))
        conf = np.where(np.isnan(conf), 0.0, np.clip(conf, 0.0, 1.0))

        # appraisal (appraisal.appraise, vectorised)
        need = ac.margin_m + v * ac.reaction_time_s + v * v / (2.0 * ac.decel_mps2)
        imp = np.where(has, np.where(g <= need, 1.0, need / np.maximum(g, 1e-300)), 0.0)
        ach = np.where(has, np.clip((g - need) / (ac.ach_span * need), 0.0, 1.0), 1.0)
        dist = np.where(has, np.minimum(1.0, g / ac.horizon_m), 1.0)
        prox = np.where(has, 1.0 - np.clip((g - need) / ac.horizon_m, 0.0, 1.0), 0.0)
        speed = np.minimum(1.0, v / ac.v_ref_mps)
        sor = ac.sor_floor + (1.0 - ac.sor_floor) * conf

        # the three systems and f_F (fear.FearComputer)
        ev = self.engine.evaluate
        u = ev("undesirability", imp, ach)
        lk = ev("likelihood", dist, speed)
        ig = ev("ig", sor, prox)
        ls = self._stretched(1, lk)
        if ahead_fear is not None:
            af = np.asarray(ahead_fear, dtype=float)
            floor = np.where(np.isnan(af), 0.0, cfg.expression.likelihood_weight * np.clip(af, 0.0, 1.0))
            ls = np.maximum(ls, floor)
        lift = cfg.fear.lift
        pot = ((1.0 - (1.0 - self._stretched(0, u)) ** lift) * (1.0 - (1.0 - ls) ** lift)
               * (1.0 - (1.0 - self._stretched(2, ig)) ** lift))
        thr = cfg.fear.threshold
        inten = np.where(pot > thr, pot - thr, 0.0)

        # levels with downward hysteresis (levels.LevelTracker)
        raw = np.searchsorted(self._bounds, inten, side="right")
        down = raw < self.level
        if down.any():
            up_to = np.searchsorted(self._bounds, inten + cfg.levels.hysteresis, side="right")
            raw = np.where(down, np.minimum(self.level, up_to), raw)
        level = raw
        self.level = level

        # rule iv (learning.TrafficPatternLearner)
        lc = cfg.learning
        side = np.where(level >= FearLevel.HIGH, 2, np.where(level == FearLevel.MEDIUM, 1, 0))
        prev = self.prev_side
        switched = ((side == 1) & (prev == 2)) | ((side == 2) & (prev == 1))
        self.prev_side = side
        if switched.any():
            rows = np.nonzero(switched)[0]
            self.switch_t[rows, self.switch_next[rows] % _SWITCH_SLOTS] = t
            self.switch_next[rows] += 1
        in_window = np.count_nonzero(self.switch_t > t - lc.window_s, axis=1)
        newly = switched & (in_window >= lc.switch_threshold)
        self.learned_until = np.where(newly, t + lc.hold_s, self.learned_until)
        learned = t < self.learned_until
        return BatchFear(has=has, g=g, ego=ego, closing=closing, need=need, ach=ach, u=u, lk=lk, ig=ig, pot=pot,
                         inten=inten, level=level, learned=learned, in_window=in_window,
                         imp=imp, dist=dist, speed=speed, sor=sor, prox=prox)

    def _rules(self, fs: "BatchFear", t: float) -> BatchDecision:
        """Rules i-iii (rules.select_rule, keep_braking, command_for), vectorised."""
        rc = self.config.rules
        has, g, ego, closing, need, ach = fs.has, fs.g, fs.ego, fs.closing, fs.need, fs.ach
        level, learned, in_window = fs.level, fs.learned, fs.in_window
        u, lk, ig, pot, inten = fs.u, fs.lk, fs.ig, fs.pot, fs.inten
        rule = np.where(level >= FearLevel.HIGH, 3, np.where(learned | (level == FearLevel.MEDIUM), 2, 1))
        opening = np.where(np.isnan(closing), 0.0, -closing)
        inside = has & (g < need)
        if rc.hold_brake:
            keep = self.braking & (ego > rc.stop_speed_mps) & inside & ~(opening > rc.follow_opening_mps)
            rule = np.where(keep, 3, rule)
        brake = rule == 3
        self.braking = brake
        up = np.where(rule == 1, rc.accel_high_mps2, rc.accel_low_mps2)
        dn = np.where(rule == 1, rc.decel_low_mps2, rc.decel_high_mps2)
        cruise = (rc.v_max_mps - ego) / rc.cruise_time_constant_s
        free = np.minimum(up, np.maximum(-dn, cruise))
        follow = np.maximum(-dn, np.minimum(0.0, cruise))
        pull = (opening > rc.follow_opening_mps) & (cruise > 0.0)
        follow = np.where(pull, np.minimum(np.minimum(up, cruise), opening / rc.cruise_time_constant_s), follow)
        accel = np.where(inside, -dn, np.where(~has | (ach >= 1.0), free, follow))
        accel = np.where(brake, -rc.brake_decel_mps2, accel)
        emergency = brake & ((level == FearLevel.VERY_HIGH) | inside)
        return BatchDecision(accel_mps2=accel, brake=brake.astype(float), emergency=emergency,
                             fear_intensity=inten, fear_potential=pot, level=level, rule=rule, learned=learned,
                             switches_in_window=in_window, undesirability=u, likelihood=lk, ig=ig,
                             required_gap_m=need)
