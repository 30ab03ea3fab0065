"""The Arduino Mega as it comes: the stock stk500v2 boot loader in simavr with
the firmware, and the USB-serial chip's DTR auto-reset when the port opens
(eeec-avr --bootloader FILE.hex --reset-on-open; sim_bench/harness/README.md).

Real Megas reset when the host opens their port and then sit ~1 s in the boot
loader; bytes that arrive in that window keep them there. These tests show it
on the emulated board, flash a firmware through the emulated boot loader with
avrdude, and open the port 20 times the way a host should (wait out the
window, then ask for Identify)."""
from __future__ import annotations

import re
import shutil
import statistics
import subprocess
import time

import pytest
from eeec.link import Link
from eeec.protocol import BoardRole, Identify, ResetCause

from sim_bench.avr import STOCK_BOOTLOADER, AvrBoard, Event

from .conftest import SketchPort  # noqa: E402

# what the stock hex does in simavr at 16 MHz, deterministic in board time
# (test_lockstep_boot_window_is_deterministic pins it down to the cycle): a
# loop of 20,000 ~1 µs delays plus the LED blink's 32-bit modulo per turn
WINDOW_US = (700_000, 1_000_000)
# once a byte has arrived the boot loader waits for its next byte with a
# timeout loop of 8,000,000 turns before it gives up and starts the sketch
SILENCE_US = (4_000_000, 6_000_000)
WAIT_OUT_S = 1.5          # what a host waits after opening before it talks


def _mega(elf, harness, board: str = "motor", **kw) -> AvrBoard:
    return AvrBoard(elf, board, harness, bootloader=STOCK_BOOTLOADER, reset_on_open=True, **kw)


def _after(board: AvrBoard, kind: str, since: int) -> list[Event]:
    return board.events(kind, since=since)


def _ext_reset(e: Event) -> bool:
    return e.kind == "reset" and e.fields.get("cause") == "external"


def _identify_after_open(board: AvrBoard) -> tuple[Identify | None, Event]:
    """Opens the port (a DTR reset), waits for the boot loader to hand over,
    asks for Identify, closes. Returns the answer and the `app` event."""
    mark = board.mark()
    link = Link.open(board.pty_path, flush_on_open=False)
    try:
        app = board.wait_app(since=mark, timeout=5)
        time.sleep(0.2)                             # the firmware's setup()
        return link.request(Identify, timeout=1.0), app
    finally:
        link.close()


def test_stock_bootloader_boots_and_hands_over_to_the_firmware(firmware_elves, avr_harness):
    with _mega(firmware_elves["motor"], avr_harness) as board:
        assert board.ready.fields["bootloader"] == "0x3e000"
        assert board.ready.fields["reset_on_open"] == "1"
        # power-on: BOOTRST starts the MCU in the boot section; it times out
        # and jumps to the firmware at 0x0000
        power_on = board.wait_app(timeout=5)
        assert power_on.fields["pc"] == "0x00000"
        assert WINDOW_US[0] <= power_on.int("boot_us") <= WINDOW_US[1]
        # the firmware's first act (the brake pin driven high) comes after the hand-over
        brake = board.wait_for(lambda e: e.is_pin("brake", 1), timeout=2)
        assert brake.t_us > power_on.t_us

        mark = board.mark()
        t_open = time.monotonic()
        link = Link.open(board.pty_path, flush_on_open=False)
        try:
            opened = board.wait_for(lambda e: e.kind == "port" and e.words == ("open",), since=mark, timeout=2)
            reset = board.wait_for(_ext_reset, since=mark, timeout=2)
            app = board.wait_app(since=mark, timeout=5)
            # the DTR model: the open is seen within a pacing period (1 ms; the
            # wall-clock bound is loose for a loaded machine), the reset at once
            assert reset.t_us == opened.t_us
            assert opened.wall - t_open < 0.5
            assert app.int("boot_us") == app.t_us - reset.t_us
            # board time from reset to hand-over is always the same (truncated to whole µs)
            assert abs(app.int("boot_us") - power_on.int("boot_us")) <= 1
            # the MCU was in reset and then in the boot loader: the brake pin
            # fell with the reset and the firmware drives it again only afterwards
            brake_again = board.wait_for(lambda e: e.is_pin("brake", 1), since=mark, timeout=2)
            assert brake_again.t_us > app.t_us
            ident = link.request(Identify, timeout=1.0)
        finally:
            link.close()
    assert ident is not None, "no Identify after the boot loader handed over"
    assert ident.role == BoardRole.MOTOR
    # The stock stk500v2 boot loader reads MCUSR, clears it and does not pass
    # it on (stk500boot.c, _FIX_ISSUE_181_: `mcuStatusReg = MCUSR; MCUSR = 0;`,
    # and the shipped hex does `in r25,0x34 ... out 0x34,r1`): behind it the
    # firmware sees MCUSR = 0 after any reset and reports `unknown`, on a real
    # Mega as here. Without the boot loader the same DTR reset reads `external`
    # (next test).
    assert ident.reset_cause == ResetCause.UNKNOWN


def test_dtr_reset_without_the_bootloader_is_an_external_reset(firmware_elves, avr_harness):
    with AvrBoard(firmware_elves["motor"], "motor", avr_harness, reset_on_open=True) as board:
        assert board.ready.fields["bootloader"] == "none"
        time.sleep(0.2)
        link = Link.open(board.pty_path, flush_on_open=False)
        try:
            board.wait_for(_ext_reset, timeout=2)
            time.sleep(0.1)
            ident = link.request(Identify, timeout=1.0)
        finally:
            link.close()
        assert ident is not None and ident.reset_cause == ResetCause.EXTERNAL
        # the `reset` command is the same external reset; nobody has the port open now
        board.wait_for(lambda e: e.kind == "port" and e.words == ("close",), timeout=2)
        ok = board.reset()
        st = board.stats()
    assert ok.t_us is not None
    assert (st["port_opens"], st["port_closes"], st["ext_resets"], st["resets"]) == (1, 1, 2, 2)
    assert st["app_entries"] == 0       # no boot loader: nothing to hand over


def test_bytes_during_the_window_keep_it_in_the_bootloader(firmware_elves, avr_harness):
    # a host that asks for Identify every 100 ms from the moment it opens the
    # port: the first bytes reach the boot loader inside its window, and every
    # later one restarts its wait, so the sketch never starts while they come
    with _mega(firmware_elves["motor"], avr_harness, extra_args=["--trace-uart"]) as board:
        board.wait_app(timeout=5)
        mark = board.mark()
        link = Link.open(board.pty_path, flush_on_open=False)
        try:
            reset = board.wait_for(_ext_reset, since=mark, timeout=2)
            answers = []
            t0 = time.monotonic()
            while time.monotonic() - t0 < 2.5:            # 3 windows
                answers.append(link.request(Identify, timeout=0.1))
            assert not _after(board, "app", mark), "the sketch started while bytes kept coming"
            assert answers and all(a is None for a in answers)
            # the boot loader got every request (the sketch's own UART output is nil)
            rx = [e for e in _after(board, "uart", mark) if e.words == ("rx",)]
            assert len(rx) >= len(answers) - 1
            assert rx[0].t_us - reset.t_us < WINDOW_US[0]
            # silence: the boot loader gives up only after its own timeout, then
            # the sketch starts and answers
            app = board.wait_app(since=mark, timeout=15)
            last_rx = max(e.int("ready_us") for e in _after(board, "uart", mark) if e.words == ("rx",))
            silence_us = app.t_us - last_rx
            assert SILENCE_US[0] <= silence_us <= SILENCE_US[1], silence_us
            time.sleep(0.1)
            ident = link.request(Identify, timeout=1.0)
        finally:
            link.close()
    assert ident is not None and ident.role == BoardRole.MOTOR
    print(f"\nin the boot loader for {app.int('boot_us') / 1e6:.3f} s of board time; "
          f"{silence_us / 1e6:.3f} s of it after the last byte")


def test_avrdude_flashes_the_firmware_through_the_bootloader(firmware_elves, avr_harness):
    assert shutil.which("avrdude"), "avrdude is not installed: run scripts/setup (Debian package avrdude)"
    # a board that comes with the thalamus firmware, on the motor board's pins
    with _mega(firmware_elves["thalamus"], avr_harness) as board:
        board.wait_app(timeout=5)
        before, _ = _identify_after_open(board)
        assert before is not None and before.role == BoardRole.THALAMUS
        assert not any(e.is_pin("brake", 1) for e in board.events("pin"))   # not the motor firmware

        mark = board.mark()
        t0 = time.monotonic()
        proc = board.upload(firmware_elves["motor"])
        upload_s = time.monotonic() - t0
        report = proc.stdout + proc.stderr
        assert proc.returncode == 0, report
        written = re.search(r"(\d+) bytes of flash written", report)
        verified = re.search(r"(\d+) bytes of flash verified", report)
        assert written and verified and written.group(1) == verified.group(1), report
        assert "device signature = 0x1e9801" in report
        # one open, one DTR reset; the boot loader got the whole image over stk500v2
        assert len([e for e in _after(board, "reset", mark) if _ext_reset(e)]) == 1
        st = board.stats()
        assert st["uart_rx"] > int(written.group(1))
        # avrdude's CMD_LEAVE_PROGMODE_ISP: the boot loader starts the new firmware
        app = board.wait_app(since=mark, timeout=5)
        assert app.int("boot_us") < (upload_s + 1) * 1e6
        brake = board.wait_for(lambda e: e.is_pin("brake", 1), since=mark, timeout=2)
        assert brake.t_us > app.t_us                 # the motor firmware's failsafe brake

        after, _ = _identify_after_open(board)
    assert after is not None and after.role == BoardRole.MOTOR
    assert after.build_id == before.build_id        # same commit, other firmware
    print(f"\navrdude: {written.group(1)} bytes written and verified in {upload_s:.1f} s")


def _daemon_connect(path: str, timeout: float = 6.0) -> Identify | None:
    """One connection the way `eeec run` makes it: the daemon's own LinkSupervisor on a
    SerialPort (open, the boot wait with not a byte sent, flush, Identify), stepped as the
    daemon steps it. Returns the board's Identify once the link is UP."""
    from eeec.daemon import wire
    from eeec.daemon.config import DaemonConfig
    from eeec.daemon.serial_port import SerialPort
    from eeec.daemon.supervisor import LinkSupervisor

    cfg = DaemonConfig()
    sup = LinkSupervisor("motor", path, lambda: SerialPort(path, "motor"), None, cfg, time.monotonic)
    deadline = time.monotonic() + timeout
    ident = None
    try:
        while time.monotonic() < deadline and not sup.up:
            now = time.monotonic()
            sup.maintain(now)
            for item in sup.poll(now):
                if item.msg is not None and isinstance(item.msg, Identify):
                    ident = item.msg
                    sup.on_identity(wire.decode(item.msg), now)
            time.sleep(0.01)
        return ident if sup.up else None
    finally:
        sup.close()


def test_twenty_opens_twenty_identifies(firmware_elves, avr_harness):
    n = 20
    identified = 0
    board_windows: list[int] = []
    wall_windows: list[float] = []
    with _mega(firmware_elves["motor"], avr_harness, extra_args=["--trace-uart"]) as board:
        board.wait_app(timeout=5)
        for _ in range(n):
            mark = board.mark()
            t_open = time.monotonic()
            ident = _daemon_connect(board.pty_path)
            identified += ident is not None and ident.role == BoardRole.MOTOR
            writes = [e for e in board.events("uart", since=mark) if e.words == ("rx",)]
            # the daemon said nothing while the boot loader listened
            apps_now = _after(board, "app", mark)
            if apps_now and writes:
                assert writes[0].t_us >= apps_now[0].t_us, "a byte reached the boot loader"
            apps = _after(board, "app", mark)
            if apps:
                board_windows.append(apps[0].int("boot_us"))
                wall_windows.append(apps[0].wall - t_open)
            time.sleep(0.05)                        # the port closed for a moment, as a reconnect does
        st = board.stats()
    assert identified == n, f"{identified} of {n} opens identified"
    assert (st["port_opens"], st["ext_resets"], st["app_entries"]) == (n, n, n + 1)
    # board time: always the same (truncated to whole µs)
    assert len(board_windows) == n and max(board_windows) - min(board_windows) <= 1
    assert WINDOW_US[0] <= board_windows[0] <= WINDOW_US[1]
    assert max(wall_windows) < WAIT_OUT_S
    print(f"\n{identified}/{n} identified; boot loader window {board_windows[0] / 1e6:.6f} s board time, "
          f"open -> hand-over {min(wall_windows):.3f}-{max(wall_windows):.3f} s wall "
          f"(median {statistics.median(wall_windows):.3f})")


def test_watchdog_reset_behind_the_bootloader_waits_out_the_window(testfw, avr_harness):
    # The stock boot loader means to jump straight to the sketch after a
    # watchdog reset (app_start(), an EICALL to 0), but its own start-up code
    # left EIND = 1: it lands at 0x20000, in erased flash, runs through it into
    # the boot loader again, which has cleared MCUSR by then and so waits its
    # whole window. The sketch (the harness's test sketch: it prints whether
    # MCUSR says watchdog) never learns it was a watchdog reset.
    with _mega(testfw["motor"], avr_harness) as board:
        board.wait_app(timeout=5)
        mark = board.mark()
        port = SketchPort(board.pty_path)           # the DTR reset
        try:
            board.wait_app(since=mark, timeout=5)
            assert port.readline_matching("boot") == "boot power-on"    # EXTRF lost as well
            mark = board.mark()
            port.send("w")                          # hang with a 15 ms watchdog
            reset = board.wait_for(lambda e: e.kind == "reset", since=mark, timeout=2)
            app = board.wait_app(since=mark, timeout=5)
            assert port.readline_matching("boot") == "boot power-on"
            erased = board.events("erased", since=mark)
        finally:
            port.close()
    assert reset.fields["cause"] == "watchdog"
    assert [e.fields["pc"] for e in erased] == ["0x20000"]
    assert WINDOW_US[0] <= app.int("boot_us") <= WINDOW_US[1] + 50_000


def test_lockstep_boot_window_is_deterministic(firmware_elves, avr_harness):
    with AvrBoard(firmware_elves["motor"], "motor", avr_harness, lockstep=True,
                  bootloader=STOCK_BOOTLOADER) as board:
        assert board.ready.fields["bootloader"] == "0x3e000"
        first = [e for e in board.run_until(1_000_000) if e.kind == "app"]
        assert len(first) == 1
        window = first[0].int("boot_us")
        assert WINDOW_US[0] <= window <= WINDOW_US[1]
        ok = board.reset()                          # the RESET pin, between runs
        assert ok.t_us == 1_000_000
        events = board.run_until(3_000_000)
        resets = board.events("reset")              # answered with the command, before the run
    apps = [e for e in events if e.kind == "app"]
    assert [e.t_us for e in resets] == [1_000_000]
    assert [e.fields["cause"] for e in resets] == ["external"]
    assert [(e.t_us, e.int("boot_us")) for e in apps] == [(1_000_000 + window, window)]


def test_bootloader_options_are_checked(firmware_elves, avr_harness, tmp_path):
    elf = str(firmware_elves["motor"])
    hexfile = firmware_elves["motor"].with_suffix(".hex")   # an application image, at 0x0000
    r = subprocess.run([str(avr_harness), "--board", "motor", "--bootloader", str(hexfile), elf],
                       capture_output=True, text=True)
    assert r.returncode == 65 and "boot section" in r.stderr
    bad = tmp_path / "bad.hex"
    bad.write_text(":10E000000D9489F10D94B2F10D94B2F10D94B2F100\n")   # wrong checksum
    r = subprocess.run([str(avr_harness), "--board", "motor", "--bootloader", str(bad), elf],
                       capture_output=True, text=True)
    assert r.returncode == 65 and "checksum" in r.stderr
    for extra in (["--lockstep"], ["--hold"]):
        r = subprocess.run([str(avr_harness), "--board", "motor", "--reset-on-open", *extra, elf],
                           capture_output=True, text=True)
        assert r.returncode == 64 and extra[0] in r.stderr
    with pytest.raises(ValueError, match="reset_on_open"):
        AvrBoard(elf, "motor", avr_harness, lockstep=True, reset_on_open=True)
    with pytest.raises(FileNotFoundError, match="nope.hex"):
        AvrBoard(elf, "motor", avr_harness, bootloader=tmp_path / "nope.hex")
