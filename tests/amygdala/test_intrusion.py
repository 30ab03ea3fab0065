"""Side intrusion (beyond the paper, off by default): a side echo that closes faster than the
ego's own motion raises fear before the front sonar sees anything."""
from __future__ import annotations

import math

import pytest

from eeec.amygdala import EEECAgent
from eeec.amygdala.config import ConfigError, IntrusionConfig, config_from_dict, load_config
from eeec.amygdala.intrusion import IntrusionTracker
from eeec.controller import Percept

V = 2.8                       # ego speed, m/s
H = 30.0                      # side sonar heading, deg
COS = math.cos(math.radians(H))


def _side_stream(range_at, n=12, dt=0.1):
    """Percepts at 30 Hz with nothing ahead and the right sonar fresh every third frame."""
    out = []
    for k in range(n * 3):
        t = k * dt / 3.0
        fresh = k % 3 == 2
        out.append((t, Percept(front_m=None, ego_speed_mps=V, closing_speed_mps=0.0, confidence=0.0,
                               right_m=range_at(t), left_fresh=False, right_fresh=fresh)))
    return out


def test_off_by_default_and_the_paper_agent_ignores_the_side_sonars():
    assert load_config().intrusion.enabled is False
    agent = EEECAgent()
    assert not hasattr(agent, "side_sonar_heading_deg")
    walker = _side_stream(lambda t: 2.4 - (V * COS + 1.0) * t)
    levels = {agent.step(p, t).details["level"] for t, p in walker}
    assert levels == {0}                                      # nothing ahead: Very Low throughout


def test_a_still_object_beside_the_road_is_no_intrusion():
    tr = IntrusionTracker(IntrusionConfig(enabled=True, side_heading_deg=H))
    for t, p in _side_stream(lambda t: 2.4 - V * COS * t):
        assert tr.update(t, V, {"left": None, "right": p.right_m}, {"right": p.right_fresh}) is None


def test_a_pedestrian_walking_toward_the_path_is_an_obstacle_at_its_distance_ahead():
    tr = IntrusionTracker(IntrusionConfig(enabled=True, side_heading_deg=H))
    hits = []
    for t, p in _side_stream(lambda t: 2.4 - (V * COS + 0.8) * t, n=4):
        hit = tr.update(t, V, {"left": None, "right": p.right_m}, {"right": p.right_fresh})
        if hit is not None:
            hits.append((t, hit))
    assert hits, "a walker closing 0.8 m/s faster than the ego's motion is an intruder"
    t0, first = hits[0]
    assert first.side == "right"
    assert first.excess_mps == pytest.approx(0.8, abs=0.05)
    assert t0 <= 0.2                                           # the second fresh ping
    assert first.ahead_m == pytest.approx((2.4 - (V * COS + 0.8) * t0) * COS, abs=0.05)


def test_the_option_raises_fear_and_brakes_where_the_paper_agent_sees_nothing():
    cfg = config_from_dict({"intrusion": {"enabled": True}})
    side, plain = EEECAgent(config=cfg), EEECAgent()
    assert side.side_sonar_heading_deg == cfg.intrusion.side_heading_deg
    assert "intrusion_m" in side.log_columns and "intrusion_m" not in plain.log_columns
    walker = _side_stream(lambda t: 2.0 - (V * COS + 1.0) * t, n=5)
    ds = [side.step(p, t) for t, p in walker]
    dp = [plain.step(p, t) for t, p in walker]
    assert max(d.details["level"] for d in dp) == 0
    assert max(d.details["level"] for d in ds) >= 3            # High or Very High
    assert any(d.command.brake > 0 for d in ds) and not any(d.command.brake > 0 for d in dp)
    assert any(d.details["intrusion_m"] is not None for d in ds)


def test_repeated_side_values_are_not_new_samples():
    tr = IntrusionTracker(IntrusionConfig(enabled=True, side_heading_deg=H))
    # the side value only changes on its own ping; stale repeats in between must not flatten the slope
    for t, p in _side_stream(lambda t: 2.4 - (V * COS + 0.8) * round(t / 0.1) * 0.1, n=4):
        hit = tr.update(t, V, {"right": p.right_m}, {"right": p.right_fresh})
    assert hit is not None and hit.excess_mps == pytest.approx(0.8, abs=0.05)


def test_a_cleared_side_ends_the_intrusion_after_the_hold():
    cfg = IntrusionConfig(enabled=True, side_heading_deg=H, hold_s=0.3)
    tr = IntrusionTracker(cfg)
    for t, p in _side_stream(lambda t: 2.0 - (V * COS + 1.0) * t, n=3):
        tr.update(t, V, {"right": p.right_m}, {"right": p.right_fresh})
    assert tr.update(0.31, V, {"right": None}, {"right": True}) is not None     # held
    assert tr.update(0.31 + cfg.hold_s + 0.05, V, {"right": None}, {"right": True}) is None


@pytest.mark.parametrize("key,value,msg", [
    ("side_heading_deg", 5.0, "intrusion.side_heading_deg = 5.0: must be >= 15.0"),
    ("min_samples", 1, "intrusion.min_samples = 1: must be >= 2"),
    ("enabled", "yes", "intrusion.enabled = 'yes': must be true or false"),
])
def test_bad_intrusion_config_names_the_key(key, value, msg):
    with pytest.raises(ConfigError, match=msg.replace(".", r"\.").replace("(", r"\(")):
        config_from_dict({"intrusion": {key: value}})
