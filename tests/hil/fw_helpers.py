"""Helpers of the firmware-in-emulator tests: a link to a board's pty and a
host-side command stream like the daemon's."""
from __future__ import annotations

import contextlib
import threading
from typing import Iterator

import serial
from eeec.link import Link
from eeec.protocol import (CONFIG_KEYS, BoardRole, ConfigGet, ConfigKey, ConfigSet, ConfigStatus, ConfigValue,
                           FearState, MotorCommand, MotorMode, SonarReadings, SonarStatus, encode)

from sim_bench.avr import AvrBoard, PwmState


@contextlib.contextmanager
def link_to(board: AvrBoard) -> Iterator[Link]:
    link = Link.open(board.pty_path)
    try:
        yield link
    finally:
        link.close()


def config_get(link: Link, key: ConfigKey, timeout: float = 2.0) -> int:
    v = link.request(ConfigValue, send=ConfigGet(key=key), timeout=timeout, predicate=lambda m: m.key == key)
    assert v is not None, f"no ConfigValue answer for {key.name}"
    assert v.status == ConfigStatus.OK, f"ConfigGet {key.name}: {v}"
    return v.value


def config_set(link: Link, key: ConfigKey, value: int, timeout: float = 2.0) -> None:
    v = link.request(ConfigValue, send=ConfigSet(key=key, value=value), timeout=timeout,
                     predicate=lambda m: m.key == key)
    assert v is not None, f"no ConfigValue answer to ConfigSet {key.name}"
    assert v.status == ConfigStatus.OK and v.value == value, f"ConfigSet {key.name}={value}: {v}"


class CommandStream:
    """Sends MotorCommand at a fixed rate from a thread, like the host's control loop; with
    `fear` set (a level 0..4), a FearState after each command too."""

    def __init__(self, link: Link, period_s: float = 0.05) -> None:
        self.link = link
        self.period_s = period_s
        self.mode = MotorMode.DRIVE
        self.throttle = 0
        self.fear: int | None = None
        self.fear_sent = 0
        self.seq = 0
        self.sent = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="motor-commands", daemon=True)
        self._thread.start()

    def set(self, throttle: int, mode: MotorMode = MotorMode.DRIVE) -> None:
        with self._lock:
            self.mode, self.throttle = mode, throttle

    def send_once(self, mode: MotorMode, throttle: int = 0) -> None:
        with self._lock:
            self._send(mode, throttle)

    def _send(self, mode: MotorMode, throttle: int) -> None:
        self.link.send(MotorCommand(command_seq=self.seq & 0xFFFF, mode=mode, throttle_permille=throttle,
                                    brake_level=255 if mode in (MotorMode.BRAKE, MotorMode.EMERGENCY_STOP) else 0))
        self.seq += 1
        self.sent += 1

    def set_fear(self, level: int | None) -> None:
        """None stops the FearStates (the commands go on)."""
        with self._lock:
            self.fear = level

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            with self._lock:
                self._send(self.mode, self.throttle)
                if self.fear is not None:
                    self.link.send(FearState(level=self.fear, intensity_permille=self.fear * 250))
                    self.fear_sent += 1

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2.0)


def signed(p: PwmState) -> int:
    """Duty with the direction as its sign (direction pin high = reverse, motor/pins.h)."""
    return -p.permille if p.direction else p.permille


CLEAR_FRONT_MM = 3500      # well beyond the stopping distance at the speed cap
# an encoder rate (pulses/s) of a car rolling at about 1 m/s: well below the speed cap, so the
# envelope lets the throttle through, and above the stall check's silence
ROLLING_TICKS_PER_S = 100


def clear_front(t_us: int, mm: int = CLEAR_FRONT_MM) -> SonarReadings:
    """A fresh, valid front reading as the thalamus sends it on the inter-board link."""
    return SonarReadings(timestamp_us=t_us & 0xFFFFFFFF, front_mm=mm, left_mm=0, right_mm=0,
                         front_status=SonarStatus.OK, left_status=SonarStatus.NO_ECHO,
                         right_status=SonarStatus.NO_ECHO, fresh_mask=1, front_age_ms=0, left_age_ms=0xFFFF,
                         right_age_ms=0xFFFF, range_mm=CONFIG_KEYS[ConfigKey.SONAR_MAX_RANGE_MM].default)


class FrontStream:
    """The thalamus's side of the inter-board wire for a paced motor board (its UART1 pty): a
    clear front every 20 ms from a thread, so the board's envelope lets the host's commands
    through (it brakes when its own front data goes stale)."""

    def __init__(self, board: AvrBoard, period_s: float = 0.02, mm: int = CLEAR_FRONT_MM) -> None:
        assert board.pty1_path, "the board has no UART1 pty"
        self.port = serial.Serial(board.pty1_path, 115200, timeout=0)
        self.period_s, self.mm = period_s, mm
        self.seq = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="front-readings", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        t_us = 0
        while not self._stop.wait(self.period_s):
            t_us += int(self.period_s * 1e6)
            self.port.write(encode(clear_front(t_us, self.mm), self.seq & 0xFF, BoardRole.THALAMUS))
            self.seq += 1

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.port.close()
