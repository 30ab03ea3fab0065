"""A framed, counted, reconnectable serial link to one eeec board (pyserial).

    link = Link.open("/dev/ttyACM0")          # or a pty path, or "loop://"
    link.send(MotorCommand(mode=MotorMode.DRIVE, throttle_permille=200))
    frame = link.recv(timeout=0.5)            # or Link.open(url, on_frame=callback)

A background thread reads and decodes; valid frames go to `on_frame` (called in
that thread) or, without a callback, to a bounded queue read with `recv()`.
A read or write error (board unplugged: SerialException/OSError) never kills
the process: the link turns `connected = False`, calls `on_connection(False,
reason)`, and stays usable: `reopen()` tries again (returns False while the
device is absent). `close()` and `connect()` are idempotent, so a daemon can
simply call `reopen()` on a timer while `not link.connected`.
"""
from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass, fields
from typing import Callable, TypeVar

import serial

from eeec.protocol import BoardRole, Decoder, DecoderCounters, Frame, Message, Request, SchemaMismatch, encode

M = TypeVar("M", bound=Message)


class LinkError(OSError):
    """The link is down or the port cannot be opened; the message names the port."""


@dataclass
class LinkCounters(DecoderCounters):
    """One link's counters: the decoder's, plus transport-level ones."""

    bytes_out: int = 0
    frames_out: int = 0
    queue_drops: int = 0   # frames dropped because nobody read the queue
    connects: int = 0
    disconnects: int = 0

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


class Link:
    """See the module docstring. Thread-safe `send`; one reader thread per open port."""

    def __init__(self, url: str, baudrate: int = 115200, *, sender: int = BoardRole.HOST,
                 on_frame: Callable[[Frame], None] | None = None,
                 on_connection: Callable[[bool, str], None] | None = None,
                 queue_size: int = 1000, read_timeout: float = 0.05, flush_on_open: bool = True) -> None:
        self.url = url
        self.baudrate = baudrate
        self.sender = int(sender)
        self.on_frame = on_frame
        self.on_connection = on_connection
        self.read_timeout = read_timeout
        self.flush_on_open = flush_on_open
        self.decoder = Decoder()
        self.last_error: str | None = None
        self._queue: queue.Queue[Frame] = queue.Queue(maxsize=queue_size)
        self._seq = 0
        self._bytes_out = 0
        self._frames_out = 0
        self._queue_drops = 0
        self._connects = 0
        self._disconnects = 0
        self._port: serial.SerialBase | None = None
        self._reader: threading.Thread | None = None
        self._stop = threading.Event()
        self._write_lock = threading.Lock()
        self._state_lock = threading.RLock()
        self._waiters: list[tuple[type[Message], Callable[[Message], bool] | None, queue.Queue[Frame]]] = []
        self._waiters_lock = threading.Lock()

    # ------------------------------------------------------------ open / close

    @classmethod
    def open(cls, url: str, baudrate: int = 115200, **kwargs) -> "Link":
        """Construct and connect; LinkError (naming the port) if it cannot be opened."""
        link = cls(url, baudrate, **kwargs)
        link.connect()
        return link

    @property
    def connected(self) -> bool:
        port = self._port
        return port is not None and port.is_open and self._reader is not None and self._reader.is_alive()

    def connect(self) -> None:
        """Open the port and start the reader; no-op if already connected."""
        with self._state_lock:
            if self.connected:
                return
            self._shutdown()  # a dead reader or a half-open port from an earlier failure
            try:
                port = serial.serial_for_url(self.url, baudrate=self.baudrate, timeout=self.read_timeout,
                                             write_timeout=1.0)
            except (serial.SerialException, OSError, ValueError) as exc:
                self.last_error = f"cannot open {self.url}: {exc}"
                raise LinkError(self.last_error) from exc
            self.decoder.reset()  # a partial frame from before is garbage now
            self._port = port
            self._stop.clear()
            self._reader = threading.Thread(target=self._read_loop, args=(port,), name=f"eeec-link {self.url}",
                                            daemon=True)
            self._reader.start()
            self._connects += 1
            self.last_error = None
            if self.flush_on_open:
                self._write(b"\x00")  # ends any partial frame the board holds
        self._notify(True, f"connected to {self.url}")

    def flush(self) -> None:
        """Discard what the port has received and the decoder's partial frame, then write a lone
        0x00 that ends any partial frame the board holds (after a boot wait, say)."""
        with self._state_lock:
            port = self._port
            if port is not None:
                try:
                    port.reset_input_buffer()
                except (serial.SerialException, OSError, AttributeError):
                    pass
            self.decoder.reset()
        self._write(b"\x00")

    def reopen(self) -> bool:
        """Close and connect again; True if connected. Never raises (see last_error)."""
        self.close()
        try:
            self.connect()
        except LinkError:
            return False
        return True

    def close(self) -> None:
        """Stop the reader and close the port; idempotent."""
        with self._state_lock:
            self._shutdown()

    def _shutdown(self) -> None:
        self._stop.set()
        port, reader = self._port, self._reader
        if port is not None:
            try:
                port.cancel_read()
            except Exception:  # noqa: BLE001 - not every backend supports it; the read timeout covers it
                pass
        if reader is not None and reader is not threading.current_thread():
            reader.join(timeout=2.0)
        if port is not None:
            try:
                port.close()
            except (serial.SerialException, OSError):
                pass
        self._port = None
        self._reader = None

    def __enter__(self) -> "Link":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------ sending

    def send(self, msg: Message) -> int:
        """Frame and write one message with this link's next sequence number; returns that seq.

        ValueError for an invalid field (nothing is sent); LinkError if the link is down.
        """
        with self._write_lock:
            seq = self._seq
            data = encode(msg, seq, self.sender)  # validates before anything is written
            self._write_locked(data)
            self._seq = (seq + 1) & 0xFF
            self._frames_out += 1
            return seq

    def _write(self, data: bytes) -> None:
        with self._write_lock:
            self._write_locked(data)

    def _write_locked(self, data: bytes) -> None:
        port = self._port
        if port is None or not port.is_open:
            raise LinkError(f"{self.url}: link is down ({self.last_error or 'not connected'})")
        try:
            port.write(data)
        except (serial.SerialException, OSError) as exc:
            self._lost(port, f"write to {self.url} failed: {exc}")
            raise LinkError(self.last_error) from exc
        self._bytes_out += len(data)

    # ------------------------------------------------------------ receiving

    def recv(self, timeout: float | None = None) -> Frame | None:
        """Next frame from the queue (only used when there is no on_frame callback); None on timeout."""
        try:
            return self._queue.get(timeout=timeout)
        except queue.Empty:
            return None

    def wait_for(self, cls: type[M], timeout: float, predicate: Callable[[M], bool] | None = None) -> M | None:
        """Block until a message of type `cls` (matching `predicate`) arrives; None on timeout.

        Register before triggering the answer: use `request()` or call send() from another thread.
        """
        q = self._add_waiter(cls, predicate)
        try:
            frame = q.get(timeout=timeout)
            return frame.message  # type: ignore[return-value]
        except queue.Empty:
            return None
        finally:
            self._remove_waiter(q)

    def request(self, cls: type[M], timeout: float = 0.5, send: Message | None = None,
                predicate: Callable[[M], bool] | None = None) -> M | None:
        """Send `send` (default: Request(message_id=cls.ID)) and wait for the answer of type `cls`."""
        q = self._add_waiter(cls, predicate)
        try:
            self.send(send if send is not None else Request(message_id=cls.ID))
            return q.get(timeout=timeout).message  # type: ignore[return-value]
        except queue.Empty:
            return None
        finally:
            self._remove_waiter(q)

    def _add_waiter(self, cls, predicate) -> queue.Queue:
        q: queue.Queue[Frame] = queue.Queue(maxsize=1)
        with self._waiters_lock:
            self._waiters.append((cls, predicate, q))
        return q

    def _remove_waiter(self, q: queue.Queue) -> None:
        with self._waiters_lock:
            self._waiters = [w for w in self._waiters if w[2] is not q]

    def _read_loop(self, port: serial.SerialBase) -> None:
        while not self._stop.is_set():
            try:
                data = port.read(max(1, port.in_waiting))
            except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
                # TypeError/AttributeError: pyserial internals after a concurrent close.
                if not self._stop.is_set():
                    self._lost(port, f"read from {self.url} failed: {exc}")
                return
            if data:
                for frame in self.decoder.feed(data):
                    self._dispatch(frame)

    def _dispatch(self, frame: Frame) -> None:
        with self._waiters_lock:
            for cls, pred, q in self._waiters:
                if isinstance(frame.message, cls) and (pred is None or pred(frame.message)) and q.empty():
                    q.put_nowait(frame)
        if self.on_frame is not None:
            try:
                self.on_frame(frame)
            except Exception as exc:  # noqa: BLE001 - a buggy callback must not kill the reader
                self.last_error = f"on_frame callback raised {exc!r}"
            return
        while True:
            try:
                self._queue.put_nowait(frame)
                return
            except queue.Full:
                try:
                    self._queue.get_nowait()  # keep the newest: stale sensor data is worth less
                    self._queue_drops += 1
                except queue.Empty:
                    pass

    def _lost(self, port: serial.SerialBase, reason: str) -> None:
        with self._state_lock:
            if self._port is not port:
                return  # already handled (a write and a read both failed)
            self.last_error = reason
            self._disconnects += 1
            self._stop.set()
            try:
                port.close()
            except (serial.SerialException, OSError):
                pass
            self._port = None
        self._notify(False, reason)

    def _notify(self, up: bool, reason: str) -> None:
        if self.on_connection is not None:
            try:
                self.on_connection(up, reason)
            except Exception as exc:  # noqa: BLE001
                self.last_error = f"on_connection callback raised {exc!r}"

    # ------------------------------------------------------------ counters

    @property
    def counters(self) -> LinkCounters:
        """A snapshot of this link's counters."""
        decoded = {f.name: getattr(self.decoder.counters, f.name) for f in fields(DecoderCounters)}
        return LinkCounters(**decoded, bytes_out=self._bytes_out, frames_out=self._frames_out,
                            queue_drops=self._queue_drops, connects=self._connects, disconnects=self._disconnects)

    @property
    def schema_mismatch(self) -> SchemaMismatch | None:
        """Set once the peer sent frames of another protocol definition; str() explains."""
        return self.decoder.schema_mismatch

    @property
    def next_seq(self) -> int:
        return self._seq


def wait_connected(link: Link, timeout: float, retry_s: float = 0.2) -> bool:
    """Call reopen() until connected or timeout (for a daemon's start-up)."""
    deadline = time.monotonic() + timeout
    while True:
        if link.connected or link.reopen():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(retry_s)
