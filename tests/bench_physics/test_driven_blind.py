"""The driven-blind count (sim_bench.driven_blind): PWM above 0 inside the stopping distance with no
fresh front reading showing the object. Synthetic steps and frames: each clause must matter."""
from __future__ import annotations

import pytest

from eeec import protocol as P
from sim_bench.driven_blind import DrivenBlindWatch, blind_after, shows, stopping_distance
from sim_bench.vehicle import VehicleParams

DT = 0.001


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def watch(fresh=0.15):
    clock = Clock()
    return DrivenBlindWatch(VehicleParams(), 0.8, DT, clock, fresh=fresh), clock


def front(mm, status=P.SonarStatus.OK, fresh=P.SonarMask.FRONT):
    msg = P.SonarReadings(timestamp_us=0, front_mm=mm, left_mm=0, right_mm=0, front_status=status,
                          left_status=P.SonarStatus.OUT_OF_RANGE, right_status=P.SonarStatus.OUT_OF_RANGE,
                          fresh_mask=fresh, front_age_ms=0, left_age_ms=0, right_age_ms=0, range_mm=5000)
    return P.encode(msg, 0, sender=P.BoardRole.THALAMUS)


def drive(w, clock, t0, t1, gap, v=2.0, pwm=500):
    n = 0
    t = t0
    while t < t1 - 1e-9:
        clock.t = t
        before = w.steps
        w.step(t, t, gap, v, pwm)
        n += w.steps - before
        t += DT
    return n


def test_the_stopping_distance_is_the_delay_at_speed_then_the_full_brake():
    p = VehicleParams()
    w, _ = watch()
    assert w.decel == pytest.approx(min(p.brake_decel_max_mps2, 0.8 * 9.81))
    assert w.delay_s == pytest.approx(0.1 + p.dead_time_s + p.brake_lag_s)
    d = stopping_distance(3.0, w.delay_s, w.decel)
    assert d == pytest.approx(3.0 * w.delay_s + 9.0 / (2 * w.decel))
    assert stopping_distance(-1.0, w.delay_s, w.decel) == 0.0


def test_driving_inside_the_stopping_distance_with_no_reading_is_blind():
    w, clock = watch()
    stop = stopping_distance(2.0, w.delay_s, w.decel)
    assert drive(w, clock, 0.0, 0.1, stop * 0.9) == 100
    r = w.report()
    assert r["steps"] == 100 and r["s"] == pytest.approx(0.1) and r["periods"] == [[0.0, 0.1]]


@pytest.mark.parametrize("gap_factor, pwm, gap_none", [(1.0, 500, False), (1.2, 500, False), (0.5, 0, False),
                                                       (0.5, -300, False), (0.5, 500, True)])
def test_not_blind_outside_the_stopping_distance_without_throttle_or_with_nothing_ahead(gap_factor, pwm, gap_none):
    w, clock = watch()
    stop = stopping_distance(2.0, w.delay_s, w.decel)
    assert drive(w, clock, 0.0, 0.05, None if gap_none else stop * gap_factor, pwm=pwm) == 0


def test_a_fresh_reading_that_shows_the_object_is_sight_until_it_is_older_than_the_bound():
    w, clock = watch(fresh=0.15)
    gap = 0.5
    w.on_thalamus_bytes(front(int(gap * 1000)))
    assert drive(w, clock, 0.0, 0.15, gap) == 0          # seen at 0.0: fresh for 150 ms
    assert drive(w, clock, 0.15, 0.2, gap) > 0           # then blind
    w2, clock2 = watch(fresh=0.15)
    w2.on_thalamus_bytes(front(int(gap * 1000)))
    drive(w2, clock2, 0.0, 0.1, gap)
    w2.on_thalamus_bytes(front(int(gap * 1000)))          # the next ping refreshes it
    assert drive(w2, clock2, 0.1, 0.24, gap) == 0


@pytest.mark.parametrize("frame", [
    front(4500),                                           # frozen far away: does not show the object
    front(0, P.SonarStatus.OUT_OF_RANGE),                  # nothing heard
    front(0, P.SonarStatus.NO_ECHO),
    front(500, fresh=P.SonarMask.LEFT),                    # a side frame repeating the front: not fresh
])
def test_readings_that_do_not_show_the_object_leave_it_blind(frame):
    w, clock = watch()
    w.on_thalamus_bytes(frame)
    assert drive(w, clock, 0.0, 0.05, 0.5) == 50


def test_shows_allows_the_median_lag_and_no_more():
    assert shows(0.5, 0.5, 0.0) and shows(0.54, 0.5, 0.0)
    assert not shows(0.6, 0.5, 0.0)
    assert shows(0.9, 0.5, 2.0) and not shows(1.2, 0.5, 2.0)
    assert shows(0.1, 0.5, 2.0)          # something nearer: the system could have braked


def test_blind_after_counts_only_the_time_from_t_on():
    periods = [[1.0, 1.5], [2.0, 2.2]]
    assert blind_after(periods, 0.0) == pytest.approx(0.7)
    assert blind_after(periods, 1.25) == pytest.approx(0.45)
    assert blind_after(periods, 3.0) == 0.0


def test_a_reading_on_the_inter_board_link_counts_as_sight_too():
    # the USB cable pulled: the motor board still reads the thalamus on Serial1
    w, clock = watch()
    w.on_link_bytes(front(500))
    assert drive(w, clock, 0.0, 0.1, 0.5) == 0
    # the two streams have decoders of their own: halves of two frames do not make one
    w2, clock2 = watch()
    a, b = front(500), front(500)
    w2.on_thalamus_bytes(a[:10])
    w2.on_link_bytes(b[:10])
    w2.on_thalamus_bytes(a[10:])
    assert drive(w2, clock2, 0.0, 0.01, 0.5) == 0


def test_the_front_log_keeps_each_fresh_ping_once_with_the_scenario_time_and_the_true_gap():
    from sim_bench.driven_blind import echoes_before, first_unheard_after, front_before, in_range_after
    w, clock = watch()
    w.on_thalamus_bytes(front(1500))
    w.on_link_bytes(front(1500))                       # the same ping on the inter-board link: once
    w.on_thalamus_bytes(front(0, status=P.SonarStatus.NO_TARGET, fresh=P.SonarMask.LEFT))   # not a front ping
    w.step(0.0, 1.0, 1.4, 1.0, 0)
    log = w.report()["front_log"]
    assert log == [[1.0, int(P.SonarStatus.OK), 1500, 1.4, 5000]]
    assert front_before(log, 0.99) is None and front_before(log, 1.0) == log[0]
    pings = [[1.0, 0, 1500, 1.4, 5000], [1.1, 0, 1400, 1.3, 5000], [1.2, 5, 0, 1.2, 5000], [1.3, 0, 1200, 1.1, 5000],
             [1.4, 4, 0, 0.01, 5000]]
    assert [echoes_before(pings, t) for t in (0.5, 1.05, 1.1, 1.2, 1.3, 1.4)] == [0, 1, 2, 0, 1, 2]
    assert front_before(pings, 1.25) == [1.2, 5, 0, 1.2, 5000]
    edge = [[1.0, 0, 4900, 4.9, 5000], [1.1, 5, 0, 5.0, 5000], [1.2, 5, 0, 5.001, 5000], [1.3, 5, 0, None, 5000]]
    assert [in_range_after(edge, t) for t in (0.9, 1.0, 1.1, 1.2, 1.3)] == [True, True, False, False, None]
    # a front deaf from 1.05 shows at its first ping that hears nothing after it (1.2 here: the ping
    # at 1.1 was triggered before the fault)
    assert first_unheard_after(pings, 1.05) == 1.2 and first_unheard_after(pings, 0.9) == 1.2
    assert first_unheard_after(pings, 1.25) is None     # ok, then too_close: both heard an object
