"""The pty-mode board emulations, talked to over their ptys with eeec.link as the daemon would.

Most tests drive the boards with a hand-moved clock (exact, repeatable board timing);
one runs the bench's real-time loop (`sim_bench.physics_loop.Physics` on an `EmulatedRig`).
A lone motor board here is the host's path alone (envelope=False): with its envelope on and
no thalamus on Serial1 it brakes, which test_envelope_board.py tests.
"""
from __future__ import annotations

import statistics
import time

import numpy as np
import pytest

from eeec import protocol as P
from sim_bench import fwlogic
from sim_bench.emulated_rig import EmulatedRig
from sim_bench.physics_loop import CATCH_UP_STEPS, Physics
from sim_bench.boards import MotorBoard, ThalamusBoard
from sim_bench.fault_models import SonarFault
from sim_bench.road_users import StationaryHazard
from sim_bench.sonar import SonarArray, SonarParams
from sim_bench.vehicle import Vehicle, VehicleParams
from sim_bench.world import World

pytestmark = pytest.mark.timeout(120)


def run(board, clock, seconds: float, step: float = 0.001) -> None:
    for _ in range(round(seconds / step)):
        clock.advance(step)
        board.poll()


def settle() -> None:
    time.sleep(0.05)   # let the link's reader thread pick up what the board wrote


def of(messages, cls):
    return [m for m in messages if isinstance(m, cls)]


def hazard_world(distance: float = 2.5) -> World:
    ego = Vehicle(VehicleParams())
    return World(ego, [StationaryHazard(distance)], SonarArray(SonarParams()),
                 sonar_rng=np.random.default_rng(3), auto_sonar=False)


# ------------------------------------------------------------------ thalamus

def test_thalamus_identifies_itself_and_reports_every_ping(clock, open_link, drain):
    world = hazard_world(2.5)
    board = ThalamusBoard(world.ping, clock=clock)
    link = open_link(board.path)
    run(board, clock, 3.1)
    settle()
    msgs = drain(link)
    ident = of(msgs, P.Identify)[0]
    assert ident.role == P.BoardRole.THALAMUS and ident.schema_hash == P.SCHEMA_HASH
    assert (ident.fw_major, ident.fw_minor, ident.fw_patch) == board.fw_version
    boot = of(msgs, P.Event)[0]
    assert boot.code == P.EventCode.BOOT and boot.detail == P.ResetCause.POWER_ON

    readings = of(msgs, P.SonarReadings)
    interval_ms = board.logic.config_get("sonar_interval_ms")
    assert len(readings) == pytest.approx(3100 / interval_ms, abs=2)
    steps = np.diff([r.timestamp_us for r in readings])
    assert np.all(np.abs(steps - interval_ms * 1000) <= 1000)         # one ping per interval
    order = [int(r.fresh_mask) for r in readings[:6]]
    assert order == [1, 2, 4, 1, 2, 4]                                 # front, left, right
    fronts = [r for r in readings[6:] if r.fresh_mask == P.SonarMask.FRONT]
    assert all(r.front_status == P.SonarStatus.OK for r in fronts)
    assert all(abs(r.front_mm - 2500) < 60 for r in fronts)
    # nothing beside the road: the side sonars hear nothing (the HC-SR04's 38 ms pulse)
    assert all(r.left_status == P.SonarStatus.NO_TARGET for r in readings[6:])
    assert len(of(msgs, P.Heartbeat)) == 3


def front_statuses(clock, open_link, drain, distance_m: float | None) -> list:
    world = hazard_world(distance_m) if distance_m is not None else \
        World(Vehicle(VehicleParams()), [], SonarArray(SonarParams()), sonar_rng=np.random.default_rng(3),
              auto_sonar=False)
    board = ThalamusBoard(world.ping, clock=clock)
    link = open_link(board.path)
    run(board, clock, 1.0)
    settle()
    fronts = [r for r in of(drain(link), P.SonarReadings) if r.fresh_mask == P.SonarMask.FRONT]
    assert fronts and all(r.front_mm == 0 for r in fronts if r.front_status != P.SonarStatus.OK)
    assert all(r.range_mm == board.logic.config_get("sonar_max_range_mm") for r in fronts)
    return [r.front_status for r in fronts]


def test_thalamus_applies_the_firmware_range_limit(clock, open_link, drain):
    # the model's sonar (10 m) sees the hazard; the firmware's sonar_max_range_mm does not accept it
    max_m = fwlogic.config_keys(fwlogic.BOARD_THALAMUS)["sonar_max_range_mm"].default / 1000.0
    assert SonarParams().max_range_m > max_m + 0.5
    # an echo from just beyond the limit ends before the echo timeout (round trip + 1 ms): heard
    statuses = front_statuses(clock, open_link, drain, max_m + 0.05)
    assert set(statuses) == {P.SonarStatus.OUT_OF_RANGE}


def test_thalamus_says_no_target_when_it_hears_nothing_in_range(clock, open_link, drain):
    # nothing at all: the HC-SR04's 38 ms nothing-heard pulse is still high at the echo timeout
    assert set(front_statuses(clock, open_link, drain, None)) == {P.SonarStatus.NO_TARGET}


def test_thalamus_cannot_hear_a_far_echo_in_time_and_says_no_target(clock, open_link, drain):
    # 0.5 m past the limit the echo is still on its way at the timeout: as nothing heard
    max_m = fwlogic.config_keys(fwlogic.BOARD_THALAMUS)["sonar_max_range_mm"].default / 1000.0
    assert set(front_statuses(clock, open_link, drain, max_m + 0.5)) == {P.SonarStatus.NO_TARGET}


def two_seconds_of_front(board, clock, open_link, drain):
    """Every message of 2 s of pings, one per reading (no median), and the front-only frames."""
    link = open_link(board.path)
    board.logic.config_set("median_window", 1)
    run(board, clock, 2.0)
    settle()
    msgs = drain(link)
    return msgs, [r for r in of(msgs, P.SonarReadings) if r.fresh_mask == P.SonarMask.FRONT]


def test_thalamus_lost_echoes_become_no_target_not_a_sensor_fault(clock, open_link, drain):
    # the model's dropouts: the HC-SR04 heard nothing and answers its no-target pulse
    world = hazard_world(2.0)
    world.sonars = SonarArray(SonarParams(dropout_prob=1.0))
    msgs, fronts = two_seconds_of_front(ThalamusBoard(world.ping, clock=clock), clock, open_link, drain)
    assert fronts and all(r.front_status == P.SonarStatus.NO_TARGET for r in fronts)
    assert not [e for e in of(msgs, P.Event) if e.code == P.EventCode.SENSOR_FAULT]


def test_thalamus_dead_echo_line_becomes_no_echo_and_a_sensor_fault(clock, open_link, drain):
    # the echo line never rises (a dead sensor, a cut wire): no_echo, and after five in a row the
    # sensor is reported faulty, once
    board = ThalamusBoard(hazard_world(2.0).ping, clock=clock)
    board.sense_fault = SonarFault("dead", 0)
    msgs, fronts = two_seconds_of_front(board, clock, open_link, drain)
    assert fronts and all(r.front_status == P.SonarStatus.NO_ECHO for r in fronts)
    faults = [e for e in of(msgs, P.Event) if e.code == P.EventCode.SENSOR_FAULT]
    assert [e.detail for e in faults] == [int(P.SonarMask.FRONT)]


def test_config_changes_the_ping_interval_and_bad_values_are_refused(clock, open_link, drain):
    board = ThalamusBoard(hazard_world().ping, clock=clock)
    link = open_link(board.path)
    run(board, clock, 0.1)
    link.send(P.ConfigSet(key=P.ConfigKey.SONAR_INTERVAL_MS, value=36))
    link.send(P.ConfigSet(key=P.ConfigKey.SONAR_INTERVAL_MS, value=5))          # below the minimum
    link.send(P.ConfigGet(key=P.ConfigKey.COMMAND_TIMEOUT_MS))                   # a motor key
    link.send(P.ConfigGet(key=99))                                               # nobody's key
    settle()
    run(board, clock, 1.0)
    settle()
    msgs = drain(link)
    answers = of(msgs, P.ConfigValue)
    assert [(a.key, a.value, a.status) for a in answers] == [
        (P.ConfigKey.SONAR_INTERVAL_MS, 36, P.ConfigStatus.OK),
        (P.ConfigKey.SONAR_INTERVAL_MS, 36, P.ConfigStatus.OUT_OF_RANGE),
        (P.ConfigKey.COMMAND_TIMEOUT_MS, 0, P.ConfigStatus.UNKNOWN_KEY),
        (99, 0, P.ConfigStatus.UNKNOWN_KEY)]
    assert any(e.code == P.EventCode.CONFIG_CHANGED for e in of(msgs, P.Event))
    late = of(msgs, P.SonarReadings)[-5:]
    assert statistics.median(np.diff([r.timestamp_us for r in late])) == pytest.approx(36_000, abs=1500)


# ------------------------------------------------------------------ motor

def command(link, mode, throttle=0, brake=0, seq=[0]):
    seq[0] += 1
    link.send(P.MotorCommand(command_seq=seq[0] & 0xFFFF, mode=mode, throttle_permille=throttle, brake_level=brake))


def stream(link, board, clock, seconds, mode, throttle=0, brake=0, period=0.02):
    for _ in range(round(seconds / period)):
        command(link, mode, throttle, brake)
        settle_short()
        run(board, clock, period)


def settle_short() -> None:
    time.sleep(0.002)


def rearm(link, board, clock) -> None:
    stream(link, board, clock, 0.1, P.MotorMode.BRAKE, brake=255)
    command(link, P.MotorMode.REARM)
    settle_short()
    run(board, clock, 0.02)


def test_motor_brakes_from_boot_until_rearmed(clock, open_link, drain):
    board = MotorBoard(clock=clock, envelope=False)
    link = open_link(board.path)
    run(board, clock, 0.5)
    assert board.actuation.brake == 1.0 and board.actuation.duty_permille == 0
    stream(link, board, clock, 0.3, P.MotorMode.DRIVE, throttle=500)     # driving without a rearm
    assert board.actuation.brake == 1.0 and board.actuation.duty_permille == 0
    settle()
    statuses = of(drain(link), P.MotorStatus)
    period_s = P.CONFIG_KEYS[P.ConfigKey.STATUS_INTERVAL_MS].default / 1000.0    # the board's default
    assert len(statuses) == pytest.approx(0.8 / period_s, abs=2)
    assert all(s.failsafe_state == P.FailsafeState.FAILSAFE and s.failsafe_reason == P.FailsafeReason.BOOT
               and s.brake_state == P.BrakeState.APPLIED and s.applied_permille == 0 for s in statuses)


def test_motor_follows_the_throttle_through_the_ramp_after_rearm(clock, open_link, drain):
    board = MotorBoard(clock=clock, envelope=False)
    link = open_link(board.path)
    run(board, clock, 0.1)
    rearm(link, board, clock)
    assert board.output.armed
    assert board.actuation.duty_permille == 0      # stays stopped until the next drive command
    up = board.logic.config_get("ramp_up_permille_per_s")
    stream(link, board, clock, 0.6, P.MotorMode.DRIVE, throttle=500)
    applied = board.actuation.duty_permille
    assert applied == pytest.approx(up * 0.6, abs=up * 0.05)         # ramp-limited, not a jump
    assert board.actuation.brake == 0.0
    stream(link, board, clock, 0.6, P.MotorMode.DRIVE, throttle=500)
    assert board.actuation.duty_permille == 500                        # reached the target
    settle()
    msgs = drain(link)
    statuses = [s for s in of(msgs, P.MotorStatus) if s.failsafe_state == P.FailsafeState.ARMED]
    applied_seq = [s.applied_permille for s in statuses]
    assert applied_seq == sorted(applied_seq) and applied_seq[-1] == 500
    assert statuses[-1].target_permille == 500 and statuses[-1].direction == P.Direction.FORWARD
    assert statuses[-1].last_command_seq > 0
    assert any(e.code == P.EventCode.FAILSAFE_CLEARED for e in of(msgs, P.Event))


def driving_motor(clock, open_link, throttle=400):
    """A motor board re-armed and driving steadily at `throttle`, with its host link."""
    board = MotorBoard(clock=clock, envelope=False)
    link = open_link(board.path)
    run(board, clock, 0.05)
    rearm(link, board, clock)
    stream(link, board, clock, 1.0, P.MotorMode.DRIVE, throttle=throttle)
    assert board.actuation.duty_permille == throttle
    return board, link


def test_motor_fails_safe_after_the_command_timeout_and_says_why(clock, open_link, drain):
    board, link = driving_motor(clock, open_link)
    drain(link, timeout=0.1)
    timeout_s = board.logic.config_get("command_timeout_ms") / 1000.0
    run(board, clock, timeout_s - 0.05)                                 # commands stopped
    assert board.actuation.duty_permille == 400
    run(board, clock, 0.1)
    assert board.actuation.duty_permille == 0 and board.actuation.brake == 1.0
    run(board, clock, 0.2)
    settle()
    msgs = drain(link)
    entered = [e for e in of(msgs, P.Event) if e.code == P.EventCode.FAILSAFE_ENTERED]
    assert [e.detail for e in entered] == [P.FailsafeReason.COMMAND_TIMEOUT]
    last = of(msgs, P.MotorStatus)[-1]
    assert last.failsafe_state == P.FailsafeState.FAILSAFE
    assert last.failsafe_reason == P.FailsafeReason.COMMAND_TIMEOUT
    assert last.brake_state == P.BrakeState.APPLIED and last.applied_permille == 0


def test_configured_command_timeout_is_obeyed(clock, open_link, drain):
    board = MotorBoard(clock=clock, envelope=False)
    link = open_link(board.path)
    run(board, clock, 0.05)
    link.send(P.ConfigSet(key=P.ConfigKey.COMMAND_TIMEOUT_MS, value=250))
    link.send(P.ConfigSet(key=P.ConfigKey.RAMP_UP_PERMILLE_PER_S, value=0))    # out of range
    settle_short()
    run(board, clock, 0.02)
    settle()
    answers = of(drain(link), P.ConfigValue)
    assert (answers[0].value, answers[0].status) == (250, P.ConfigStatus.OK)
    default_up = fwlogic.config_keys(fwlogic.BOARD_MOTOR)["ramp_up_permille_per_s"].default
    assert (answers[1].value, answers[1].status) == (default_up, P.ConfigStatus.OUT_OF_RANGE)
    rearm(link, board, clock)
    stream(link, board, clock, 0.3, P.MotorMode.DRIVE, throttle=300)   # the last one 20 ms ago
    run(board, clock, 0.2)
    assert board.output.armed
    run(board, clock, 0.04)
    assert not board.output.armed


def test_emergency_stop_cuts_the_motor_at_once(clock, open_link, drain):
    board, link = driving_motor(clock, open_link)
    command(link, P.MotorMode.EMERGENCY_STOP)
    settle_short()
    run(board, clock, 0.001)
    assert board.actuation.duty_permille == 0 and board.actuation.brake == 1.0
    stream(link, board, clock, 0.2, P.MotorMode.DRIVE, throttle=400)   # still braked until rearm
    assert board.actuation.duty_permille == 0
    link.send(P.Request(message_id=P.MotorStatus.ID))
    settle_short()
    run(board, clock, 0.001)
    settle()
    last = of(drain(link), P.MotorStatus)[-1]
    assert last.failsafe_reason == P.FailsafeReason.HOST_REQUEST


def test_motor_status_reports_the_encoder(clock, open_link, drain):
    board = MotorBoard(clock=clock, envelope=False)
    link = open_link(board.path)
    um = board.um_per_tick
    assert VehicleParams().tick_length_m == pytest.approx(um * 1e-6, rel=1e-3)   # plant and firmware agree
    board.feed_encoder(0)
    run(board, clock, 0.1)
    rearm(link, board, clock)
    ticks = 0
    for _ in range(100):            # 1 s at 100 ticks/s, driving forward
        command(link, P.MotorMode.DRIVE, 300)
        settle_short()
        for _ in range(10):
            ticks += 1 if _ % 10 == 0 else 0
            board.feed_encoder(ticks)
            run(board, clock, 0.001)
    link.send(P.Request(message_id=P.MotorStatus.ID))
    settle_short()
    run(board, clock, 0.001)
    settle()
    last = of(drain(link), P.MotorStatus)[-1]
    assert last.odometer_mm == pytest.approx(ticks * um / 1000, abs=um / 1000)
    assert last.wheel_speed_mm_s == pytest.approx(100 * um / 1000, rel=0.25)


# ------------------------------------------------------------------ link faults

def test_corrupted_bytes_are_rejected_and_counted_by_the_host(clock, open_link, drain):
    board = ThalamusBoard(hazard_world().ping, clock=clock, rng=np.random.default_rng(5))
    link = open_link(board.path)
    board.corrupt_tx = 0.01
    run(board, clock, 6.0)
    settle()
    good = of(drain(link), P.SonarReadings)
    c = link.counters
    assert board.counters.tx_bytes_corrupted > 0
    assert c.crc_errors + c.cobs_errors + c.length_errors + c.invalid_fields > 0
    sent = 6000 / board.logic.config_get("sonar_interval_ms")
    assert 0.5 * sent < len(good) < sent - 1      # most frames still get through, the bad ones do not


def test_corrupted_commands_are_rejected_and_counted_by_the_board(clock, open_link, drain):
    board = MotorBoard(clock=clock, rng=np.random.default_rng(2), envelope=False)
    link = open_link(board.path)
    run(board, clock, 0.01)
    board.corrupt_rx = 0.01
    for _ in range(200):
        link.send(P.Heartbeat(uptime_ms=1))
    settle()
    run(board, clock, 0.01)
    board.corrupt_rx = 0.0
    link.send(P.Request(message_id=P.LinkCounters.ID))
    settle()
    run(board, clock, 0.01)
    settle()
    counters = of(drain(link), P.LinkCounters)[-1]
    assert counters.crc_errors + counters.cobs_errors + counters.length_errors > 0
    assert 100 < counters.frames_ok < 201
    assert counters.resyncs > 0


def test_a_foreign_schema_is_reported_once(clock, open_link, drain):
    board = MotorBoard(clock=clock, envelope=False)
    link = open_link(board.path)
    run(board, clock, 0.01)
    for seq in range(3):
        link._write(P.encode_raw(P.Heartbeat.ID, P.Heartbeat(uptime_ms=1).pack(), seq, schema_hash16=0x1234))
    settle()
    run(board, clock, 2.5)            # reported with the next heartbeat, not once per frame
    settle()
    events = [e for e in of(drain(link), P.Event) if e.code == P.EventCode.SCHEMA_MISMATCH]
    assert [e.detail for e in events] == [(0x1234 << 16) | P.SCHEMA_HASH16]
    assert board.rx_counters.schema_mismatches == 3


def test_link_loss_and_replug_through_a_stable_path(clock, open_link, drain, tmp_path):
    board = MotorBoard(clock=clock, link=tmp_path / "motor", envelope=False)
    link = open_link(str(tmp_path / "motor"))
    run(board, clock, 0.2)
    settle()
    assert of(drain(link), P.MotorStatus)
    board.disconnect()
    deadline = time.monotonic() + 3.0
    while link.connected and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not link.connected
    assert not (tmp_path / "motor").exists()
    run(board, clock, 0.2)                      # the board goes on without a host: it counts drops
    assert board.counters.tx_dropped > 0
    board.reconnect()
    assert link.reopen()
    time.sleep(0.05)
    link.send(P.Request(message_id=P.Identify.ID))
    settle_short()
    run(board, clock, 0.01)
    settle()
    ident = of(drain(link), P.Identify)[-1]
    assert ident.role == P.BoardRole.MOTOR and ident.reset_cause == P.ResetCause.EXTERNAL
    # a rebooted board starts its counters afresh and boots braked again
    assert board.rx_counters.frames_ok == 1
    assert board.actuation.brake == 1.0 and not board.output.armed


def test_a_silent_board_sends_nothing(clock, open_link, drain):
    board = ThalamusBoard(hazard_world().ping, clock=clock)
    link = open_link(board.path)
    run(board, clock, 0.2)
    board.silent = True
    silent_from_us, sent = board.board_us(clock.t), board.counters.tx_frames
    run(board, clock, 1.0)
    assert board.counters.tx_frames == sent and board.counters.tx_dropped > 0
    board.silent = False
    back_from_us = board.board_us(clock.t)
    run(board, clock, 0.3)
    settle()
    stamps = [r.timestamp_us for r in of(drain(link), P.SonarReadings)]
    # nothing from the silent second (a ping triggered just before the end may be sent after it)
    last_ping_us = back_from_us - board.logic.params()["echo_timeout_us"] - 1000
    assert not [t for t in stamps if silent_from_us <= t < last_ping_us]
    assert [t for t in stamps if t >= back_from_us]                          # and it talks again after


# ------------------------------------------------------------------ the bench, real time

def test_the_real_time_bench_loop_closes_the_loop_over_ptys(open_link, drain, tmp_path):
    world = hazard_world(3.0)
    rig = EmulatedRig(world, tmp_path)
    bench = Physics(world, rig, duration_s=60.0)
    bench.start()
    try:
        thalamus = open_link(str(tmp_path / "thalamus"))
        motor = open_link(str(tmp_path / "motor"))
        ident = thalamus.request(P.Identify, timeout=1.0)
        assert ident is not None and ident.role == P.BoardRole.THALAMUS
        # no median filter: the reported front gap then lags the truth by one sample at most
        ack = thalamus.request(P.ConfigValue, send=P.ConfigSet(key=P.ConfigKey.MEDIAN_WINDOW, value=1))
        assert ack is not None and ack.status == P.ConfigStatus.OK and ack.value == 1
        assert world.t == 0.0                              # held until the motor is armed
        for mode, n in ((P.MotorMode.BRAKE, 5), (P.MotorMode.REARM, 1)):
            for _ in range(n):
                command(motor, mode, 0, 255 if mode == P.MotorMode.BRAKE else 0)
                time.sleep(0.02)
        drain(motor, timeout=0.01, max_s=0.05)
        drain(thalamus, timeout=0.01, max_s=0.05)
        statuses, readings = [], []
        for _ in range(75):                                # 1.5 s of driving at 40 %
            command(motor, P.MotorMode.DRIVE, 400)
            time.sleep(0.02)
            statuses += of(drain(motor, timeout=0.0, max_s=0.0), P.MotorStatus)
            readings += of(drain(thalamus, timeout=0.0, max_s=0.0), P.SonarReadings)
        state = world.state
        assert world.t > 1.0
        assert state.ego.speed_mps > 0.3 and state.gap_m < 3.0 and not state.collided
        status = statuses[-1]
        assert status.failsafe_state == P.FailsafeState.ARMED and status.applied_permille == 400
        assert status.wheel_speed_mm_s == pytest.approx(state.ego.speed_mps * 1000, rel=0.3, abs=80)
        fronts = [r for r in readings if r.fresh_mask == P.SonarMask.FRONT and r.front_status == P.SonarStatus.OK]
        assert fronts and fronts[-1].front_mm < fronts[0].front_mm <= 3050     # the hazard comes closer
        assert fronts[-1].front_mm == pytest.approx(state.gap_m * 1000, abs=200)
        time.sleep(0.6)                                    # commands stopped: failsafe brakes
        assert rig.motor.actuation.brake == 1.0
        assert len(bench.samples()) > 500                  # the loop ran at ~1 kHz meanwhile
    finally:
        bench.stop_flag.set()
        bench.join(5)
        rig.close()
    assert bench.error is None


def test_a_late_real_time_tick_catches_up_a_period_at_a_time():
    """The physics thread descheduled for 40 ms: the World and the boards then step through those
    40 ms about a period at a time, as the plant and the boards' loops went on meanwhile. Stepped
    at once, the motor board saw the stall's encoder edges together, read a faster wheel whose
    next edge was overdue and stopped the car (a false encoder_stall, loaded real-time runs)."""
    wall = [0.0]
    gaps = [0.001] * 5 + [0.040] + [0.001] * 3 + [0.7]      # the last: an absurd stall, cut short
    ticks: list[tuple[float, float]] = []

    class Loop:
        done = False

        def tick(self, now: float, dt: float) -> None:
            ticks.append((now, dt))
            if now == wall[0]:              # the tick at the wall time: the thread's next wake-up
                if gaps:
                    wall[0] += gaps.pop(0)
                else:
                    self.done = True

    world = hazard_world()
    bench = Physics(world, None, duration_s=60.0, clock=lambda: wall[0])
    bench.loop = Loop()
    bench.run()                                             # in this thread: the clock is the test's
    assert bench.error is None and bench.overruns == 1     # the 0.7 s stall
    times = [t for t, _ in ticks]
    assert times == sorted(times) and times[-1] == wall[0]
    before_cut = [dt for t, dt in ticks if t <= 0.048 + 1e-9]
    assert max(before_cut) <= 0.00105 and len(before_cut) == 1 + 8 + 40     # 40 steps for the 40 ms
    assert sum(before_cut) == pytest.approx(0.048)                  # world time on the wall clock
    # the absurd stall steps its 0.5 s cap in CATCH_UP_STEPS steps
    assert len(ticks) - len(before_cut) == CATCH_UP_STEPS
    assert sum(dt for _, dt in ticks) == pytest.approx(0.048 + 0.5)


def test_the_emulated_motor_keeps_the_firmware_link_policy(clock, open_link, drain):
    # the same rules as the ELF (tests/hil/test_hardening.py), through the firmware's own code
    board, link = driving_motor(clock, open_link, throttle=300)
    drain(link, timeout=0.1)
    spoofed = P.encode(P.ConfigSet(key=P.ConfigKey.COMMAND_TIMEOUT_MS, value=5000), 0, P.BoardRole.THALAMUS)
    link._write(spoofed)
    for _ in range(5):
        link._write(P.encode(P.MotorCommand(command_seq=0, mode=P.MotorMode.DRIVE, throttle_permille=900), 1,
                             P.BoardRole.THALAMUS))
        stream(link, board, clock, 0.04, P.MotorMode.DRIVE, throttle=300)
    assert board.actuation.duty_permille == 300
    command(link, P.MotorMode.DRIVE, 300)
    link.send(P.ConfigSet(key=P.ConfigKey.RAMP_DOWN_PERMILLE_PER_S, value=3000))
    settle_short()
    run(board, clock, 0.02)
    link.send(P.Request(message_id=P.LinkCounters.ID))
    settle_short()
    run(board, clock, 0.02)
    settle()
    msgs = drain(link)
    values = of(msgs, P.ConfigValue)
    assert [(v.key, v.status) for v in values] == [
        (P.ConfigKey.COMMAND_TIMEOUT_MS, P.ConfigStatus.NOT_PERMITTED),
        (P.ConfigKey.RAMP_DOWN_PERMILLE_PER_S, P.ConfigStatus.LOCKED)]
    assert board.logic.config_get("command_timeout_ms") == 250
    assert of(msgs, P.LinkCounters)[-1].refused == 1 + 5 + 1


def thalamus_answers(board, link, clock, drain, key, value) -> P.ConfigValue:
    link.send(P.ConfigSet(key=key, value=value))
    settle_short()
    run(board, clock, 0.002)
    settle()
    return of(drain(link), P.ConfigValue)[-1]


def test_the_thalamus_locks_its_settings_while_the_motor_board_says_armed(clock, open_link, drain):
    board = ThalamusBoard(hazard_world().ping, clock=clock)
    link = open_link(board.path)
    run(board, clock, 0.1)
    drain(link, timeout=0.1)
    rng = P.ConfigKey.SONAR_MAX_RANGE_MM
    # a lone thalamus (no MotorStatus ever heard): the host configures it
    v = thalamus_answers(board, link, clock, drain, rng, 4000)
    assert (v.value, v.status) == (4000, P.ConfigStatus.OK)
    # the motor board's status on the inter-board link says armed: every sonar key is locked
    for key, value in ((rng, 3000), (P.ConfigKey.SONAR_INTERVAL_MS, 36), (P.ConfigKey.MEDIAN_WINDOW, 1)):
        board.motor_status_heard(True, clock())
        v = thalamus_answers(board, link, clock, drain, key, value)
        assert v.status == P.ConfigStatus.LOCKED, key
    assert board.logic.config_get("sonar_max_range_mm") == 4000
    assert board.logic.config_get("median_window") == 3
    # in failsafe: unlocked again
    board.motor_status_heard(False, clock())
    v = thalamus_answers(board, link, clock, drain, rng, 3000)
    assert (v.value, v.status) == (3000, P.ConfigStatus.OK)
    # the link falls silent after it was heard (a cut wire): unknown, so locked
    run(board, clock, fwlogic.build_constant("EEEC_MOTOR_STATUS_SILENCE_MS", "link_policy.h") / 1000.0)
    assert board.vehicle_armed(clock())
    v = thalamus_answers(board, link, clock, drain, rng, 2500)
    assert (v.value, v.status) == (3000, P.ConfigStatus.LOCKED)
    # a reboot forgets the motor board: a lone thalamus again
    board.reboot()
    run(board, clock, 0.1)
    drain(link, timeout=0.1)
    assert not board.vehicle_armed(clock())
