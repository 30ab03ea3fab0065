"""The C++ side: doctest unit tests (g++ -Werror, sanitizers), the AVR compile check, and a short fuzz run."""
from __future__ import annotations

import re
import subprocess


def test_native_doctest_suite_passes(protocol_dir):
    PROTOCOL = protocol_dir
    res = subprocess.run(["make", "-C", str(PROTOCOL), "test"], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-4000:]
    assert "Status: SUCCESS" in res.stdout
    m = re.search(r"test cases:\s+(\d+) \|\s+(\d+) passed \|\s+(\d+) failed", res.stdout)
    assert m and int(m.group(1)) >= 15 and m.group(3) == "0"
    assert (PROTOCOL / "build" / "avr_check.o").exists()  # the header also builds for the ATmega2560


def test_short_fuzz_run_finds_nothing(protocol_dir):
    PROTOCOL = protocol_dir
    res = subprocess.run(["make", "-C", str(PROTOCOL), "fuzz", "FUZZ_SECONDS=5"], capture_output=True, text=True)
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-4000:]
    assert "ERROR: AddressSanitizer" not in out and "deadly signal" not in out
    runs = re.search(r"stat::number_of_executed_units:\s+(\d+)", out)
    assert runs and int(runs.group(1)) > 1000  # it really ran
