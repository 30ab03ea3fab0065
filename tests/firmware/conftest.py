"""Fixtures of the firmware tests: the native C API library and its constants."""
from __future__ import annotations

import ctypes

import pytest

from .fw_util import CAPI_HEADER, NATIVE_LIB, int_macros, make


@pytest.fixture(scope="session")
def native_lib() -> ctypes.CDLL:
    """Builds and loads build/native/libeeec_fw_logic.so."""
    proc = make("-s", "native-lib")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return ctypes.CDLL(str(NATIVE_LIB))


@pytest.fixture(scope="session")
def capi() -> dict[str, int]:
    """The EEEC_* constants of the C API header (what a ctypes user reads)."""
    return {k[5:]: v for k, v in int_macros(CAPI_HEADER).items() if k.startswith("EEEC_") and isinstance(v, int)}
