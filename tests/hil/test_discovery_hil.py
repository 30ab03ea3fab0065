"""`eeec boards` and `eeec run --check` finding both firmware ELFs as a user's Megas are found.

Each ELF runs in simavr behind the Mega's stock stk500v2 boot loader, with the
USB-serial chip's DTR reset on open: opening the port to ask who it is resets
the board into its boot loader, and a byte sent in that window would keep it
there. The port list is faked (pyserial's list_ports: the ptys with a Mega R3's
USB id); everything else is real. The boot wait is the daemon's own, lengthened: the
emulated boot loader's 0.83 s window is board time, and on a loaded machine simavr runs
slower than the wall clock (a byte that lands in the window would keep the board there).
"""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from eeec.cli import main as eeec_main
from sim_bench.avr import STOCK_BOOTLOADER, AvrBoard


@pytest.fixture
def megas(firmware_elves, avr_harness):
    boards = [AvrBoard(firmware_elves[b], b, avr_harness, bootloader=STOCK_BOOTLOADER, reset_on_open=True)
              for b in ("thalamus", "motor")]
    try:
        for b in boards:
            b.wait_app(timeout=10)
        yield {b.board: b for b in boards}
    finally:
        for b in boards:
            b.close()


SLOW_BOARDS = "[timeouts]\nboot_wait_s = 4.0\nidentify_s = 4.0\n"


def _list(monkeypatch, *paths):
    from serial.tools import list_ports

    monkeypatch.setattr(list_ports, "comports",
                        lambda *a, **kw: [SimpleNamespace(device=p, vid=0x2341, pid=0x0042, description="Mega")
                                          for p in paths])


def test_boards_finds_both_elves_through_their_boot_loaders(megas, monkeypatch, capsys, tmp_path):
    thal, motor = megas["thalamus"], megas["motor"]
    _list(monkeypatch, motor.pty_path, thal.pty_path)
    marks = {b: megas[b].mark() for b in megas}
    cfg = tmp_path / "d.toml"
    cfg.write_text(SLOW_BOARDS)
    rc = eeec_main(["boards", "--config", str(cfg)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert f"--thalamus {thal.pty_path} --motor {motor.pty_path}" in out
    assert out.count("matches the host's") == 2
    assert "command_timeout_ms" in out and "sonar_max_range_mm" in out
    for name, board in megas.items():
        # the open reset it into its boot loader, which handed over to the firmware: nothing kept it there
        assert board.events("reset", since=marks[name]) and board.events("app", since=marks[name]), name


def test_run_check_without_ports_on_the_elves(megas, monkeypatch, capsys, tmp_path):
    thal, motor = megas["thalamus"], megas["motor"]
    _list(monkeypatch, thal.pty_path, motor.pty_path)
    cfg = tmp_path / "d.toml"
    cfg.write_text(SLOW_BOARDS)
    rc = eeec_main(["run", "--check", "--config", str(cfg)])
    cap = capsys.readouterr()
    assert rc == 0, cap.out + cap.err
    assert f"thalamus board on {thal.pty_path}" in cap.out and f"motor board on {motor.pty_path}" in cap.out
