"""SUMO's platoon (10 followers, the leader 25 -> 12 m/s at 3 m/s^2) driven by eeec-plus's batch twin:
string-stable by the traffic page's rule (every step ratio <= 1.001), and not with fear's headway
applied at once (the law before the fix: T(f) whatever the gap, 1.10 on these seeds)."""
import pytest

from eeec.plus import gap_law
from sim_bench.traffic.cosim import RunOptions, run
from sim_bench.traffic.scenarios import load_scenario

pytestmark = pytest.mark.slow


def _platoon(seed):
    return run(load_scenario("platoon"), RunOptions(controller="eeec-plus", seed=seed, record=False)).summary


@pytest.mark.parametrize("seed", [1, 4])     # a tuning seed (1-3) and an evaluation seed (4-10)
def test_the_platoon_is_string_stable_without_collision_or_hard_braking(seed):
    s = _platoon(seed)
    pl = s["platoon"]
    assert pl["string_stable"] and pl["max_step_ratio"] <= 1.001, pl
    assert pl["amplification_last"] < 0.5, pl            # the last follower drops less than half the leader's
    assert s["collisions"] == 0
    assert s["max_decel_controlled_mps2"] < 3.0           # b-scale braking, far from the 8 m/s^2 brake


def test_fears_headway_applied_at_once_amplifies_down_the_platoon(monkeypatch):
    monkeypatch.setattr(gap_law, "fear_headway", lambda frac, held, v, gap, v_lead, has, b, p: gap_law.headway(frac, p))
    pl = _platoon(1)["platoon"]
    assert not pl["string_stable"] and pl["max_step_ratio"] > 1.05, pl
