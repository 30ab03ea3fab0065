"""EgoSpeed, the ego speed from the motor board's odometer, rule by rule (written to kill its
surviving mutants, docs/safety-mutation.md): the least-squares slope over the reports of the
last window_s, standing still at once when the odometer has not moved for still_s, a restart
of the window on a hard brake or launch, the board's own speed only for the first report, a
reboot (the board clock going back) restarting it, a repeated report adding nothing, and no
change faster than 1.5 g. Report times on a 1/16 s grid are exact in binary, so the window's
edges are tested exactly."""
from __future__ import annotations

import numpy as np
import pytest

from eeec import protocol as P
from eeec.daemon.percept import EgoSpeed

DT = 1 / 16


def lsq_slope(points) -> float:
    t, d = np.array(points).T
    return float(np.polyfit(t, d, 1)[0])


def test_the_estimate_is_the_odometer_slope_over_the_last_window_both_ends_included():
    est = EgoSpeed(window_s=4 * DT, still_s=2 * DT, jump_mps=0.4)
    reports = []
    for i in range(16):
        t = 10.0 + i * DT
        odo = 3.0 + 0.5 * t + 0.5 * (t - 10.0) ** 2      # accelerating at 1 m/s^2
        reports.append((t, odo))
        v = est.update(t, odo, 0.0)
    window = [(t, d) for t, d in reports if t >= reports[-1][0] - 4 * DT]
    assert len(window) == 5                         # the report exactly window_s old is in
    assert v == pytest.approx(lsq_slope(window), abs=1e-9)
    assert v != pytest.approx(lsq_slope(window[1:]), abs=1e-4)


@pytest.mark.parametrize("odo0", [0.0, 100.0])      # whatever the odometer read before
def test_a_slow_vehicle_that_stops_reads_0_once_the_odometer_is_still_for_still_s(odo0):
    est = EgoSpeed(window_s=4 * DT, still_s=2 * DT, jump_mps=0.4)
    t, odo = 1.0, odo0
    for _ in range(12):                              # creeping at 0.25 m/s
        est.update(t, odo, 0.25)
        t += DT
        odo += 0.25 * DT
    odo -= 0.25 * DT                                 # the odometer stops at the last report
    # one still report: the one still_s ago had moved, so it is not standing yet
    assert est.update(t, odo, 0.0) > 0.1
    t += DT
    assert est.update(t, odo, 0.0) == 0.0            # still over exactly still_s: standing, at once
    t += DT
    assert est.update(t, odo, 0.0) == 0.0


def test_a_stop_reads_0_with_reports_at_uneven_times():
    # reports need not come every 50 ms (an answer to a Request comes between): the rule is the
    # reports of the last still_s, whatever their number
    est = EgoSpeed(window_s=0.25, still_s=0.125, jump_mps=0.4)
    for t, d in [(2.0, 0.0), (2.07, 0.02), (2.1, 0.02)]:
        v = est.update(t, d, 0.2)
    assert v > 0.0                                   # 2.0's report, still_s before, had moved
    assert est.update(2.135, 0.02, 0.0) == 0.0       # unchanged since 2.07: standing


def test_the_estimate_never_changes_faster_than_1_5_g():
    # a standing vehicle, then an odometer that says 1.0 m/s in 1/16 s: more than 15 m/s^2 is a
    # glitch, so the estimate moves by at most 15 m/s^2 x dt (the least-squares slope is exactly 1.0)
    est = EgoSpeed()
    assert est.update(0.0, 0.0, 0.0) == 0.0
    assert est.update(DT, 0.0, 0.0) == 0.0
    assert est.update(2 * DT, 1 / 8, 0.0) == EgoSpeed.MAX_ACCEL_MPS2 * DT


def test_a_hard_brake_restarts_the_window_so_the_estimate_follows_at_once():
    est = EgoSpeed()
    t, odo, v, seen = 0.5, 0.0, 2.5, []
    while t < 1.5:
        seen.append((round(t, 3), est.update(t, odo, v)))
        if t >= 1.0:
            v = 1.0                                  # 2.5 -> 1.0 m/s within one report
        odo += v * 0.05
        t += 0.05
    after = dict(seen)
    assert after[1.05] == pytest.approx(2.5 - EgoSpeed.MAX_ACCEL_MPS2 * 0.05)   # as fast as 1.5 g allows
    assert all(abs(s - 1.0) < 1e-6 for tt, s in seen if tt >= 1.1)


@pytest.mark.parametrize("period_s", [0.05, P.CONFIG_KEYS[P.ConfigKey.STATUS_INTERVAL_MS].default / 1000.0, 0.02])
def test_a_hard_brake_restarts_the_window_at_any_report_rate(period_s):
    # the motor board reports every status_interval_ms (25 ms by default): the newest reports
    # that span 80 ms (five at 25 ms, not the last three: 50 ms) still show the brake at once
    est = EgoSpeed()
    t, odo, v, seen = 0.5, 0.0, 2.5, []
    while t < 1.5:
        seen.append((t, est.update(t, odo, v)))
        if t >= 1.0:
            v = 1.0                                  # 2.5 -> 1.0 m/s within one report
        odo += v * period_s
        t += period_s
    # within 150 ms of the brake the estimate is the new speed (the window alone: 0.25 s of lag)
    assert all(abs(s - 1.0) < 0.05 for tt, s in seen if tt >= 1.0 + 0.15), seen


def test_three_reports_within_80_ms_do_not_restart_the_window():
    # a report that comes early (an answer to a Request) makes a short slope of noise: ignored
    est = EgoSpeed()
    reports = [(1.0 + 0.05 * i, 1.0 * 0.05 * i) for i in range(6)]
    for t, d in reports:
        v = est.update(t, d, 1.0)
    assert v == pytest.approx(1.0)
    # two reports 15 ms apart, the last one a tick (16 mm) ahead of the line
    est.update(1.265, 0.265, 1.0)
    v = est.update(1.28, 0.28 + 0.016, 1.0)
    assert abs(v - 1.0) < 0.1                        # the short slope (~1.5) is not taken


def test_the_first_report_takes_the_boards_speed_and_the_third_the_odometer():
    est = EgoSpeed()
    assert est.update(5.0, 2.0, 1.0) == 1.0          # nothing to fit yet: the board's own speed
    assert est.update(5.05, 2.06, 1.3) == 1.0        # two reports: still nothing to fit, held
    assert est.update(5.1, 2.12, 1.3) == pytest.approx(1.2)   # three: the odometer's slope


def test_a_repeated_report_adds_nothing():
    # the board answers a Request with the report it last sent (same board time): same speed, and
    # the estimates after it are those without it
    def run(repeat: bool) -> list[float]:
        est, out = EgoSpeed(), []
        for i in range(12):
            t = 3.0 + 0.05 * i
            d = 0.8 * (t - 3.0) + 0.6 * (t - 3.0) ** 2
            out.append(est.update(t, d, 0.8))
            if repeat and i == 6:
                assert est.update(t, d, 0.8) == out[-1]
        return out
    assert run(True) == run(False)


@pytest.mark.parametrize("back_s", [0.03, 0.2, 3.0])
def test_a_board_clock_that_goes_back_is_a_reboot_and_restarts_the_estimate(back_s):
    est = EgoSpeed()
    for i in range(6):
        t = 3.0 + 0.05 * i
        est.update(t, 2.0 * (t - 3.0), 2.0)
    assert est.speed_mps == pytest.approx(2.0)
    t = 3.25 - back_s
    assert est.update(t, 0.0, 0.0) == 0.0            # rebooted: the board's own speed, not the old 2 m/s
    assert est.update(t + 0.05, 0.0, 0.0) == 0.0
    assert est.update(t + 0.1, 0.0, 0.0) == 0.0


def test_after_a_restart_the_window_holds_the_three_reports_that_showed_the_jump():
    # 2.5 m/s, then a brake to 1.2 m/s easing off at 2 m/s^2: the window restarts from the last
    # three reports, and the next estimate is the slope of those three and the new one
    est = EgoSpeed()
    t, odo, v, reports, seen = 0.5, 0.0, 2.5, [], {}
    while t < 1.2:
        reports.append((round(t, 3), odo))
        seen[round(t, 3)] = est.update(t, odo, v)
        if t >= 1.0:
            v = max(0.2, 1.2 - 2.0 * (t - 1.0))
        odo += v * 0.05
        t += 0.05
    at = {tt: i for i, (tt, _) in enumerate(reports)}
    assert seen[1.15] == pytest.approx(lsq_slope(reports[at[1.0]:at[1.15] + 1]), abs=1e-9)


@pytest.mark.parametrize("odo0", [0.0, 100.0])      # the span is in seconds, whatever the odometer reads
def test_three_reports_within_80_ms_do_not_restart_the_window_at_any_odometer(odo0):
    est = EgoSpeed()
    for i in range(6):
        v = est.update(1.0 + 0.05 * i, odo0 + 0.05 * i, 1.0)
    assert v == pytest.approx(1.0)
    est.update(1.265, odo0 + 0.265, 1.0)
    v = est.update(1.28, odo0 + 0.28 + 0.016, 1.0)   # 15 ms later, a tick ahead of the line
    assert abs(v - 1.0) < 0.1


def test_with_the_daemons_defaults_a_creeping_car_that_stops_reads_0_within_150_ms():
    est = EgoSpeed()                                 # what the daemon uses
    t, odo = 1.0, 0.0
    for _ in range(10):                              # creeping at 0.25 m/s, a report every 50 ms
        est.update(t, odo, 0.25)
        t += 0.05
        odo += 0.25 * 0.05
    stop_t = t
    while t <= stop_t + 0.15 + 1e-9:
        v = est.update(t, odo, 0.0)
        t += 0.05
    assert v == 0.0
