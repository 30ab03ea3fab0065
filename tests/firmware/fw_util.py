"""Helpers for the firmware tests: pin maps, README tables, make."""
from __future__ import annotations

import pathlib
import re
import subprocess

REPO = pathlib.Path(__file__).resolve().parents[2]
FIRMWARE = REPO / "firmware"
ARDUINO_VARIANT = pathlib.Path("/usr/share/arduino/hardware/arduino/avr/variants/mega/pins_arduino.h")
CAPI_HEADER = FIRMWARE / "lib" / "eeec_logic" / "eeec_logic_capi.h"
NATIVE_LIB = FIRMWARE / "build" / "native" / "libeeec_fw_logic.so"
# Mega 2560: Arduino pin -> external interrupt INTn
MEGA_INT_PINS = {2: 4, 3: 5, 18: 3, 19: 2, 20: 1, 21: 0}


def make(*targets: str) -> subprocess.CompletedProcess[str]:
    """Runs make in firmware/ and returns the finished process (never raises)."""
    return subprocess.run(["make", "-C", str(FIRMWARE), *targets], capture_output=True, text=True)


def header_macros(path: pathlib.Path) -> dict[str, str]:
    """Object-like #defines of a header: name -> value text (comments stripped)."""
    text = re.sub(r"/\*.*?\*/", "", path.read_text(), flags=re.S)
    text = re.sub(r"//[^\n]*", "", text)
    out = {}
    for m in re.finditer(r"^\s*#define\s+([A-Z][A-Z0-9_]*)[ \t]+(\S[^\n]*?)\s*$", text, re.M):
        out[m.group(1)] = m.group(2)
    return out


def int_macros(path: pathlib.Path) -> dict[str, int | str]:
    """Like header_macros, with ints and char literals ('A') decoded."""
    out: dict[str, int | str] = {}
    for k, v in header_macros(path).items():
        if re.fullmatch(r"-?(0x[0-9A-Fa-f]+|\d+)", v):
            out[k] = int(v, 0)
        elif re.fullmatch(r"'.'", v):
            out[k] = v[1]
        else:
            out[k] = v
    return out


def readme_table(marker: str) -> list[dict[str, str]]:
    """The markdown table that follows `<!-- marker -->` in firmware/README.md."""
    lines = (FIRMWARE / "README.md").read_text().splitlines()
    start = lines.index(f"<!-- {marker} -->")
    rows = []
    header: list[str] | None = None
    for line in lines[start + 1:]:
        if not line.startswith("|"):
            if header is None:
                continue
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if header is None:
            header = cells
        elif not set("".join(cells)) <= set("-: "):
            rows.append(dict(zip(header, cells)))
    assert rows, f"no table after <!-- {marker} --> in firmware/README.md"
    return rows


def arduino_port_map() -> dict[int, tuple[str, int]]:
    """Arduino pin -> (port letter, bit), from the Mega variant's PROGMEM table comments."""
    text = ARDUINO_VARIANT.read_text()
    body = text[text.index("digital_pin_to_port_PGM[]"):]
    body = body[:body.index("};")]
    out = {}
    for m in re.finditer(r"P([A-L])\s*,\s*//\s*P([A-L])\s*(\d)\s*\*\*\s*(\d+)\s*\*\*", body):
        out[int(m.group(4))] = (m.group(2), int(m.group(3)))
    assert len(out) >= 70, "could not parse the Mega variant's port table"
    return out
