"""The Euro NCAP CCR scenarios are generated from sim_bench.ncap and start as the protocol says."""
from __future__ import annotations

import pytest

from sim_bench import ncap
from sim_bench.scenario import load_scenario


def test_shipped_files_are_what_the_generator_writes():
    for name, text in ncap.files().items():
        assert (ncap.OUT / f"{name}.toml").read_text() == text, f"{name}.toml: run python -m sim_bench.ncap"


def test_scaling_keeps_ttc_and_headway():
    assert ncap.speed(50) == pytest.approx(50 / 3.6 * ncap.K, abs=1e-4)
    for seed in range(1, 6):
        w = load_scenario("comparison/ccrs").build(seed)
        tgt = w.user("target")
        gap = tgt.box().x_rear - w.ego.x
        assert gap / w.ego.v == pytest.approx(ncap.START_TTC_S)                  # stationary target: TTC 4 s
        w = load_scenario("comparison/ccrm").build(seed)
        tgt = w.user("target")
        assert (tgt.box().x_rear - w.ego.x) / (w.ego.v - tgt.speed_mps) == pytest.approx(ncap.START_TTC_S)
    w = load_scenario("comparison/ccrb_12m").build(1)
    gap = w.user("target").box().x_rear - w.ego.x
    # the protocol's 12 m at 50 km/h is a 0.86 s headway; scaled, the same headway
    assert gap / w.ego.v == pytest.approx(12.0 / (50 / 3.6), rel=1e-3)


def test_ccrb_target_brakes_to_a_stop_at_the_drawn_deceleration():
    decels = set()
    for seed in range(1, 9):
        w = load_scenario("comparison/ccrb_12m").build(seed)
        tgt = w.user("target")
        decels.add(tgt.decel)
        v0 = tgt.speed_mps
        for _ in range(int(ncap.CCRB_BRAKE_AT_S / 0.001) + 100):
            w.step(0.001)
        assert tgt.speed_mps == pytest.approx(v0 - tgt.decel * 0.1, abs=0.01)
    assert decels == set(ncap.CCRB_DECELS_MPS2)


def test_cut_out_reveals_the_stopped_car():
    w = load_scenario("comparison/cut_out").build(1)
    names = []
    for _ in range(4000):
        st = w.step(0.001)
        names.append(st.lead)
    assert names[0] == "leader" and names[-1] == "stopped_car"


def test_ghost_echoes_only_when_asked_and_never_beyond_the_truth():
    import numpy as np

    from sim_bench.sonar import Box, SonarArray, SonarParams, SonarStatus

    box = Box(3.0, 3.3, -0.2, 0.2)
    plain = SonarArray(SonarParams(dropout_prob=0.0))
    ghosty = SonarArray(SonarParams(dropout_prob=0.0, ghost_prob=0.3))
    rng1, rng2 = np.random.default_rng(1), np.random.default_rng(1)
    ghosts = 0
    for i in range(400):
        a = plain.ping(0, i * 0.1, 0.0, [box], rng1)
        b = ghosty.ping(0, i * 0.1, 0.0, [box], rng2)
        assert a.status == SonarStatus.OK and a.distance_m == pytest.approx(3.0, abs=0.05)
        assert b.status == SonarStatus.OK and b.distance_m <= 3.0 + 0.05
        ghosts += b.distance_m < 2.9
    assert 80 < ghosts < 160       # about 30 % of 400


@pytest.mark.parametrize("name", [f"{t}_{p}" for t in ncap.CP for p in (25, 50, 75)])
def test_crossing_pedestrian_meets_an_unbraked_ego_at_the_impact_point(name):
    """Euro NCAP CPNA/CPFA: with no braking the ego's front meets the dummy at TTC 4 s, the
    dummy's centre at 25/50/75 % of the ego's width from the side it comes from."""
    from sim_bench.vehicle import Actuation

    side, walk_kmh, start_m, acc_m, _ = ncap.CP[name.split("_")[0]]
    frac = int(name.split("_")[1]) / 100.0
    speeds = set()
    for seed in (1, 2, 3):
        w = load_scenario(f"comparison/{name}").build(seed)
        ped = w.user("pedestrian")
        assert ped.y0 == pytest.approx((-1 if side == "near" else 1) * start_m * ncap.K)
        assert ped.v_walk == pytest.approx(ncap.speed(walk_kmh))
        half = w.ego.params.width_m / 2.0
        entry = -half if side == "near" else half          # the edge it crosses first
        want_y = entry + (1 if side == "near" else -1) * frac * w.ego.params.width_m
        speeds.add(w.ego.v)
        v0 = w.ego.v
        hold = Actuation(int(round(w.ego.params.duty_for_speed(v0) * 1000)), 0.0)   # the ego cruises on
        while not w.state.collided and w.t < 6.0:
            w.step(0.001, hold)
        assert w.state.collided and w.impact_object == "pedestrian"
        assert w.collision_t == pytest.approx(ncap.CP_START_TTC_S, abs=0.02)
        assert ped.y == pytest.approx(want_y, abs=0.01)
        assert w.impact_speed == pytest.approx(v0, rel=2e-3)   # it walks across, not along
    assert len(speeds) > 1


def test_crossing_pedestrian_walks_at_the_protocol_speed_after_its_acceleration_distance():
    from sim_bench.road_users import CrossingPedestrian

    p = CrossingPedestrian(5.0, -0.7, 0.7, 1.0, 0.278, 0.2)
    t, dt = 0.0, 0.001
    while t < 1.0 + 2 * 0.2 / 0.278 + 0.01:
        p.step(t, dt, 0.0)
        t += dt
    assert p.vy == pytest.approx(0.278, rel=1e-3)
    assert p.y - p.y0 == pytest.approx(0.2 + 0.278 * 0.01, abs=2e-3)
    assert CrossingPedestrian.travel_time(0.5, 0.278, 0.2) == pytest.approx(2 * 0.2 / 0.278 + 0.3 / 0.278)
