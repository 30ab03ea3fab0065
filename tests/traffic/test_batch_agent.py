"""The batch agent makes the decisions n scalar EEECAgents make on the same percepts."""
import math

import numpy as np
import pytest

from eeec.amygdala import EEECAgent
from eeec.amygdala.batch import BatchEEEC
from eeec.amygdala.config import ConfigError, config_from_dict
from eeec.controller import Percept


def _streams(n, steps, seed):
    """Approach / recede / dropout / expressed-fear percept streams, one per agent."""
    rng = np.random.default_rng(seed)
    gap = rng.uniform(0.5, 12.0, n)
    ego = rng.uniform(0.0, 3.0, n)
    out = []
    for k in range(steps):
        closing = rng.normal(0.5, 1.2, n)
        gap = np.clip(gap - closing * 0.033, 0.0, 15.0)
        ego = np.clip(ego + rng.normal(0, 0.1, n), 0.0, 3.5)
        g = np.where(rng.random(n) < 0.05, np.nan, gap)
        af = np.where(rng.random(n) < 0.5, np.nan, rng.random(n))
        conf = rng.uniform(0.3, 1.0, n)
        out.append((g, ego.copy(), closing, conf, af))
    return out


@pytest.mark.parametrize("seed", [1, 2])
def test_batch_matches_scalar_agents_tick_by_tick(seed):
    n, steps = 40, 600
    batch = BatchEEEC(n)
    agents = [EEECAgent() for _ in range(n)]
    levels_seen, learned_seen = set(), False
    for k, (g, ego, closing, conf, af) in enumerate(_streams(n, steps, seed)):
        t = k / 30.0
        d = batch.step(g, ego, closing, t, confidence=conf, ahead_fear=af)
        for i, agent in enumerate(agents):
            p = Percept(front_m=None if math.isnan(g[i]) else float(g[i]), ego_speed_mps=float(ego[i]),
                        closing_speed_mps=float(closing[i]), confidence=float(conf[i]),
                        ahead_fear=None if math.isnan(af[i]) else float(af[i]))
            ref = agent.step(p, t)
            det = ref.details
            assert d.level[i] == det["level"], (k, i)
            assert d.rule[i] == det["rule"], (k, i)
            assert bool(d.learned[i]) == det["learned_mode"], (k, i)
            assert d.fear_intensity[i] == pytest.approx(det["fear_intensity"], abs=1e-12)
            assert d.accel_mps2[i] == pytest.approx(ref.command.accel_mps2, abs=1e-12)
            assert d.brake[i] == ref.command.brake
            assert bool(d.emergency[i]) == ref.command.emergency
            assert min(int(d.switches_in_window[i]), 3) == min(det["switches_in_window"], 3)
        levels_seen.update(int(x) for x in d.level)
        learned_seen |= bool(d.learned.any())
    assert levels_seen == {0, 1, 2, 3, 4}      # the streams exercise every level
    assert learned_seen                         # and rule iv


def test_expressed_fear_raises_fear_only_within_the_horizon():
    b = BatchEEEC(2)
    # both at 2 m/s (required gap 3.2 m, horizon 9 m): one 2.6 m behind its leader, one 12.5 m
    gaps = np.array([2.6, 12.5])
    none = b.step(gaps, np.array([2.0, 2.0]), np.array([0.0, 0.0]), 0.0)
    b.reset()
    warned = b.step(gaps, np.array([2.0, 2.0]), np.array([0.0, 0.0]), 0.0, ahead_fear=np.array([0.9, 0.9]))
    assert warned.fear_intensity[0] > none.fear_intensity[0] + 0.05
    assert warned.level[0] > none.level[0]
    assert warned.fear_intensity[1] == 0.0      # beyond the horizon: the product keeps it calm


def test_batch_refuses_the_intrusion_option_and_time_going_back():
    with pytest.raises(ConfigError, match="intrusion"):
        BatchEEEC(3, config=config_from_dict({"intrusion": {"enabled": True}}))
    b = BatchEEEC(1)
    b.step(np.array([5.0]), np.array([1.0]), np.array([0.0]), 1.0)
    with pytest.raises(ValueError, match="backwards"):
        b.step(np.array([5.0]), np.array([1.0]), np.array([0.0]), 0.5)
