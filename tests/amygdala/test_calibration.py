"""Calibration against the prototype's fear test (paper section 6 A).

A vehicle at 1-3 m/s approaching a stationary hazard felt Very Low fear near
10 m, Low below 6 m, Medium at 4 m and (very) high at 2 m. With the shipped
defaults, a scripted constant-speed approach from 12 m at 30 Hz must show the
levels in that order, never going back down, and first enter Low, Medium and
High at the paper's 6, 4 and 2 m within +-40 % at 1 and 3 m/s (the faster
vehicle fears earlier, the slower later) and within +-10 % at 2 m/s. (Measured: see docs/appraisal.md.)
"""
from __future__ import annotations

import pytest
from hypothesis import given, settings, strategies as st

from eeec.amygdala import FearLevel

PAPER = {FearLevel.LOW: 6.0, FearLevel.MEDIUM: 4.0, FearLevel.HIGH: 2.0}


@pytest.fixture(scope="module")
def agent(model):
    from eeec.amygdala import EEECAgent
    return EEECAgent(model=model)


@pytest.mark.parametrize("speed", [1.0, 2.0, 3.0])
def test_levels_appear_in_order_as_the_gap_closes(agent, approach, speed):
    trace = approach(agent, speed)
    levels = [d["level"] for _, d in trace]
    assert levels == sorted(levels), "a level went back down during a steady approach"
    seen = list(dict.fromkeys(levels))
    assert seen[:4] == [0, 1, 2, 3]
    far = [d["level"] for gap, d in trace if gap >= 8.0]
    assert set(far) == {FearLevel.VERY_LOW}


@pytest.mark.parametrize("speed, tolerance", [(1.0, 0.40), (2.0, 0.10), (3.0, 0.40)])
def test_first_entry_distances_match_the_prototype(agent, approach, entries, speed, tolerance):
    first = entries(approach(agent, speed))
    for level, paper_m in PAPER.items():
        assert first[level] == pytest.approx(paper_m, rel=tolerance), (level.label, first[level])


def test_faster_approach_fears_earlier(agent, approach, entries):
    at = {v: entries(approach(agent, v)) for v in (1.0, 3.0)}
    for level in PAPER:
        assert at[3.0][level] >= at[1.0][level]


@settings(max_examples=15, deadline=None)
@given(st.floats(0.3, 4.0), st.floats(0.3, 1.0))
def test_any_steady_approach_raises_levels_monotonically(agent, approach, speed, confidence):
    # the hysteresis (0.05) exceeds the FIS ripple on the platform's speeds (0.033)
    from eeec.controller import Percept
    agent.reset()
    gap, t, last = 12.0, 0.0, 0
    while gap > 0.2:
        level = agent.step(Percept(gap, speed, speed, confidence), t).details["level"]
        assert level >= last
        last, gap, t = level, gap - speed / 30.0, t + 1 / 30.0
    assert last >= FearLevel.MEDIUM
