"""The batch twin (SUMO) makes the decisions n scalar eeec-plus controllers make on the same percepts."""
import math

import numpy as np
import pytest

from eeec.controller import Percept
from eeec.plus import BatchEEECPlus, EEECPlus


def _streams(n, steps, seed):
    rng = np.random.default_rng(seed)
    gap = rng.uniform(0.3, 8.0, n)
    ego = rng.uniform(0.0, 3.0, n)
    out = []
    for _ in range(steps):
        closing = rng.normal(0.4, 1.0, n)
        closing = np.where(rng.random(n) < 0.03, np.nan, closing)      # unknown closing now and then
        gap = np.clip(gap - np.nan_to_num(closing) * 0.1, 0.0, 10.0)
        ego = np.clip(ego + rng.normal(0, 0.15, n), 0.0, 3.2)
        g = np.where(rng.random(n) < 0.05, np.nan, gap)
        out.append((g, ego.copy(), closing, rng.uniform(0.3, 1.0, n)))
    return out


@pytest.mark.parametrize("seed", [1, 2])
def test_batch_twin_matches_the_scalar_controller_tick_by_tick(seed):
    n, steps = 30, 400
    batch = BatchEEECPlus(n)
    ctl = [EEECPlus() for _ in range(n)]
    states, guards = set(), 0
    for k, (g, ego, closing, conf) in enumerate(_streams(n, steps, seed)):
        t = k * 0.1
        d = batch.step(g, ego, closing, t, confidence=conf)
        for i, c in enumerate(ctl):
            ref = c.step(Percept(front_m=None if math.isnan(g[i]) else float(g[i]), ego_speed_mps=float(ego[i]),
                                 closing_speed_mps=float(closing[i]), confidence=float(conf[i]),
                                 left_m=None, right_m=None), t)
            det = ref.details
            assert d.level[i] == det["level"], (k, i)
            assert d.fear_intensity[i] == pytest.approx(det["fear_intensity"], abs=1e-12)
            assert d.accel_mps2[i] == pytest.approx(ref.command.accel_mps2, abs=1e-9), (k, i)
            assert d.brake[i] == pytest.approx(ref.command.brake, abs=1e-9), (k, i)
            assert bool(d.emergency[i]) == ref.command.emergency, (k, i)
            assert ("cruise", "follow", "brake", "guard")[int(d.state[i])] == det["ctrl_state"], (k, i)
            if det["desired_gap_m"] is None:
                assert math.isnan(d.desired_gap_m[i])
            else:
                assert d.desired_gap_m[i] == pytest.approx(det["desired_gap_m"], abs=1e-9)
        states.update(int(s) for s in d.state)
        guards += int(d.emergency.sum())
    assert states == {0, 1, 2, 3} and guards > 0        # the streams exercise every term and the guard


def test_batch_twin_resets_one_slot_only():
    b = BatchEEECPlus(2)
    b.step(np.array([0.5, 0.5]), np.array([2.5, 2.5]), np.array([2.5, 2.5]), 0.0)
    assert b.guard.all()
    b.reset(np.array([1]))
    assert b.guard.tolist() == [True, False]
