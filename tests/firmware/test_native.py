"""make -C firmware test: the doctest suite of lib/eeec_logic passes."""
from __future__ import annotations

import re

from .fw_util import make


def test_native_doctest_suite_passes():
    proc = make("-s", "test")
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-4000:]
    m = re.search(r"test cases:\s*(\d+)\s*\|\s*(\d+) passed\s*\|\s*(\d+) failed\s*\|\s*(\d+) skipped", out)
    assert m, out[-2000:]
    total, passed, failed, skipped = map(int, m.groups())
    assert failed == 0 and skipped == 0
    assert passed == total >= 50  # the suite is not accidentally empty
