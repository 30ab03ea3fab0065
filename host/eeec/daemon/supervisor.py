"""Link health: one supervisor per board connects, identifies, watches and reconnects.

States: DOWN (closed; the next open attempt waits for the backoff) ->
IDENTIFYING (open; after the boot wait, Identify requested, the answer is checked) -> UP.
Any read/write error, an identify timeout or a link that has gone silent
(`link_silence_s`) goes back to DOWN with an exponential backoff.

Opening a Mega's USB port resets it (DTR) into its bootloader for about a
second, and bytes sent in that window keep it there: after an open the
supervisor writes nothing for `boot_wait_s` (unless the port says it does not
reset on open), then flushes what arrived and identifies.

Dropping a link never blocks the caller: `drop` marks it DOWN and hands the
port to `reap`, which the daemon calls after it has reacted (the safety brake
goes out first); the real-time daemon closes ports in a thread of their own,
since a pulled USB cable can make a close take seconds. With an inbox, each open port gets a
Reader thread feeding it (the real-time daemon); without one, `poll(now)`
drains the port synchronously (the lockstep bench: no threads, no waiting).
A board whose Identify names the wrong
role or a different protocol schema is refused: that is a wiring or
firmware mistake no retry can fix, so it is fatal (the CLI exits 2).
"""
from __future__ import annotations

import queue
import threading
from dataclasses import dataclass
from typing import Any, Callable

from . import wire
from .config import DaemonConfig
from .ports import Inbound, LinkCounts, Port, PortFactory, Reader, Stamped

DOWN, IDENTIFYING, UP = "down", "identifying", "up"
_NO_COUNTS = LinkCounts()   # the totals before any connection closed


class IdentityMismatch(RuntimeError):
    """A board is not the one expected (role, schema); the daemon refuses to drive it."""


@dataclass(frozen=True)
class Note:
    """Something the supervisor wants logged as an event."""

    name: str
    detail: str
    role: str = ""


class LinkSupervisor:
    def __init__(self, role: str, device: str, factory: PortFactory, inbox: "queue.Queue[Inbound] | None",
                 cfg: DaemonConfig, clock: Callable[[], float]) -> None:
        self.role, self.device, self.factory, self.inbox = role, device, factory, inbox
        self.cfg, self.clock = cfg, clock
        self.state = DOWN
        self.port: Port | None = None
        self.reader: Reader | None = None
        self.generation = 0
        self.identity: wire.Identity | None = None
        self.backoff = cfg.reconnect.backoff_initial_s
        self.next_attempt = 0.0
        self.identify_deadline = 0.0
        self.next_identify_request = 0.0
        self.last_rx = float("-inf")
        self.quiet_until = float("-inf")   # boot wait: nothing is written before this
        self.booting = False
        self.last_identify_request = float("-inf")
        self.connects = 0
        self.disconnects = 0
        self._counts_base = _NO_COUNTS   # totals of closed connections
        self._last_error = ""
        self._open_failed_logged = False
        self._closing: list[tuple[Port | None, Reader | None]] = []
        # how a dropped port is closed: inline (the lockstep bench: closes are instant), or in
        # a thread (the real-time daemon: a close can hang on a pulled cable)
        self.close_in_thread = False

    # -- counters over all connections of this run ------------------------------
    def counters(self) -> LinkCounts:
        cur = self.port.counters() if self.port is not None else _NO_COUNTS
        b = self._counts_base
        if b is _NO_COUNTS:
            return cur   # nothing to add (the usual case, on every tick); LinkCounts is frozen
        return LinkCounts(b.ok + cur.ok, b.crc_errors + cur.crc_errors, b.seq_gaps + cur.seq_gaps,
                          b.other_errors + cur.other_errors,
                          b.schema_mismatches + cur.schema_mismatches,
                          cur.last_foreign_schema or b.last_foreign_schema)

    @property
    def up(self) -> bool:
        return self.state == UP

    @property
    def writable(self) -> bool:
        """A port is open and the board is past its boot loader window (or does not have one)."""
        return self.port is not None and not self.booting

    # -- state machine ----------------------------------------------------------
    def maintain(self, now: float) -> list[Note]:
        """Opens when due, re-requests Identify, times identification out."""
        notes: list[Note] = []
        if self.state == DOWN and now >= self.next_attempt:
            notes += self._try_open(now)
        elif self.state == IDENTIFYING:
            if self.booting:
                if now < self.quiet_until:
                    return notes      # the board may sit in its bootloader: not a byte to it
                self._boot_done(now)
            elif now >= self.identify_deadline:
                counts = self.port.counters() if self.port else LinkCounts()
                if counts.schema_mismatches and counts.ok == 0:
                    raise IdentityMismatch(
                        f"{self.role} board on {self.device} speaks another protocol schema "
                        f"(its hash16 0x{counts.last_foreign_schema:04x}, ours "
                        f"0x{wire.SCHEMA_HASH & 0xFFFF:04x}): flash matching firmware")
                notes += self.drop(now, "no Identify answer within "
                                        f"{self.cfg.timeouts.identify_s:g} s")
            elif now >= self.next_identify_request:
                self._send_quiet(wire.request_identify())
                self.next_identify_request = now + 0.25
        elif self.state == UP and now - self.last_rx > self.cfg.timeouts.link_silence_s:
            notes += self.drop(now, f"silent for {(now - self.last_rx) * 1000:.0f} ms "
                                    f"(link_silence_s {self.cfg.timeouts.link_silence_s:g})")
        return notes

    def _boot_done(self, now: float) -> None:
        """The boot wait is over: drop what arrived meanwhile, end any partial frame, identify."""
        self.booting = False
        flush = getattr(self.port, "flush", None)
        if flush is not None:
            try:
                flush()
            except (OSError, ValueError):
                pass
        self.identify_deadline = now + self.cfg.timeouts.identify_s
        self._send_quiet(wire.request_identify())
        self.next_identify_request = now + 0.25

    def _try_open(self, now: float) -> list[Note]:
        port = self.factory()
        try:
            port.open()
        except OSError as exc:
            self.next_attempt = now + self.backoff
            self.backoff = min(self.backoff * 2, self.cfg.reconnect.backoff_max_s)
            err = str(exc) or type(exc).__name__
            if not self._open_failed_logged or err != self._last_error:
                self._open_failed_logged = True
                self._last_error = err
                return [Note("open_failed", f"{self.role} {self.device}: {err}", self.role)]
            return []
        self._open_failed_logged = False
        self.port = port
        self.generation += 1
        self.state = IDENTIFYING
        self.identity = None
        self.last_rx = now
        if self.inbox is not None:
            self.reader = Reader(self.role, self.generation, port, self.inbox, self.clock)
            self.reader.start()
        self.connects += 1
        wait = self.cfg.timeouts.boot_wait_s if getattr(port, "resets_on_open", True) else 0.0
        self.booting = True
        self.quiet_until = now + wait
        if wait <= 0.0:
            self._boot_done(now)
        name = "connect" if self.connects == 1 else "reconnect"
        waits = f", {wait:g} s boot wait" if wait > 0 else ""
        return [Note(name, f"{self.role} {self.device} opened (attempt {self.generation}{waits})", self.role)]

    def drop(self, now: float, why: str) -> list[Note]:
        """Marks the connection lost after an error (DOWN at once, the port closed by `reap`,
        so the caller reacts first); the next open waits for the backoff."""
        if self.state == DOWN:
            return []
        self._detach()
        self.disconnects += 1
        self.next_attempt = now + self.backoff
        self.backoff = min(self.backoff * 2, self.cfg.reconnect.backoff_max_s)
        return [Note("disconnect", f"{self.role} {self.device}: {why}", self.role)]

    def _detach(self) -> None:
        """DOWN now, without touching the port: it waits in `_closing` for `reap`."""
        if self.reader is not None:
            self.reader.stop()
        if self.port is not None:
            self._counts_base = self.counters()
        if self.port is not None or self.reader is not None:
            self._closing.append((self.port, self.reader))
        self.port, self.reader = None, None
        self.state = DOWN
        self.booting = False

    def reap(self) -> None:
        """Closes the ports dropped since the last call (in a thread if `close_in_thread`)."""
        pending, self._closing = self._closing, []
        for port, reader in pending:
            if self.close_in_thread:
                threading.Thread(target=_close, args=(port, reader), name=f"eeec-close-{self.role}",
                                 daemon=True).start()
            else:
                _close(port, reader)

    def close(self) -> None:
        """Closes the connection now (shutdown)."""
        self._detach()
        pending, self._closing = self._closing, []
        for port, reader in pending:
            _close(port, reader)

    # -- traffic ------------------------------------------------------------------
    def poll(self, now: float) -> list[Inbound]:
        """Without a reader thread: what the open port holds now (a closed port: one error item)."""
        out: list[Inbound] = []
        if self.port is None or self.reader is not None:
            return out
        try:
            while (msg := self.port.recv(0.0)) is not None:
                out.append(Inbound(self.role, self.generation, now, msg.msg if isinstance(msg, Stamped) else msg))
        except (OSError, EOFError, ValueError) as exc:
            out.append(Inbound(self.role, self.generation, now, error=str(exc) or type(exc).__name__))
        return out

    def accept(self, item: Inbound) -> bool:
        """True if the item belongs to the current connection (older ones are stale)."""
        return item.generation == self.generation and self.port is not None

    def on_identity(self, ident: "wire.Identity", now: float) -> list[Note]:
        problems = []
        if ident.role != self.role:
            problems.append(f"it says it is the {ident.role} board")
        if ident.schema_hash != wire.SCHEMA_HASH:
            problems.append(f"its schema hash is 0x{ident.schema_hash:08x}, ours 0x{wire.SCHEMA_HASH:08x}")
        if problems:
            raise IdentityMismatch(f"{self.device} was given as the {self.role} board, but "
                                   + " and ".join(problems)
                                   + f" (firmware {ident.version}); check the wiring/ports and the firmware")
        first = self.identity is None
        self.identity = ident
        if self.state == IDENTIFYING:
            self.state = UP
            self.booting = False        # the firmware answered: it runs, the boot loader is gone
            self.backoff = self.cfg.reconnect.backoff_initial_s
            return [Note("identified", f"{self.role} {self.device}: firmware {ident.version} "
                                       f"build {ident.build_id:08x} reset {ident.reset_cause}", self.role)]
        if not first and self.unsolicited(now):
            # an Identify nobody asked for on a live link: the board rebooted
            return [Note("board_reset", f"{self.role}: {ident.reset_cause}", self.role)]
        return []

    def send(self, msg: Any, now: float) -> list[Note]:
        """Sends on an open port; a failure drops the link (and is reported)."""
        if not self.writable:
            return []
        try:
            self.port.send(msg)
        except (OSError, ValueError) as exc:
            return self.drop(now, f"write failed: {exc}")
        return []

    def unsolicited(self, now: float) -> bool:
        """An Identify now was not asked for: a board sends one unasked only when it boots."""
        return now - self.last_identify_request > 0.5

    def _send_quiet(self, msg: Any) -> None:
        # identify requests during IDENTIFYING: a failure shows up in the reader
        if msg == wire.request_identify():
            self.last_identify_request = self.clock()
        try:
            if self.port is not None:
                self.port.send(msg)
        except (OSError, ValueError):
            pass


def _close(port: Port | None, reader: Reader | None) -> None:
    if port is not None:
        try:
            port.close()
        except OSError:
            pass
    if reader is not None and reader.is_alive():
        reader.join(timeout=0.5)
