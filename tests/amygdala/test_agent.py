"""EEECAgent: the Controller interface, the run-log details, learned mode and safety."""
from __future__ import annotations

import math

import pytest

from eeec.amygdala import DETAIL_KEYS, EEECAgent
from eeec.controller import Command, Controller, Decision, Percept

REQUIRED = ("imp_goal", "ach_goal", "distance_in", "speed_in", "sor", "proximity", "undesirability",
            "likelihood", "ig", "fear_potential", "fear_intensity", "level", "level_name", "rule",
            "learned_mode", "switches_in_window")


def test_implements_controller(make_agent):
    agent = make_agent()
    assert isinstance(agent, Controller) and agent.name == "eeec"
    d = agent.step(Percept(5.0, 2.0, 2.0), 0.0)
    assert isinstance(d, Decision) and isinstance(d.command, Command)


def test_details_have_the_stable_keys_and_types(make_agent):
    d = make_agent().step(Percept(3.0, 2.0, 2.0, 0.8), 0.0).details
    assert tuple(d) == DETAIL_KEYS and set(REQUIRED) <= set(d)
    for key in REQUIRED[:11]:
        assert isinstance(d[key], float) and 0.0 <= d[key] <= 1.0 and math.isfinite(d[key]), key
    assert isinstance(d["level"], int) and 0 <= d["level"] <= 4
    assert d["level_name"] in ("Very Low", "Low", "Medium", "High", "Very High")
    assert d["rule"] in (1, 2, 3) and type(d["rule"]) is int
    assert type(d["learned_mode"]) is bool and type(d["switches_in_window"]) is int


def test_same_percepts_same_decisions(make_agent):
    percepts = [Percept(12 - 0.1 * i, 2.0, 2.0, 0.9) for i in range(110)]
    runs = []
    for _ in range(2):
        agent = make_agent()
        runs.append([agent.step(p, i / 30).details for i, p in enumerate(percepts)])
    assert runs[0] == runs[1]


def test_nothing_ahead_is_calm_cruising(make_agent):
    d = make_agent().step(Percept(None, 1.0, 0.0, 0.0), 0.0)
    assert d.details["fear_intensity"] == 0.0 and d.details["rule"] == 1
    assert d.command.accel_mps2 > 0 and d.command.brake == 0.0


def test_high_fear_brakes(make_agent):
    d = make_agent().step(Percept(1.5, 3.0, 3.0), 0.0)
    assert d.details["level"] >= 3 and d.details["rule"] == 3
    assert d.command.brake == 1.0 and d.command.emergency


def _oscillate(agent, seconds, t0=0.0):
    """A leader braking and pulling away: the gap swings between High and Medium fear."""
    out, t = [], t0
    while t < t0 + seconds:
        gap = 1.8 if int(t / 0.5) % 2 == 0 else 3.6
        out.append(agent.step(Percept(gap, 2.0, 2.0), t).details)
        t += 1 / 30
    return out, t


def test_learned_mode_never_suppresses_the_brake(make_agent):
    agent = make_agent()
    trace, t = _oscillate(agent, 6.0)
    assert trace[-1]["learned_mode"] and trace[-1]["switches_in_window"] >= 4
    learned = [d for d in trace if d["learned_mode"]]
    assert any(d["level"] >= 3 for d in learned)
    assert all(d["rule"] == 3 for d in learned if d["level"] >= 3)
    # calm traffic afterwards: rule ii is held, not rule i ...
    calm = agent.step(Percept(20.0, 2.0, 2.0), t)
    assert calm.details["level"] <= 1 and calm.details["learned_mode"] and calm.details["rule"] == 2
    # ... until hold_s after the last switch
    later = agent.step(Percept(20.0, 2.0, 2.0), t + agent.config.learning.hold_s + 0.1)
    assert not later.details["learned_mode"] and later.details["rule"] == 1


def test_reset_forgets_the_learned_pattern(make_agent):
    agent = make_agent()
    trace, t = _oscillate(agent, 6.0)
    assert trace[-1]["learned_mode"]
    agent.reset()
    d = agent.step(Percept(20.0, 2.0, 2.0), 0.0).details
    assert not d["learned_mode"] and d["switches_in_window"] == 0 and d["rule"] == 1


def test_config_changes_behaviour(make_agent):
    # a hair-trigger learner learns from one brake event
    agent = make_agent(learning={"switch_threshold": 1, "hold_s": 1.0})
    agent.step(Percept(3.6, 2.0, 2.0), 0.0)
    d = agent.step(Percept(1.8, 2.0, 2.0), 0.1).details
    assert d["learned_mode"] and d["rule"] == 3


def test_reference_backend_gives_the_same_decisions(model):
    fast, ref = EEECAgent(model=model), EEECAgent(model=model, backend="skfuzzy")
    for i, gap in enumerate((10.0, 6.0, 4.0, 2.5, 1.5)):
        a, b = fast.step(Percept(gap, 2.0, 2.0), i * 0.1), ref.step(Percept(gap, 2.0, 2.0), i * 0.1)
        assert b.details["fear_intensity"] == pytest.approx(a.details["fear_intensity"], abs=0.02)


def test_default_construction_uses_shipped_model_and_config():
    agent = EEECAgent()
    assert agent.backend == "fast" and agent.model.name == "eeec-table2"
    with pytest.raises(ValueError):
        EEECAgent(backend="matlab")
