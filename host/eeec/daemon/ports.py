"""The daemon's view of a board connection, and the reader threads feeding its inbox.

A Port is anything that opens, sends and receives decoded protocol messages
and counts what it received: `eeec.link.Link` on a serial device in
production (see `serial_port`), a fake in the unit tests. The daemon never
knows which: the bench's pty paths are opened exactly like /dev/ttyACM0.
"""
from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Protocol


@dataclass(frozen=True)
class LinkCounts:
    ok: int = 0
    crc_errors: int = 0
    seq_gaps: int = 0
    other_errors: int = 0   # cobs, length, oversize, invalid field, unknown id
    schema_mismatches: int = 0
    last_foreign_schema: int = 0


class Port(Protocol):
    name: str

    def open(self) -> None:
        """Opens the device; raises OSError when it cannot."""

    def close(self) -> None: ...

    def send(self, msg: Any) -> None:
        """Sends one message; raises OSError when the device is gone."""

    def recv(self, timeout: float) -> Any | None:
        """The next decoded message, or None after `timeout` s; OSError when the device is gone.

        A port that knows when a message arrived (stamped by its reader thread as the
        frame was decoded) returns `Stamped(msg, t_rx)`, so the latency the daemon logs
        starts at the wire, not at the hand-over."""

    def counters(self) -> LinkCounts: ...


PortFactory = Callable[[], Port]


@dataclass(frozen=True)
class Stamped:
    msg: Any
    t_rx: float     # host monotonic time the frame was decoded


@dataclass(frozen=True)
class Inbound:
    """One item in the daemon's inbox."""

    role: str          # "thalamus" or "motor": which supervisor it belongs to
    generation: int    # connection attempt number (stale items of an old connection are dropped)
    t_rx: float        # host monotonic time of arrival
    msg: Any = None    # decoded message, or None for a closed connection
    error: str = ""    # why the connection closed


class Reader(threading.Thread):
    """Moves messages from one open Port into the shared inbox until told to stop."""

    def __init__(self, role: str, generation: int, port: Port, inbox: "queue.Queue[Inbound]",
                 clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__(name=f"eeec-reader-{role}", daemon=True)
        self.role, self.generation, self.port, self.inbox = role, generation, port, inbox
        self.clock = clock
        self.stopping = threading.Event()

    def run(self) -> None:
        while not self.stopping.is_set():
            try:
                msg = self.port.recv(0.05)
            except (OSError, EOFError, ValueError) as exc:
                if not self.stopping.is_set():
                    self.inbox.put(Inbound(self.role, self.generation, self.clock(),
                                           error=str(exc) or type(exc).__name__))
                return
            if isinstance(msg, Stamped):
                self.inbox.put(Inbound(self.role, self.generation, msg.t_rx, msg.msg))
            elif msg is not None:
                self.inbox.put(Inbound(self.role, self.generation, self.clock(), msg))

    def stop(self) -> None:
        self.stopping.set()
