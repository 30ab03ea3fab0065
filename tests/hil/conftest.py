"""Fixtures of the emulated-board (HIL) tests: test sketches and boards."""
from __future__ import annotations

import pathlib
import subprocess
import time
from typing import Iterator

import pytest
import serial

from sim_bench.avr import AvrBoard

HARNESS_DIR = pathlib.Path(__file__).resolve().parents[2] / "sim_bench" / "harness"


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    here = pathlib.Path(__file__).parent
    for item in items:
        if here in pathlib.Path(str(item.fspath)).parents:
            item.add_marker(pytest.mark.hil)


@pytest.fixture(scope="session")
def testfw(avr_harness: pathlib.Path) -> dict[str, pathlib.Path]:
    """The harness's own test sketches (built with the firmware's pin maps)."""
    subprocess.run(["make", "-s", "-C", str(HARNESS_DIR), "testfw"], check=True)
    elves = {b: HARNESS_DIR / "build" / "testfw" / f"{b}_test.elf" for b in ("thalamus", "motor")}
    for path in elves.values():
        assert path.exists(), f"{path} was not built"
    return elves


class SketchPort:
    """Line-oriented access to a test sketch's serial port."""

    def __init__(self, path: str) -> None:
        self.port = serial.Serial(path, 115200, timeout=0.05)

    def send(self, line: str) -> None:
        self.port.write(line.encode() + b"\n")

    def readline_matching(self, prefix: str, timeout: float = 3.0) -> str:
        deadline = time.monotonic() + timeout
        buf = b""
        while time.monotonic() < deadline:
            buf += self.port.read_until(b"\n")
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                text = line.decode(errors="replace").strip()
                if text.startswith(prefix):
                    return text
        raise TimeoutError(f"no line starting {prefix!r} within {timeout} s")

    def close(self) -> None:
        self.port.close()


def _sketch(elf, board_name, harness, **kw) -> Iterator[tuple[AvrBoard, SketchPort]]:
    # held in reset until the port is open: pyserial flushes input on open,
    # which would race with the sketch's boot line
    with AvrBoard(elf, board_name, harness, hold=True, **kw) as board:
        port = SketchPort(board.pty_path)
        board.start()
        try:
            yield board, port
        finally:
            port.close()


@pytest.fixture
def motor_sketch(testfw, avr_harness) -> Iterator[tuple[AvrBoard, SketchPort]]:
    yield from _sketch(testfw["motor"], "motor", avr_harness)


@pytest.fixture
def thalamus_sketch(testfw, avr_harness) -> Iterator[tuple[AvrBoard, SketchPort]]:
    yield from _sketch(testfw["thalamus"], "thalamus", avr_harness)
