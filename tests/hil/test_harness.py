"""The emulated board itself (sim_bench/harness + sim_bench/avr.py), exercised
with the harness's small test sketches: pin map, pacing, PWM/direction/brake
reporting, encoder, sonar echoes and the line protocol."""
from __future__ import annotations

import re
import signal
import subprocess
import time

import pytest

from sim_bench.avr import AvrBoard, Event, HarnessError

from .conftest import SketchPort  # noqa: E402

VARIANT = "/usr/share/arduino/hardware/arduino/avr/variants/mega/pins_arduino.h"


def _array(text: str, name: str) -> str:
    start = text.index(name)
    return text[start:text.index("};", start)]


def test_pin_table_matches_the_arduino_mega_variant(avr_harness):
    text = open(VARIANT).read()
    ports = re.findall(r"\bP([A-L])\s*,\s*//", _array(text, "digital_pin_to_port_PGM[]"))
    bits = [int(b) for b in re.findall(r"_BV\(\s*(\d)\s*\)", _array(text, "digital_pin_to_bit_mask_PGM[]"))]
    assert len(ports) == len(bits) == 70
    out = subprocess.run([str(avr_harness), "--pinmap"], capture_output=True, text=True, check=True).stdout
    table = {int(n): (p, int(b), int(i)) for n, p, b, i in re.findall(r"^(\d+) P([A-L])(\d) int=(-?\d+)$", out, re.M)}
    assert len(table) == 70
    for pin in range(70):
        port, bit, intn = table[pin]
        assert (port, bit) == (ports[pin], bits[pin]), f"D{pin}"
        # INT0-3 are PD0-3, INT4-5 PE4-5 (ATmega2560 datasheet); nothing else has one
        expected = bit if (port == "D" and bit < 4) or (port == "E" and bit in (4, 5)) else -1
        assert intn == expected, f"D{pin}"


def test_ready_line_gives_the_pty_and_the_brake_pin_follows_the_sketch(motor_sketch):
    board, port = motor_sketch
    assert re.fullmatch(r"/dev/pts/\d+", board.pty_path)
    assert board.ready.fields["board"] == "motor" and board.ready.fields["f_cpu"] == "16000000"
    mark = board.mark()
    port.send("b1")
    assert port.readline_matching("ok") == "ok b1"
    ev = board.wait_for(lambda e: e.is_pin("brake", 1), since=mark)
    assert board.brake == 1 and board.pin("brake").t_us == ev.t_us


def test_brake_time_is_board_time_from_reset(motor_sketch):
    # the sketch brakes once millis() passes 250 without a command: board
    # time says when, however slowly the host ran the emulation
    board, _ = motor_sketch
    ev = board.wait_for(lambda e: e.is_pin("brake", 1), timeout=10)
    assert 250_000 <= ev.t_us <= 260_000


def test_fast_pwm_duty_comes_from_ocr_over_icr_top(motor_sketch):
    board, port = motor_sketch
    # fast PWM is high for OCR+1 of TOP+1 counts
    for cmd, ocr, duty in (("p500", 399, 500), ("p1000", 799, 1000), ("p125", 99, 125)):
        mark = board.mark()
        port.send(cmd)
        ev = board.wait_for(lambda e: e.kind == "pwm" and e.int("ocr") == ocr, since=mark)
        assert (ev.int("top"), ev.int("duty")) == (799, duty)
        assert board.pwm_permille == duty


def test_phase_correct_analogwrite_and_digital_levels_are_seen(motor_sketch):
    board, port = motor_sketch
    port.send("ma")
    port.readline_matching("ok ma")
    mark = board.mark()
    port.send("p500")                      # analogWrite(127): phase-correct 8-bit
    port.readline_matching("ok p500")
    ev = board.wait_for(lambda e: e.kind == "pwm" and e.int("duty") > 0, since=mark)
    assert (ev.int("duty"), ev.int("ocr"), ev.int("top")) == (498, 127, 255)
    time.sleep(0.05)
    # one register update (COM bits, then OCR) is one event, never a glitch
    assert [e.int("duty") for e in board.events("pwm", since=mark)] == [498]
    mark = board.mark()
    port.send("p1000")                     # analogWrite(255) = digitalWrite(HIGH)
    assert board.wait_for(lambda e: e.kind == "pwm", since=mark).int("duty") == 1000
    mark = board.mark()
    port.send("p0")                        # analogWrite(0) = digitalWrite(LOW)
    assert board.wait_for(lambda e: e.kind == "pwm", since=mark).int("duty") == 0


def test_direction_pin_is_reported_with_the_duty(motor_sketch):
    board, port = motor_sketch
    port.send("p500")
    port.send("d1")
    ev = board.wait_for(lambda e: e.is_pin("dir", 1))
    pwm = board.wait_for(lambda e: e.kind == "pwm" and e.int("dir") == 1)
    assert pwm.t_us == ev.t_us and pwm.int("duty") == 500
    assert board.direction == 1


def test_uart_trace_dates_what_reached_the_board(testfw, avr_harness):
    with AvrBoard(testfw["motor"], "motor", avr_harness, extra_args=["--trace-uart"], hold=True) as board:
        port = SketchPort(board.pty_path)
        assert board.events("bye") == [] and board.board_time_us() == 0   # held in reset
        board.start()
        try:
            port.readline_matching("boot")   # the sketch is up and done talking
            time.sleep(0.01)
            mark = board.mark()
            port.send("b1")
            rx = board.wait_for(lambda e: e.kind == "uart" and e.words == ("rx",), since=mark)
            brake = board.wait_for(lambda e: e.is_pin("brake", 1), since=mark)
            tx = board.wait_for(lambda e: e.kind == "uart" and e.words == ("tx",) and e.t_us > brake.t_us,
                                since=mark)
        finally:
            port.close()
    assert rx.int("bytes") == 3 and tx.int("bytes") == len("ok b1\r\n")
    # 3 bytes at 115200 baud take ~260 µs; the sketch acts on the newline
    assert 200 <= rx.int("ready_us") - rx.t_us <= 400
    assert rx.int("ready_us") <= brake.t_us < rx.int("ready_us") + 2000


def test_watchdog_reset_restarts_the_board_and_the_link_survives(motor_sketch):
    board, port = motor_sketch
    assert port.readline_matching("boot") == "boot power-on"
    port.send("p500")
    board.wait_for(lambda e: e.kind == "pwm" and e.int("duty") == 500)
    mark = board.mark()
    port.send("w")                        # hang with a 15 ms watchdog
    reset = board.wait_for(lambda e: e.kind == "reset", since=mark)
    assert port.readline_matching("boot") == "boot watchdog"
    # the pins are inputs again (PWM off), and pacing, pins and UART carry on
    assert board.wait_for(lambda e: e.kind == "pwm", since=mark).int("duty") == 0
    port.send("b1")
    assert port.readline_matching("ok") == "ok b1"
    assert board.wait_for(lambda e: e.is_pin("brake", 1), since=mark).t_us > reset.t_us
    st = board.stats()
    assert st["t_us"] <= st["wall_us"] + 2000


def _encoder_rate(port, window_s: float = 0.4) -> float:
    port.send("e")
    n1, t1 = map(int, port.readline_matching("enc").split()[1:])
    time.sleep(window_s)
    port.send("e")
    n2, t2 = map(int, port.readline_matching("enc").split()[1:])
    return (n2 - n1) * 1e6 / (t2 - t1)


def test_encoder_ticks_at_the_fed_rate_and_direction(motor_sketch):
    board, port = motor_sketch
    # the sketch counts both edges of A (CHANGE): two per pulse
    ok = board.set_encoder_rate(1000)
    assert ok.kind == "ok" and ok.t_us is not None
    time.sleep(0.05)
    assert _encoder_rate(port) == pytest.approx(2000, rel=0.02)
    board.set_encoder_rate(-350)   # B leads A: counted backwards
    time.sleep(0.05)
    assert _encoder_rate(port) == pytest.approx(-700, rel=0.03)
    board.set_encoder_rate(0)
    time.sleep(0.05)
    # stopped wheel: no edges, even though the sketch has INPUT_PULLUP on both
    assert _encoder_rate(port, 0.2) == 0


def test_sonar_echo_lasts_the_round_trip_of_the_fed_distance(thalamus_sketch):
    board, port = thalamus_sketch
    board.set_distance("front", 0.3)
    board.set_distance("left", 2.5)
    board.set_distance("right", None)
    port.port.reset_input_buffer()
    seen: dict[str, str] = {}
    deadline = time.monotonic() + 5
    while len(seen) < 3 and time.monotonic() < deadline:
        words = port.readline_matching("s ").split()
        if board.events("ok") and words[1] not in seen:
            seen[words[1]] = " ".join(words[2:])
    front_us, front_delay = map(int, seen["front"].split())
    left_us, _ = map(int, seen["left"].split())
    assert front_us == pytest.approx(2 * 0.3 / 343 * 1e6, abs=8)     # micros() has 4 µs steps
    assert left_us == pytest.approx(2 * 2.5 / 343 * 1e6, abs=8)
    assert front_delay == pytest.approx(450, abs=12)
    assert seen["right"] == "none"
    assert board.wait_for(lambda e: e.kind == "noecho" and e.words == ("right",))
    echo = board.wait_for(lambda e: e.kind == "echo" and e.words == ("front",))
    assert echo.int("mm") == 300 and echo.int("width_us") == 1749


def test_bad_commands_are_refused_by_name(motor_sketch, thalamus_sketch):
    motor, _ = motor_sketch
    thalamus, _ = thalamus_sketch
    with pytest.raises(HarnessError, match="unknown command 'dist' for board motor"):
        motor.command("dist front 100")
    with pytest.raises(HarnessError, match="'fast'"):
        motor.command("enc fast")
    with pytest.raises(HarnessError, match="'back'"):
        thalamus.command("dist back 100")
    with pytest.raises(HarnessError, match="'-1'"):
        thalamus.command("dist front -1")
    with pytest.raises(ValueError):
        thalamus.set_distance("front", -0.5)
    with pytest.raises(ValueError):
        motor.set_encoder_rate(float("nan"))
    with pytest.raises(HarnessError, match="already running"):
        motor.start()
    # nothing was changed by the refused lines, and the boards keep running
    assert motor.board_time_us() > 0 and thalamus.alive
    # fire-and-forget commands are acknowledged in the history
    assert thalamus.set_distance("left", 1.2, wait=False) is None
    assert thalamus.wait_for(lambda e: e.kind == "ok" and e.words == ("dist", "left", "1200"))


def test_quit_sigterm_and_eof_exit_cleanly(testfw, avr_harness):
    board = AvrBoard(testfw["motor"], "motor", avr_harness)
    assert board.close() == 0
    assert board.events("bye")[-1].fields["reason"] == "quit"

    board = AvrBoard(testfw["motor"], "motor", avr_harness)
    board.send_signal(signal.SIGTERM)
    assert board.wait_for(lambda e: e.kind == "bye").fields["reason"] == "signal"
    assert board.close() == 0

    board = AvrBoard(testfw["motor"], "motor", avr_harness)
    board.end_input()
    assert board.wait_for(lambda e: e.kind == "bye").fields["reason"] == "eof"
    assert board.close() == 0
    with pytest.raises(HarnessError):
        board.wait_for(lambda e: e.kind == "never", timeout=1)


def test_bad_arguments_name_the_problem(avr_harness, tmp_path):
    r = subprocess.run([str(avr_harness), "--board", "sonar", "x.elf"], capture_output=True, text=True)
    assert r.returncode == 64 and "'sonar'" in r.stderr
    missing = tmp_path / "nope.elf"
    r = subprocess.run([str(avr_harness), "--board", "motor", str(missing)], capture_output=True, text=True)
    assert r.returncode == 66 and str(missing) in r.stderr
    with pytest.raises(FileNotFoundError, match="nope.elf"):
        AvrBoard(missing, "motor", avr_harness)


@pytest.mark.parametrize("speed", [1.0, 3.0])
def test_paced_board_never_runs_ahead_of_the_wall_clock(testfw, avr_harness, speed):
    # unpaced, simavr runs this sketch several times faster than real time
    with AvrBoard(testfw["motor"], "motor", avr_harness, speed=speed) as board:
        time.sleep(1.5)
        st = board.stats()
    ahead_us = st["t_us"] - speed * st["wall_us"]
    assert ahead_us <= speed * 2000          # at most a pacing period or two
    assert st["t_us"] > 0                    # how much slower depends on the host's load


def test_event_parsing():
    ev = Event.parse("pwm duty=250 dir=1 t_us=1234 ocr=199 top=799")
    assert (ev.kind, ev.t_us, ev.int("duty"), ev.words) == ("pwm", 1234, 250, ())
    pin = Event.parse("pin brake 1 t_us=5")
    assert pin.is_pin("brake", 1) and not pin.is_pin("brake", 0) and not pin.is_pin("dir")
