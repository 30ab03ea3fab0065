"""Driving rules i-iii: rule selection and the Command each rule becomes."""
from __future__ import annotations

import pytest
from hypothesis import given, settings, strategies as st

from eeec.approach import simulate
from eeec.amygdala import Config, FearLevel, Rule, command_for, select_rule

R = Config().rules
L = FearLevel


@pytest.mark.parametrize("level, learned, rule", [
    (L.VERY_LOW, False, 1), (L.LOW, False, 1), (L.MEDIUM, False, 2), (L.HIGH, False, 3), (L.VERY_HIGH, False, 3),
    (L.VERY_LOW, True, 2), (L.LOW, True, 2), (L.MEDIUM, True, 2), (L.HIGH, True, 3), (L.VERY_HIGH, True, 3),
])
def test_rule_selection(level, learned, rule):
    assert select_rule(level, learned) == rule


def test_rule_i_accelerates_high_and_decelerates_low():
    # far below the cruise speed with nothing ahead: the rule's full rate
    clear = command_for(Rule.GENTLE, L.LOW, None, 0.5, 3.0, 1.0, R)
    assert clear.accel_mps2 == R.accel_high_mps2 == 1.5 and clear.brake == 0.0
    inside = command_for(Rule.GENTLE, L.LOW, 2.0, 1.0, 3.0, 0.0, R)
    assert inside.accel_mps2 == -R.decel_low_mps2 == -0.9


def test_rule_ii_accelerates_low_and_decelerates_high():
    assert command_for(Rule.CAUTIOUS, L.MEDIUM, None, 1.0, 3.0, 1.0, R).accel_mps2 == R.accel_low_mps2 == 0.9
    assert command_for(Rule.CAUTIOUS, L.MEDIUM, 2.0, 1.0, 3.0, 0.0, R).accel_mps2 == -R.decel_high_mps2 == -1.5


def test_the_rates_are_the_papers_per_tick_values():
    # 0.05 / 0.03 m/s per control tick (one sonar frame, 33 ms apart: 30 per second)
    assert R.accel_high_mps2 == R.decel_high_mps2 == pytest.approx(0.05 * 30)
    assert R.accel_low_mps2 == R.decel_low_mps2 == pytest.approx(0.03 * 30)


def test_between_required_and_comfortable_gap_speed_is_held():
    # gap 5 m, required 3 m, goal not fully achieved: no acceleration toward the obstacle
    assert command_for(Rule.GENTLE, L.LOW, 5.0, 1.0, 3.0, 0.5, R).accel_mps2 == 0.0
    # ... but a car over the cruise speed still slows
    assert command_for(Rule.GENTLE, L.LOW, 5.0, R.v_max_mps + 1, 3.0, 0.5, R).accel_mps2 < 0


def test_cruise_is_tracked_without_overshoot():
    assert command_for(Rule.GENTLE, L.VERY_LOW, None, R.v_max_mps, 3.0, 1.0, R).accel_mps2 == 0.0
    assert command_for(Rule.GENTLE, L.VERY_LOW, None, R.v_max_mps - 0.01, 3.0, 1.0, R).accel_mps2 == pytest.approx(0.01)


def test_crawling_vehicle_inside_the_required_gap_comes_to_rest():
    # below stop_speed the agent still asks to slow, so the crawl ends (speed floors at 0)
    assert command_for(Rule.CAUTIOUS, L.MEDIUM, 1.0, 0.01, 1.5, 0.0, R).accel_mps2 == -R.decel_high_mps2


def test_rule_iii_is_the_hardware_brake():
    c = command_for(Rule.BRAKE, L.HIGH, 5.0, 1.0, 3.0, 0.4, R)
    assert c.brake == 1.0 and c.accel_mps2 == -R.brake_decel_mps2 and not c.emergency
    assert command_for(Rule.BRAKE, L.HIGH, 2.0, 1.0, 3.0, 0.0, R).emergency      # inside the required gap
    assert command_for(Rule.BRAKE, L.VERY_HIGH, 5.0, 1.0, 3.0, 0.4, R).emergency  # Very High fear


@settings(max_examples=25, deadline=None)
@given(st.floats(0.3, 3.0), st.floats(4.0, 15.0))
def test_closed_loop_approach_stops_short_of_the_hazard(make_agent, speed, start):
    # the agent's commands applied with a 3 m/s^2 brake at 30 Hz: no collision up to 3 m/s
    rows = list(simulate(make_agent(), speed, start, hz=30.0, brake_decel=3.0, max_time=60.0))
    last = rows[-1]
    assert last.speed_mps < 1e-9 and last.gap_m > 0.3, (speed, start, last)


@pytest.mark.parametrize("speed", [1.0, 2.0, 3.0])
def test_approach_at_platform_speeds_brakes_at_high_fear_and_stops(make_agent, speed):
    rows = list(simulate(make_agent(), speed, 12.0))
    first_brake = next(r for r in rows if r.brake)
    assert first_brake.rule == 3 and first_brake.level_name in ("High", "Very High")
    assert 1.0 < first_brake.gap_m < 3.5
    assert rows[-1].speed_mps == 0.0 and rows[-1].gap_m > 0.5


def test_brake_is_held_until_stopped(make_agent):
    rows = list(simulate(make_agent(), 3.0, 12.0))
    first_brake = next(i for i, r in enumerate(rows) if r.brake)
    stop = next(i for i, r in enumerate(rows) if r.speed_mps == 0.0)
    assert all(r.brake for r in rows[first_brake:stop])
    # fear fell below High before the stop, the brake stayed on (hold_brake)
    assert any(r.level_name != "High" and r.level_name != "Very High" for r in rows[first_brake:stop])


def test_without_hold_brake_the_stop_is_abandoned_and_resumed(make_agent):
    rows = list(simulate(make_agent(rules={"hold_brake": False}), 3.0, 12.0))
    brakes = [r.brake for r in rows]
    released_while_moving = any(a and not b and r.speed_mps > 0.05 for a, b, r in zip(brakes, brakes[1:], rows[1:]))
    assert released_while_moving
