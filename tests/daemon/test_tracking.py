"""The closing-speed tracker (eeec.tracking): lag, noise, missing readings, outliers, new objects,
and against the regression fit on the issue-22 cut-out run."""
import bisect
import csv
import json
import math
import random

import pytest

from eeec.daemon.percept import PerceptBuilder, SonarFrame
from eeec.tracking import CLEAR, DROPOUT, ECHO, ClosingSpeedTracker, TrackerParams

DT = 0.1   # a 10 Hz front sonar


def _sonar(rng, gap):
    return gap + rng.gauss(0.0, 0.005 + 0.002 * gap)   # the bench's sonar noise


def _leader_brakes(seed, decel=2.0):
    """Ego at 3 m/s behind a leader at 3 m/s, 5 m ahead; from t = 2 s the leader brakes at `decel` to 1 m/s.
    Yields (t, measured gap, ego speed, true closing speed)."""
    rng = random.Random(seed)
    gap, v, v_lead = 5.0, 3.0, 3.0
    for i in range(45):   # to 4.4 s, 1 m short of it
        t = i * DT
        if t >= 2.0:
            v_lead = max(1.0, v_lead - decel * DT)
        gap += (v_lead - v) * DT
        yield t, _sonar(rng, gap), v, v - v_lead


def test_follows_a_ramp_of_closing_speed_with_no_more_than_a_ping_of_lag():
    # the stated lag, over 10 noisy runs: on the ramp (the leader braking at 2 m/s^2) the estimate is within a
    # mean 0.2 m/s of the truth at the same instant (measured 0.13: under one 0.1 s ping of lag), where the
    # regression fit over its 0.5 s window is a mean 0.37 off (two pings late); on the plateau after it,
    # within a mean 0.12 m/s (measured 0.09)
    ramp, ramp_fit, flat = [], [], []
    for seed in range(1, 11):
        tracker, builder = ClosingSpeedTracker(), PerceptBuilder()
        for t, d, v, true in _leader_brakes(seed):
            kf = tracker.update(t, ECHO, d, v).closing_mps
            fit = builder.update(SonarFrame(t, d), v).closing_speed_mps
            if 2.25 <= t <= 2.95:
                ramp.append(abs(kf - true))
                ramp_fit.append(abs(fit - true))
            if t >= 3.5:
                flat.append(abs(kf - true))
    mean = lambda xs: sum(xs) / len(xs)  # noqa: E731
    assert mean(ramp) < 0.2
    assert mean(ramp_fit) > 0.3   # the old estimate lags more (the reason for the tracker)
    assert mean(flat) < 0.12


def test_a_new_object_starts_closing_at_the_ego_speed_then_learns_its_speed():
    tracker = ClosingSpeedTracker()
    rng = random.Random(3)
    gap = 4.0
    first = tracker.update(0.0, ECHO, _sonar(rng, gap), 2.0)
    assert first.new_object and first.closing_mps == pytest.approx(2.0)   # standing still until shown otherwise
    for i in range(1, 20):   # it moves away from the ego at the ego's speed minus 0.5: closing 0.5 m/s
        gap -= 0.5 * DT
        est = tracker.update(i * DT, ECHO, _sonar(rng, gap), 2.0)
    assert est.closing_mps == pytest.approx(0.5, abs=0.15)


def test_missing_readings_grow_the_uncertainty_and_keep_the_closing_speed():
    tracker = ClosingSpeedTracker()
    gap = 5.0
    for i in range(20):
        gap -= 1.5 * DT
        est = tracker.update(i * DT, ECHO, gap, 2.0)
    sigma = est.closing_sigma_mps
    for i in range(20, 25):   # five lost echoes: half a second
        held = tracker.update(i * DT, DROPOUT, None, 2.0)
        assert held.coasting
        assert held.closing_mps == pytest.approx(1.5, abs=0.05)   # not zero: nothing says it stopped closing
        assert held.closing_sigma_mps > sigma                     # but less sure of it
        sigma = held.closing_sigma_mps
    assert held.gap_m == pytest.approx(gap - 5 * 1.5 * DT, abs=0.05)   # the prediction stands in


def test_too_long_without_an_echo_is_unknown_not_clear_and_not_zero():
    tracker = ClosingSpeedTracker(TrackerParams(max_coast_s=0.5))
    for i in range(10):
        tracker.update(i * DT, ECHO, 3.0 - 0.1 * i, 1.0)
    for i in range(10, 14):   # up to 0.4 s after the last echo: coasting
        assert tracker.update(i * DT, DROPOUT, None, 1.0).closing_mps is not None
    lost = tracker.update(1.6, DROPOUT, None, 1.0)
    assert lost.gap_m is None and lost.closing_mps is None and math.isinf(lost.closing_sigma_mps)


def test_a_clear_road_ends_the_track():
    tracker = ClosingSpeedTracker()
    tracker.update(0.0, ECHO, 3.0, 1.0)
    assert tracker.update(0.1, CLEAR, None, 1.0).closing_mps is None
    assert tracker.update(0.2, ECHO, 2.0, 1.0).new_object


def test_a_single_outlier_is_gated_and_two_in_a_row_restart_the_track():
    tracker = ClosingSpeedTracker()
    for i in range(20):
        est = tracker.update(i * DT, ECHO, 4.0, 1.0)   # a leader at the ego's speed: closing 0
    assert est.closing_mps == pytest.approx(0.0, abs=0.05)
    spike = tracker.update(2.0, ECHO, 4.4, 1.0)           # beyond the gate, short of a jump
    assert spike.outlier and not spike.new_object
    assert spike.closing_mps == pytest.approx(0.0, abs=0.05)   # not fused: the speed is untouched
    back = tracker.update(2.1, ECHO, 4.0, 1.0)
    assert not back.outlier
    wide = ClosingSpeedTracker(TrackerParams(jump_m=1.0))
    for i in range(20):
        wide.update(i * DT, ECHO, 4.0, 1.0)
    assert wide.update(2.0, ECHO, 4.8, 1.0).outlier
    again = wide.update(2.1, ECHO, 4.8, 1.0)   # the gate has widened (a ping coasted), not to 0.8 m
    assert again.new_object and again.gap_m == 4.8   # max_outliers = 2 in a row: the track was wrong


def test_a_jump_is_a_new_object_at_the_stationary_prior():
    tracker = ClosingSpeedTracker()
    for i in range(20):
        tracker.update(i * DT, ECHO, 4.0, 2.0)
    est = tracker.update(2.0, ECHO, 2.5, 2.0)   # the leader cut out: a stopped car 1.5 m nearer
    assert est.new_object and est.closing_mps == pytest.approx(2.0)


def test_the_ego_braking_causes_no_lag():
    # a stationary object; the ego brakes hard: the closing speed follows the odometry at once
    tracker = ClosingSpeedTracker()
    gap, v = 4.0, 2.5
    for i in range(30):
        v_before = v
        if i >= 10:
            v = max(0.0, v - 6.0 * DT)
        gap -= 0.5 * (v_before + v) * DT
        est = tracker.update(i * DT, ECHO, gap, v)
        if i >= 5:
            assert est.closing_mps == pytest.approx(v, abs=0.1)


def test_bad_readings_and_parameters_are_refused_by_name():
    with pytest.raises(ValueError, match="kind"):
        ClosingSpeedTracker().update(0.0, "noise", 1.0, 0.0)
    with pytest.raises(ValueError, match="echo distance"):
        ClosingSpeedTracker().update(0.0, ECHO, float("nan"), 0.0)
    with pytest.raises(ValueError, match="meas_sigma_m"):
        ClosingSpeedTracker(TrackerParams(meas_sigma_m=0.0))


def test_the_builder_uses_the_tracker_only_when_asked():
    with pytest.raises(ValueError, match="closing_estimator"):
        PerceptBuilder.for_estimator("kalman")
    fit, kf = PerceptBuilder.for_estimator("regression"), PerceptBuilder.for_estimator("tracker")
    assert fit.tracker is None and kf.tracker is not None
    for i in range(10):
        p_fit = fit.update(SonarFrame(i * DT, 4.0 - 0.2 * i), 2.0)
        p_kf = kf.update(SonarFrame(i * DT, 4.0 - 0.2 * i), 2.0)
    assert p_kf.closing_speed_mps == pytest.approx(2.0, abs=0.05)
    assert kf.info.closing_sigma_mps is not None and fit.info.closing_sigma_mps is None
    # a dropout keeps the tracked closing speed (the fit's prediction holds the front)
    held = kf.update(SonarFrame(1.0, None), 2.0)
    assert held.front_m is not None and held.closing_speed_mps == pytest.approx(2.0, abs=0.05)


def test_the_eeec_default_stays_the_regression_fit_and_the_baselines_take_the_tracker():
    from eeec.controller_registry import make_controller

    assert getattr(make_controller("eeec"), "closing_estimator", "regression") == "regression"
    for name in ("acc", "aeb", "idm", "fuzzy-ttc", "acc-aeb"):
        assert make_controller(name).closing_estimator == "tracker"


def _replay(run_dir, estimator):
    """The run's fresh front readings through a builder: [(scenario time, estimate, true closing, truth gap)]."""
    offset = json.loads((run_dir / "summary.json").read_text())["log_offset_s"]
    rows = [r for r in csv.DictReader(line for line in open(run_dir / "run.csv") if not line.startswith("#"))
            if r["board_time_s"] and r["front_fresh"]]
    truth = list(csv.DictReader(open(run_dir / "truth.csv")))
    times = [float(r["t_s"]) for r in truth]
    builder = PerceptBuilder.for_estimator(estimator)
    out = []
    for r in rows:
        status = r["front_status"]
        echo = float(r["front_m"]) if status in ("ok", "too_close") and r["front_m"] else None
        frame = SonarFrame(float(r["board_time_s"]), echo, front_fresh=r["front_fresh"] == "1",
                           front_clear=status == "out_of_range")
        p = builder.update(frame, float(r["ego_speed_mps"]))
        t = float(r["host_time_s"]) + offset
        s = truth[min(bisect.bisect_left(times, t), len(truth) - 1)]
        if s["lead_speed_mps"] and s["gap_m"]:
            out.append((t, p.closing_speed_mps, float(s["ego_speed_mps"]) - float(s["lead_speed_mps"]),
                        float(s["gap_m"]), p.front_m))
    return out


def test_beats_the_regression_fit_on_the_cut_out_run_of_issue_22(tmp_path):
    # cut_out seed 1: the leader swerves away; its echo stays in the sonar's cone for another second, then the
    # reading slides from it to the stopped car behind (3.2 -> 3.1 -> 2.9 -> 2.7 m: no jump, so the fit keeps the
    # leader's echoes in its window and averages the two objects for half a second). Measured over the 0.5 s from
    # the first reading that falls >= 0.1 m below the one before (the slide), against the true closing speed.
    # Measured: mean error 0.28 m/s (tracker) against 0.99 (fit); the fit reads 0.20, 0.63, 1.15, 1.64 m/s
    # ping by ping while the truth is 2.21, the tracker 1.10, 2.27, 2.20, 2.00.
    import pathlib

    import sim_bench
    from sim_bench.bench import run_bench
    from sim_bench.bench_options import BenchOptions

    sc = pathlib.Path(sim_bench.__file__).parent / "scenarios" / "comparison" / "cut_out.toml"
    run_dir = tmp_path / "run"
    run_bench(BenchOptions(scenario=sc, controller="acc", plots=False, seed=1, out_dir=run_dir))
    errors = {}
    for estimator in ("regression", "tracker"):
        rows = [(t, est, true, front) for t, est, true, gap, front in _replay(run_dir, estimator) if front is not None]
        t0 = next(t for (t, _, true, front), (_, _, _, before) in zip(rows[1:], rows) if true > 1.0
                  and front < before - 0.1)
        window = [abs(est - true) for t, est, true, _ in rows if t0 <= t < t0 + 0.5]
        errors[estimator] = sum(window) / len(window)
    print("cut_out seed 1, mean |closing error| over the 0.5 s of the slide to the stopped car:", errors)
    assert errors["tracker"] < 0.5 * errors["regression"]
    assert errors["tracker"] < 0.5


def test_the_daemon_config_picks_the_estimator_for_any_controller_eeec_included():
    from eeec import protocol as proto
    from eeec.controller_registry import make_controller
    from eeec.daemon.config import ConfigError, config_from_dict
    from eeec.daemon.core import DaemonCore

    from .conftest import Cruise, ScriptPort

    def core(controller, estimator=None):
        cfg = config_from_dict({"percept": {"closing_estimator": estimator}} if estimator else {})
        ports = {"thalamus": ScriptPort(proto.BoardRole.THALAMUS), "motor": ScriptPort(proto.BoardRole.MOTOR)}
        return DaemonCore(controller, cfg, {r: (f"/dev/{r}", (lambda p=p: p)) for r, p in ports.items()},
                          clock=lambda: 0.0, started=0.0)

    assert core(make_controller("eeec")).builder.tracker is None            # the paper-faithful default
    assert core(make_controller("eeec"), "tracker").builder.tracker is not None   # offered to EEEC too
    assert core(make_controller("acc")).builder.tracker is not None         # the baselines ask for it
    assert core(make_controller("acc"), "regression").builder.tracker is None
    assert core(Cruise()).builder.tracker is None                           # a controller that says nothing
    with pytest.raises(ConfigError, match="closing_estimator"):
        config_from_dict({"percept": {"closing_estimator": "kalman"}})


def test_a_clock_that_goes_back_is_a_reboot_the_track_restarts():
    tracker = ClosingSpeedTracker()
    for i in range(10):
        tracker.update(5.0 + i * DT, ECHO, 3.0 - 0.1 * i, 1.0)
    est = tracker.update(0.1, ECHO, 2.0, 1.0)    # the board rebooted: its clock restarts
    assert est.new_object and est.closing_mps == pytest.approx(1.0)


def test_a_repeated_reading_keeps_the_tracked_object_speed_against_the_ego_speed_now():
    builder = PerceptBuilder.for_estimator("tracker")
    for i in range(10):   # an object standing still, the ego at 2 m/s
        builder.update(SonarFrame(i * DT, 4.0 - 0.2 * i), 2.0)
    p = builder.update(SonarFrame(0.95, 2.2, front_fresh=False), 1.0)   # not a new ping; the ego has slowed
    assert p.closing_speed_mps == pytest.approx(1.0, abs=0.05)
