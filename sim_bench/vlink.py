"""Virtual serial cables for the lockstep bench: bytes, not ptys, between the daemon and a board.

A `Wire` is one cable: a byte queue each way. Its board end (`BoardEnd`) has the
interface of `sim_bench.boards.PtyPort`, so an emulated board runs on it unchanged;
the simavr rig moves the same bytes into and out of the ELF's UART. Its host end
(`HostPort`) is a daemon `Port` (open, send, recv, counters) that frames and decodes
with the same codec as `eeec.link.Link`. Nothing here has a thread or a clock: bytes
move when the bench steps, so a run depends only on the scenario and the seed.

`Cables` keeps the current wire of each role, as a stable device path does: after a
"cable pulled" fault the host's open fails until the board is plugged in again,
then it gets the new wire.
"""
from __future__ import annotations

from typing import Any, Callable

import numpy as np

from eeec.daemon.ports import LinkCounts
from eeec.daemon.serial_port import link_counts
from eeec.protocol import BoardRole, Decoder, encode


LINE_BYTES_PER_S = 115200 / 10   # 8N1 at the boards' 115200 baud


class Wire:
    """One cable. Faults, both ways, seeded: `corrupt` flips one bit in that share of the bytes;
    `lost_until` drops every byte until that bench time (a burst loss); `duplicate` / `reorder`
    repeat a frame or swap it with the next one in that share of the frames; `garbage` inserts
    random bytes between frames at that share of the line's byte rate. Every write is one frame
    (or a lone delimiter), as the boards and the host write them."""

    def __init__(self, name: str, rng: np.random.Generator | None = None,
                 clock: "Callable[[], float] | None" = None) -> None:
        self.name = name
        self.to_board = bytearray()
        self.to_host = bytearray()
        self.connected = True
        self.corrupt = 0.0
        self.corrupted = {"to_board": 0, "to_host": 0}
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.clock = clock or (lambda: 0.0)
        self.lost_until = float("-inf")
        self.duplicate = 0.0
        self.reorder = 0.0
        self.garbage = 0.0
        self.lost_bytes = 0
        self.duplicated = 0
        self.reordered = 0
        self.garbage_bytes = 0
        self._held = {"to_board": b"", "to_host": b""}
        self._last_write: dict[str, float | None] = {"to_board": None, "to_host": None}
        self._last_byte = {"to_board": 0, "to_host": 0}     # an idle line: as after a delimiter
        self._owed = {"to_board": 0.0, "to_host": 0.0}      # garbage bytes due at the next gap
        # what a watcher sees arrive at the board end (after the faults): see `watch_board`
        self.board_rx_watch: "Callable[[bytes], None] | None" = None
        # what a watcher sees the board put out (before the faults): see `watch_board_tx`
        self.board_tx_watch: "Callable[[bytes], None] | None" = None

    def _flip(self, data: bytes, way: str) -> bytes:
        if self.corrupt <= 0.0 or not data:
            return data
        hits = np.flatnonzero(self.rng.random(len(data)) < self.corrupt)
        if not len(hits):
            return data
        out = bytearray(data)
        for i in hits:
            out[i] ^= 1 << int(self.rng.integers(8))
        self.corrupted[way] += len(hits)
        return bytes(out)

    def _faulted(self, data: bytes, way: str) -> bytes:
        """The bytes that reach the other end for one write, after the faults. The host and the
        emulated boards write one frame a time; the simavr rig writes the ELF's UART bytes as they
        come, in pieces: garbage goes only between two 0x00 (after one frame's trailing and before
        the next one's leading delimiter, never inside a frame), and duplicates and reordering act
        on writes that are one whole frame."""
        now = self.clock()
        last = self._last_write[way]
        self._last_write[way] = now
        if now < self.lost_until:
            self.lost_bytes += len(data)
            return b""
        if not data:
            return b""
        if self.garbage > 0.0 and last is not None and now > last:
            self._owed[way] += self.garbage * LINE_BYTES_PER_S * (now - last)
        at = -1
        if self._owed[way] > 0.0:
            if self._last_byte[way] == 0 and data[0] == 0:
                at = 0
            else:
                k = data.find(b"\x00\x00")
                at = -1 if k < 0 else k + 1
        self._last_byte[way] = data[-1]
        junk = b""
        if at >= 0:
            n = int(self.rng.poisson(self._owed[way]))
            self._owed[way] = 0.0
            if n:
                junk = self.rng.integers(0, 256, n, dtype=np.uint8).tobytes()
                self.garbage_bytes += n
        whole = len(data) > 2 and data[0] == 0 and data[-1] == 0 and 0 not in data[1:-1]
        if not whole:
            flipped = self._flip(data, way)
            return flipped[:at] + junk + flipped[at:] if at >= 0 else flipped
        out = junk
        frame = data
        if self.reorder > 0.0:
            held = self._held[way]
            if held:
                frame, self._held[way] = data + held, b""       # the held frame after this one
                self.reordered += 1
            elif self.rng.random() < self.reorder:
                self._held[way] = data
                frame = b""
        if self.duplicate > 0.0 and frame and self.rng.random() < self.duplicate:
            frame += data
            self.duplicated += 1
        return out + self._flip(frame, way)

    def host_write(self, data: bytes) -> None:
        data = self._faulted(data, "to_board")
        self.to_board += data
        if self.board_rx_watch is not None and data:
            self.board_rx_watch(data)

    def board_write(self, data: bytes) -> None:
        if self.board_tx_watch is not None and data:
            self.board_tx_watch(data)
        self.to_host += self._faulted(data, "to_host")

    @staticmethod
    def _take(buf: bytearray) -> bytes:
        if not buf:
            return b""
        data = bytes(buf)
        buf.clear()
        return data

    def board_read(self) -> bytes:
        return self._take(self.to_board)

    def host_read(self) -> bytes:
        return self._take(self.to_host)

    def unplug(self) -> None:
        self.connected = False
        self.to_board.clear()
        self.to_host.clear()


class BoardEnd:
    """The board's end of a wire, shaped like `PtyPort` (read, write, close, is_open, path)."""

    def __init__(self, cables: "Cables", role: str) -> None:
        self.cables, self.role = cables, role
        self.wire: Wire | None = None
        self.next_name: str | None = None      # re-enumeration: the name the next open gets
        self.open()

    def open(self) -> None:
        self.wire = self.cables.plug(self.role, self.next_name)
        self.next_name = None

    @property
    def path(self) -> str:
        return self.cables.path(self.role)

    @property
    def is_open(self) -> bool:
        return self.wire is not None and self.wire.connected

    def close(self) -> None:
        if self.wire is not None:
            self.cables.unplug(self.role)
            self.wire = None

    def has_input(self) -> bool:
        wire = self.wire
        return wire is not None and bool(wire.to_board)

    def read(self) -> bytes:
        wire = self.wire     # the board polls this at every step it is due: nothing waiting is the rule
        if wire is None or not wire.connected or not wire.to_board:
            return b""
        return wire.board_read()

    def write(self, data: bytes) -> bool:
        if not self.is_open:
            return False
        self.wire.board_write(data)
        return True


class HostPort:
    """The daemon's end: one connection attempt, like `SerialPort` on a device path."""

    resets_on_open = False   # a virtual cable has no DTR line: the board does not reboot on open

    def __init__(self, cables: "Cables", role: str) -> None:
        self.cables, self.role, self.name = cables, role, role
        self.wire: Wire | None = None
        self.decoder = Decoder()
        self._seq = 0
        self._frames: list[Any] = []

    def open(self) -> None:
        wire = self.cables.at(self.cables.path(self.role), self.role)
        if wire is None:
            now = self.cables.names.get(self.role)
            where = f"; the board is now {now}" if now and now != self.cables.path(self.role) and \
                self.cables.current(self.role) is not None else ""
            raise OSError(f"{self.cables.path(self.role)}: no such device (the cable is unplugged{where})")
        wire.to_host.clear()   # as Link's flush on open: what the board sent before is gone
        self.wire = wire

    def close(self) -> None:
        self.wire = None

    def _alive(self) -> Wire:
        if self.wire is None or not self.wire.connected:
            raise OSError(f"{self.cables.path(self.role)}: device disconnected")
        return self.wire

    def send(self, msg: Any) -> None:
        wire = self._alive()
        data = encode(msg, self._seq, int(BoardRole.HOST))   # validates before anything is written
        self._seq = (self._seq + 1) & 0xFF
        wire.host_write(data)

    def recv(self, timeout: float = 0.0) -> Any | None:
        """The next decoded message or None (never waits: the bench steps the time)."""
        if not self._frames:
            wire = self._alive()
            data = wire.host_read()
            if data:
                self._frames = [f.message for f in self.decoder.feed(data)]
                self._frames.reverse()
        return self._frames.pop() if self._frames else None

    def counters(self) -> LinkCounts:
        return link_counts(self.decoder.counters, self.decoder.schema_mismatch)


class Cables:
    """The bench's cables by role; `factory(role)` is what the daemon opens."""

    FAULTS = ("corrupt", "duplicate", "reorder", "garbage")

    def __init__(self, seed: int = 0, clock: Callable[[], float] | None = None) -> None:
        self._wires: dict[str, Wire | None] = {}
        self._rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(11,)))
        self.clock = clock
        self.faults = {k: 0.0 for k in self.FAULTS}
        self.names: dict[str, str] = {}          # role -> the device name it has now
        self.watchers: dict[str, Callable[[bytes], None]] = {}
        self.tx_watchers: dict[str, Callable[[bytes], None]] = {}

    @property
    def corrupt(self) -> float:
        return self.faults["corrupt"]

    def path(self, role: str) -> str:
        """The device path the host was given for a role (what it opens)."""
        return f"virtual:{role}"

    def plug(self, role: str, name: str | None = None) -> Wire:
        """A board is plugged in, under its usual name or (re-enumerated) another one."""
        wire = Wire(role, self._rng, self.clock)
        for k, v in self.faults.items():
            setattr(wire, k, v)
        wire.board_rx_watch = self.watchers.get(role)
        wire.board_tx_watch = self.tx_watchers.get(role)
        self._wires[role] = wire
        self.names[role] = name or self.path(role)
        return wire

    def set_fault(self, kind: str, value: float) -> None:
        """A wire fault (`FAULTS`) on every cable, both ways, from now on (0 turns it off)."""
        if kind not in self.FAULTS:
            raise ValueError(f"wire fault {kind!r}: must be one of {', '.join(self.FAULTS)}")
        self.faults[kind] = value
        for wire in self._wires.values():
            if wire is not None:
                setattr(wire, kind, value)

    def lose(self, until: float) -> None:
        """Burst loss: every byte on every cable, both ways, is lost until bench time `until`."""
        for wire in self._wires.values():
            if wire is not None:
                wire.lost_until = until

    def watch_board(self, role: str, fn: Callable[[bytes], None]) -> None:
        """`fn(bytes)` sees what reaches the board of `role` (after the faults), on every wire."""
        self.watchers[role] = fn
        wire = self._wires.get(role)
        if wire is not None:
            wire.board_rx_watch = fn

    def watch_board_tx(self, role: str, fn: Callable[[bytes], None]) -> None:
        """`fn(bytes)` sees what the board of `role` puts out (before the faults), on every wire."""
        self.tx_watchers[role] = fn
        wire = self._wires.get(role)
        if wire is not None:
            wire.board_tx_watch = fn

    def unplug(self, role: str) -> None:
        wire = self._wires.get(role)
        if wire is not None:
            wire.unplug()
        self._wires[role] = None

    def current(self, role: str) -> Wire | None:
        return self._wires.get(role)

    def at(self, path: str, role: str) -> Wire | None:
        """The wire the host finds at device `path` (None: no such device right now)."""
        return self._wires.get(role) if self.names.get(role) == path else None

    def set_corruption(self, prob_per_byte: float) -> None:
        self.set_fault("corrupt", prob_per_byte)

    def wire_counts(self) -> dict[str, int]:
        out = {"lost_bytes": 0, "duplicated": 0, "reordered": 0, "garbage_bytes": 0}
        for w in self._wires.values():
            if w is not None:
                for k in out:
                    out[k] += getattr(w, k)
        return out

    def host_pending(self) -> bool:
        """Bytes are waiting for the host on some cable."""
        for w in self._wires.values():
            if w is not None and w.to_host:
                return True
        return False

    def factory(self, role: str):
        return lambda: HostPort(self, role)


class BoardLink:
    """The inter-board cable (issue 21): thalamus Serial1 TX -> motor Serial1 RX and motor
    Serial1 TX -> thalamus Serial1 RX, ground shared. Two byte queues, no host, no clock:
    what one board writes the other reads at its next poll, so a run stays a function of the
    scenario and the seed. `cut` drops every byte both ways (a pulled wire)."""

    def __init__(self) -> None:
        self.to = {"motor": bytearray(), "thalamus": bytearray()}
        self.cut = False
        self.bytes = {"motor": 0, "thalamus": 0}     # delivered to each board
        # fn(bytes) sees what a board sends on it, by sender role (the bench's driven-blind watch)
        self.tx_watch: dict[str, "Callable[[bytes], None] | None"] = {"motor": None, "thalamus": None}

    def end(self, role: str) -> "BoardLinkEnd":
        if role not in self.to:
            raise ValueError(f"role {role!r}: the inter-board link joins 'motor' and 'thalamus'")
        return BoardLinkEnd(self, role)


class BoardLinkEnd:
    """One board's Serial1 on the inter-board cable: `write` sends to the peer, `read` takes
    what the peer sent (shaped like the PtyPort calls a board makes)."""

    def __init__(self, link: BoardLink, role: str) -> None:
        self.link, self.role = link, role
        self.peer = "thalamus" if role == "motor" else "motor"

    def has_input(self) -> bool:
        return bool(self.link.to[self.role])

    def read(self) -> bytes:
        buf = self.link.to[self.role]
        if not buf:
            return b""
        data = bytes(buf)
        buf.clear()
        return data

    def write(self, data: bytes) -> bool:
        watch = self.link.tx_watch[self.role]
        if watch is not None and data:
            watch(data)
        if self.link.cut:
            return True          # a UART sends whether or not a wire is there
        self.link.to[self.peer] += data
        self.link.bytes[self.peer] += len(data)
        return True
