"""What a faulty sensor gives instead of the truth, and a watch on the motor board's safety.

`SonarFault` wraps the thalamus emulation's sonar model (`ThalamusBoard.sense_fault`): a
stuck sensor's echo line rises at a ping and never falls again (status TIMEOUT to the board
emulation: the line stays high), a dead one never answers, a ghost hears an echo at a random
range, crosstalk hears the neighbouring transducer's burst almost at once; a deaf one hears
nothing and answers every ping with the HC-SR04's no-target pulse (~38 ms: status
OUT_OF_RANGE with no echo to the board emulation, which classifies it as no_target); a
frozen one repeats the echo of its last ping before the fault (a plausible distance that
stops changing). Draws come from a stream of their own, so a fault does not shift the
scenario's sonar noise.

`CommandWatch` decodes what actually reaches the motor board (after the wire's faults) and
knows when the last fresh MotorCommand from the host arrived: the reference for the
campaign's unsafe-state count (PWM above 0 while that command is older than the board's
command timeout), independent of the firmware's own bookkeeping.
"""
from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from eeec import protocol as P
from sim_bench.sonar import SonarReading, SonarStatus

SOUND_MPS = 343.0


def _echo(reading: SonarReading, distance_m: float) -> SonarReading:
    echo_us = max(1, int(round(2.0 * distance_m / SOUND_MPS * 1e6)))
    return dataclasses.replace(reading, status=SonarStatus.OK, distance_m=distance_m, echo_us=echo_us)


class SonarFault:
    KINDS = ("stuck", "dead", "ghost", "crosstalk", "deaf", "frozen")

    def __init__(self, kind: str, sensor: int = 0, rate: float = 0.0, max_range_m: float = 5.0,
                 rng: np.random.Generator | None = None, held: SonarReading | None = None) -> None:
        if kind not in self.KINDS:
            raise ValueError(f"sonar fault {kind!r}: one of {', '.join(self.KINDS)}")
        self.kind, self.sensor, self.rate, self.max_range_m = kind, sensor, rate, max_range_m
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.held = held          # frozen: the reading every later ping repeats (None: the first one seen)
        self.hits = 0

    def __call__(self, sensor: int, reading: SonarReading) -> SonarReading:
        if sensor != self.sensor:
            return reading
        if self.kind == "deaf":
            # nothing heard: the HC-SR04 still raises its echo line for its ~38 ms no-target pulse
            self.hits += 1
            return dataclasses.replace(reading, status=SonarStatus.OUT_OF_RANGE, distance_m=None, echo_us=0)
        if self.kind == "frozen":
            if self.held is None:
                self.held = reading
            self.hits += 1
            return dataclasses.replace(self.held, t=reading.t, true_range_m=reading.true_range_m)
        if self.kind == "stuck":
            self.hits += 1
            return dataclasses.replace(reading, status=SonarStatus.TIMEOUT, distance_m=None, echo_us=0)
        if self.kind == "dead":
            self.hits += 1
            return dataclasses.replace(reading, status=SonarStatus.NO_ECHO, distance_m=None, echo_us=0)
        u, where = self.rng.random(), self.rng.random()     # always two draws: a steady stream
        if u >= self.rate:
            return reading
        self.hits += 1
        if self.kind == "ghost":
            return _echo(reading, 0.2 + where * max(self.max_range_m - 0.2, 0.0))
        return _echo(reading, 0.05 + where * 0.25)          # crosstalk: the neighbour's burst


class ArmedWatch:
    """Whether the motor board's newest MotorStatus (decoded from its output bytes) says armed."""

    def __init__(self) -> None:
        self.decoder = P.Decoder()
        self.armed = False

    def __call__(self, data: bytes) -> None:
        for frame in self.decoder.feed(data):
            if isinstance(frame.message, P.MotorStatus):
                self.armed = frame.message.failsafe_state == P.FailsafeState.ARMED

    def is_armed(self) -> bool:
        return self.armed


class CommandWatch:
    """The bench time of the last fresh host MotorCommand that reached the motor board intact."""

    def __init__(self, clock: Any) -> None:
        self.clock = clock
        self.decoder = P.Decoder()
        self.last_fresh_t: float | None = None
        self._seq: int | None = None

    def __call__(self, data: bytes) -> None:
        for frame in self.decoder.feed(data):
            msg = frame.message
            if not isinstance(msg, P.MotorCommand) or int(frame.sender) != int(P.BoardRole.HOST):
                continue
            seq = msg.command_seq
            # fresh: a newer command_seq (a duplicate or a reordered older frame is not)
            if self._seq is None or 0 < ((seq - self._seq) & 0xFFFF) < 0x8000:
                self._seq = seq
                self.last_fresh_t = self.clock()

    def reset(self) -> None:
        """The board rebooted: its command stream starts again."""
        self._seq = None


# ---------------------------------------------------------------- a hung main loop

_WDTO_S = {"15MS": 0.015, "30MS": 0.030, "60MS": 0.060, "120MS": 0.120, "250MS": 0.250, "500MS": 0.500,
           "1S": 1.0, "2S": 2.0, "4S": 4.0, "8S": 8.0}


def watchdog_period_s(role: str) -> float:
    """The watchdog period the board's sketch sets (`wdt_enable(WDTO_...)` in firmware/ROLE/main.cpp).

    The real ATmega2560 watchdog runs on its own 128 kHz oscillator: WDTO_250MS is 250 ms nominal
    (the datasheet's typical time-out at 5 V; the oscillator drifts by some per cent with voltage
    and temperature). A loop that stops calling wdt_reset() is reset that long after its last call;
    the reset makes every pin an input (the motor driver's inputs fall to their pull-downs), the
    boot loader runs, then setup() starts the board in failsafe."""
    import pathlib
    import re

    path = pathlib.Path(__file__).resolve().parents[1] / "firmware" / role / "main.cpp"
    m = re.search(r"wdt_enable\(\s*WDTO_(\w+)\s*\)", path.read_text())
    if m is None or m.group(1) not in _WDTO_S:
        raise ValueError(f"{path}: no wdt_enable(WDTO_...) found: the {role} board has no watchdog to emulate")
    return _WDTO_S[m.group(1)]


def watchdog_reset(board: Any) -> None:
    """An emulated board's watchdog reset: what came in while it hung is lost (the UART's receive
    buffer does not survive a reset), then it boots with reset cause watchdog."""
    port = getattr(board, "port", None)
    if port is not None and port.is_open:
        port.read()
    board.reboot(P.ResetCause.WATCHDOG)
