"""The traffic sensor: the bench's sonar model's outcomes, and a radar, vectorised."""
import numpy as np
import pytest

from sim_bench.sonar import SonarParams
from sim_bench.traffic.profiles import load_profile
from sim_bench.traffic.sensing import SensorArray, sonar_spec


def _sonar(n=4000, seed=1):
    return SensorArray(load_profile("prototype").sensor, n, np.random.default_rng(seed))


def test_sonar_uses_the_bench_sonar_models_noise_and_dropouts():
    spec = load_profile("prototype").sensor
    sp = sonar_spec(spec)
    bench = SonarParams()
    assert (sp.noise_sd_m, sp.noise_rel, sp.dropout_prob, sp.resolution_m) == (
        bench.noise_sd_m, bench.noise_rel, bench.dropout_prob, bench.resolution_m)
    s = _sonar()
    n = s.n
    gap = np.full(n, 3.0)
    pc = s.update(0.0, gap, np.zeros(n), np.zeros(n))
    ok = np.isfinite(pc.front_m)
    assert 0.97 < ok.mean() < 1.0                    # 1 % dropouts, nothing to bridge on the first ping
    err = pc.front_m[ok] - 3.0
    assert np.std(err) == pytest.approx(bench.noise_sd_m + bench.noise_rel * 3.0, rel=0.1)


def test_sonar_far_is_a_clear_road_and_the_blind_zone_reads_zero():
    s = _sonar(3)
    pc = s.update(0.0, np.array([np.nan, 6.0, 0.005]), np.zeros(3), np.ones(3))
    assert np.isnan(pc.front_m[0]) and np.isnan(pc.front_m[1])     # no leader / beyond the 5 m range
    assert pc.front_m[2] == 0.0                                     # too close: a gap of 0, never clear
    assert s.counts["too_close"] == 1 and s.counts["out_of_range"] == 2


def test_a_lost_echo_is_bridged_for_hold_s_then_dropped():
    spec = load_profile("prototype").sensor
    s = SensorArray(spec, 1, np.random.default_rng(3))
    t = 0.0
    s.update(t, np.array([4.0]), np.array([1.0]), np.array([1.0]))
    s.update(t + spec.period_s, np.array([3.9]), np.array([1.0]), np.array([1.0]))
    s.dropout = 1.0                                  # from now on every ping is lost
    pc = s.update(t + 2 * spec.period_s, np.array([3.8]), np.array([1.0]), np.array([1.0]))
    assert pc.confidence[0] == 0.5 and 3.7 < pc.front_m[0] < 3.9    # predicted from the closing speed
    pc = s.update(t + 2 * spec.period_s + spec.hold_s + 0.2, np.array([3.5]), np.array([1.0]), np.array([1.0]))
    assert np.isnan(pc.front_m[0])


def test_sonar_closing_speed_follows_the_range_rate():
    spec = load_profile("prototype").sensor
    s = SensorArray(spec, 1, np.random.default_rng(5))
    s.dropout = 0.0
    gap = 4.5
    for k in range(40):
        pc = s.update(k * spec.period_s, np.array([gap]), np.array([1.0]), np.array([1.0]))
        gap -= 1.0 * spec.period_s
    assert pc.closing_mps[0] == pytest.approx(1.0, abs=0.15)


def test_radar_measures_the_closing_speed():
    s = SensorArray(load_profile("passenger").sensor, 2000, np.random.default_rng(2))
    pc = s.update(0.0, np.full(2000, 80.0), np.full(2000, 5.0), np.full(2000, 20.0))
    ok = np.isfinite(pc.front_m)
    assert np.mean(pc.closing_mps[ok]) == pytest.approx(5.0, abs=0.02)
    assert np.isnan(s.update(1.0, np.full(2000, 200.0), np.zeros(2000), np.zeros(2000)).front_m).all()
