"""Helpers of the firmware-in-emulator tests: a link to a board's pty and a
host-side command stream like the daemon's."""
from __future__ import annotations

import contextlib
import threading
from typing import Iterator

from eeec.link import Link
from eeec.protocol import (ConfigGet, ConfigKey, ConfigSet, ConfigStatus, ConfigValue, FearState, MotorCommand,
                           MotorMode)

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
