"""Fixtures for the protocol tests: paths, the generator, golden vectors, the native codec tool."""
from __future__ import annotations

import importlib.util
import json
import pathlib
import subprocess
import sys
from typing import Callable

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
PROTOCOL = REPO / "protocol"


@pytest.fixture(scope="session")
def protocol_dir() -> pathlib.Path:
    return PROTOCOL


@pytest.fixture(scope="session")
def golden() -> dict:
    return json.loads((PROTOCOL / "golden" / "vectors.json").read_text())


@pytest.fixture(scope="session")
def run_generator() -> Callable[..., subprocess.CompletedProcess]:
    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, str(PROTOCOL / "generate.py"), *args], capture_output=True, text=True)
    return run


@pytest.fixture(scope="session")
def generator():
    """protocol/generate.py imported as a module (its load() and schema_hash())."""
    spec = importlib.util.spec_from_file_location("eeec_protocol_generate", PROTOCOL / "generate.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses need the module registered
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="session")
def codec_tool() -> pathlib.Path:
    """Builds protocol/build/eeec_codec_tool (the C++ codec behind stdin/stdout)."""
    subprocess.run(["make", "-s", "-C", str(PROTOCOL), "tool"], check=True)
    exe = PROTOCOL / "build" / "eeec_codec_tool"
    assert exe.exists()
    return exe
