"""Watchdog, bounded loop work and safe outputs through reset, on the production motor ELF
(lockstep simavr: board time, deterministic).

- a main loop that hangs (the harness's `hang`: the CPU stuck in a loop, timers and ISRs
  running on, so the PWM keeps driving) is ended by the watchdog: reset, brake, PWM 0;
  with wdt_enable deleted from the sketch the board drives on and this test fails;
- a sustained byte burst on the host port does not hold the loop: the logic steps;
- through reset and the stock boot loader's window the PWM, direction and brake pins are
  inputs (high impedance): the wiring's pull resistors hold the driver off then.
"""
from __future__ import annotations

import pathlib
import re
import time

import numpy as np
import pytest
from eeec.protocol import (ConfigGet, ConfigKey, ConfigValue, FailsafeReason, FailsafeState, Heartbeat, LinkCounters,
                           MotorMode, MotorStatus, Request, encode)

from sim_bench.avr import STOCK_BOOTLOADER, AvrBoard
from sim_bench.fwlogic import build_constant

from .test_hardening import MotorHost
from .test_lockstep import MS, motor  # noqa: F401 - the lockstep motor fixture

FIRMWARE = pathlib.Path(__file__).resolve().parents[2] / "firmware"
BAUD = 115200


def _watchdog_period_ms() -> int:
    """The period the motor sketch arms its watchdog with (WDTO_<n>MS in setup())."""
    text = (FIRMWARE / "motor" / "main.cpp").read_text()
    found = re.findall(r"^\s*wdt_enable\(WDTO_(\d+)MS\);", text, re.M)
    assert len(found) == 1, "the motor sketch must arm the watchdog once: wdt_enable(WDTO_...MS) in setup()"
    return int(found[0])


def _pins() -> dict[str, int]:
    text = (FIRMWARE / "motor" / "pins.h").read_text()
    return {k: int(v) for k, v in re.findall(r"#define (MOTOR_\w+)_PIN (\d+)", text)}


def _drive(host: MotorHost, throttle: int, until_us: int) -> None:
    while host.t_us < until_us:
        host.command(MotorMode.DRIVE, throttle)
        host.step_to(host.t_us + 33 * MS)


def test_a_hung_main_loop_is_reset_by_the_watchdog_and_the_wheels_brake(motor):
    period_us = _watchdog_period_ms() * MS
    host = MotorHost(motor)
    host.feed_front()                      # the thalamus's front data, a turning wheel
    host.step_to(50 * MS)
    host.arm()
    _drive(host, 400, host.t_us + 500 * MS)
    assert motor.brake == 0 and motor.pwm_permille > 0, "the board does not drive"
    ok = motor.hang()
    hung_at = ok.t_us
    # the host goes on commanding DRIVE: only the watchdog can end this
    _drive(host, 400, hung_at + period_us + 300 * MS)
    resets = [e for e in motor.events("reset") if e.t_us >= hung_at]
    assert resets, "no reset after the main loop hung: is the watchdog armed (wdt_enable)?"
    reset = resets[0]
    assert reset.fields["cause"] == "watchdog"
    # until the reset the PWM drove on (the hazard the watchdog is there for)
    assert not [p for p in motor.pwm_history() if hung_at <= p.t_us < reset.t_us]
    # the watchdog period (its counter was cleared at most one loop pass before the hang) plus margin
    assert period_us - 5 * MS <= reset.t_us - hung_at <= period_us + 20 * MS
    brake = [e for e in motor.events("pin") if e.is_pin("brake", 1) and e.t_us >= reset.t_us]
    assert brake and brake[0].t_us - reset.t_us <= 20 * MS, "setup() did not brake at once"
    assert [p.permille for p in motor.pwm_history() if p.t_us >= reset.t_us] == [0] * len(
        [p for p in motor.pwm_history() if p.t_us >= reset.t_us])
    # and it stays braked, in failsafe(watchdog_reset), whatever DRIVE says, until re-armed
    assert motor.brake == 1 and motor.pwm_permille == 0
    status = [s for s in host.messages(MotorStatus)][-1]
    assert (status.failsafe_state, status.failsafe_reason) == (FailsafeState.FAILSAFE,
                                                               FailsafeReason.WATCHDOG_RESET)


def _flood(motor, host: MotorHost, data: bytes) -> list[Heartbeat]:
    start = host.t_us
    motor.write_uart(data)
    before = len(host.frames)
    host.step_to(start + int(len(data) * 10 / BAUD * 1e6) + 900 * MS)
    assert motor.stats()["uart_rx_waiting"] == 0, "the burst did not all enter the UART"
    assert not motor.events("reset"), "the watchdog reset the board during the burst"
    return [f.message for f in host.frames[before:] if isinstance(f.message, Heartbeat)]


def test_noise_at_the_full_line_rate_does_not_hold_the_loop(motor):
    """1.5 s of noise at the full line rate on the host port: each pass decodes a bounded number
    of bytes, and the longest pass (Heartbeat.loop_max_us) stays within 3 ms."""
    host = MotorHost(motor)
    host.feed_front()
    host.step_to(1200 * MS)                 # past the first heartbeat after boot (its own long pass)
    data = np.random.default_rng(3).integers(1, 256, int(1.5 * BAUD / 10), dtype=np.uint8).tobytes()
    beats = _flood(motor, host, data)
    assert len(beats) >= 2, "the board stopped sending heartbeats during the burst"
    # measured 2,040 us with the session-9 envelope rules (the driven wheel's motion bound, the frozen
    # reading) and the idle sleep counted in the pass; 2,696 us since MotorStatus goes out every 25 ms
    # (twice the status frames to encode and write, to the host and the thalamus): well inside the watchdog
    assert max(b.loop_max_us for b in beats) <= 3000, [b.loop_max_us for b in beats]


@pytest.mark.parametrize("asked", [MotorStatus.ID, LinkCounters.ID])
def test_a_flood_of_requests_does_not_delay_the_command_timeout_brake(motor, asked):
    """Back-to-back Requests for a reply the line cannot carry back as fast, for 1.5 s, right
    after the last command. Before the bound the loop stayed inside the decoder while bytes kept
    coming and each reply waited for TX room: the logic did not step. Now it steps every
    millisecond between frames, reads only while a reply fits, and brakes at the command
    timeout as it does on a quiet line."""
    host = MotorHost(motor)
    host.feed_front()
    host.step_to(50 * MS)
    timeout_us = host.request(ConfigGet(key=ConfigKey.COMMAND_TIMEOUT_MS), ConfigValue).value * MS
    host.arm()
    _drive(host, 300, host.t_us + 300 * MS)
    assert motor.brake == 0
    host.command(MotorMode.DRIVE, 300)      # the last command
    last_at = host.t_us
    n = int(1.5 * BAUD / 10)
    data = b"".join(encode(Request(message_id=asked), i & 0xFF) for i in range(n // 12 + 1))[:n]
    _flood(motor, host, data)
    brakes = [e for e in motor.events("pin") if e.is_pin("brake", 1) and e.t_us > last_at]
    assert brakes, "no brake after the commands stopped"
    # the command's 10 bytes take ~1 ms to arrive; the board trips EEEC_COMMAND_AGE_GUARD_MS early by
    # its own clock, so the brake is on by the timeout from the last byte, flood or not
    guard_us = build_constant("EEEC_COMMAND_AGE_GUARD_MS") * MS
    dt = brakes[0].t_us - last_at
    # under a request flood a pass lasts 2-5 ms, so the brake may come up to ~2 ms past the timeout
    # from the last byte (measured 252.0 ms from the command's first byte): the guard covers a quiet
    # line, not a flood (the closing note of session 9 says so)
    assert timeout_us - guard_us <= dt <= timeout_us + 3 * MS, dt - timeout_us


def test_outputs_float_through_reset_and_the_boot_loader_window(firmware_elves, avr_harness):
    """With the stock boot loader, from power-on until it hands over (~0.8 s) and again after a
    reset, the PWM, direction and brake pins are inputs (DDR bit 0, no pull-up): the driver's
    pull resistors (firmware/README.md, Wiring) hold it off. The sketch makes them outputs."""
    pins = _pins()
    outs = [pins["MOTOR_PWM"], pins["MOTOR_DIR"], pins["MOTOR_BRAKE"]]
    query = "ddr " + " ".join(map(str, outs))
    with AvrBoard(firmware_elves["motor"], "motor", avr_harness, lockstep=True,
                  bootloader=STOCK_BOOTLOADER) as board:
        samples: list[tuple[int, dict[str, str], bool]] = []

        def sample_until(t_end: int, app_since: int) -> int:
            app_at = None
            t = board.now_us
            while t < t_end:
                t += 50 * MS
                evs = board.run_until(t)
                apps = [e for e in evs if e.kind == "app"]
                if apps and app_at is None:
                    app_at = apps[0].t_us
                ev = board.command(query)
                samples.append((t, {str(p): ev.fields[str(p)] for p in outs}, app_at is not None))
            assert app_at is not None and app_at > app_since, "the boot loader never handed over"
            return app_at

        first = sample_until(1300 * MS, 0)
        board.reset()
        second = sample_until(2600 * MS, first)
    in_window = [s for s in samples if not s[2] or s[0] < first]
    assert len(in_window) >= 10
    for t, levels, _ in samples:
        in_boot = t < first or (1300 * MS < t < second)
        if in_boot:
            assert set(levels.values()) == {"00"}, f"t={t} us, in the boot loader: {levels} (DDR, PORT)"
        elif t > second + 50 * MS or first + 50 * MS < t < 1300 * MS:
            assert all(v[0] == "1" for v in levels.values()), f"t={t} us, sketch running: {levels}"


def test_a_hang_in_real_time_is_reset_by_the_watchdog_too(firmware_elves, avr_harness):
    """The same on a paced board (the real-time HIL rig's, fault hang_motor): the harness hangs
    the CPU between two instructions, and the watchdog resets it one period later."""
    from .fw_helpers import ROLLING_TICKS_PER_S, CommandStream, FrontStream, link_to

    period_us = _watchdog_period_ms() * MS
    with AvrBoard(firmware_elves["motor"], "motor", avr_harness) as motor:
        motor.set_encoder_rate(ROLLING_TICKS_PER_S)
        front = FrontStream(motor)
        try:
            with link_to(motor) as link:
                stream = CommandStream(link)
                try:
                    stream.set(0)
                    time.sleep(0.4)               # a live command stream first (wall time: enough on any host)
                    stream.send_once(MotorMode.REARM)
                    stream.set(300)
                    motor.wait_for(lambda e: e.kind == "pwm" and e.int("duty") > 0, timeout=10)
                    hung = motor.hang()
                    reset = motor.wait_for(lambda e: e.kind == "reset", timeout=10, since=0)
                    brake = motor.wait_for(lambda e: e.is_pin("brake", 1) and e.t_us >= reset.t_us, timeout=10)
                finally:
                    stream.stop()
        finally:
            front.stop()
    assert reset.fields["cause"] == "watchdog"
    assert period_us - 5 * MS <= reset.t_us - hung.t_us <= period_us + 20 * MS
    assert brake.t_us - reset.t_us <= 20 * MS
