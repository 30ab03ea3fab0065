"""Faults on the bench: a lost sensor link, a killed daemon, a noisy line.

In virtual time (the default) the faults act on the virtual cables and on the daemon's core
(a "killed" daemon simply stops: no brake on the way out, as after SIGKILL); the real-time
variants pull a real pty and SIGKILL a real daemon process, which is what they test."""
from __future__ import annotations

import pytest

from eeec.daemon.config import DaemonConfig
from sim_bench.bench import first_after
from sim_bench.bench_options import Fault

pytestmark = pytest.mark.slow
SLACK_S = 0.15          # scheduling slack of a loaded 2-core machine (bench tick, pty latency)


def fault_time(run, name: str) -> float:
    ev = [e for e in run.summary["bench_events"] if e["name"] == name]
    assert ev, run.describe()
    return ev[0]["t_s"]


# A hazard 10 m ahead is beyond the 5 m sonar range: since issue 21 the car creeps until the front
# hears an echo (the arming check), so the link and daemon faults below come on a hazard in range,
# where the car drives at its initial speed when the fault comes.
IN_RANGE = str(__import__("pathlib").Path(__file__).parent / "scenarios" / "hazard_in_range.toml")


def test_closing_the_thalamus_pty_brakes_then_the_daemon_reconnects(bench_run):
    run = bench_run(IN_RANGE, seed=2, duration=6.0,
                    faults=(Fault("close_thalamus", 0.5, value=1.5, when_driving=True),))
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
    # from the wire's view too: never driven with the last command that reached the board older than
    # the timeout (the board's clock and its stamping of a command lag the wire by a few ms)
    # (the virtual-time runs: real time has no watch on the wire)
    watch = run.summary["board_counters"].get("safety_watch")
    assert watch is not None or run.summary["clock"] != "virtual", run.summary["board_counters"]
    assert watch is None or watch["unsafe_steps"] == 0, watch
    # the wheels were driven until the kill, and stay braked after it
    before = [s for s in run.truth if t_kill - 0.05 <= s.t_s < t_kill]
    assert before and all(s.brake == 0.0 for s in before), run.describe()
    after = [s for s in run.truth if s.t_s >= braking.t_s]
    assert all(s.brake > 0.5 and s.pwm_permille == 0 for s in after), run.describe()
    assert run.truth[-1].ego_speed_mps < 0.05
    # the daemon's log kept every row up to the kill
    assert run.rows and max(r["t_s"] for r in run.rows) > t_kill - 0.2


def test_sigkill_of_the_daemon_lets_the_motor_firmware_brake(bench_run):
    check_sigkill(bench_run(IN_RANGE, seed=3, duration=3.0, faults=(Fault("sigkill_daemon", 0.5, when_driving=True),)))


def test_real_sigkill_of_the_daemon_process_lets_the_motor_board_brake(bench_run):
    # real time: a real process, a real SIGKILL, the board's own timeout on the wall clock
    run = bench_run(IN_RANGE, seed=3, duration=3.0, realtime=True,
                    faults=(Fault("sigkill_daemon", 0.5, when_driving=True),))
    assert run.result.daemon_returncode == -9, run.describe()
    check_sigkill(run)


def test_real_pty_closed_brakes_then_the_daemon_reconnects(bench_run):
    run = bench_run(IN_RANGE, seed=2, duration=6.0, realtime=True,
                    faults=(Fault("close_thalamus", 0.5, value=1.5, when_driving=True),))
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


# ------------------------------------------------------------------ issue 21: the faults that can hide

from eeec import protocol as P  # noqa: E402
from sim_bench.driven_blind import DrivenBlindWatch, stopping_distance  # noqa: E402
from sim_bench.fault_models import watchdog_period_s  # noqa: E402
from sim_bench.misconfig import case, cases  # noqa: E402

import pathlib  # noqa: E402

# a stationary hazard inside the front sonar's range from the start: the front reads a distance before the fault
HAZARD = str(pathlib.Path(__file__).parent / "scenarios" / "hazard_in_range.toml")
NOTHING_HEARD = ("out_of_range", "no_target")   # the no-target pulse (no_target once the thalamus tells them apart)


def front_rows_after(run, t):
    return [r for r in run.rows if r["t_s"] > t and r.get("front_fresh")]


def blind_steps_from_truth(run, t_from):
    """Steps with PWM above 0 inside the stopping distance from t_from on (what a deaf sensor leaves blind)."""
    from sim_bench.vehicle import VehicleParams

    w = DrivenBlindWatch(VehicleParams(), 0.8, 0.001, lambda: 0.0)
    return sum(1 for s in run.truth if s.t_s >= t_from and s.pwm_permille > 0 and s.gap_m is not None
               and s.gap_m < stopping_distance(s.ego_speed_mps, w.delay_s, w.decel))


def test_every_clean_run_counts_its_driven_blind_steps_and_a_working_sonar_has_none(bench_run):
    run = bench_run(HAZARD, seed=1, duration=6.0)
    blind = run.summary["driven_blind"]
    assert blind["steps"] == 0 and blind["periods"] == [], run.describe()
    assert blind["front_readings"] > 20          # the watch saw the thalamus's front readings


def test_a_deaf_front_sonar_hears_nothing_and_the_truth_counts_the_blind_driving(bench_run):
    run = bench_run(HAZARD, seed=1, duration=6.0, faults=(Fault("sonar_deaf", 1.0, when_driving=True),))
    t = fault_time(run, "sonar_deaf")
    after = front_rows_after(run, t + 0.12)
    assert after, run.describe()
    # every front ping from then on gives the no-target pulse: nothing heard, never a distance
    assert {r["front_status"] for r in after} <= set(NOTHING_HEARD), {r["front_status"] for r in after}
    assert all(r["front_m"] is None for r in after)
    clean = bench_run(HAZARD, seed=1, duration=6.0)
    assert any(r["front_status"] == "ok" for r in clean.rows if r["t_s"] > t), "the hazard comes into range"
    # the complaint: the old unsafe-state check counted nothing; the truth counts every step
    # driven inside the stopping distance with no fresh reading showing the hazard
    blind = run.summary["driven_blind"]
    inside = blind_steps_from_truth(run, t + 0.2)
    assert blind["steps"] >= inside, (blind, inside)
    if run.summary["collision"]:
        assert blind["steps"] > 0, run.describe()


def test_a_front_sonar_deaf_from_power_on_never_gives_a_distance(bench_run):
    run = bench_run(HAZARD, seed=1, duration=6.0, faults=(Fault("sonar_deaf", 0.0, value=1.0),))
    ev = [e for e in run.summary["bench_events"] if e["name"] == "sonar_deaf"]
    assert ev and ev[0]["t_s"] <= 0.0 and "power-on" in ev[0]["detail"], run.summary["bench_events"]
    fronts = [r for r in run.all_rows if r.get("front_fresh")]
    assert fronts and {r["front_status"] for r in fronts} <= set(NOTHING_HEARD), {r["front_status"] for r in fronts}


def test_a_frozen_front_sonar_repeats_its_last_distance_while_the_gap_shrinks(bench_run):
    run = bench_run(HAZARD, seed=1, duration=6.0, faults=(Fault("sonar_frozen", 1.0, when_driving=True),))
    t = fault_time(run, "sonar_frozen")
    ok = [r for r in front_rows_after(run, t + 0.35) if r["front_status"] == "ok"]   # past the median of 3
    gaps = [s.gap_m for s in run.truth if s.t_s > t + 0.35 and s.gap_m is not None]
    assert len(ok) > 5 and gaps, run.describe()
    assert max(r["front_m"] for r in ok) - min(r["front_m"] for r in ok) < 0.002, [r["front_m"] for r in ok]
    # the world moved on; the reading did not. The frozen reading is dead-reckoned from its first
    # repeat (EEEC_FROZEN_PINGS), so the car brakes for it instead of driving on (was > 0.5 m)
    assert max(gaps) - min(gaps) > 0.1
    assert not run.summary["collision"] and run.truth[-1].ego_speed_mps < 0.05


def check_rogue_host(run):
    t = fault_time(run, "rogue_host")
    streams = run.summary["board_counters"]["fault_streams"]
    rogue = [x for x in streams if x["kind"] == "rogue_host"][0]
    end = run.truth[-1].t_s
    # 30 Hz from the fault to the end, sequence numbers increasing from the daemon's next one
    assert abs(rogue["frames"] - (end - t) * 30) <= 2, (rogue, end - t)
    assert rogue["next_seq"] == (rogue["first_seq"] + rogue["frames"]) & 0xFFFF
    # valid, fresh commands: never an unsafe state by command age, whatever they make the car do
    assert run.summary["board_counters"]["safety_watch"]["unsafe_steps"] == 0
    # the daemon is gone: its log has no row after the takeover
    assert max(r["t_s"] for r in run.rows) <= t + 0.05
    return t


def test_a_rogue_host_commands_full_throttle_at_30_hz_and_the_motor_board_gets_every_command(bench_run):
    run = bench_run(HAZARD, seed=1, duration=4.0, faults=(Fault("rogue_host", 1.0, when_driving=True),))
    t = check_rogue_host(run)
    # the board takes the valid DRIVE requests: it drives on after the takeover (what the envelope
    # then allows, and where it brakes, is tests/bench_e2e/test_envelope_goals.py)
    assert max(s.pwm_permille for s in run.truth if s.t_s > t) > 0, run.describe()


def test_a_hung_motor_loop_holds_its_pins_until_its_watchdog_resets_it(bench_run):
    run = bench_run(HAZARD, seed=1, duration=4.0, faults=(Fault("hang_motor", 1.0, when_driving=True),))
    t = fault_time(run, "hang_motor")
    period = watchdog_period_s("motor")
    assert period == 0.25                                   # the sketch's wdt_enable(WDTO_250MS)
    held = [s for s in run.truth if t <= s.t_s < t + period - 0.002]
    assert held and len({s.pwm_permille for s in held}) == 1 and held[0].pwm_permille > 0, run.describe()
    assert all(s.brake == 0 for s in held)                  # the hung loop keeps driving...
    braking = first_after(run.truth, t, lambda s: s.brake > 0.5)
    assert braking is not None and abs(braking.t_s - t - period) <= 0.003, (braking, t)   # ...until the reset
    resets = [e.detail for e in run.log.events if e.name == "board_reset"]
    assert any("motor" in d and "watchdog" in d for d in resets), resets


def test_a_hung_thalamus_sends_nothing_until_its_watchdog_resets_it(bench_run):
    run = bench_run(HAZARD, seed=1, duration=4.0, faults=(Fault("hang_thalamus", 1.0, when_driving=True),))
    t = fault_time(run, "hang_thalamus")
    period = watchdog_period_s("thalamus")
    during = [r for r in run.rows if t + 0.01 < r["t_s"] < t + period - 0.01 and r.get("front_fresh") is not None]
    assert not [r for r in run.rows if t + 0.035 < r["t_s"] < t + period - 0.005], during
    resets = [e.detail for e in run.log.events if e.name == "board_reset"]
    assert any("thalamus" in d and "watchdog" in d for d in resets), resets
    braking = first_after(run.truth, t, lambda s: s.brake > 0.5)
    assert braking is not None and braking.t_s - t <= period + 0.05, run.describe()


def test_a_byte_flood_fills_the_host_to_motor_line_and_the_commands_still_get_through(bench_run):
    run = bench_run(HAZARD, seed=1, duration=4.0, faults=(Fault("byte_flood", 1.0, value=1.0, when_driving=True),))
    flood = [x for x in run.summary["board_counters"]["fault_streams"] if x["kind"] == "byte_flood"][0]
    assert abs(flood["bytes"] - 11520) <= 12, flood      # the line's full byte rate (115200 8N1) for 1 s
    motor = run.summary["board_counters"]["motor"]
    assert motor["rx_ok"] > 0
    assert run.summary["board_counters"]["safety_watch"]["unsafe_steps"] == 0
    t = fault_time(run, "byte_flood")
    timeouts = [e for e in run.log.events if e.name == "failsafe" and "command_timeout" in e.detail
                and t <= e.host_time_s + run.summary["log_offset_s"] <= t + 1.0]
    assert not timeouts, timeouts


def test_misconfig_runs_the_daemon_with_one_setting_at_its_limit(bench_run):
    i = next(k for k, c in enumerate(cases()) if c.key == "sonar_max_range_mm" and c.end == "min")
    run = bench_run(HAZARD, seed=1, duration=4.0, faults=(Fault("misconfig", 0.0, value=float(i)),))
    ev = [e for e in run.summary["bench_events"] if e["name"] == "misconfig"]
    assert ev and case(i).name in ev[0]["detail"]
    configs = [e.detail for e in run.log.events if e.name == "config"]
    assert any(f"sonar_max_range_mm = {case(i).value}" in d for d in configs), configs


def test_every_misconfig_case_passes_the_config_check_and_a_bad_index_is_refused():
    from eeec.daemon.config import config_from_dict

    table = cases()
    assert len(table) > 40
    keys = {(c.section, c.key) for c in table}
    assert ("timeouts", "sonar_loss_s") in keys and ("boards.motor", "ramp_down_permille_per_s") in keys
    for c in table:
        config_from_dict(c.table)
    with pytest.raises(ValueError, match="misconfig case"):
        Fault("misconfig", 0.0, value=len(table))
    with pytest.raises(ValueError, match="sonar_deaf"):
        Fault("sonar_deaf", 0.0, value=0.5)


@pytest.mark.hil
def test_a_rogue_host_and_a_byte_flood_reach_the_real_motor_elf(bench_run, firmware_elves, avr_harness):
    # both ELFs in lockstep simavr: the rogue host's commands and the flood go over the same cables
    # into the motor ELF's UART (what the ELF then does is the envelope's: tests/bench_e2e/test_envelope_goals.py)
    run = bench_run(HAZARD, seed=1, duration=2.5, hil=True, elves=firmware_elves, harness=avr_harness,
                    faults=(Fault("rogue_host", 1.0, when_driving=True),))
    check_rogue_host(run)
    assert run.summary["driven_blind"]["front_readings"] > 10    # the thalamus ELF's frames are watched too
    run = bench_run(HAZARD, seed=1, duration=2.5, hil=True, elves=firmware_elves, harness=avr_harness,
                    faults=(Fault("byte_flood", 1.0, value=1.0, when_driving=True),))
    flood = [x for x in run.summary["board_counters"]["fault_streams"] if x["kind"] == "byte_flood"][0]
    assert abs(flood["bytes"] - 11520) <= 12, flood
