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
