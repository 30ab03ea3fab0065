"""The comparison's metrics on scripted truth with known answers."""
from __future__ import annotations

import pytest

from sim_bench.metrics import run_metrics
from sim_bench.summary import TruthSample


def truth(speeds, gaps=None, lead=None, dt=0.001, brake_from=None):
    out, x = [], 0.0
    for i, v in enumerate(speeds):
        t = i * dt
        x += v * dt
        g = None if gaps is None else gaps[i]
        lv = None if lead is None else lead[i]
        ttc = g / (v - lv) if g is not None and lv is not None and v - lv > 0 and g > 0 else None
        out.append(TruthSample(t, x, v, 0.0, g, lv, ttc, False, 0, 1.0 if brake_from is not None and t >= brake_from
                               else 0.0, True))
    return out


def test_throughput_and_headway_of_steady_following():
    n = 10001                                   # 10 s at 2 m/s, 3 m behind a car at 2 m/s
    m = run_metrics(truth([2.0] * n, [3.0] * n, [2.0] * n), {"collision": False})
    assert m["mean_speed_mps"] == pytest.approx(2.0, rel=1e-3)
    assert m["distance_m"] == pytest.approx(20.0, rel=1e-3)
    assert m["mean_headway_s"] == pytest.approx(1.5, rel=1e-3)
    assert m["ttc_under_1_5_s"] == 0.0 and m["hard_brakes"] == 0 and m["rms_jerk_mps3"] == pytest.approx(0, abs=1e-9)
    assert m["comfort_violation_s"] == 0.0 and m["first_brake_t_s"] is None


def test_a_hard_stop_counts_once_and_breaks_the_comfort_limit():
    dt = 0.001
    speeds = [2.0] * 1000 + [max(0.0, 2.0 - 8.0 * i * dt) for i in range(1000)] + [0.0] * 3000
    m = run_metrics(truth(speeds, brake_from=1.0), {"collision": False})
    assert m["hard_brakes"] == 1
    assert m["comfort_violation_s"] > 0.0           # 8 m/s^2 is an emergency brake, not comfort
    assert m["first_brake_t_s"] == pytest.approx(1.0, abs=0.002)


def test_time_with_ttc_under_1_5_s():
    dt = 0.001
    n = 4001                                        # closing at 1 m/s from 3 m: TTC < 1.5 s in the last 1.5 s of
    gaps = [3.0 - i * dt for i in range(n)]         # the 4 s (the gap runs 3 -> -1, TTC only while gap > 0)
    m = run_metrics(truth([1.0] * n, gaps, [0.0] * n), {"collision": False})
    assert m["ttc_under_1_5_s"] == pytest.approx(1.5, abs=0.01)


def test_the_crash_is_not_a_deceleration():
    """After the first contact the World holds the ego behind the object: that stop is the
    crash. The driving metrics end at the contact."""
    dt = 0.001
    speeds = [2.0] * 2000 + [0.0] * 1000          # at full speed into the object, stopped by it
    samples = truth(speeds)
    for s in samples[2000:]:
        s.collided = True
    m = run_metrics(samples, {"collision": True, "impact_speed_mps": 2.0, "impact_object": "hazard"})
    assert m["collision"] == 1 and m["impact_object"] == "hazard"
    assert m["max_decel_mps2"] == 0.0 and m["hard_brakes"] == 0
    assert m["mean_speed_mps"] == pytest.approx(2.0 * 2.0 / 3.0, rel=1e-2)   # throughput over the whole run


# ------------------------------------------------------------------ severity and comfort (issue 22)

from sim_bench import metrics  # noqa: E402


def test_an_emergency_stop_is_a_hard_brake_to_a_standstill_and_a_slow_down_is_not():
    dt = 0.001
    stop = [2.0] * 1000 + [max(0.0, 2.0 - 8.0 * i * dt) for i in range(1000)] + [0.0] * 1000
    m = run_metrics(truth(stop), {"collision": False})
    assert m["emergency_stops"] == 1 and m["hard_brakes"] == 1
    assert m["approach_speed_mps"] == pytest.approx(2.0)
    assert m["max_jerk_mps3"] > 40.0        # 0 -> -8 m/s^2 within one 0.1 s step, and back
    # hard braking from 2 to 1 m/s, then driving on: a hard brake, no emergency stop
    slow = [2.0] * 1000 + [2.0 - 8.0 * i * dt for i in range(125)] + [1.0] * 2000
    m = run_metrics(truth(slow), {"collision": False})
    assert m["hard_brakes"] == 1 and m["emergency_stops"] == 0
    # a gentle stop is no emergency stop either
    gentle = [2.0] * 1000 + [max(0.0, 2.0 - 1.0 * i * dt) for i in range(2000)] + [0.0] * 1000
    assert run_metrics(truth(gentle), {"collision": False})["emergency_stops"] == 0


def test_the_emergency_stop_counter_ends_an_episode_when_the_ego_accelerates_again():
    import numpy as np

    # hard brake to 0.5 m/s, accelerate, then roll to a stop gently: not an emergency stop
    a = np.array([-6.0, -6.0, 1.0, -0.5, -0.5])
    v = np.array([1.4, 0.8, 0.9, 0.05, 0.0])
    assert metrics.emergency_stops(a, v) == 0
    assert metrics.emergency_stops(np.array([-6.0, -6.0, -1.0]), np.array([1.4, 0.8, 0.05])) == 1


def row(**kw):
    base = {"scenario": "s", "sonar": "nominal", "controller": "c", "seed": 1, "status": "ok", "collision": 0,
            "impact_speed_mps": None, "impact_object": None, "approach_speed_mps": 2.0, "hard_brakes": 0,
            "first_brake_t_s": None}
    return {**base, **kw}


def test_the_ncap_style_score_is_the_relative_speed_reduction():
    assert metrics.ncap_score(row()) == 1.0
    assert metrics.ncap_score(row(collision=1, impact_speed_mps=0.5, approach_speed_mps=2.0)) == pytest.approx(0.75)
    assert metrics.ncap_score(row(collision=1, impact_speed_mps=2.0, approach_speed_mps=2.0)) == 0.0
    assert metrics.ncap_score(row(collision=1, impact_speed_mps=None)) is None
    assert metrics.ncap_score(row(status="error")) is None


def test_the_pedestrian_risk_curve_at_full_scale():
    # Rosen & Sander (2009): 50 km/h at full scale is 50 / 3.6 * K on the platform
    v50 = 50 / 3.6 * metrics.K
    assert metrics.full_scale_kmh(v50) == pytest.approx(50.0)
    r50, r40, r30 = (metrics.pedestrian_fatality_risk(v50 * f) for f in (1.0, 0.8, 0.6))
    assert r50 == pytest.approx(1 / (1 + 2.718281828 ** (6.9 - 4.5)), rel=1e-6)
    assert r50 > 2 * r40 and r50 > 5 * r30        # the abstract's ratios
    assert metrics.fatality_risk(row()) == 0.0
    hit = row(collision=1, impact_speed_mps=v50, impact_object="pedestrian")
    assert metrics.fatality_risk(hit) == pytest.approx(r50)
    assert metrics.fatality_risk({**hit, "impact_object": "target"}) is None   # no curve for vehicles


def test_a_nuisance_brake_is_a_hard_brake_where_the_physical_oracle_never_braked():
    rows = [row(controller="oracle-physical", seed=1), row(controller="oracle-physical", seed=2, first_brake_t_s=3.0),
            row(controller="aeb", seed=1, hard_brakes=2), row(controller="aeb", seed=2, hard_brakes=1),
            row(controller="eeec", seed=1), row(controller="eeec", seed=2, hard_brakes=1),
            row(controller="idm", seed=3, hard_brakes=1)]        # no oracle twin: not counted either way
    got = metrics.nuisance_runs(rows)
    assert got[("s", "nominal", "aeb")] == (1, 1)     # seed 1 only: on seed 2 the oracle braked too
    assert got[("s", "nominal", "eeec")] == (0, 1)
    assert ("s", "nominal", "idm") not in got


def test_counts_per_full_scale_km():
    # 200 m on the platform is 1 km at full scale (K = 0.2)
    assert metrics.per_full_scale_km(3, 1000 * metrics.K) == pytest.approx(3.0)
    assert metrics.per_full_scale_km(3, 0.0) is None
