"""Brown-out detection at 4.3 V: `make -C firmware fuses` and the README say the same avrdude line,
and its extended fuse value codes BODLEVEL 4.3 V (ATmega2560 datasheet, "BODLEVEL Fuse Coding")."""
from __future__ import annotations

import re
import subprocess

from .fw_util import FIRMWARE

# extended fuse bits 2..0 -> the brown-out level (V); None = detection off
BODLEVEL_V = {0b111: None, 0b110: 1.8, 0b101: 2.7, 0b100: 4.3}


def _make(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["make", "-s", "-C", str(FIRMWARE), "fuses", *args], capture_output=True, text=True,
                          timeout=60)


def test_the_fuse_command_sets_brown_out_at_4v3_and_nothing_else():
    r = _make("PROGRAMMER=usbasp", "PRINT=1")
    assert r.returncode == 0, r.stderr
    line = r.stdout.strip()
    assert line.startswith("avrdude -c usbasp -p atmega2560 ")
    writes = re.findall(r"-U (\w+):w:(0x[0-9A-Fa-f]{2}):m", line)
    assert [w[0] for w in writes] == ["efuse"], "only the extended fuse changes"
    value = int(writes[0][1], 16)
    assert value | 0b111 == 0xFF, "the unused bits 7..3 stay 1 (unprogrammed)"
    assert BODLEVEL_V[value & 0b111] == 4.3


def test_the_fuse_command_needs_an_isp_programmer():
    r = _make()
    assert r.returncode != 0
    assert "PROGRAMMER" in r.stderr and "boot loader cannot write fuses" in r.stderr
    r = _make("PROGRAMMER=stk500v1", "PORT=/dev/ttyACM0", "ISP_BAUD=19200", "PRINT=1")
    assert r.stdout.strip() == "avrdude -c stk500v1 -p atmega2560 -P /dev/ttyACM0 -b 19200 -U efuse:w:0xFC:m"


def test_the_readme_documents_the_same_fuse_line():
    line = _make("PROGRAMMER=usbasp", "PRINT=1").stdout.strip()
    readme = (FIRMWARE / "README.md").read_text()
    assert line in readme
    assert "make -C firmware fuses PROGRAMMER=" in readme
