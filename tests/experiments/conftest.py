"""Helpers for the experiment tests: run `eeec experiment ...` in-process."""
from __future__ import annotations

import pathlib

import pytest

from eeec.cli import main as eeec_main


@pytest.fixture
def run_experiment():
    def run(name: str, out: pathlib.Path, *extra: str) -> pathlib.Path:
        rc = eeec_main(["experiment", name, "--out", str(out), "--no-progress", *extra])
        assert rc == 0
        return out / name
    return run
