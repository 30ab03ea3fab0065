"""Emulations of the two boards, speaking the real protocol (on ptys or on virtual cables).

Each board holds the master side of an `os.openpty()` pair and exposes the slave
path (optionally behind a stable symlink), which the daemon opens exactly as it
would open /dev/ttyACM0. Frames are built and parsed with `eeec.protocol`; the
board logic that matters for safety runs in the firmware's own C++ through
`sim_bench.fwlogic` (libeeec_fw_logic.so):

  ThalamusBoard  the sonar round robin, echo classification and median filters
                 (eeec_thalamus); echo edges come from the sonar model via a
                 `sense(sensor) -> SonarReading` callable (usually `World.ping`).
                 Sends Identify + Event(boot) at boot, SonarReadings after every
                 ping, Heartbeat at its heartbeat period.
  MotorBoard     failsafe + safety envelope + comfort ramp (eeec_motor): boots in
                 failsafe (brake) until a re-arm, trips on the command timeout,
                 emergency stop, encoder stall; clips the host's requests with its own
                 front data and encoder (`envelope=False`: the host alone).
                 Its pins are `actuation` (a `vehicle.Actuation`); the wheel
                 encoder is fed with `feed_encoder(ticks)`. Sends MotorStatus every
                 status period, Events on failsafe and envelope changes, Heartbeat.

`link1` is a board's Serial1 on the inter-board cable (`sim_bench.vlink.BoardLink`):
the thalamus sends every SonarReadings on it too, the motor board every MotorStatus;
each obeys only its peer's one message there (counted in `link1_refused` otherwise).

Both answer Request (Identify, Heartbeat, LinkCounters, MotorStatus), ConfigSet and
ConfigGet, and count every rejected frame. Fault hooks for tests: `disconnect()` /
`reconnect()` (link loss), `corrupt_tx` / `corrupt_rx` (probability of a bit flip
per byte), `silent` (stop sending), `reboot()`.

Everything a board does happens inside `poll(now)`, so the same boards are ticked by
the bench loop (`sim_bench.bench`) in real time on ptys or in virtual time on
`sim_bench.vlink` cables (`port=`), or by a test's hand-moved clock.
"""
from __future__ import annotations

import errno
import functools
import os
import pathlib
import re
import subprocess
import threading
import time
import tty
from dataclasses import dataclass
from typing import Callable

import numpy as np

from eeec import paths, protocol as P
from sim_bench import fwlogic
from sim_bench.fwlogic import C, EchoCapture
from sim_bench.sonar import SonarReading, SonarStatus
from sim_bench.vehicle import BRAKE, Actuation



@functools.lru_cache(maxsize=1)
def firmware_version() -> tuple[int, int, int]:
    """The firmware's version as its build defines it (EEEC_FW_MAJOR/MINOR/PATCH), else 0.1.0."""
    found: dict[str, int] = {}
    for path in sorted((paths.source_root() / "firmware" / "lib").glob("**/*.[ch]*")):
        try:
            text = path.read_text(errors="replace")
        except OSError:
            continue
        for m in re.finditer(r"#define\s+EEEC_FW_(MAJOR|MINOR|PATCH)\s+(\d+)", text):
            found.setdefault(m.group(1), int(m.group(2)))
    if len(found) == 3:
        return found["MAJOR"], found["MINOR"], found["PATCH"]
    return 0, 1, 0


@functools.lru_cache(maxsize=1)
def build_id() -> int:
    """First 8 hex digits of the checked-out commit, 0 if unknown (as firmware/Makefile sets it)."""
    try:
        out = subprocess.run(["git", "-C", str(paths.source_root()), "rev-parse", "--short=8", "HEAD"], capture_output=True,
                             text=True, timeout=5)
        rev = out.stdout.strip()
        return int(rev, 16) if out.returncode == 0 and re.fullmatch(r"[0-9a-f]{8}", rev) else 0
    except (OSError, ValueError, subprocess.SubprocessError):
        return 0


# ------------------------------------------------------------------ the pty

class PtyPort:
    """The board's end of a pty pair. Raw mode; non-blocking; optional stable symlink."""

    def __init__(self, link: str | os.PathLike[str] | None = None) -> None:
        self.link = pathlib.Path(link) if link is not None else None
        self.master: int | None = None
        self._slave: int | None = None
        self.slave_name = ""
        self.open()

    def open(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)          # no echo, no line discipline: bytes are bytes
        os.set_blocking(master, False)
        self.master, self._slave = master, slave
        self.slave_name = os.ttyname(slave)
        if self.link is not None:
            tmp = self.link.with_name(self.link.name + ".new")
            tmp.unlink(missing_ok=True)
            tmp.symlink_to(self.slave_name)
            tmp.replace(self.link)   # atomic: an opener sees the old or the new pty, never none

    @property
    def path(self) -> str:
        """What the daemon opens: the symlink if there is one, else /dev/pts/N."""
        return str(self.link) if self.link is not None else self.slave_name

    @property
    def is_open(self) -> bool:
        return self.master is not None

    def has_input(self) -> bool:
        """Whether bytes may be waiting: a pty cannot say without a system call, so always."""
        return True

    def close(self) -> None:
        # the daemon's open file sees a hang-up, as when a USB cable is pulled
        for fd in (self.master, self._slave):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self.master = self._slave = None
        if self.link is not None:
            self.link.unlink(missing_ok=True)

    def read(self) -> bytes:
        if self.master is None:
            return b""
        chunks = []
        while True:
            try:
                data = os.read(self.master, 4096)
            except BlockingIOError:
                break
            except OSError as exc:
                if exc.errno == errno.EIO:
                    break           # nobody on the slave side right now
                raise
            if not data:
                break
            chunks.append(data)
        return b"".join(chunks)

    def write(self, data: bytes) -> bool:
        """True if all bytes were queued; False (nothing partial kept) if the pty buffer is full."""
        if self.master is None:
            return False
        try:
            n = os.write(self.master, data)
        except BlockingIOError:
            return False
        except OSError as exc:
            if exc.errno in (errno.EIO, errno.EAGAIN):
                return False
            raise
        if n < len(data):
            # finish the frame so the stream stays framed (a short write is rare on a pty)
            rest = data[n:]
            deadline = time.monotonic() + 0.05
            while rest and time.monotonic() < deadline:
                try:
                    rest = rest[os.write(self.master, rest):]
                except BlockingIOError:
                    time.sleep(0.0005)
            return not rest
        return True


# ------------------------------------------------------------------ board base

@dataclass
class BoardCounters:
    tx_frames: int = 0
    tx_dropped: int = 0       # pty buffer full, or the board was told to be silent
    tx_bytes_corrupted: int = 0
    rx_bytes_corrupted: int = 0
    rx_overruns: int = 0
    refused: int = 0          # valid frames refused by the link policy (since the last reboot)


class EmulatedBoard:
    role: P.BoardRole = P.BoardRole.UNKNOWN
    # A bench may skip `poll` while `due()` is False: nothing arrived and nothing the board
    # does is due, so that poll would change nothing; and take the short poll (`poll_quiet`)
    # while `quiet()`, and skip a logic call that would change nothing (the motor board's
    # unchanged encoder count). tests/bench_e2e/test_virtual_time.py checks that runs are
    # byte-identical either way. False: `due()` and never `quiet()`, every call made.
    skip_idle_polls = True

    def __init__(self, *, link: str | os.PathLike[str] | None = None, clock: Callable[[], float] = time.monotonic,
                 rng: np.random.Generator | None = None, reset_cause: P.ResetCause = P.ResetCause.POWER_ON,
                 fw_version: tuple[int, int, int] | None = None, port: "PtyPort | None" = None,
                 loop_timer: Callable[[], float] = time.perf_counter) -> None:
        self.clock = clock
        self.rng = rng if rng is not None else np.random.default_rng(0)
        # a pty by default; the lockstep bench gives a virtual cable's board end (same interface)
        self.port = port if port is not None else PtyPort(link)
        # what loop_max_us is measured with (the lockstep bench: a constant, so runs repeat exactly)
        self.loop_timer = loop_timer
        self.fw_version = fw_version or firmware_version()
        self.build_id = build_id()
        self.lock = threading.RLock()
        self.corrupt_tx = 0.0      # probability of a bit flip per byte sent
        self.corrupt_rx = 0.0      # probability of a bit flip per byte received
        self.silent = False        # send nothing (a hung UART, a crashed sketch's TX)
        self.counters = BoardCounters()     # the emulation's own totals, kept across reboots
        self.received: list[P.Frame] = []   # last frames from the host (tests); bounded
        self._reset_cause = reset_cause
        self._boot_pending = True
        self._boot_t = clock()
        self._loop_max_us = 0
        self._next_heartbeat: float | None = None
        self._wake: float | None = None      # bench time of the next poll that can change anything
        self._last_dropped_id = 0
        # Serial1, the inter-board cable (sim_bench.vlink.BoardLinkEnd); None: not wired
        self.link1: "object | None" = None
        self.link1_refused = 0               # valid frames on Serial1 that are not the peer's one message
        self._fresh_link_state()

    def _fresh_link_state(self) -> None:
        # what a reset board starts again from: its decoder and counters, its sequence number
        self._decoder = P.Decoder()
        self._seq = 0
        self._decoder1 = P.Decoder()         # Serial1 has its own decoder and sequence number
        self._seq1 = 0
        self._reported_mismatches = 0
        self._dropped_at_boot = self._reported_dropped = self.counters.tx_dropped
        self.counters.refused = 0
        self._reported_refused = 0
        self._last_refused = 0

    # -- time ----------------------------------------------------------------------
    def board_ms(self, now: float) -> int:
        return int((now - self._boot_t) * 1000.0) & 0xFFFFFFFF

    def board_us(self, now: float) -> int:
        return int((now - self._boot_t) * 1e6) & 0xFFFFFFFF

    # -- the pty -------------------------------------------------------------------
    @property
    def path(self) -> str:
        return self.port.path

    def disconnect(self) -> None:
        """Link loss: close the pty (the daemon's reads fail / see EOF)."""
        with self.lock:
            self.port.close()

    def reconnect(self, *, reboot: bool = True) -> None:
        """A new pty (a replugged cable); the symlink, if any, now points at it.
        `reboot`: the board resets as an Arduino does when its USB port is opened."""
        with self.lock:
            self.port.close()
            self.port.open()
            self._decoder.reset()
            if reboot:
                self.reboot(P.ResetCause.EXTERNAL)

    def reboot(self, cause: P.ResetCause = P.ResetCause.EXTERNAL) -> None:
        with self.lock:
            self._reset_cause = cause
            self._boot_pending = True
            self._boot_t = self.clock()
            self._next_heartbeat = None
            self._fresh_link_state()
            self._on_reboot()

    def close(self) -> None:
        with self.lock:
            self.port.close()
            self._close_logic()

    # -- the loop ------------------------------------------------------------------
    def poll(self, now: float | None = None) -> None:
        """Everything the board does up to `now`: boot messages, input, periodic output."""
        with self.lock:
            now = self.clock() if now is None else now
            started = self.loop_timer()
            if self._boot_pending:
                self._boot_pending = False
                self._boot(now)
                # as BoardCore::begin: a lone delimiter ends any partial frame the host holds
                if self.port.is_open and not self.silent:
                    self.port.write(b"\x00")
                self.send(self.identify())
                self.event(now, P.EventCode.BOOT, int(self._reset_cause))
                self._after_boot(now)
            data = self.port.read()
            if data and self.corrupt_rx > 0.0:
                data = self._corrupt(data, self.corrupt_rx, "rx_bytes_corrupted")
            for frame in self._decoder.feed(data) if data else ():
                self.received.append(frame)
                del self.received[:-200]
                self._handle(frame, now)
            link1 = self.link1
            if link1 is not None and link1.has_input():
                for frame in self._decoder1.feed(link1.read()):
                    self._handle_link1(frame, now)
            self._tick(now)
            if self._next_heartbeat is None or now >= self._next_heartbeat:
                if self._next_heartbeat is not None:
                    self.send(self.heartbeat(now))
                    self._report_errors(now)
                self._next_heartbeat = now + self._heartbeat_period()
            self._loop_max_us = max(self._loop_max_us, int((self.loop_timer() - started) * 1e6))
            wake = self._tick_wake(now)
            self._wake = None if wake is None else min(wake, self._next_heartbeat)

    def poll_quiet(self, now: float) -> None:
        """`poll(now)` when the bench knows nothing came in on either port and no boot is pending
        (`quiet()`): the board's own step and its heartbeat, without reading empty ports."""
        with self.lock:
            started = self.loop_timer()
            self._tick(now)
            nxt = self._next_heartbeat
            if nxt is None or now >= nxt:
                if nxt is not None:
                    self.send(self.heartbeat(now))
                    self._report_errors(now)
                nxt = self._next_heartbeat = now + self._heartbeat_period()
            self._loop_max_us = max(self._loop_max_us, int((self.loop_timer() - started) * 1e6))
            wake = self._tick_wake(now)
            self._wake = None if wake is None else min(wake, nxt)

    def quiet(self) -> bool:
        """Nothing waits on the board's ports and it is not booting: `poll_quiet` does what `poll` would."""
        link1 = self.link1
        return self.skip_idle_polls and not (self._boot_pending or self.port.has_input()
                                             or (link1 is not None and link1.has_input()))

    def due(self, now: float) -> bool:
        """Whether `poll(now)` can do anything: bytes came in, a reboot, or the board's next action
        (its logic's next deadline, a status, a heartbeat) is due."""
        return (not self.skip_idle_polls or self._wake is None or now >= self._wake or self._boot_pending
                or self.port.has_input() or (self.link1 is not None and self.link1.has_input()))

    def _tick_wake(self, now: float) -> float | None:
        """When `_tick` can next act (bench time), None: at every step. Subclasses know."""
        return None

    def event(self, now: float, code: P.EventCode, detail: int = 0) -> bool:
        return self.send(P.Event(board_time_ms=self.board_ms(now), code=code, detail=detail & 0xFFFFFFFF))

    # what a board also sends on Serial1 to its peer (the sketches: every SonarReadings /
    # every MotorStatus on both ports)
    LINK1_SENDS: tuple[type, ...] = ()

    def send(self, msg: P.Message) -> bool:
        if self.link1 is not None and not self.silent and isinstance(msg, self.LINK1_SENDS):
            self.link1.write(P.encode(msg, seq=self._seq1, sender=self.role))
            self._seq1 = (self._seq1 + 1) & 0xFF
        if self.silent or not self.port.is_open:
            self.counters.tx_dropped += 1
            self._last_dropped_id = msg.ID
            return False
        wire = P.encode(msg, seq=self._seq, sender=self.role)
        self._seq = (self._seq + 1) & 0xFF
        if self.corrupt_tx > 0.0:
            wire = self._corrupt(wire, self.corrupt_tx, "tx_bytes_corrupted")
        if self.port.write(wire):
            self.counters.tx_frames += 1
            return True
        self.counters.tx_dropped += 1
        self._last_dropped_id = msg.ID
        return False

    def _report_errors(self, now: float) -> None:
        # as BoardCore::tick: errors are reported once per heartbeat at most
        c = self._decoder.counters
        if c.schema_mismatches != self._reported_mismatches:
            self._reported_mismatches = c.schema_mismatches
            mm = self._decoder.schema_mismatch
            foreign = mm.remote_hash16 if mm is not None else 0
            self.event(now, P.EventCode.SCHEMA_MISMATCH, (foreign << 16) | P.SCHEMA_HASH16)
        if self.counters.tx_dropped != self._reported_dropped:
            self._reported_dropped = self.counters.tx_dropped
            self.event(now, P.EventCode.TX_DROPPED, self._last_dropped_id)
        if self.counters.refused != self._reported_refused:
            n = self.counters.refused - self._reported_refused
            self._reported_refused = self.counters.refused
            self.event(now, P.EventCode.FRAME_REFUSED, (min(n, 0xFFFF) << 16) | self._last_refused)

    # -- messages every board sends --------------------------------------------------
    def identify(self) -> P.Identify:
        major, minor, patch = self.fw_version
        return P.Identify(role=self.role, fw_major=major, fw_minor=minor, fw_patch=patch, build_id=self.build_id,
                          schema_hash=P.SCHEMA_HASH, reset_cause=self._reset_cause)

    def heartbeat(self, now: float) -> P.Heartbeat:
        c = self._decoder.counters
        hb = P.Heartbeat(uptime_ms=self.board_ms(now), rx_ok=c.frames_ok & 0xFFFF, rx_errors=c.rejected & 0xFFFF,
                         loop_max_us=min(self._loop_max_us, 0xFFFF), free_ram=4096)
        self._loop_max_us = 0
        return hb

    def link_counters(self) -> P.LinkCounters:
        c = self._decoder.counters
        foreign = self._decoder.schema_mismatch.remote_hash16 if self._decoder.schema_mismatch else 0
        return P.LinkCounters(frames_ok=c.frames_ok, crc_errors=c.crc_errors, cobs_errors=c.cobs_errors,
                              length_errors=c.length_errors, oversize=c.oversize,
                              schema_mismatches=c.schema_mismatches, unknown_ids=c.unknown_ids,
                              invalid_fields=c.invalid_fields, seq_gaps=c.seq_gaps, seq_lost=c.seq_lost,
                              resyncs=c.resyncs, rx_overruns=self.counters.rx_overruns,
                              tx_dropped=(self.counters.tx_dropped - self._dropped_at_boot) & 0xFFFFFFFF,
                              refused=self.counters.refused & 0xFFFFFFFF, last_foreign_schema=foreign)

    @property
    def rx_counters(self) -> P.DecoderCounters:
        """The board's receive counters since its last (re)boot, as LinkCounters reports them."""
        return self._decoder.counters

    # -- handling --------------------------------------------------------------------
    def _refuse(self, frame: P.Frame) -> None:
        self.counters.refused += 1
        self._last_refused = ((int(frame.sender) & 0xFF) << 8) | frame.msg_id

    def _handle(self, frame: P.Frame, now: float) -> None:
        msg = frame.message
        # as BoardCore::next_frame: commands and settings only from the host (link_policy.h)
        if fwlogic.frame_policy(int(frame.sender), frame.msg_id) != C["POLICY_OK"]:
            self._refuse(frame)
            if isinstance(msg, P.ConfigSet):
                self.send(P.ConfigValue(key=int(msg.key), value=self._config_value_or_zero(int(msg.key)),
                                        status=P.ConfigStatus(fwlogic.config_status(C["CFG_NOT_PERMITTED"]))))
            return
        if isinstance(msg, P.ConfigSet) and int(msg.key) in self._fw_key_numbers():
            refusal = self._config_policy(int(msg.key), now)
            if refusal != C["CFG_OK"]:
                self._refuse(frame)
                self.send(P.ConfigValue(key=int(msg.key), value=self._config_get(int(msg.key)),
                                        status=P.ConfigStatus(fwlogic.config_status(refusal))))
                return
        if isinstance(msg, P.Request):
            reply = self._reply_to_request(msg.message_id, now)
            if reply is not None:
                self.send(reply)
        elif isinstance(msg, (P.ConfigSet, P.ConfigGet)):
            reply = self._config(msg, now)
            if reply is not None:
                self.send(reply)
        else:
            self._handle_own(msg, now)

    def _reply_to_request(self, message_id: int, now: float) -> P.Message | None:
        if message_id == P.Identify.ID:
            return self.identify()
        if message_id == P.Heartbeat.ID:
            return self.heartbeat(now)
        if message_id == P.LinkCounters.ID:
            return self.link_counters()
        return None

    def _config(self, msg: P.ConfigSet | P.ConfigGet, now: float) -> P.ConfigValue | None:
        key = int(msg.key)    # protocol ConfigKey numbers are the firmware's key numbers
        if key not in self._fw_key_numbers():
            return P.ConfigValue(key=key, value=0, status=P.ConfigStatus.UNKNOWN_KEY)
        if isinstance(msg, P.ConfigSet):
            result = self._config_set(key, msg.value)
            status = P.ConfigStatus(fwlogic.config_status(result))
            reply = P.ConfigValue(key=key, value=self._config_get(key), status=status)
            if status is P.ConfigStatus.OK:
                self.send(reply)      # the reply first, then the event, as BoardCore does
                self.event(now, P.EventCode.CONFIG_CHANGED, key)
                return None
            return reply
        return P.ConfigValue(key=key, value=self._config_get(key), status=P.ConfigStatus.OK)

    def _corrupt(self, data: bytes, prob: float, counter: str) -> bytes:
        hits = np.flatnonzero(self.rng.random(len(data)) < prob)
        if hits.size == 0:
            return data
        buf = bytearray(data)
        for i in hits:
            buf[i] ^= 1 << int(self.rng.integers(8))
        setattr(self.counters, counter, getattr(self.counters, counter) + int(hits.size))
        return bytes(buf)

    def _heartbeat_period(self) -> float:
        return fwlogic.build_constant("EEEC_HEARTBEAT_MS") / 1000.0

    # -- for subclasses ----------------------------------------------------------------
    logic: fwlogic.MotorLogic | fwlogic.ThalamusLogic

    def _fw_key_numbers(self) -> set[int]:
        return {spec.key for spec in self.logic.keys.values()}

    def _config_value_or_zero(self, key: int) -> int:
        return self._config_get(key) if key in self._fw_key_numbers() else 0

    def _config_policy(self, key: int, now: float) -> int:
        """C["CFG_OK"], or the refusal of a setting at `now` (the sketch's config policy)."""
        return C["CFG_OK"]

    def _config_set(self, key: int | str, value: int) -> int:
        result = self.logic.config_set(key, value)
        self._config_changed()
        return result

    def _config_changed(self) -> None:
        """A subclass drops what it caches of the config."""

    def _config_get(self, key: int | str) -> int:
        return self.logic.config_get(key)

    def _boot(self, now: float) -> None:
        pass

    def _after_boot(self, now: float) -> None:
        pass

    def _on_reboot(self) -> None:
        pass

    def _tick(self, now: float) -> None:
        pass

    def _handle_own(self, msg: P.Message, now: float) -> None:
        pass

    def _handle_link1(self, frame: P.Frame, now: float) -> None:
        """A valid frame on Serial1 (the peer board's); a subclass obeys its one message."""
        self.link1_refused += 1

    def _close_logic(self) -> None:
        pass


# ------------------------------------------------------------------ thalamus

class ThalamusBoard(EmulatedBoard):
    """The sonar board. `sense(sensor)` pings the world's sonar model at the trigger."""

    role = P.BoardRole.THALAMUS
    LINK1_SENDS = (P.SonarReadings,)
    ECHO_RISE_US = 450          # HC-SR04: the echo line rises after the 8-cycle burst has gone out
    NO_TARGET_PULSE_US = 38000  # HC-SR04: nothing heard -> a ~38 ms pulse
    FAULT_STREAK = 5            # consecutive no_echo/timeout readings -> Event(sensor_fault), as the sketch

    def __init__(self, sense: Callable[[int], SonarReading], no_target_pulse_us: int | None = None, **kw) -> None:
        self.sense = sense
        # fault hook: (sensor, model reading) -> the reading the transducer actually gives
        self.sense_fault: Callable[[int, SonarReading], SonarReading] | None = None
        if no_target_pulse_us is not None:
            self.NO_TARGET_PULSE_US = int(no_target_pulse_us)
        self.logic = fwlogic.ThalamusLogic()
        super().__init__(**kw)
        self._reset_state()
        self.readings_sent = 0
        self.last_model: list[SonarReading | None] = [None, None, None]

    def _reset_state(self) -> None:
        self._capture = EchoCapture()
        self._edges: tuple[int | None, int | None] = (None, None)   # planned rise/fall (board us)
        # before a sensor's first reading: nothing heard yet
        self._latest = [(int(SonarStatus.NO_ECHO), 0)] * 3
        self._latest_us: list[int | None] = [None, None, None]   # trigger time of each sensor's newest reading
        self._bad_streak = [0, 0, 0]
        self._stuck_high = [False, False, False]
        self.faulty_mask = 0
        self._phase = "idle"
        self._trigger_us: int | None = None
        self._flight: dict[str, int] | None = None
        self._wake_us: int | None = None
        self._params_now: dict[str, int] | None = None

    def _on_reboot(self) -> None:
        self.logic.close()
        self.logic = fwlogic.ThalamusLogic()
        self._reset_state()

    def _close_logic(self) -> None:
        self.logic.close()

    # -- the inter-board link -----------------------------------------------------------
    def motor_status_heard(self, armed: bool, now: float) -> None:
        """A MotorStatus from the motor board arrived on the inter-board link (Serial1):
        `armed` = its failsafe_state is armed. Feeds the firmware's MotorLinkWatch, which
        locks this board's settings while the vehicle is armed (link_policy.h)."""
        with self.lock:
            self.logic.motor_status(armed, self.board_ms(now))

    def _handle_link1(self, frame: P.Frame, now: float) -> None:
        # as the sketch: on Serial1 only the motor board's MotorStatus is obeyed
        msg = frame.message
        if int(frame.sender) == int(P.BoardRole.MOTOR) and isinstance(msg, P.MotorStatus):
            self.motor_status_heard(msg.failsafe_state == P.FailsafeState.ARMED, now)
        else:
            self.link1_refused += 1

    def vehicle_armed(self, now: float) -> bool:
        """Whether this board takes the vehicle as armed now (its settings locked)."""
        with self.lock:
            return self.logic.vehicle_armed(self.board_ms(now))

    def _config_policy(self, key: int, now: float) -> int:
        # as the thalamus sketch: the sonar keys lock while the motor board's status says armed
        # (or its link fell silent after it was heard)
        armed = self.logic.vehicle_armed(self.board_ms(now))
        policy = fwlogic.thalamus_config_policy(key, armed)
        return C["CFG_OK"] if policy == C["POLICY_OK"] else C["CFG_LOCKED"]

    def _tick(self, now: float) -> None:
        us = self.board_us(now)
        if self._wake_us is not None:
            if not _reached(us, self._wake_us):
                return       # the scheduler has nothing to do before then: a poll would be IDLE
            # the sketch's loop polls every ~100 us, so it acts at the due moment, not at our next
            # bench step: polled late, the round robin would drift (33 ms + the step's lateness per
            # ping, 2 % slow on a 1 kHz real-time bench) and the echo edges would be timed late
            us = self._wake_us
        for _ in range(8):   # a few scheduler actions can be due at one instant
            cap = self._capture_at(us)
            kind, sensor, reading = self.logic.poll(us, cap)
            if kind == _ACT_TRIGGER_HIGH:
                self._trigger(sensor, us)
            elif kind == _ACT_TRIGGER_LOW:
                self._phase = "wait"
            elif kind == _ACT_READING and reading is not None:
                self._phase = "idle"
                self._publish(reading, now)
            elif kind == _ACT_IDLE:
                break
        self._wake_us = self._next_wake(us)

    def _next_wake(self, us: int) -> int | None:
        """When the firmware's scheduler (SonarScheduler::poll, classify_echo) can next act.
        Polls before then return IDLE and change nothing, so skipping them changes no result;
        it only makes a bench step cheaper. None: poll at every step."""
        t0, fp = self._trigger_us, self._flight
        if t0 is None or fp is None or self._phase == "trigger":
            return None      # the trigger pulse (10 us) ends before the next step anyway
        if self._phase == "idle":
            # the next ping waits for the interval configured now (SonarScheduler::poll: params_)
            return (t0 + self._params()["interval_us"]) & 0xFFFFFFFF
        rise, fall = self._edges
        # the reading comes when the pulse falls, or at the echo timeout (classify_echo)
        ahead = [(t0 + fp["echo_timeout_us"]) & 0xFFFFFFFF]
        if rise is not None:
            ahead.append(rise)
            if fall is not None:
                ahead.append(fall)
        ahead = [t for t in ahead if not _reached(us, t)]
        return min(ahead, key=lambda t: (t - us) & 0xFFFFFFFF) if ahead else None

    def _config_changed(self) -> None:
        self._wake_us = None   # a new interval applies from the next ping
        self._params_now = None

    def _params(self) -> dict[str, int]:
        """The scheduler's parameters now (read once per config change)."""
        if self._params_now is None:
            self._params_now = self.logic.params()
        return self._params_now

    def _tick_wake(self, now: float) -> float | None:
        if self._wake_us is None:
            return None
        ahead = (self._wake_us - self.board_us(now)) & 0xFFFFFFFF
        # a microsecond early: `_tick` itself decides on the integer board time
        return now if ahead >= 0x80000000 else now + (ahead - 1) / 1e6

    def _trigger(self, sensor: int, us: int) -> None:
        self._phase, self._trigger_us = "trigger", us
        # the parameters this ping flies with (new config applies from the next ping)
        fp = dict(self._params())
        fp["max_pulse_us"] = fwlogic.mm_to_echo_us(fp["max_mm"], fp["sound_speed_mps"])
        self._flight = fp
        model = self.sense(sensor)
        if self.sense_fault is not None:
            model = self.sense_fault(sensor, model)
        self.last_model[sensor] = model
        rise = (us + self.ECHO_RISE_US) & 0xFFFFFFFF
        if model.status is SonarStatus.TIMEOUT:
            # the echo line sticks high: it rises once and never falls, so later pings see no edge
            self._edges = (None, None) if self._stuck_high[sensor] else (rise, None)
            self._stuck_high[sensor] = True
        elif model.status is SonarStatus.NO_ECHO:
            self._edges = (None, None)                       # lost echo: the line never rises
        elif model.echo_us > 0:
            self._edges = (rise, (rise + model.echo_us) & 0xFFFFFFFF)
        else:
            self._edges = (rise, (rise + self.NO_TARGET_PULSE_US) & 0xFFFFFFFF)

    def _capture_at(self, us: int) -> EchoCapture:
        rise, fall = self._edges
        rose = rise is not None and _reached(us, rise)
        fell = rose and fall is not None and _reached(us, fall)
        return EchoCapture(rose, rise or 0, fell, fall or 0)

    def _publish(self, r: fwlogic.FwSonarReading, now: float) -> None:
        if r.sensor < 3:
            self._latest[r.sensor] = (r.status, r.distance_mm if r.status == C["SONAR_OK"] else 0)
            self._latest_us[r.sensor] = r.trigger_us
            self._track_fault(r, now)
        (fs, fd), (ls, ld), (rs, rd) = self._latest
        fa, la, ra = (_age_ms(r.trigger_us, t) for t in self._latest_us)
        msg = P.SonarReadings(timestamp_us=r.trigger_us, front_mm=fd, left_mm=ld, right_mm=rd,
                              front_status=P.SonarStatus(fs), left_status=P.SonarStatus(ls),
                              right_status=P.SonarStatus(rs), fresh_mask=P.SonarMask(1 << r.sensor),
                              front_age_ms=fa, left_age_ms=la, right_age_ms=ra,
                              range_mm=self._params()["max_mm"],
                              front_echo_age_ms=self.logic.front_echo_age_ms(r.trigger_us))
        if self.send(msg):
            self.readings_sent += 1

    def _track_fault(self, r: fwlogic.FwSonarReading, now: float) -> None:
        # as the sketch: a sensor that keeps not answering is reported once, until it recovers
        bit = 1 << r.sensor
        if r.status in (C["SONAR_NO_ECHO"], C["SONAR_TIMEOUT"]):
            self._bad_streak[r.sensor] += 1
            if self._bad_streak[r.sensor] == self.FAULT_STREAK and not self.faulty_mask & bit:
                self.faulty_mask |= bit
                self.event(now, P.EventCode.SENSOR_FAULT, self.faulty_mask)
        else:
            self._bad_streak[r.sensor] = 0
            self.faulty_mask &= ~bit


# read at every motor board step: names, not dict look-ups
_ENV_NONE, _MODE_DRIVE = C["ENV_NONE"], C["MODE_DRIVE"]

_ACT_TRIGGER_HIGH, _ACT_TRIGGER_LOW, _ACT_READING, _ACT_IDLE = (
    C["SONAR_ACT_TRIGGER_HIGH"], C["SONAR_ACT_TRIGGER_LOW"], C["SONAR_ACT_READING"], C["SONAR_ACT_IDLE"])


def _age_ms(now_us: int, then_us: int | None) -> int:
    """SonarReadings' per-sensor age, as the sketch: 65535 for none since boot, else saturating at 65534."""
    if then_us is None:
        return 0xFFFF
    return min(((now_us - then_us) & 0xFFFFFFFF) // 1000, 0xFFFE)


def _reached(now: int, deadline: int) -> bool:
    return ((now - deadline) & 0xFFFFFFFF) < 0x80000000


# ------------------------------------------------------------------ motor

class MotorBoard(EmulatedBoard):
    """The motor board: pins out as `actuation`, encoder in via `feed_encoder`."""

    role = P.BoardRole.MOTOR
    LINK1_SENDS = (P.MotorStatus,)
    _FRONT = int(P.SonarMask.FRONT)

    def __init__(self, *, envelope: bool = True, **kw) -> None:
        self.logic = fwlogic.MotorLogic()
        # the safety envelope (issue 21); False: the host alone (the bench's comparison runs)
        self.envelope = bool(envelope)
        self.logic.set_envelope(self.envelope)
        # the firmware's build-time wheel calibration (no ConfigKey for it)
        self.um_per_tick = fwlogic.build_constant("EEEC_WHEEL_UM_PER_TICK")
        # Event(envelope_clip) counts by rule name, kept across reboots (tests, the bench's summary)
        self.envelope_clips: dict[str, int] = {}
        self.fronts_heard = 0                   # SonarReadings obeyed on Serial1
        super().__init__(**kw)
        self._reset_state()

    def _reset_state(self) -> None:
        self.output: fwlogic.MotorOutput | None = None
        self.actuation: Actuation = BRAKE       # what the pins drive; braked until the logic says otherwise
        self._pins: tuple | None = None
        self.last_command_seq = 0
        self.command_effects: list[int] = []    # C["CMD_*"] of every command, newest last (bounded)
        self._was_armed = False
        self._ticks_in: int | None = None
        self._ticks = 0                         # signed count (direction from the direction pin)
        self._speed_ticks = 0
        self._speed_t: float | None = None
        self._next_status: float | None = None
        self._wheel_speed = 0
        self._status_period: float | None = None
        self._timeout_ms: int | None = None
        self._rule = C["ENV_NONE"]              # the envelope rule last reported
        # the count last given to the logic since it booted (every boot follows this reset):
        # Envelope::encoder ignores the same count again, so a step without a new edge skips that
        # call (one ctypes call a millisecond)
        self._encoder_sent: int | None = None

    def _on_reboot(self) -> None:
        self._reset_state()

    def _boot(self, now: float) -> None:
        reason = C["FS_WATCHDOG_RESET"] if self._reset_cause == P.ResetCause.WATCHDOG else C["FS_BOOT"]
        self.logic.boot(self.board_ms(now), reason)
        self.output = self.logic.step(self.board_ms(now))

    def _after_boot(self, now: float) -> None:
        # the sketch reports the boot failsafe at once; the first status follows right away
        self.event(now, P.EventCode.FAILSAFE_ENTERED, self.output.failsafe_reason if self.output else 0)

    def _close_logic(self) -> None:
        self.logic.close()

    # -- the plant side --------------------------------------------------------------
    def feed_encoder(self, ticks: int) -> None:
        """The wheel encoder's running edge count (monotonic, as the vehicle model gives it)."""
        if ticks == self._ticks_in:
            return            # most bench steps: no new edge (and nothing to change)
        with self.lock:
            if self._ticks_in is not None and ticks > self._ticks_in:
                reverse = self.output.reverse if self.output is not None else False
                self._ticks += -(ticks - self._ticks_in) if reverse else (ticks - self._ticks_in)
                # an edge is news for the envelope (odometry, speed, stall): poll at this step
                self._wake = None
            self._ticks_in = ticks

    # -- protocol ---------------------------------------------------------------------
    def fear_shown(self, now: float) -> fwlogic.FearShown:
        """What the fear indicator pin shows now (the firmware's FearDisplay)."""
        return self.logic.fear_show(self.board_ms(now))

    def _handle_own(self, msg: P.Message, now: float) -> None:
        if isinstance(msg, P.FearState):
            self.logic.fear_state(self.board_ms(now), msg.level, msg.intensity_permille)
            return
        if not isinstance(msg, P.MotorCommand):
            return
        effect = self.logic.command(self.board_ms(now), int(msg.mode), msg.throttle_permille, msg.brake_level,
                                    seq=msg.command_seq)
        self.command_effects.append(effect)
        del self.command_effects[:-100]
        # the newest seq obeyed (a refused or stale one leaves it)
        self.last_command_seq = self.logic.last_command_seq()

    def _handle_link1(self, frame: P.Frame, now: float) -> None:
        # as the sketch: on Serial1 only the thalamus's SonarReadings are obeyed
        msg = frame.message
        if int(frame.sender) != int(P.BoardRole.THALAMUS) or not isinstance(msg, P.SonarReadings):
            self.link1_refused += 1
            return
        self.fronts_heard += 1
        self.logic.front(self.board_ms(now), int(msg.front_status), msg.front_mm, msg.front_age_ms, msg.range_mm,
                         bool(int(msg.fresh_mask) & self._FRONT), msg.front_echo_age_ms)

    def _reply_to_request(self, message_id: int, now: float) -> P.Message | None:
        if message_id == P.MotorStatus.ID:
            return self.status(now)
        return super()._reply_to_request(message_id, now)

    def _tick(self, now: float) -> None:
        ms = int((now - self._boot_t) * 1000.0) & 0xFFFFFFFF      # board_ms, inline: every bench step
        ticks = self._ticks
        if ticks != self._encoder_sent or not self.skip_idle_polls:
            self.logic.encoder(ms, ticks)       # as the sketch: the count, then the step
            self._encoder_sent = ticks
        out = self.logic.step(ms)
        self.output = out
        if out.envelope_rule != self._rule:
            self._rule = out.envelope_rule
            if out.envelope_rule != _ENV_NONE:
                name = fwlogic.ENV_NAMES.get(out.envelope_rule, str(out.envelope_rule))
                self.envelope_clips[name] = self.envelope_clips.get(name, 0) + 1
            self.event(now, P.EventCode.ENVELOPE_CLIP, int(out.envelope_rule))
        # brake pin high at level 0 would be a digital brake: full
        brake = (out.brake_level / 255.0 if out.brake_level else 1.0) if out.brake else 0.0
        pins = (out.pwm_permille, out.reverse, brake)
        if pins != self._pins:     # the same object while the pins hold: the physics sees no new input
            self._pins = pins
            self.actuation = Actuation.from_pins(out.pwm_permille, not out.reverse, brake)
        if out.armed != self._was_armed:
            if out.armed:
                self.event(now, P.EventCode.FAILSAFE_CLEARED, 0)
            else:
                self.event(now, P.EventCode.FAILSAFE_ENTERED, int(out.failsafe_reason))
            self._was_armed = out.armed
        if self._status_period is None:   # read once per config change: a ctypes call per tick adds up
            self._status_period = self.logic.config_get("status_interval_ms") / 1000.0
        period = self._status_period
        if self._next_status is None or now >= self._next_status:
            self._update_speed(now, period)
            self.send(self.status(now))
            # a fixed rate that keeps its phase, resynced when more than a period late (eeec::Periodic)
            self._next_status = now + period if self._next_status is None else self._next_status + period
            if now >= self._next_status:
                self._next_status = now + period

    def _config_changed(self) -> None:
        self._status_period = self._timeout_ms = None
        self._wake = None

    def _config_policy(self, key: int, now: float) -> int:
        # as the motor sketch: the safety keys stay as they were when the board armed
        armed = self.output is not None and self.output.armed
        return C["CFG_OK"] if fwlogic.motor_config_policy(key, armed) == C["POLICY_OK"] else C["CFG_LOCKED"]

    def catch_up(self, now: float) -> None:
        """After polls were skipped: the logic's clock as a step at `now` (the bench's previous
        step) would have left it. The comfort ramp moves by the time since its last step, so
        without this the first step after a skip would move it by the whole skipped time."""
        with self.lock:
            if self.output is not None and not self._boot_pending:
                ms = self.board_ms(now)
                self.logic.encoder(ms, self._ticks)
                self._encoder_sent = self._ticks
                self.output = self.logic.step(ms)

    def _tick_wake(self, now: float) -> float | None:
        out = self.output
        if out is None or out.applied_permille != out.target_permille:
            return None                        # the comfort ramp is moving: every step
        if self.envelope and out.envelope_rule != _ENV_NONE:
            return None                        # a clip is reported: its end is an event, every step
        if self.envelope and out.armed and not (out.brake and out.brake_level == 255 and out.applied_permille == 0
                                                and out.mode != _MODE_DRIVE):
            # the envelope decides at every step while the wheels may be driven or coast: its
            # deadlines (front stale, creep, stall, release) and its speed bound move with the
            # time. Braked in full by the host's own brake, nothing it decides changes the pins.
            return None
        wake = self._next_status
        if out.armed:
            # the command timeout trips the failsafe at a known moment; from a millisecond
            # before it on, every step
            if self._timeout_ms is None:
                self._timeout_ms = self.logic.command_timeout_ms()
            timeout_ms = self._timeout_ms
            if out.command_age_ms >= timeout_ms:
                return None
            deadline = now + (timeout_ms - out.command_age_ms - 1) / 1000.0
            wake = deadline if wake is None else min(wake, deadline)
        return wake

    def _update_speed(self, now: float, period: float) -> None:
        # once per status period, like a sketch sampling its tick counter at a steady rate. The
        # status rate keeps its phase, so a status sent late (the bench thread stalled) is followed
        # by one due early; over that short interval one encoder tick would read as an outlier
        # (a 10 mm tick in 5 ms = 2 m/s). An AVR loop never stalls like that: an interval shorter
        # than half a period keeps the last speed and the next measurement spans both.
        if self._speed_t is not None and now - self._speed_t < 0.5 * period:
            return
        if self._speed_t is not None:
            self._wheel_speed = fwlogic.wheel_speed_mm_s(self._ticks - self._speed_ticks,
                                                         int((now - self._speed_t) * 1e6), self.um_per_tick)
        self._speed_t, self._speed_ticks = now, self._ticks

    def status(self, now: float) -> P.MotorStatus:
        out = self.output or self.logic.step(self.board_ms(now))
        fear = self.logic.fear_show(self.board_ms(now))
        um = self.um_per_tick
        if out.pwm_permille == 0:
            direction = P.Direction.STOPPED
        else:
            direction = P.Direction.REVERSE if out.reverse else P.Direction.FORWARD
        age = out.command_age_ms
        return P.MotorStatus(
            board_time_ms=self.board_ms(now), applied_permille=out.applied_permille,
            target_permille=max(-1000, min(1000, out.target_permille)),
            wheel_speed_mm_s=max(-0x8000, min(0x7FFF, self._wheel_speed)),
            odometer_mm=max(-0x80000000, min(0x7FFFFFFF, self._ticks * um // 1000)),
            direction=direction, brake_state=P.BrakeState.APPLIED if out.brake else P.BrakeState.RELEASED,
            brake_level=out.brake_level,
            failsafe_state=P.FailsafeState.ARMED if out.armed else P.FailsafeState.FAILSAFE,
            failsafe_reason=P.FailsafeReason(out.failsafe_reason),
            command_age_ms=min(age, 0xFFFF), last_command_seq=self.last_command_seq,
            fear_level=fear.level, fear_display=P.FearDisplay(fear.show),
            envelope_rule=P.EnvelopeRule(out.envelope_rule), envelope_gap_mm=out.envelope_gap_mm,
            front_age_ms=out.front_age_ms)
