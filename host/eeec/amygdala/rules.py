"""Driving rules i-iii (Driving Rule Selection Module) and how a rule becomes a Command.

  i.   Low or Very Low fear    -> acceleration in the High range, deceleration in the Low range
  ii.  Medium fear             -> acceleration in the Low range,  deceleration in the High range
  iii. High or Very High fear  -> apply the brake

Rule iv (learned aggressive leader / busy traffic) replaces rule i by rule ii; it
never suppresses rule iii: braking at High fear is a safety rule, not a habit.

Rules i/ii pick the rule's rates and use them in three zones of the gap:
inside the required gap (margin + SSD) they decelerate at the rule's rate; where
the safety goal is fully achieved (AchGoal = 1, or nothing ahead) they track the
cruise speed v_max, capped by the rule's rates; in between they never approach
faster than the obstacle moves away: they hold the speed (only slowing to v_max),
so a vehicle stopped near a stationary obstacle stays stopped, and when the gap
opens (a leader pulling away, faster than `follow_opening_mps`) they follow it,
accelerating toward its speed at the rule's rate (a stopped vehicle behind a
leader that drives off must not wait until the leader is out of sonar range).
Rule iii is the hardware brake (brake = 1), reported with the brake's
deceleration; it is an emergency (no comfort ramps) at Very High fear or when
the gap is inside the required gap.
"""
from __future__ import annotations

from enum import IntEnum

from ..controller import Command
from .config import RulesConfig
from .levels import FearLevel

__all__ = ["Rule", "select_rule", "command_for", "keep_braking"]


class Rule(IntEnum):
    GENTLE = 1     # rule i
    CAUTIOUS = 2   # rule ii
    BRAKE = 3      # rule iii


def select_rule(level: FearLevel, learned: bool) -> Rule:
    """Rule iii at High/Very High always; else rule ii at Medium or in learned mode; else rule i."""
    if level >= FearLevel.HIGH:
        return Rule.BRAKE
    if learned or level == FearLevel.MEDIUM:
        return Rule.CAUTIOUS
    return Rule.GENTLE


def command_for(rule: Rule, level: FearLevel, gap_m: float | None, speed_mps: float,
                required_gap_m: float, ach_goal: float, cfg: RulesConfig, closing_mps: float = 0.0) -> Command:
    """The Command for `rule`; `gap_m` None means nothing seen ahead; `closing_mps` is the
    rate the gap shrinks at (< 0: the obstacle pulls away)."""
    inside = gap_m is not None and gap_m < required_gap_m
    if rule == Rule.BRAKE:
        return Command(accel_mps2=-cfg.brake_decel_mps2, brake=1.0,
                       emergency=level == FearLevel.VERY_HIGH or inside)
    if rule == Rule.GENTLE:
        up, down = cfg.accel_high_mps2, cfg.decel_low_mps2
    else:
        up, down = cfg.accel_low_mps2, cfg.decel_high_mps2
    cruise = (cfg.v_max_mps - speed_mps) / cfg.cruise_time_constant_s
    if inside:
        accel = -down
    elif gap_m is None or ach_goal >= 1.0:
        accel = min(up, max(-down, cruise))
    else:
        accel = max(-down, min(0.0, cruise))
        opening = -closing_mps if closing_mps == closing_mps else 0.0   # NaN: not opening
        if opening > cfg.follow_opening_mps and cruise > 0.0:
            # the obstacle pulls away at `opening` m/s relative to us: follow it up to its speed
            accel = min(up, cruise, opening / cfg.cruise_time_constant_s)
    # A negative target at standstill means "stay stopped" (speed floors at 0); it is
    # kept rather than zeroed so a vehicle crawling below stop_speed still comes to rest.
    return Command(accel_mps2=accel)


def keep_braking(gap_m: float | None, speed_mps: float, required_gap_m: float, cfg: RulesConfig,
                 closing_mps: float = 0.0) -> bool:
    """Whether a brake already applied must stay on although fear fell below High.

    Fear falls with the speed while braking; releasing at half speed inside the
    required gap would roll on toward the obstacle and re-brake (and count as
    High<->Medium switches). So the brake stays until stopped or clear, unless the
    gap is opening faster than `follow_opening_mps` (a leader that braked and drives
    on again): then rule i/ii take over and follow it instead of stopping dead.
    """
    opening = -closing_mps if closing_mps == closing_mps else 0.0   # NaN: not opening
    return (speed_mps > cfg.stop_speed_mps and gap_m is not None and gap_m < required_gap_m
            and not opening > cfg.follow_opening_mps)
