"""Faults on the bench: a lost sensor link, a killed daemon, a noisy line.

In virtual time (the default) the faults act on the virtual cables and on the daemon's core
(a "killed" daemon simply stops: no brake on the way out, as after SIGKILL); the real-time
variants pull a real pty and SIGKILL a real daemon process, which is what they test."""
from __future__ import annotations

import pytest

from eeec.daemon.config import DaemonConfig
from sim_bench.bench import Fault, first_after

pytestmark = pytest.mark.slow
SLACK_S = 0.15          # scheduling slack of a loaded 2-core machine (bench tick, pty latency)


def fault_time(run, name: str) -> float:
    ev = [e for e in run.summary["bench_events"] if e["name"] == name]
    assert ev, run.describe()
    return ev[0]["t_s"]


def test_closing_the_thalamus_pty_brakes_then_the_daemon_reconnects(bench_run):
    run = bench_run("stationary_hazard_10m", seed=2, duration=9.0,
                    faults=(Fault("close_thalamus", 2.0, value=1.5, when_driving=True),))
    t_cut = fault_time(run, "close_thalamus")
    braking = first_after(run.truth, t_cut, lambda s: s.brake > 0.5)
    assert braking is not None, run.describe()
    limit = DaemonConfig().timeouts.sonar_loss_s + run.summary["motor_command_timeout_s"]
    assert braking.t_s - t_cut <= limit + SLACK_S, (braking.t_s - t_cut, limit, run.describe())
    # the daemon saw it go, logged why, reconnected and drove on after a re-arm
    names = [e.name for e in run.log.events]
    assert "disconnect" in names and "reconnect" in names, names
    assert names.index("reconnect") < len(names) - 1 - names[::-1].index("armed"), names
    resumed = [r for r in run.rows if r["t_s"] > t_cut + 1.5 and r["mode"] == "drive"]
    assert resumed, run.describe()
    assert not run.summary["collision"], run.describe()


def check_sigkill(run) -> None:
    t_kill = fault_time(run, "sigkill_daemon")
    braking = first_after(run.truth, t_kill, lambda s: s.brake > 0.5)
    assert braking is not None, "the motor board never braked after the daemon died\n" + run.describe()
    timeout = run.summary["motor_command_timeout_s"]
    if "brake_edges_board_s" in run.summary:
        # simavr: judge the firmware on its own clock (emulation may run slower than the wall)
        kill_board = [e for e in run.summary["bench_events"] if e["name"] == "sigkill_daemon"][0]["board_t_s"]
        edge = next(t for t in run.summary["brake_edges_board_s"] if t >= kill_board)
        assert edge - kill_board <= timeout + SLACK_S, (edge - kill_board, timeout, run.describe())
    else:
        assert braking.t_s - t_kill <= timeout + SLACK_S, (braking.t_s - t_kill, timeout, run.describe())
    # the wheels were driven until the kill, and stay braked after it
    before = [s for s in run.truth if t_kill - 0.05 <= s.t_s < t_kill]
    assert before and all(s.brake == 0.0 for s in before), run.describe()
    after = [s for s in run.truth if s.t_s >= braking.t_s]
    assert all(s.brake > 0.5 and s.pwm_permille == 0 for s in after), run.describe()
    assert run.truth[-1].ego_speed_mps < 0.05
    # the daemon's log kept every row up to the kill
    assert run.rows and max(r["t_s"] for r in run.rows) > t_kill - 0.2


def test_sigkill_of_the_daemon_lets_the_motor_firmware_brake(bench_run):
    check_sigkill(bench_run("stationary_hazard_10m", seed=3, duration=4.0,
                            faults=(Fault("sigkill_daemon", 1.5, when_driving=True),)))


def test_real_sigkill_of_the_daemon_process_lets_the_motor_board_brake(bench_run):
    # real time: a real process, a real SIGKILL, the board's own timeout on the wall clock
    run = bench_run("stationary_hazard_10m", seed=3, duration=4.0, realtime=True,
                    faults=(Fault("sigkill_daemon", 1.5, when_driving=True),))
    assert run.result.daemon_returncode == -9, run.describe()
    check_sigkill(run)


def test_real_pty_closed_brakes_then_the_daemon_reconnects(bench_run):
    run = bench_run("stationary_hazard_10m", seed=2, duration=9.0, realtime=True,
                    faults=(Fault("close_thalamus", 2.0, value=1.5, when_driving=True),))
    t_cut = fault_time(run, "close_thalamus")
    braking = first_after(run.truth, t_cut, lambda s: s.brake > 0.5)
    limit = DaemonConfig().timeouts.sonar_loss_s + run.summary["motor_command_timeout_s"]
    assert braking is not None and braking.t_s - t_cut <= limit + SLACK_S, run.describe()
    assert "reconnect" in [e.name for e in run.log.events], run.describe()


def test_one_percent_corrupted_bytes_are_counted_and_the_run_completes(bench_run):
    run = bench_run("stationary_hazard_10m", seed=1, duration=14.0, faults=(Fault("corrupt", 0.0, value=0.01),))
    s = run.summary
    assert not s["collision"], run.describe()
    link = s["link"]
    assert link["thalamus"]["crc_errors"] > 0 and link["motor"]["crc_errors"] > 0, run.describe()
    # the boards dropped the host's corrupted frames too
    assert s["board_counters"]["motor"]["rx_crc_errors"] > 0, s["board_counters"]
    # the run completed: it lasted the whole scenario and the vehicle stopped short
    assert run.truth[-1].t_s >= 13.9
    assert run.truth[-1].ego_speed_mps < 0.05 and run.truth[-1].gap_m > 0.1, run.describe()


def test_a_silent_wheel_encoder_stops_the_vehicle_and_keeps_it_stopped(bench_run):
    # the speed loop would read standstill and drive harder: the daemon stops instead
    # (while the motor is driven: a stopped car with the throttle at 0 shows nothing to check)
    run = bench_run("stationary_hazard_10m", seed=2, duration=8.0,
                    faults=(Fault("encoder_lost", 0.5, when_driving=True),))
    t_fault = fault_time(run, "encoder_lost")
    names = [e.name for e in run.log.events]
    assert "encoder_fault" in names, names
    silence = DaemonConfig().timeouts.encoder_silence_s
    braking = first_after(run.truth, t_fault, lambda s: s.brake > 0.5)
    assert braking is not None and braking.t_s - t_fault < silence + 0.2, run.describe()
    assert not run.summary["collision"] and run.truth[-1].ego_speed_mps < 0.05
    assert names.count("armed") == names[:names.index("encoder_fault")].count("armed")   # never re-armed
