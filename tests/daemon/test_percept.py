"""Percept builder: closing speed from the distance history, confidence from the echoes."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, settings, strategies as st

from eeec.daemon.config import PerceptCfg
from eeec.daemon.percept import PerceptBuilder, SonarFrame

DT = 0.06  # one thalamus frame


def feed(builder: PerceptBuilder, distances, ego=1.0, t0=0.0, dt=DT):
    out = None
    for i, d in enumerate(distances):
        out = builder.update(SonarFrame(t0 + i * dt, d), ego)
    return out


def test_approaching_obstacle_gives_positive_closing_speed_equal_to_the_rate():
    b = PerceptBuilder()
    p = feed(b, [5.0 - 1.5 * i * DT for i in range(8)])
    assert p.closing_speed_mps == pytest.approx(1.5, abs=1e-6)
    assert p.front_m == pytest.approx(5.0 - 1.5 * 7 * DT)
    assert p.confidence == pytest.approx(1.0, abs=1e-6)


def test_receding_leader_gives_negative_closing_speed():
    b = PerceptBuilder()
    p = feed(b, [3.0 + 0.5 * i * DT for i in range(8)], ego=1.0)
    assert p.closing_speed_mps == pytest.approx(-0.5, abs=1e-6)


def test_invalid_readings_are_left_out_of_the_fit_and_lower_confidence():
    b = PerceptBuilder()
    ds = [4.0 - 1.0 * i * DT for i in range(8)]
    ds[5] = None  # one lost echo
    p = feed(b, ds)
    assert p.closing_speed_mps == pytest.approx(1.0, abs=1e-6)
    clean = feed(PerceptBuilder(), [4.0 - 1.0 * i * DT for i in range(8)])
    assert p.confidence < clean.confidence


def test_noise_is_averaged_by_the_least_squares_fit():
    b = PerceptBuilder(PerceptCfg(window_s=0.5))
    noise = [0.02, -0.02, 0.015, -0.01, 0.0, 0.02, -0.02, 0.01, -0.015, 0.0]
    ds = [5.0 - 1.0 * i * DT + n for i, n in enumerate(noise)]
    p = feed(b, ds)
    naive = (ds[-2] - ds[-1]) / DT
    assert abs(p.closing_speed_mps - 1.0) < 0.15
    assert abs(p.closing_speed_mps - 1.0) < abs(naive - 1.0)


def test_sudden_object_uses_the_stationary_prior_and_then_the_fit():
    b = PerceptBuilder()
    feed(b, [None] * 5, ego=2.0)
    p = b.update(SonarFrame(5 * DT, 1.5), 2.0)   # a pedestrian steps in
    assert b.info.new_object
    assert p.front_m == 1.5
    assert p.closing_speed_mps == pytest.approx(2.0)   # closing at the ego speed
    assert 0.0 < p.confidence < 1.0
    # a far-off reading (jump) restarts the history instead of bending the slope
    b2 = PerceptBuilder()
    feed(b2, [4.0 - 1.0 * i * DT for i in range(6)], ego=1.0)
    p2 = b2.update(SonarFrame(6 * DT, 1.0), 1.0)
    assert b2.info.new_object and p2.closing_speed_mps == pytest.approx(1.0)


def test_no_echo_means_nothing_to_close_on():
    b = PerceptBuilder()
    p = feed(b, [None] * 4, ego=1.0)
    assert p.front_m is None and p.closing_speed_mps == 0.0 and p.confidence == 0.0


def test_repeated_front_reading_is_not_a_new_sample():
    b = PerceptBuilder()
    ds = [5.0 - 1.0 * i * DT for i in range(6)]
    feed(b, ds)
    # two frames of other sonars repeat the last front distance
    b.update(SonarFrame(6 * DT, ds[-1], front_fresh=False), 1.0)
    p = b.update(SonarFrame(7 * DT, ds[-1], front_fresh=False), 1.0)
    assert p.closing_speed_mps == pytest.approx(1.0, abs=1e-6)


def test_board_clock_going_back_restarts_the_history():
    b = PerceptBuilder()
    feed(b, [5.0 - 1.0 * i * DT for i in range(6)], t0=100.0)
    p = b.update(SonarFrame(0.0, 2.0), 0.7)   # the thalamus rebooted
    assert p.closing_speed_mps == pytest.approx(0.7)


@settings(max_examples=40, deadline=None)
@given(v=st.floats(-3.0, 3.0), d0=st.floats(1.0, 5.0), n=st.integers(4, 10))
def test_closing_speed_matches_any_constant_rate(v, d0, n):
    ds = [d0 - v * i * DT for i in range(n)]
    if min(ds) <= 0.05 or max(ds) > 6.0:
        return
    p = feed(PerceptBuilder(), ds)
    assert math.isclose(p.closing_speed_mps, v, abs_tol=1e-6)


def test_a_dropout_while_tracking_holds_the_object_with_lower_confidence():
    b = PerceptBuilder()
    feed(b, [4.0 - 1.0 * i * DT for i in range(8)])
    p = b.update(SonarFrame(8 * DT, None), 1.0)          # no_echo: the sensor missed one ping
    assert b.info.held
    assert p.front_m == pytest.approx(4.0 - 1.0 * 8 * DT, abs=1e-6)   # the fitted line stands in
    assert p.closing_speed_mps == pytest.approx(1.0, abs=1e-6)
    assert 0.0 < p.confidence < 0.6


def test_a_clear_road_before_an_object_does_not_count_against_it():
    b = PerceptBuilder()
    for i in range(6):
        p = b.update(SonarFrame(i * DT, None, front_clear=True), 1.0)
        assert p.front_m is None
    p = b.update(SonarFrame(6 * DT, 2.5), 1.0)             # something appears
    assert b.info.new_object
    assert p.confidence == pytest.approx(b.cfg.new_object_agreement)
    p = b.update(SonarFrame(7 * DT, 2.5 - DT), 1.0)         # the next ping confirms it
    assert p.confidence > 0.95


# ---------------------------------------------------------------- each rule at its edge (the surviving mutants)
def closing_line(n, v=1.5, d0=4.0):
    """n echoes of an object closing at v m/s, one frame apart."""
    return [d0 - v * i * DT for i in range(n)]


def test_the_fit_takes_over_at_exactly_min_samples_echoes():
    # the object closes at 1.5 m/s, the ego drives at 0.5: min_samples echoes already give the fit's
    # closing speed (one fewer: the stationary prior, the ego speed)
    n = PerceptCfg().min_samples
    b = PerceptBuilder()
    p = feed(b, closing_line(n), ego=0.5)
    assert b.info.closing_from_fit
    assert p.closing_speed_mps == pytest.approx(1.5, abs=1e-6)
    b = PerceptBuilder()
    p = feed(b, closing_line(n - 1), ego=0.5)
    assert not b.info.closing_from_fit and p.closing_speed_mps == pytest.approx(0.5)


def test_a_dropout_after_exactly_min_samples_echoes_is_held_on_the_fitted_line():
    n = PerceptCfg().min_samples
    b = PerceptBuilder()
    feed(b, closing_line(n), ego=0.5)
    p = b.update(SonarFrame(n * DT, None), 0.5)
    assert b.info.held
    assert p.front_m == pytest.approx(4.0 - 1.5 * n * DT, abs=1e-6)   # not the prior's 4.0 - ...0.5


def test_echoes_all_at_one_board_time_give_no_closing_speed_from_the_fit():
    b = PerceptBuilder()
    p = None
    for _ in range(PerceptCfg().min_samples):
        p = b.update(SonarFrame(1.0, 3.0), 0.7)
    assert b.info.closing_from_fit
    assert p.closing_speed_mps == 0.0


def test_a_frame_at_the_board_time_of_the_last_keeps_the_history():
    # the same board time again is no clock going backwards (a reboot): the fit goes on
    b = PerceptBuilder()
    ds = closing_line(6)
    feed(b, ds, ego=0.3)
    p = b.update(SonarFrame(5 * DT, ds[-1]), 0.3)
    assert not b.info.new_object
    assert p.closing_speed_mps == pytest.approx(1.5, abs=1e-6)


def test_a_negative_distance_is_no_echo():
    b = PerceptBuilder()
    p = b.update(SonarFrame(0.0, -0.5, left_m=-0.2, right_m=0.8), 1.0)
    assert p.front_m is None and p.left_m is None and p.right_m == 0.8
    assert p.closing_speed_mps == 0.0


def test_the_confidence_is_the_share_of_echoes_in_the_window_times_the_agreement():
    ds = closing_line(8, v=1.0)
    ds[5] = None                    # one dropout among eight frames, the newest reading on the line
    p = feed(PerceptBuilder(), ds)
    assert p.confidence == pytest.approx(7 / 8, abs=1e-9)


def test_a_reading_off_the_line_by_the_tolerance_has_half_the_agreement():
    tol = PerceptCfg().agreement_tolerance_m
    b = PerceptBuilder()
    feed(b, [3.0] * 5, ego=0.0)     # a stationary object, standing still
    p = b.update(SonarFrame(5 * DT, 3.0 + tol), 0.0)
    assert not b.info.new_object
    assert p.confidence == pytest.approx(0.5, abs=1e-9)


def test_a_clear_road_has_no_confidence_in_an_object():
    b = PerceptBuilder()
    p = b.update(SonarFrame(0.0, None, front_clear=True), 1.0)
    assert p.front_m is None and p.confidence == 0.0


def test_for_estimator_builds_with_the_settings_it_is_given():
    cfg = PerceptCfg(max_range_m=3.0)
    for estimator in ("regression", "tracker"):
        b = PerceptBuilder.for_estimator(estimator, cfg)
        assert b.cfg is cfg and (b.tracker is not None) == (estimator == "tracker")
        assert b.update(SonarFrame(0.0, 4.0), 1.0).front_m is None     # beyond its range: nothing ahead
        assert b.update(SonarFrame(DT, 2.5), 1.0).front_m == 2.5


def test_the_tracker_without_a_track_falls_back_to_the_stationary_prior():
    # a tracker that gives a track up after 0.2 s without an echo, while the window still holds the
    # object (0.5 s): the dropout's held object closes at the ego speed, not at an unknown speed
    from eeec.tracking import ClosingSpeedTracker, TrackerParams

    b = PerceptBuilder(tracker=ClosingSpeedTracker(TrackerParams(max_coast_s=0.2)))
    p = feed(b, closing_line(5), ego=0.8)
    assert b.info.closing_from_fit                       # the tracker's own estimate, tracked
    assert p.closing_speed_mps is not None
    first = b.update(SonarFrame(4 * DT + 0.1, None), 0.8)    # coasting: still its track
    assert b.info.held and b.info.closing_from_fit and first.closing_speed_mps is not None
    p = b.update(SonarFrame(4 * DT + 0.3, None), 0.8)        # past max_coast_s: the track is gone
    assert b.info.held and p.front_m is not None
    assert p.closing_speed_mps == pytest.approx(0.8)
    assert not b.info.closing_from_fit


def test_the_tracker_closing_speed_is_from_a_track_only_after_its_first_echo():
    from eeec.tracking import ClosingSpeedTracker

    b = PerceptBuilder(tracker=ClosingSpeedTracker())
    b.update(SonarFrame(0.0, 4.0), 0.8)
    assert not b.info.closing_from_fit                   # a new object: the standing-still prior
    feed(b, closing_line(4)[1:], ego=0.8, t0=DT)
    assert b.info.closing_from_fit
