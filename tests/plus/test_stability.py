"""eeec-plus's gap law is string-stable in the regimes it drives: the prototype at 0-3 m/s with its
0.1 s actuation delay, the passenger car (SUMO's platoon) with its parameters and 0.3 s delay."""
import pytest

from eeec.plus import load_plus_params
from eeec.plus.stability import max_gain
from sim_bench.traffic.profiles import load_profile


def test_prototype_is_string_stable_at_every_speed_and_level():
    p = load_plus_params()
    for v in (0.3, 1.0, 2.0, 2.5, 2.9):
        for level in range(5):
            assert max_gain(p, v, level, delay_s=0.1) <= 1.0 + 1e-6, (v, level)


def test_passenger_profile_is_string_stable_and_would_not_be_with_the_idms_a():
    prof = load_profile("passenger")
    p = load_plus_params(prof.controller_overrides("eeec-plus", 25.0))
    delay = prof.vehicle.actuation_delay_s
    for v in (2.5, 8.0, 12.0, 20.0, 24.0):
        for level in range(5):
            assert max_gain(p, v, level, delay) <= 1.0 + 1e-6, (v, level)
    # the check has teeth: with the IDM's a = 1 m/s^2 a slow platoon amplifies
    weak = load_plus_params({**prof.controller_overrides("eeec-plus", 25.0), "max_accel_mps2": 1.0})
    assert max_gain(weak, 2.5, 0, delay) > 1.05


def test_steady_state_gain_is_one():
    assert max_gain(load_plus_params(), 2.0, 2, 0.0) == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("profile", ["prototype", "passenger"])
def test_every_headway_fear_may_hold_is_string_stable(profile):
    """fear_headway holds any T between T_calm and the level's T (it is taken up only as far as the gap
    affords): each of them, with the level's b, is string-stable at the profile's speeds and delay."""
    if profile == "prototype":
        p, delay, speeds = load_plus_params(), 0.1, (0.3, 1.0, 2.0, 2.9)
    else:
        prof = load_profile("passenger")
        p = load_plus_params(prof.controller_overrides("eeec-plus", 25.0))
        delay, speeds = prof.vehicle.actuation_delay_s, (2.5, 12.0, 24.0)
    for level in range(5):
        top = p.headway_calm_s + (p.headway_fear_s - p.headway_calm_s) * level / 4
        for k in range(5):
            t_h = p.headway_calm_s + (top - p.headway_calm_s) * k / 4
            for v in speeds:
                assert max_gain(p, v, level, delay, headway_s=t_h) <= 1.0 + 1e-6, (v, level, t_h)
