"""Sonar model: noise, range limits, dropouts, beam width, resolution, round robin."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sim_bench.sonar import Box, ParamError, Sonar, SonarArray, SonarMount, SonarParams, SonarSchedule, \
    SonarStatus, beam_range, default_mounts

FRONT, LEFT, RIGHT = default_mounts()


def wall(x: float, y: float = 0.0, width: float = 0.5) -> Box:
    """A thin object whose rear face is x metres ahead of the ego front, centred at y."""
    return Box(x, x + 0.3, y - width / 2, y + width / 2)


def pings(sonar: Sonar, boxes, n: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    return [sonar.ping(i * 0.033, 0.0, boxes, rng) for i in range(n)]


def test_noise_is_unbiased_with_the_configured_spread():
    params = SonarParams(dropout_prob=0.0, noise_sd_m=0.01, noise_rel=0.0)
    readings = pings(Sonar(FRONT, params), [wall(3.0)], 4000)
    d = np.array([r.distance_m for r in readings])
    assert all(r.status is SonarStatus.OK for r in readings)
    assert d.mean() == pytest.approx(3.0, abs=0.001)
    assert d.std() == pytest.approx(0.01, rel=0.08)


def test_noise_grows_with_range():
    params = SonarParams(dropout_prob=0.0, noise_sd_m=0.0, noise_rel=0.01)
    near = np.std([r.distance_m for r in pings(Sonar(FRONT, params), [wall(1.0)], 2000)])
    far = np.std([r.distance_m for r in pings(Sonar(FRONT, params), [wall(8.0)], 2000)])
    assert far / near == pytest.approx(8.0, rel=0.15)


def test_readings_are_quantised_to_the_resolution():
    for res in (0.001, 0.01):
        for r in pings(Sonar(FRONT, SonarParams(resolution_m=res)), [wall(2.345)], 200):
            if r.status is SonarStatus.OK:
                assert r.distance_m / res == pytest.approx(round(r.distance_m / res), abs=1e-6)


def test_nothing_in_range_is_no_target_an_echo_past_the_limit_out_of_range_the_blind_zone_too_close():
    sonar = Sonar(FRONT, SonarParams(max_range_m=4.0, dropout_prob=0.0))
    far, = pings(sonar, [wall(5.0)], 1)
    # beyond the sensor's range: it hears nothing, no pulse width to measure
    assert far.status is SonarStatus.NO_TARGET and far.distance_m is None and far.distance_mm == 0
    assert far.echo_us == 0 and far.true_range_m == pytest.approx(5.0)
    nothing, = pings(sonar, [], 1)
    assert nothing.status is SonarStatus.NO_TARGET and nothing.true_range_m is None and nothing.echo_us == 0
    assert SonarStatus.NO_TARGET == 5 and SonarStatus.OUT_OF_RANGE == 2     # the protocol's numbers
    # an object right at the limit whose noisy echo comes back from just beyond it: an echo
    # heard (with its pulse), reported out_of_range, never no_target
    noisy = Sonar(FRONT, SonarParams(max_range_m=4.0, dropout_prob=0.0, noise_sd_m=0.05, noise_rel=0.0))
    edge = pings(noisy, [wall(3.999)], 400)
    beyond = [r for r in edge if r.status is SonarStatus.OUT_OF_RANGE]
    assert beyond and all(r.echo_us > 0 and r.distance_m is None for r in beyond)
    assert all(r.status in (SonarStatus.OK, SonarStatus.OUT_OF_RANGE) for r in edge)
    blind, = pings(sonar, [wall(0.005)], 1)
    # a near object is never a clear road: its short echo comes back and says too close
    assert blind.status is SonarStatus.TOO_CLOSE and blind.echo_us > 0
    ok, = pings(sonar, [wall(3.9)], 1)
    assert ok.status is SonarStatus.OK and ok.distance_mm == pytest.approx(3900, abs=60)


def test_default_range_covers_the_paper_approach():
    # paper 6 A starts ~10 m from the hazard: the default "high range" sonar sees it
    r, = pings(Sonar(FRONT), [wall(9.5)], 1, seed=3)
    assert SonarParams().max_range_m >= 10.0
    assert r.status is SonarStatus.OK


def test_dropouts_happen_at_the_configured_rate_and_sound_like_nothing_heard():
    # a lost echo is the HC-SR04's nothing-heard pulse (no_target), never a line that does not
    # rise (no_echo: a dead sensor, a fault)
    readings = pings(Sonar(FRONT, SonarParams(dropout_prob=0.1)), [wall(2.0)], 5000)
    lost = sum(r.status is SonarStatus.NO_TARGET for r in readings) / len(readings)
    assert lost == pytest.approx(0.1, abs=0.015)
    assert all(r.distance_m is None and r.echo_us == 0 for r in readings if r.status is SonarStatus.NO_TARGET)
    assert not any(r.status is SonarStatus.NO_ECHO for r in readings)


def test_beam_width_limits_what_is_seen():
    half = 15.0
    edge = 4.0 * math.tan(math.radians(half))          # 1.07 m off-axis at 4 m
    inside = Box(4.0, 4.3, edge - 0.05, edge + 0.5)     # nearest edge just inside the cone
    outside = Box(4.0, 4.1, edge + 0.05, edge + 0.5)  # shallow: the cone has not widened enough
    assert beam_range(FRONT, 0.0, 0.0, inside, half) == pytest.approx(math.hypot(4.0, edge - 0.05))
    assert beam_range(FRONT, 0.0, 0.0, outside, half) is None
    # a long box beside the lane enters the cone further along its side
    side = Box(4.0, 20.0, edge + 0.05, edge + 0.5)
    assert beam_range(FRONT, 0.0, 0.0, side, half) == pytest.approx((edge + 0.05) / math.sin(math.radians(half)))
    # a wider beam sees the off-axis box
    assert beam_range(FRONT, 0.0, 0.0, outside, 20.0) is not None


def test_side_sonars_see_the_neighbours_and_not_the_lane_ahead():
    neighbour_left = Box(-0.6, -0.1, 0.55, 0.85)   # beside the ego's left sonar (mounted mid-car)
    ahead = wall(3.0)
    assert beam_range(LEFT, 0.0, 0.0, neighbour_left, 15.0) == pytest.approx(0.55 - 0.15)
    assert beam_range(RIGHT, 0.0, 0.0, neighbour_left, 15.0) is None
    assert beam_range(LEFT, 0.0, 0.0, ahead, 15.0) is None
    assert beam_range(FRONT, 0.0, 0.0, neighbour_left, 15.0) is None


def test_nearest_target_wins():
    r, = pings(Sonar(FRONT, SonarParams(dropout_prob=0.0, noise_sd_m=0.0, noise_rel=0.0)), [wall(6.0), wall(2.5)], 1)
    assert r.distance_m == pytest.approx(2.5)


def test_echo_pulse_width_matches_the_range():
    r, = pings(Sonar(FRONT, SonarParams(dropout_prob=0.0, noise_sd_m=0.0, noise_rel=0.0)), [wall(1.715)], 1)
    assert r.echo_us == 10000      # 2 * 1.715 m / 343 m/s


def test_same_seed_same_readings():
    a = pings(Sonar(FRONT), [wall(3.0)], 50, seed=9)
    b = pings(Sonar(FRONT), [wall(3.0)], 50, seed=9)
    c = pings(Sonar(FRONT), [wall(3.0)], 50, seed=10)
    assert a == b and a != c


def test_round_robin_front_left_right_one_ping_per_interval():
    sched = SonarSchedule(3, 0.033)
    fired = []
    t = 0.0
    while t < 0.5:
        fired += sched.due(t)
        t += 0.001
    times = [ft for ft, _ in fired]
    assert [i for _, i in fired[:6]] == [0, 1, 2, 0, 1, 2]
    assert np.allclose(np.diff(times), 0.033, atol=1e-6)
    assert len(fired) == 16


def test_round_robin_skips_disabled_sensors_and_never_bursts():
    sched = SonarSchedule(3, 0.033, enabled=[True, False, True])
    first = sched.due(0.0)
    stalled = sched.due(1.0)           # a caller stalled for a second: one ping, not thirty
    assert [i for _, i in first + stalled] == [0, 2]
    assert len(stalled) == 1


def test_array_order_matches_the_firmware():
    arr = SonarArray()
    assert [s.mount.name for s in arr.sonars] == ["front", "left", "right"]
    assert arr.index("right") == 2


def test_bad_sonar_parameters_are_named():
    with pytest.raises(ParamError, match="SonarParams.half_angle_deg = 95"):
        SonarParams(half_angle_deg=95)
    with pytest.raises(ParamError, match="min_range_m = 5.0: must be < max_range_m"):
        SonarParams(min_range_m=5.0, max_range_m=4.0)
    with pytest.raises(ParamError, match=r"heading_deg = 200: must be a number in \(-180, 180\]"):
        SonarMount("diag", heading_deg=200)
    SonarMount("corner", heading_deg=30)      # any angle in range is a sensor at that angle


def test_an_oblique_beam_agrees_with_the_axis_aligned_geometry():
    """The general (clipped-wedge) geometry gives the exact axis-aligned ranges at 0/90/-90/180 deg,
    on random boxes and mounts (the fast path the paper's layout uses)."""
    import random

    from sim_bench.sonar import Box, _oblique_range, beam_range

    rnd = random.Random(7)
    seen = 0
    for _ in range(5000):
        m = SonarMount("s", rnd.uniform(-1, 1), rnd.uniform(-1, 1), rnd.choice([0, 90, -90, 180]))
        x0, y0 = rnd.uniform(-3, 3), rnd.uniform(-3, 3)
        b = Box(x0, x0 + rnd.uniform(0.05, 1.0), y0, y0 + rnd.uniform(0.05, 1.0))
        fast = beam_range(m, 0.0, 0.0, b, 15.0)
        general = _oblique_range(m.heading_deg, m.x_m, m.y_m, b, 15.0)
        assert (fast is None) == (general is None)
        if fast is not None:
            seen += 1
            assert general == pytest.approx(fast, abs=1e-9)
    assert seen > 200


def test_a_corner_sonar_sees_a_kerbside_pedestrian_the_front_beam_does_not():
    from sim_bench.sonar import Box, beam_range, corner_mounts, default_mounts

    ped = Box(1.6, 1.9, -1.2, -0.8)            # 1.6 m ahead, on the right kerb
    front, _, right = default_mounts()
    assert beam_range(front, 0.0, 0.0, ped, 15.0) is None
    assert beam_range(right, 0.0, 0.0, ped, 15.0) is None          # the paper's sideways sonar
    c_front, c_left, c_right = corner_mounts(30.0)
    r = beam_range(c_right, 0.0, 0.0, ped, 15.0)
    assert r is not None and 1.6 < r < 2.0
    assert beam_range(c_left, 0.0, 0.0, ped, 15.0) is None
