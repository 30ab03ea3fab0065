"""Appraisal: percept -> six FIS inputs in [0, 1], each moving the fear-raising way."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, settings, strategies as st

from eeec.amygdala import Config, appraise, stopping_sight_distance
from eeec.controller import Percept

CFG = Config().appraisal
INPUTS = ("imp_goal", "ach_goal", "distance", "speed", "sense_of_reality", "proximity")
# +1: rises with danger (closer / faster), -1: falls with danger
DANGER_SIGN = {"imp_goal": +1, "ach_goal": -1, "distance": -1, "speed": +1, "proximity": +1}

gaps = st.floats(0.0, 50.0)
speeds = st.floats(0.0, 20.0)
conf = st.floats(0.0, 1.0)


def _a(gap, v, c=1.0, closing=None):
    return appraise(Percept(gap, v, v if closing is None else closing, c), CFG)


def test_ssd_is_eq2_in_si_units():
    # eq. 2 in feet/mph with t = 2.5 s, a = 11.2 ft/s^2 at 60 mph ...
    v_mph, t, a_ft = 60.0, 2.5, 11.2
    ssd_ft = 1.47 * v_mph * t + 1.075 * v_mph ** 2 / a_ft
    # ... equals v*t + v^2/(2a) in SI (1.47 and 1.075 are the unit conversions, to 1 %)
    v = v_mph * 0.44704
    ssd_m = stopping_sight_distance(v, t, a_ft * 0.3048)
    assert ssd_m == pytest.approx(ssd_ft * 0.3048, rel=0.01)
    assert stopping_sight_distance(2.0, 0.5, 3.0) == pytest.approx(1.0 + 4.0 / 6.0)


@settings(max_examples=80, deadline=None)
@given(gaps, speeds, conf, st.floats(-20.0, 20.0))
def test_inputs_lie_in_unit_interval(g, v, c, closing):
    a = _a(g, v, c, closing)
    for name in INPUTS:
        assert 0.0 <= getattr(a, name) <= 1.0, name


@settings(max_examples=80, deadline=None)
@given(gaps, gaps, speeds, conf)
def test_inputs_move_the_fear_raising_way_as_the_gap_closes(g1, g2, v, c):
    near, far = _a(min(g1, g2), v, c), _a(max(g1, g2), v, c)
    for name, sign in DANGER_SIGN.items():
        assert sign * (getattr(near, name) - getattr(far, name)) >= -1e-12, name


@settings(max_examples=80, deadline=None)
@given(gaps, speeds, speeds, conf)
def test_inputs_move_the_fear_raising_way_as_speed_grows(g, v1, v2, c):
    slow, fast = _a(g, min(v1, v2), c), _a(g, max(v1, v2), c)
    for name, sign in DANGER_SIGN.items():
        assert sign * (getattr(fast, name) - getattr(slow, name)) >= -1e-12, name


def test_required_gap_and_goal_inputs_at_reference_points():
    a = _a(2.0, 2.0)   # required gap = 1.5 + 2*0.5 + 4/6 = 3.17 m > 2 m: cannot stop with margin
    assert a.required_gap_m == pytest.approx(1.5 + 1.0 + 4 / 6)
    assert (a.imp_goal, a.ach_goal, a.proximity) == (1.0, 0.0, 1.0)
    far = _a(100.0, 0.0)
    assert far.ach_goal == 1.0 and far.proximity == 0.0 and far.distance == 1.0 and far.speed == 0.0


def test_closing_speed_counts_when_it_exceeds_own_speed():
    assert _a(5.0, 0.0, closing=2.0).approach_speed_mps == 2.0   # obstacle coming at a stopped car
    assert _a(5.0, 2.0, closing=-1.0).approach_speed_mps == 2.0  # leader pulling away: brick wall
    assert _a(5.0, 0.0, closing=2.0).imp_goal > _a(5.0, 0.0, closing=0.0).imp_goal


def test_confidence_sets_sense_of_reality():
    assert _a(3.0, 1.0, 1.0).sense_of_reality == 1.0
    assert _a(3.0, 1.0, 0.0).sense_of_reality == CFG.sor_floor
    assert _a(3.0, 1.0, float("nan")).sense_of_reality == CFG.sor_floor   # NaN confidence = none
    assert _a(3.0, 1.0, 7.0).sense_of_reality == 1.0


@pytest.mark.parametrize("front", [None, float("nan"), float("inf")])
def test_no_echo_means_nothing_in_range(front):
    a = appraise(Percept(front, 2.0, 2.0), CFG)
    assert a.gap_m is None
    assert (a.imp_goal, a.ach_goal, a.distance, a.proximity) == (0.0, 1.0, 1.0, 0.0)


def test_bad_numbers_never_give_nan():
    for p in (Percept(-1.0, 2.0, 2.0), Percept(1.0, float("nan"), float("nan")),
              Percept(1.0, float("inf"), 0.0), Percept(1e308, 1e300, 1e300), Percept(0.0, -3.0, -3.0)):
        a = appraise(p, CFG)
        assert all(math.isfinite(getattr(a, n)) and 0 <= getattr(a, n) <= 1 for n in INPUTS), p
    assert appraise(Percept(-1.0, 2.0, 2.0), CFG).gap_m == 0.0
    # a lost speed reading is read as the worst case, not as standing still
    assert appraise(Percept(3.0, float("nan"), 0.0), CFG).speed == 1.0
