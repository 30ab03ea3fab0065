"""`eeec flash` on two emulated Megas: build, find, upload through the stock stk500v2 boot
loader with avrdude, check each board answers with its role.

Each board runs in simavr behind the Mega's stock boot loader with the USB-serial chip's DTR
reset on open (as tests/hil/test_discovery_hil.py). The boards start with each other's
firmware, so a board that answers with the right role afterwards was flashed, and flashed with
the ELF of the role it was named for. The port list is faked (pyserial's list_ports); the boot
wait is lengthened because the emulated boot window is board time and simavr runs slower than
the wall clock on a loaded machine.
"""
from __future__ import annotations

import re
import shutil
from types import SimpleNamespace

import pytest

from eeec.cli import main as eeec_main
from sim_bench.avr import STOCK_BOOTLOADER, AvrBoard

SLOW_BOARDS = "[timeouts]\nboot_wait_s = 4.0\nidentify_s = 4.0\n"


@pytest.fixture
def swapped(firmware_elves, avr_harness):
    """Two Megas, each with the other role's firmware: a = motor.elf, b = thalamus.elf."""
    assert shutil.which("avrdude"), "avrdude is not installed: run scripts/setup (Debian package avrdude)"
    boards = {"a": AvrBoard(firmware_elves["motor"], "motor", avr_harness, bootloader=STOCK_BOOTLOADER,
                            reset_on_open=True),
              "b": AvrBoard(firmware_elves["thalamus"], "thalamus", avr_harness, bootloader=STOCK_BOOTLOADER,
                            reset_on_open=True)}
    try:
        for b in boards.values():
            b.wait_app(timeout=10)
        yield boards
    finally:
        for b in boards.values():
            b.close()


def _list(monkeypatch, *paths):
    from serial.tools import list_ports

    monkeypatch.setattr(list_ports, "comports",
                        lambda *a, **kw: [SimpleNamespace(device=p, vid=0x2341, pid=0x0042, description="Mega")
                                          for p in paths])


def _roles(paths, cfg):
    from eeec.daemon import discovery as D
    from eeec.daemon.config import load_config

    return {p.device: p.identity.role if p.identity else None for p in D.probe(paths, load_config(cfg))}


def test_flash_uploads_each_elf_to_the_board_named_for_its_role(swapped, monkeypatch, capsys, tmp_path):
    a, b = swapped["a"], swapped["b"]
    _list(monkeypatch, a.pty_path, b.pty_path)
    cfg = tmp_path / "d.toml"
    cfg.write_text(SLOW_BOARDS)
    assert _roles([a.pty_path, b.pty_path], cfg) == {a.pty_path: "motor", b.pty_path: "thalamus"}
    marks = {k: v.mark() for k, v in swapped.items()}
    rc = eeec_main(["flash", "--thalamus", a.pty_path, "--motor", b.pty_path, "--config", str(cfg)])
    out = capsys.readouterr()
    assert rc == 0, out.out + out.err
    assert f"thalamus on {a.pty_path}: flashed and checked: thalamus board" in out.out
    assert f"motor on {b.pty_path}: flashed and checked: motor board" in out.out
    # both went through the boot loader: an external (DTR) reset and the whole image over stk500v2
    for k, board in swapped.items():
        resets = [e for e in board.events("reset", since=marks[k]) if e.fields.get("cause") == "external"]
        assert resets, k
        assert board.stats()["uart_rx"] > 16_000, k
    # and now each answers with the role it was flashed for (a fresh look, as the daemon would)
    assert _roles([a.pty_path, b.pty_path], cfg) == {a.pty_path: "thalamus", b.pty_path: "motor"}


def test_flash_finds_the_boards_by_themselves(swapped, monkeypatch, capsys, tmp_path):
    """No ports given: each board says what it is, and gets that role's ELF back."""
    a, b = swapped["a"], swapped["b"]
    _list(monkeypatch, b.pty_path, a.pty_path)
    cfg = tmp_path / "d.toml"
    cfg.write_text(SLOW_BOARDS)
    rc = eeec_main(["flash", "--config", str(cfg)])
    out = capsys.readouterr()
    assert rc == 0, out.out + out.err
    assert re.search(rf"boards: thalamus {re.escape(b.pty_path)}, motor {re.escape(a.pty_path)}", out.out), out.out
    assert _roles([a.pty_path, b.pty_path], cfg) == {a.pty_path: "motor", b.pty_path: "thalamus"}


def test_flash_without_boards_or_with_a_missing_port_says_which(monkeypatch, capsys, tmp_path):
    _list(monkeypatch)
    cfg = tmp_path / "d.toml"
    cfg.write_text(SLOW_BOARDS)
    assert eeec_main(["flash", "--config", str(cfg)]) == 1
    err = capsys.readouterr().err
    assert "no board says it is the thalamus" in err and "--thalamus PORT" in err
    assert eeec_main(["flash", "--thalamus", "/dev/ttyNOPE9", "--config", str(cfg)]) == 2
    assert "no such port" in capsys.readouterr().err


def test_fuses_need_an_isp_programmer_and_print_the_makefiles_line(capsys):
    assert eeec_main(["flash", "--fuses"]) == 2
    assert "boot loader cannot" in capsys.readouterr().err
    assert eeec_main(["flash", "--fuses", "--programmer", "usbasp", "--print"]) == 0
    line = capsys.readouterr().out.strip()
    assert line.endswith("-U efuse:w:0xFC:m") and "-c usbasp" in line and "-p atmega2560" in line


def test_flash_builds_through_platformio_too():
    """--build pio: the ELFs firmware/tools/pio-offline makes (tests/firmware/test_platformio.py
    checks them against the Makefile's), with the sections an upload needs."""
    import subprocess

    from eeec import flash as F

    elves = F.build("pio")
    for role, elf in elves.items():
        assert elf.exists() and elf.name == "firmware.elf" and elf.parent.name == role
        sections = subprocess.run(["avr-objdump", "-h", str(elf)], capture_output=True, text=True).stdout
        assert ".text" in sections and ".data" in sections, role
