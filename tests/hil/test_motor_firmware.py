"""Acceptance tests of the real motor firmware (firmware/build/motor.elf) in
the emulated board: failsafe brake, ramped PWM, emergency stop.

Every time below is board time (the harness's t_us: emulated CPU cycles since
reset), so the results do not depend on how fast the host ran the emulation.
The host side is the real protocol stack (eeec.link over the board's pty).
"""
from __future__ import annotations

import time

import pytest
from eeec.protocol import CONFIG_KEYS, ConfigKey, FailsafeReason, FailsafeState, MotorMode, MotorStatus

from sim_bench.avr import AvrBoard
from sim_bench.fwlogic import build_constant

from .fw_helpers import CommandStream, FrontStream, config_get, link_to, signed

MARGIN_US = 50_000    # the brief's allowance on top of the command timeout
PWM_TOL = 3           # permille: the 800-step PWM and the harness's rounding
# the firmware ramps on millis(), which advances in 1.024 ms ticks and now
# and then by 2 at once: one step may carry up to one extra tick of ramp
CLOCK_JITTER_S = 0.0011
# the envelope lets reverse (no sensor behind) go up to creep, below creep speed
CREEP_PERMILLE = build_constant("EEEC_CREEP_PERMILLE")
SLOW_ROLL_TICKS_PER_S = 20      # ~0.2 m/s: below creep speed, and a tick well within the stall check


@pytest.fixture
def motor(firmware_elves, avr_harness):
    # the board's own front data (the thalamus's readings on UART1) and a turning wheel: what
    # its envelope needs to let the host drive
    with AvrBoard(firmware_elves["motor"], "motor", avr_harness, extra_args=["--trace-uart"]) as board:
        board.set_encoder_rate(SLOW_ROLL_TICKS_PER_S)
        front = FrontStream(board)
        try:
            yield board
        finally:
            front.stop()


def _status(link, timeout=2.0, predicate=None) -> MotorStatus:
    st = link.wait_for(MotorStatus, timeout, predicate)
    assert st is not None, "no MotorStatus from the board"
    return st


def _arm(board: AvrBoard, link, stream: CommandStream) -> None:
    """The failsafe re-arm handshake: a live command stream first, then rearm."""
    stream.set(0)
    time.sleep(0.3)                       # >= rearm_min_commands fresh commands
    stream.send_once(MotorMode.REARM)
    st = _status(link, predicate=lambda s: s.failsafe_state == FailsafeState.ARMED)
    assert st.failsafe_reason == FailsafeReason.NONE


def test_brake_engages_at_boot_and_when_commands_stop(motor):
    # What is measured, in board time: (1) from reset (t_us 0, so the boot
    # counts) to the brake pin going high with no command ever sent; (2) from
    # the moment the firmware could have read the last byte of the last
    # MotorCommand (the harness's uart rx ready_us) to the brake pin going
    # high. Both must be within command_timeout_ms + 50 ms, and (2) must not
    # trip early either.
    first = motor.wait_for(lambda e: e.is_pin("brake", 1), timeout=5)
    with link_to(motor) as link:
        timeout_us = config_get(link, ConfigKey.COMMAND_TIMEOUT_MS) * 1000
        assert first.t_us <= timeout_us + MARGIN_US
        st = _status(link)
        assert (st.failsafe_state, st.failsafe_reason) == (FailsafeState.FAILSAFE, FailsafeReason.BOOT)
        assert motor.brake == 1 and not motor.pwm_permille
        assert not [e for e in motor.events("pin") if e.is_pin("brake", 0) and e.t_us > first.t_us]

        stream = CommandStream(link)
        try:
            _arm(motor, link, stream)
            stream.set(300)
            motor.wait_for(lambda e: e.kind == "pwm" and e.int("duty") >= 100, timeout=10)
            assert motor.brake == 0
        finally:
            stream.stop()
        mark = motor.mark()
        tripped = motor.wait_for(lambda e: e.is_pin("brake", 1), timeout=5, since=mark)
        last_rx = [e for e in motor.events("uart", 0) if e.words == ("rx",) and e.t_us < tripped.t_us][-1]
        waited = tripped.t_us - last_rx.int("ready_us")
        assert timeout_us - 20_000 <= waited <= timeout_us + MARGIN_US
        assert motor.pwm_permille == 0
        st = _status(link, predicate=lambda s: s.failsafe_state == FailsafeState.FAILSAFE)
        assert st.failsafe_reason == FailsafeReason.COMMAND_TIMEOUT


def _check_ramp(history, up: float, down: float) -> None:
    """No PWM change is faster than the comfort ramp (beyond one PWM step)."""
    for a, b in zip(history, history[1:]):
        dt = (b.t_us - a.t_us) / 1e6
        sa, sb = signed(a), signed(b)
        if sa and sb and (sa > 0) != (sb > 0):
            pytest.fail(f"direction flipped without passing 0: {a} -> {b}")
        grow = abs(sb) - abs(sa)
        limit = (up if grow > 0 else down) * (dt + CLOCK_JITTER_S) + PWM_TOL
        assert abs(grow) <= limit, f"PWM {a.permille}->{b.permille} in {dt*1e3:.1f} ms exceeds the ramp"
    # and over longer spans too, where one PWM step of slack no longer hides a jump
    for i, a in enumerate(history):
        for b in history[i + 1:]:
            dt = (b.t_us - a.t_us) / 1e6
            if dt >= 0.05 and (signed(a) >= 0) == (signed(b) >= 0):
                grow = abs(signed(b)) - abs(signed(a))
                assert abs(grow) <= (up if grow > 0 else down) * dt * 1.05 + PWM_TOL, (a, b)


def test_pwm_follows_throttle_steps_within_the_ramp_limits(motor):
    with link_to(motor) as link:
        up = config_get(link, ConfigKey.RAMP_UP_PERMILLE_PER_S)
        down = config_get(link, ConfigKey.RAMP_DOWN_PERMILLE_PER_S)
        stream = CommandStream(link)
        try:
            _arm(motor, link, stream)
            start = motor.mark()
            for target in (400, 700, CREEP_PERMILLE // 2, -CREEP_PERMILLE):   # the clip to creep in reverse is no ramp
                stream.set(target)
                prev = signed(motor.pwm) if motor.pwm else 0
                hold = (abs(target - prev) if prev * target >= 0 else abs(prev) + abs(target)) / min(up, down) + 0.4
                reached = motor.wait_for(
                    lambda e: e.kind == "pwm" and abs((-1 if e.int("dir") else 1) * e.int("duty") - target) <= PWM_TOL,
                    timeout=4 * hold + 3, since=motor.mark())   # wall time: a loaded host runs slow
                assert reached.int("dir") == (1 if target < 0 else 0)
            time.sleep(0.2)
            history = motor.pwm_history(since=start)
        finally:
            stream.stop()
    assert len(history) > 20, "the PWM moved in a few big jumps, not a ramp"
    _check_ramp(history, up, down)
    assert abs(signed(history[-1]) - -CREEP_PERMILLE) <= PWM_TOL


def test_emergency_stop_cuts_pwm_and_brakes_at_once(motor):
    with link_to(motor) as link:
        stream = CommandStream(link)
        try:
            _arm(motor, link, stream)
            stream.set(400)
            # 0.8 s of board time at 500 permille/s; wall time is longer on a loaded host
            motor.wait_for(lambda e: e.kind == "pwm" and e.int("duty") >= 400 - PWM_TOL, timeout=12)
        finally:
            stream.stop()
        time.sleep(0.08)                  # well inside the command timeout: still driving
        assert motor.pwm_permille >= 400 - PWM_TOL and motor.brake == 0
        mark = motor.mark()
        stream.send_once(MotorMode.EMERGENCY_STOP)
        rx = motor.wait_for(lambda e: e.kind == "uart" and e.words == ("rx",), since=mark)
        pwm = motor.wait_for(lambda e: e.kind == "pwm" and e.t_us >= rx.t_us, since=mark)
        brake = motor.wait_for(lambda e: e.is_pin("brake", 1), since=mark)
        assert pwm.int("duty") == 0           # straight to 0: no ramp down
        assert pwm.t_us - rx.int("ready_us") <= 5_000
        assert brake.t_us - rx.int("ready_us") <= 5_000
        st = _status(link, predicate=lambda s: s.failsafe_state == FailsafeState.FAILSAFE)
        assert st.failsafe_reason == FailsafeReason.HOST_REQUEST


def _um_per_tick(repo_root) -> int:
    # the firmware's build-time wheel constant (lib/eeec_logic/src/board_config.h)
    import re

    text = (repo_root / "firmware" / "lib" / "eeec_logic" / "src" / "board_config.h").read_text()
    return int(re.search(r"#define EEEC_WHEEL_UM_PER_TICK (\d+)", text).group(1))


def test_wheel_speed_follows_the_encoder_pulses(motor, repo_root):
    um = _um_per_tick(repo_root)
    with link_to(motor) as link:
        motor.set_encoder_rate(150)           # 150 slots/s
        first = _status(link, timeout=3, predicate=lambda s: s.wheel_speed_mm_s > 0)
        statuses = []
        while len(statuses) < 10:             # 0.25 s of MotorStatus
            statuses.append(_status(link, predicate=lambda s: s.board_time_ms > first.board_time_ms))
        expected = 150 * um / 1000
        # one status spans status_interval_ms (25 ms: 3.75 pulses), so single values are +-1 pulse
        period_s = CONFIG_KEYS[ConfigKey.STATUS_INTERVAL_MS].default / 1000.0
        speeds = [s.wheel_speed_mm_s for s in statuses]
        assert all(abs(v - expected) <= um / 1000 / period_s * 1.1 for v in speeds), speeds
        assert sum(speeds) / len(speeds) == pytest.approx(expected, rel=0.05)
        a, b = statuses[0], statuses[-1]
        travelled = (b.odometer_mm - a.odometer_mm) / ((b.board_time_ms - a.board_time_ms) / 1000)
        assert travelled == pytest.approx(expected, rel=0.05)
        motor.set_encoder_rate(0)
        st = _status(link, timeout=3, predicate=lambda s: s.wheel_speed_mm_s == 0)
        odo = st.odometer_mm
        assert odo > 0
        time.sleep(0.2)
        assert _status(link).odometer_mm == odo   # a stopped wheel adds nothing
