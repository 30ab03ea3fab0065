"""Shared fixtures: the repository root and the firmware/harness builds."""
from __future__ import annotations

import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def repo_root() -> pathlib.Path:
    return REPO


def _make(target_dir: pathlib.Path, *targets: str) -> None:
    # make is incremental: cheap when the build is already up to date
    subprocess.run(["make", "-s", "-C", str(target_dir), *targets], check=True)


@pytest.fixture(scope="session")
def firmware_elves() -> dict[str, pathlib.Path]:
    """Builds both firmwares with gcc-avr (make -C firmware) and returns their ELF paths."""
    _make(REPO / "firmware")
    elves = {b: REPO / "firmware" / "build" / f"{b}.elf" for b in ("thalamus", "motor")}
    for path in elves.values():
        assert path.exists(), f"{path} was not built"
    return elves


@pytest.fixture(scope="session")
def avr_harness() -> pathlib.Path:
    """Builds the simavr harness (make -C sim_bench/harness) and returns the binary's path."""
    _make(REPO / "sim_bench" / "harness")
    exe = REPO / "sim_bench" / "harness" / "build" / "eeec-avr"
    assert exe.exists(), f"{exe} was not built"
    return exe
