"""The production Port: an `eeec.link.Link` on a serial device (a board, or a bench pty)."""
from __future__ import annotations

import queue
import time
from typing import Any

from eeec.link import Link

from .ports import LinkCounts, Stamped


class SerialPort:
    """One connection attempt to one device; the supervisor makes a new one per attempt.

    Frames are taken from the link's reader thread by callback and stamped there, so
    the daemon's latency figure starts when the frame was decoded."""

    def __init__(self, device: str, name: str, baudrate: int = 115200) -> None:
        self.name = name
        self._frames: "queue.Queue[Stamped]" = queue.Queue(maxsize=1000)
        # nothing is written on open: a Mega resets (DTR) into its bootloader, which any byte
        # keeps there; the supervisor waits, then calls flush() (a lone 0x00 among it)
        self.link = Link(device, baudrate, on_frame=self._on_frame, flush_on_open=False)
        # a URL (loop://, socket://) is no USB board: no DTR reset to wait out
        self.resets_on_open = "://" not in device

    def _on_frame(self, frame: Any) -> None:
        item = Stamped(frame.message, time.monotonic())
        try:
            self._frames.put_nowait(item)
        except queue.Full:          # nobody reading: keep the newest
            try:
                self._frames.get_nowait()
            except queue.Empty:
                pass
            self._frames.put_nowait(item)

    def open(self) -> None:
        self.link.connect()           # LinkError is an OSError naming the port

    def close(self) -> None:
        self.link.close()

    def flush(self) -> None:
        """Drops what arrived so far (bootloader noise, a partial frame) and ends the board's
        partial frame with a lone delimiter."""
        self.link.flush()
        while True:
            try:
                self._frames.get_nowait()
            except queue.Empty:
                break

    def send(self, msg: Any) -> None:
        self.link.send(msg)

    def recv(self, timeout: float) -> Stamped | None:
        try:
            return self._frames.get(timeout=timeout)
        except queue.Empty:
            pass
        if not self.link.connected:
            raise OSError(self.link.last_error or f"{self.link.url}: link is down")
        return None

    def counters(self) -> LinkCounts:
        return link_counts(self.link.counters, self.link.schema_mismatch)


def link_counts(c: Any, mismatch: Any) -> LinkCounts:
    """A decoder's counters as the daemon counts them."""
    return LinkCounts(ok=c.frames_ok, crc_errors=c.crc_errors, seq_gaps=c.seq_gaps,
                      other_errors=c.cobs_errors + c.length_errors + c.oversize + c.unknown_ids
                      + c.invalid_fields,
                      schema_mismatches=c.schema_mismatches,
                      last_foreign_schema=mismatch.remote_hash16 if mismatch else 0)
