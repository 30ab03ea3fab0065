"""Link hazards from the daemon review (real-time daemon, fake boards behind the Port interface).

- a lost link brakes at once, before the close (which can hang on a pulled USB cable);
- a link that stays open but goes silent is dropped and reopened;
- after every reconnect and every board reboot the settings are sent again, and what the
  daemon knew of the rebooted board (percept, controller, clocks) is reset;
- after an open nothing is written during the boot wait (a Mega's bootloader window);
- a too-close echo is a gap of 0, never a clear road.
"""
from __future__ import annotations

import dataclasses
import threading
import time

from eeec import protocol as proto
from eeec.daemon.config import BoardSettings, DaemonConfig, Reconnect, Timeouts
from eeec.daemon.core import RUNNING, WAITING
from eeec.runlog import read_log

from .test_daemon import M, Running, make, wait_for

FAST = Reconnect(backoff_initial_s=0.05, backoff_max_s=0.2)


def test_a_lost_link_brakes_before_the_close_that_hangs(fakes, tmp_path):
    thal, motor = fakes.thalamus(lambda t: 3.0), fakes.motor()
    closing: dict[str, float] = {}

    class HangingPort(fakes.Port):
        def close(self) -> None:
            closing.setdefault("start", time.monotonic())
            time.sleep(2.0)            # a pulled USB cable: the close hangs
            super().close()
            closing.setdefault("end", time.monotonic())

    d = make(fakes, thal, motor, tmp_path)
    d.sups["thalamus"].factory = lambda: HangingPort("thalamus", thal)
    r = Running(d)
    try:
        assert wait_for(lambda: d.state == RUNNING)
        # reconnect once so the hanging port is the one in use
        thal.unplug()
        assert wait_for(lambda: d.state == WAITING, 1.0)
        thal.replug()
        assert wait_for(lambda: d.state == RUNNING, 5.0)
        assert isinstance(d.thalamus.port, HangingPort)
        closing.clear()
        t_cut = time.monotonic()
        thal.unplug()
        assert wait_for(lambda: any(M(m.mode) == M.EMERGENCY_STOP for t, m in motor.commands() if t > t_cut), 1.0)
        brake_t = min(t for t, m in motor.commands() if t > t_cut and M(m.mode) == M.EMERGENCY_STOP)
        # the brake went out before the close had finished, and the control loop kept running
        assert wait_for(lambda: "end" in closing, 3.0)
        assert brake_t < closing["end"], (brake_t, closing)
        assert brake_t - t_cut < 0.5, brake_t - t_cut       # detection (50 ms reads) + one step
        steps = len([1 for t, m in motor.commands() if closing["start"] < t < closing["end"]])
        assert steps >= 5, "the daemon stopped commanding while the dropped port was closing"
    finally:
        r.stop()


def test_a_silent_link_is_dropped_and_reopened(fakes, tmp_path):
    cfg = DaemonConfig(reconnect=FAST, timeouts=dataclasses.replace(Timeouts(), link_silence_s=0.4))
    thal, motor = fakes.thalamus(lambda t: 3.0), fakes.motor()
    d = make(fakes, thal, motor, tmp_path, cfg=cfg)
    r = Running(d)
    try:
        assert wait_for(lambda: d.state == RUNNING)
        opens = thal.opens
        thal.paused = True                 # open, but nothing comes any more (a hung USB-serial chip)
        assert wait_for(lambda: thal.opens > opens, 2.0), "the silent link was never reopened"
        thal.paused = False
        assert wait_for(lambda: d.state == RUNNING, 5.0)
    finally:
        r.stop()
    events = read_log(tmp_path / "run.csv").events
    drops = [e for e in events if e.name == "disconnect" and "silent" in e.detail]
    assert drops and "thalamus" in drops[0].detail, [(e.name, e.detail) for e in events]


def test_settings_are_sent_again_after_every_reconnect_and_reboot(fakes, tmp_path):
    cfg = DaemonConfig(reconnect=FAST, boards=BoardSettings(
        thalamus=(("sonar_interval_ms", 20), ("sonar_max_range_mm", 2000))))
    thal, motor = fakes.thalamus(lambda t: 3.0), fakes.motor()
    d = make(fakes, thal, motor, tmp_path, cfg=cfg)

    def sets():
        return [m for _, m in thal.received if isinstance(m, proto.ConfigSet)]

    r = Running(d)
    try:
        assert wait_for(lambda: d.state == RUNNING)
        first = sets()
        # in an order the board accepts from its defaults: the range first, then the interval
        assert [proto.ConfigKey(m.key) for m in first] == [proto.ConfigKey.SONAR_MAX_RANGE_MM,
                                                           proto.ConfigKey.SONAR_INTERVAL_MS]
        thal.unplug()
        assert wait_for(lambda: d.state == WAITING, 1.0)
        thal.replug()
        assert wait_for(lambda: len(sets()) == 4, 3.0), sets()
        # the board reboots under a live link: it announces itself, unasked (an Identify nobody
        # asked for: behind the stock boot loader its reset cause reads unknown)
        time.sleep(0.6)
        d.controller.steps.append((0.0, None))   # state the reset must clear
        thal.to_host(proto.Identify(role=proto.BoardRole.THALAMUS, fw_major=0, fw_minor=1, fw_patch=0,
                                    build_id=0, schema_hash=proto.SCHEMA_HASH,
                                    reset_cause=proto.ResetCause.UNKNOWN))
        assert wait_for(lambda: len(sets()) == 6, 3.0), sets()
        assert wait_for(lambda: d.state == RUNNING, 5.0)
    finally:
        r.stop()
    names = [e.name for e in read_log(tmp_path / "run.csv").events]
    assert "board_reset" in names and names.count("state_reset") >= 3, names


def test_nothing_is_written_during_the_boot_wait_after_an_open(fakes, tmp_path):
    cfg = DaemonConfig(reconnect=FAST, timeouts=dataclasses.replace(Timeouts(), boot_wait_s=0.6))
    thal, motor = fakes.thalamus(lambda t: 3.0), fakes.motor()
    flushed: list[float] = []

    class ResettingPort(fakes.Port):
        resets_on_open = True             # a Mega: opening the port resets it into its bootloader

        def open(self) -> None:
            super().open()
            self.opened = time.monotonic()

        def flush(self) -> None:
            flushed.append(time.monotonic())

    ports: dict[str, list[ResettingPort]] = {"thalamus": [], "motor": []}

    def factory(role, board):
        def make_port():
            ports[role].append(ResettingPort(role, board))
            return ports[role][-1]
        return make_port

    d = make(fakes, thal, motor, tmp_path, cfg=cfg)
    d.sups["thalamus"].factory = factory("thalamus", thal)
    d.sups["motor"].factory = factory("motor", motor)
    r = Running(d)
    try:
        assert wait_for(lambda: d.state == RUNNING, 5.0)
    finally:
        r.stop()
    # not a byte to either board before its boot wait was over: no Identify request, no command
    for role, board in (("thalamus", thal), ("motor", motor)):
        opened = ports[role][0].opened
        first_write = min(t for t, _ in board.received)
        assert first_write - opened >= 0.6 - 0.02, (role, first_write - opened)
    assert len(flushed) >= 2 and all(f - min(p[0].opened for p in ports.values()) >= 0.58 for f in flushed)


def test_a_too_close_echo_is_a_gap_of_zero_and_brakes(fakes, tmp_path):
    gap = {"status": proto.SonarStatus.OK}
    thal, motor = fakes.thalamus(lambda t: 3.0), fakes.motor()
    d = make(fakes, thal, motor, tmp_path)
    original = thal.to_host

    def to_host(msg):
        if isinstance(msg, proto.SonarReadings) and gap["status"] != proto.SonarStatus.OK:
            msg = dataclasses.replace(msg, front_mm=0, front_status=gap["status"])
        original(msg)

    thal.to_host = to_host
    r = Running(d)
    try:
        assert wait_for(lambda: d.state == RUNNING)
        t0 = time.monotonic()
        gap["status"] = proto.SonarStatus.TOO_CLOSE
        assert wait_for(lambda: any(M(m.mode) == M.EMERGENCY_STOP for t, m in motor.commands() if t > t0), 1.0)
        seen = [p for t, p in d.controller.steps if t > t0 - 1e-3 and p is not None]
        assert seen and all(p.front_m == 0.0 for p in seen[-3:]), seen[-3:]
    finally:
        r.stop()
    rows = read_log(tmp_path / "run.csv").ticks
    close = [row for row in rows if row.get("front_status") == "too_close"]
    assert close and all(row["front_m"] == 0.0 for row in close)
