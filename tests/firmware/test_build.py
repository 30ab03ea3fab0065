"""make -C firmware: both firmwares build within their budgets, incrementally."""
from __future__ import annotations

import subprocess

from .fw_util import FIRMWARE, make


def _symbols(elf) -> set[str]:
    out = subprocess.run(["avr-nm", "-C", str(elf)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1].split("(")[0] for line in out.splitlines() if line.strip()}


def test_both_elves_and_hexes_are_built(firmware_elves):
    for board, elf in firmware_elves.items():
        assert elf.stat().st_size > 0
        hex_file = elf.with_suffix(".hex")
        assert hex_file.exists(), f"{board}: no .hex"
        assert hex_file.read_text().startswith(":"), f"{board}: .hex is not Intel HEX"


def test_budgets_are_met_and_reported(firmware_elves):
    proc = make("-s")
    assert proc.returncode == 0, proc.stderr
    for board in firmware_elves:
        line = next(l for l in proc.stdout.splitlines() if l.startswith(f"{board}.elf: flash"))
        assert "OVER BUDGET" not in line
    # avr-size's own table is printed too
    assert "text" in proc.stdout and "bss" in proc.stdout


def test_budget_check_rejects_an_oversized_image(firmware_elves):
    check = FIRMWARE / "tools" / "check_size.sh"
    elf = firmware_elves["motor"]
    tight_flash = subprocess.run([str(check), str(elf), "1024", "2048"], capture_output=True, text=True)
    assert tight_flash.returncode == 1
    assert "flash" in tight_flash.stderr and "exceeds the budget of 1024" in tight_flash.stderr
    tight_ram = subprocess.run([str(check), str(elf), "32768", "64"], capture_output=True, text=True)
    assert tight_ram.returncode == 1
    assert "static RAM" in tight_ram.stderr
    ok = subprocess.run([str(check), str(elf), "32768", "2048"], capture_output=True, text=True)
    assert ok.returncode == 0


def test_second_make_compiles_nothing(firmware_elves):
    proc = make()  # not silent: every compile would be echoed
    assert proc.returncode == 0, proc.stderr
    assert "avr-g++ " not in proc.stdout and "avr-gcc " not in proc.stdout, proc.stdout


def test_no_blocking_arduino_calls_are_linked(firmware_elves):
    # the sketches must never block on pulseIn()/delay(); the motor must not use
    # analogWrite (phase-correct PWM that simavr cannot show)
    for board, elf in firmware_elves.items():
        syms = _symbols(elf)
        assert "pulseIn" not in syms and "pulseInLong" not in syms, board
        assert "delay" not in syms, board
    assert "analogWrite" not in _symbols(firmware_elves["motor"])


def test_reset_cause_is_captured_in_init3(firmware_elves):
    # MCUSR saved and the watchdog disabled before the C runtime starts
    for board, elf in firmware_elves.items():
        out = subprocess.run(["avr-objdump", "-d", "-j", ".text", str(elf)], capture_output=True, text=True,
                             check=True).stdout
        assert "<eeec_early_init>:" in out, board
        init_start = out.index("<eeec_early_init>:")
        main_start = out.index("<main>:")
        assert init_start < main_start, f"{board}: the early init must come before main"
