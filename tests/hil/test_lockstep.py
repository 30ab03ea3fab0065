"""Lockstep (virtual time) mode of the simavr harness: the caller owns the
clock, the boards run only inside `run`, and their UART travels over the line
protocol (eeec-avr --lockstep, AvrBoard(..., lockstep=True)).

Everything here is board time; nothing depends on how fast the host is."""
from __future__ import annotations

import subprocess

import pytest
from eeec.protocol import (BoardRole, ConfigGet, ConfigKey, ConfigValue, Decoder, FailsafeReason, FailsafeState,
                           Identify, LinkCounters, MotorCommand, MotorMode, MotorStatus, Request, SonarReadings,
                           SonarStatus, encode)

from sim_bench.avr import AvrBoard, Event, HarnessError, run_all

from .fw_helpers import CLEAR_FRONT_MM, ROLLING_TICKS_PER_S, clear_front

MS = 1000


class Host:
    """The host's side of one lockstep board: frames out with a running seq,
    frames in through the real decoder, the board stepped in fixed quanta."""

    def __init__(self, board: AvrBoard) -> None:
        self.board = board
        self.seq = 0
        self.t_us = 0
        self.decoder = Decoder()
        self.frames: list = []
        self.events: list[Event] = []
        self.uart = bytearray()
        self.front_mm: int | None = None    # set: a clear front on the motor board's UART1 every 20 ms
        self._front_seq = 0
        self._front_next = 0

    def feed_front(self, mm: int = CLEAR_FRONT_MM, ticks_per_s: float = ROLLING_TICKS_PER_S) -> None:
        """What the motor board's envelope needs to let the host drive: its own front data
        (the thalamus's readings on UART1) and a turning wheel (the encoder)."""
        self.front_mm = mm
        self.board.set_encoder_rate(ticks_per_s)

    def send(self, msg) -> None:
        self.board.write_uart(encode(msg, self.seq))
        self.seq = (self.seq + 1) & 0xFF

    def step_to(self, t_us: int, quantum_us: int = MS) -> None:
        while self.t_us < t_us:
            if self.front_mm is not None and self.t_us >= self._front_next:
                # a few mm of echo noise: a reading the same to the mm over 4 pings while the wheel
                # turns is frozen to the envelope (EEEC_FROZEN_PINGS)
                mm = self.front_mm + self._front_seq % 5
                frame = encode(clear_front(self.t_us, mm), self._front_seq, BoardRole.THALAMUS)
                self.board.write_uart(frame, uart=1)
                self._front_seq = (self._front_seq + 1) & 0xFF
                self._front_next = self.t_us + 20 * MS
            self.t_us = min(self.t_us + quantum_us, t_us)
            self.events += self.board.run_until(self.t_us)
            data = self.board.read_uart()
            self.uart += data
            self.frames += self.decoder.feed(data)

    def messages(self, kind: type) -> list:
        return [f.message for f in self.frames if isinstance(f.message, kind)]


@pytest.fixture
def motor(firmware_elves, avr_harness):
    with AvrBoard(firmware_elves["motor"], "motor", avr_harness, lockstep=True) as board:
        yield board


@pytest.fixture
def thalamus(firmware_elves, avr_harness):
    with AvrBoard(firmware_elves["thalamus"], "thalamus", avr_harness, lockstep=True) as board:
        yield board


def _motor_session(elf, harness, quantum_us: int = MS) -> tuple[list[str], bytes]:
    """A fixed command sequence: Identify request before boot, a command
    stream every 50 ms with a re-arm, an encoder, a LinkCounters request."""
    with AvrBoard(elf, "motor", harness, lockstep=True) as board:
        host = Host(board)
        host.feed_front(ticks_per_s=150)
        host.send(Request(message_id=Identify.ID))
        cmd = 0
        for t in range(50 * MS, 2000 * MS + 1, 50 * MS):
            host.step_to(t, quantum_us)
            if t <= 1500 * MS:
                mode = MotorMode.REARM if t == 400 * MS else MotorMode.DRIVE
                host.send(MotorCommand(command_seq=cmd, mode=mode, throttle_permille=300 if t > 400 * MS else 0))
                cmd += 1
            if t == 1800 * MS:
                host.send(Request(message_id=LinkCounters.ID))
        return [e.line for e in host.events], bytes(host.uart)


def test_the_same_commands_give_the_same_run(firmware_elves, avr_harness):
    first = _motor_session(firmware_elves["motor"], avr_harness)
    second = _motor_session(firmware_elves["motor"], avr_harness)
    assert first[1] == second[1], "UART output differs between two identical sessions"
    assert first[0] == second[0], "event lines differ between two identical sessions"
    lines, uart = first
    # and the session did what it says: the board answered, armed, drove, failed safe
    msgs = [f.message for f in Decoder().feed(uart)]
    assert any(isinstance(m, Identify) for m in msgs)
    assert any(isinstance(m, LinkCounters) and m.frames_ok >= 30 for m in msgs)
    assert any(line.startswith("pwm duty=") and not line.startswith("pwm duty=0 ") for line in lines)
    # how the time is cut into runs does not change the emulation either
    assert _motor_session(firmware_elves["motor"], avr_harness, quantum_us=2 * MS) == first


def test_thalamus_boots_and_reports_the_sonars(thalamus):
    host = Host(thalamus)
    ok = thalamus.set_distance("front", 1.5)
    assert ok is not None and ok.t_us == 0          # nothing ran yet
    host.step_to(1000 * MS)
    assert thalamus.now_us == 1000 * MS
    ident = host.messages(Identify)
    assert ident and ident[0].role == BoardRole.THALAMUS
    assert host.frames[0].sender == BoardRole.THALAMUS
    readings = host.messages(SonarReadings)
    assert len(readings) >= 5, "SonarReadings are not coming"
    last = readings[-1]
    assert last.front_status == SonarStatus.OK and abs(last.front_mm - 1500) <= 10
    assert last.left_status == SonarStatus.NO_ECHO and last.right_status == SonarStatus.NO_ECHO
    assert [e for e in host.events if e.kind == "echo" and e.words == ("front",)]
    assert all(e.t_us is None or e.t_us <= 1000 * MS for e in host.events)
    assert host.decoder.counters.rejected == 0


def _config(host: Host, key: ConfigKey) -> int:
    before = len(host.frames)
    host.send(ConfigGet(key=key))
    host.step_to(host.t_us + 20 * MS)
    values = [f.message for f in host.frames[before:] if isinstance(f.message, ConfigValue) and f.message.key == key]
    assert values, f"no ConfigValue for {key.name}"
    return values[0].value


def test_motor_failsafe_brakes_a_command_timeout_after_the_last_command(firmware_elves, avr_harness):
    with AvrBoard(firmware_elves["motor"], "motor", avr_harness, lockstep=True,
                  extra_args=["--trace-uart"]) as motor:
        host = Host(motor)
        host.feed_front()
        host.step_to(100 * MS)
        assert motor.brake == 1                      # braked from boot on
        timeout_us = _config(host, ConfigKey.COMMAND_TIMEOUT_MS) * 1000
        cmd = 0
        for i in range(20):                          # 1 s of commands every 50 ms, re-armed after 6
            mode = MotorMode.REARM if i == 6 else MotorMode.DRIVE
            host.send(MotorCommand(command_seq=cmd, mode=mode, throttle_permille=300 if i > 6 else 0))
            cmd += 1
            host.step_to(host.t_us + 50 * MS)
        assert motor.brake == 0 and motor.pwm_permille > 0
        last_sent = host.t_us - 50 * MS
        host.step_to(host.t_us + 600 * MS)           # and then nothing
    brakes = [e for e in host.events if e.is_pin("brake", 1) and e.t_us > last_sent]
    assert len(brakes) == 1
    rx = [e for e in host.events if e.kind == "uart" and e.words == ("rx",) and e.t_us < brakes[0].t_us]
    assert rx[-1].t_us == last_sent                  # queued between runs: enters at the next run's start
    waited = brakes[0].t_us - rx[-1].int("ready_us")
    assert timeout_us - 20 * MS <= waited <= timeout_us + 50 * MS
    status = host.messages(MotorStatus)[-1]
    assert (status.failsafe_state, status.failsafe_reason) == (FailsafeState.FAILSAFE, FailsafeReason.COMMAND_TIMEOUT)
    assert motor.pwm_permille == 0


def test_flow_control_delivers_a_long_burst_whole(motor):
    host = Host(motor)
    host.step_to(50 * MS)                             # booted, receiver on
    burst = b""
    n = 0
    while len(burst) < 300:
        burst += encode(MotorCommand(command_seq=n, mode=MotorMode.DRIVE), seq=n)
        n += 1
    motor.write_uart(burst)                           # one `rx` line: far more than simavr's 64-byte FIFO
    host.step_to(150 * MS)
    request = encode(Request(message_id=LinkCounters.ID), seq=n)
    motor.write_uart(request)
    host.step_to(200 * MS)
    counters = host.messages(LinkCounters)[-1]
    assert counters.frames_ok == n + 1                # every command and the request
    assert (counters.rx_overruns, counters.cobs_errors, counters.crc_errors, counters.seq_gaps) == (0, 0, 0, 0)
    assert [s for s in host.messages(MotorStatus) if s.last_command_seq == n - 1]
    st = motor.stats()
    assert st["uart_rx_queued"] == st["uart_rx_in"] == len(burst) + len(request)
    assert st["uart_rx_waiting"] == 0


def test_watchdog_reset_in_lockstep(testfw, avr_harness):
    with AvrBoard(testfw["motor"], "motor", avr_harness, lockstep=True) as board:
        host = Host(board)
        host.step_to(20 * MS)
        board.write_uart(b"w\n")                      # hang with a 15 ms watchdog
        host.step_to(100 * MS)
        resets = [e for e in host.events if e.kind == "reset"]
        assert len(resets) == 1 and 20 * MS < resets[0].t_us < 60 * MS
        assert host.uart.count(b"boot ") == 2 and b"boot watchdog" in host.uart
        board.write_uart(b"b1\n")                     # the UART takes bytes again after the reset
        host.step_to(150 * MS)
        assert b"ok b1" in host.uart
        assert [e for e in host.events if e.is_pin("brake", 1) and e.t_us > 100 * MS]


def test_protocol_details(motor):
    assert motor.pty_path is None and motor.ready.fields["lockstep"] == "1"
    assert motor.ready.fields["board"] == "motor"
    assert motor.run_until(0) == [] and motor.now_us == 0
    motor.run_until(10 * MS)
    assert motor.run_until(5 * MS) == [] and motor.now_us == 10 * MS   # the past: only `at`
    assert motor.board_time_us() == 10 * MS
    with pytest.raises(HarnessError, match="not hex"):
        motor.command("rx 0g", ack="err")
    with pytest.raises(HarnessError, match="needs 1 argument"):
        motor.command("run soon", ack="at")        # refused, and still answered `at`
    assert motor.events("err")[-1].line.startswith("err run")
    # a run that was started can be waited for later, events in order
    motor.run_start(20 * MS)
    motor.set_encoder_rate(100, wait=False)                            # sent during the run, handled after it
    evs = motor.run_wait()
    # a run ends at the first instruction boundary at or after its target: with the session-10
    # motor ELF the one to 20 ms ends at 20.034 ms (every other run here ends on its target)
    assert 20 * MS <= motor.now_us < 20 * MS + 100
    assert motor.wait_for(lambda e: e.kind == "ok" and e.words[:1] == ("enc",)).t_us == motor.now_us
    assert all(e.kind != "ok" for e in evs)
    with pytest.raises(HarnessError, match="no run in progress"):
        motor.run_wait()


def test_two_boards_in_parallel_match_them_alone(firmware_elves, avr_harness):
    def boards():
        return (AvrBoard(firmware_elves["thalamus"], "thalamus", avr_harness, lockstep=True),
                AvrBoard(firmware_elves["motor"], "motor", avr_harness, lockstep=True))

    th, mo = boards()
    try:
        th.set_distance("left", 0.8)
        together = [[], []]
        for t in range(MS, 300 * MS + 1, MS):
            for acc, evs in zip(together, run_all([th, mo], t)):
                acc += [e.line for e in evs]
        uart_together = (th.read_uart(), mo.read_uart())
    finally:
        th.close()
        mo.close()
    th, mo = boards()
    try:
        th.set_distance("left", 0.8)
        alone = [[e.line for e in th.run_until(300 * MS)], [e.line for e in mo.run_until(300 * MS)]]
        assert (th.read_uart(), mo.read_uart()) == uart_together
    finally:
        th.close()
        mo.close()
    assert alone == together


def test_lockstep_refuses_pacing_options(firmware_elves, avr_harness):
    for extra in (["--hold"], ["--speed", "2"], ["--pace-us", "500"]):
        r = subprocess.run([str(avr_harness), "--board", "motor", "--lockstep", *extra,
                            str(firmware_elves["motor"])], capture_output=True, text=True, timeout=10)
        assert r.returncode == 64 and extra[0] in r.stderr and "--lockstep" in r.stderr
    for kw in ({"hold": True}, {"speed": 1.0}):
        with pytest.raises(ValueError):
            AvrBoard(firmware_elves["motor"], "motor", avr_harness, lockstep=True, **kw)


def test_an_encoder_rate_fed_every_5_ms_keeps_the_wheel_turning(motor):
    """The bench feeds the wheel's rate every 5 ms while the speed changes, and at a creeping start
    one step of the encoder takes longer than that. A new rate carries the part of the step already
    turned over: the pulses are the integral of the rate (restarting the step at each new rate held
    every edge back, and the encoder stayed silent while the car crept off)."""
    turned = 0.0
    rate = 0.0
    for k in range(1, 401):  # 2 s, the rate rising from 0 to 8 pulses/s in 5 ms steps
        motor.run_until(k * 5 * MS)
        turned += rate * 0.005
        rate = 8.0 * k / 400
        motor.set_encoder_rate(rate)
    assert turned == pytest.approx(8.0, abs=0.05)
    assert abs(motor.stats()["enc_pulses"] - turned) <= 1.0
    # stopped and started again: the wheel goes on from where it stood
    motor.set_encoder_rate(0)
    motor.run_until(2_500 * MS)
    before = motor.stats()["enc_pulses"]
    motor.set_encoder_rate(4.0)
    motor.run_until(3_000 * MS)
    assert motor.stats()["enc_pulses"] - before in (2, 3)


def test_queued_lines_go_out_with_the_next_run_in_one_write(motor):
    """The bench queues its commands (the encoder rate, the host's bytes) between runs; they reach
    the harness with the next `run` line in one write (one wake-up of the harness per run), still
    before the run: they take effect where the previous run stopped, as if sent one by one."""
    motor.run_until(500 * MS)
    writes = motor.writes
    motor.set_encoder_rate(100, wait=False)
    motor.write_uart(encode(Request(message_id=Identify.ID), 0))
    assert motor.writes == writes, "a queued line was written before the run"
    events = motor.run_until(600 * MS)
    assert motor.writes == writes + 1, "the queued lines and the run line took more than one write"
    enc = [e for e in events if e.kind == "ok" and e.words[:1] == ("enc",)]
    assert [e.t_us for e in enc] == [500 * MS], "the encoder rate did not take effect at the run's start"
    assert any(isinstance(f.message, Identify) for f in Decoder().feed(motor.read_uart())), \
        "the queued host bytes were not delivered in the run"
    # a command that waits for its answer goes out by itself
    assert motor.set_encoder_rate(50).t_us == 600 * MS
    assert motor.writes == writes + 2


def test_stats_count_the_board_time_the_mcu_slept(motor):
    """`asleep_us`: the board time simavr skipped while the MCU slept (what perf/hil_profile.py
    reads as the firmware's idle share). The motor firmware idles between its 1 ms passes."""
    motor.run_until(2000 * MS)
    st = motor.stats()
    assert 0.2 * st["t_us"] < st["asleep_us"] < 0.9 * st["t_us"]
    motor.run_until(2100 * MS)
    assert motor.stats()["asleep_us"] > st["asleep_us"]
