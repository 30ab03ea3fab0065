"""UDP multicast transport of FearBroadcast datagrams: non-blocking, never raising into the loop.

Every network error (no route, interface down, buffer full, a socket that cannot be
opened yet) is counted and kept in `last_error`; a sender whose socket could not be
opened tries again at most once a second. TTL 1 by default: the datagrams stay on
the local link (the vehicles in radio range), no router forwards them.
"""
from __future__ import annotations

import ipaddress
import socket
import struct
import time
from typing import Callable

from .codec import FearMessage, encode
from .receiver import Receiver

DEFAULT_GROUP = "239.255.70.70"   # IPv4 organisation-local scope (RFC 2365)
DEFAULT_PORT = 47070
REOPEN_S = 1.0


def _interface(interface: str) -> tuple[bytes, int]:
    """(IPv4 address bytes, interface index) for "" (the OS's choice), an address or a name."""
    if not interface:
        return socket.inet_aton("0.0.0.0"), 0
    try:
        return ipaddress.IPv4Address(interface).packed, 0
    except ValueError:
        return socket.inet_aton("0.0.0.0"), socket.if_nametoindex(interface)   # OSError if there is none


def _mreqn(group: str, interface: str) -> bytes:
    """struct ip_mreqn (Linux): group, local address, interface index."""
    addr, index = _interface(interface)
    return socket.inet_aton(group) + addr + struct.pack("@i", index)


class MulticastSender:
    """Sends FearMessages to group:port. `send` returns False on any error and counts it
    (`errors`: datagrams that did not go out; `last_error` says why). `loop`: our own
    datagrams come back to listeners on this host (IP_MULTICAST_LOOP; receivers drop
    them by own_id); `interface` as for the listener."""

    def __init__(self, group: str = DEFAULT_GROUP, port: int = DEFAULT_PORT, ttl: int = 1,
                 interface: str = "", loop: bool = True, clock: Callable[[], float] = time.monotonic) -> None:
        self.group, self.port, self.ttl, self.interface, self.loop = group, int(port), int(ttl), interface, loop
        self._clock = clock
        self._sock: socket.socket | None = None
        self._next_open = -float("inf")
        self.sent = 0
        self.errors = 0
        self.last_error = ""
        self._open()

    def _open(self) -> bool:
        self._next_open = self._clock() + REOPEN_S
        try:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                sock.setblocking(False)
                sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, self.ttl)
                sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1 if self.loop else 0)
                if self.interface:
                    sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, _mreqn(self.group, self.interface))
            except BaseException:
                sock.close()
                raise
        except OSError as exc:
            self.last_error = f"open: {exc}"
            return False
        self._sock = sock
        return True

    def _fail(self, why: str) -> None:
        self.errors += 1
        self.last_error = why

    def send(self, msg: FearMessage) -> bool:
        """Encodes and sends one message; False if it could not go out (counted, never raised)."""
        try:
            data = encode(msg)
        except ValueError as exc:
            self._fail(f"encode: {exc}")
            return False
        return self.send_bytes(data)

    def send_bytes(self, data: bytes) -> bool:
        if self._sock is None:
            if self._clock() >= self._next_open:
                self._open()            # at most once a second; sets last_error when it fails
            if self._sock is None:
                self.errors += 1
                return False
        try:
            self._sock.sendto(data, (self.group, self.port))
        except OSError as exc:       # BlockingIOError (buffer full), ENETUNREACH, EPERM...
            self._fail(f"send: {exc}")
            return False
        self.sent += 1
        return True

    @property
    def counters(self) -> dict[str, int]:
        return {"sent": self.sent, "errors": self.errors}

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def __enter__(self) -> "MulticastSender":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class MulticastListener:
    """Joins group:port (on `interface`: "" the OS's choice, an IPv4 address or a name) and
    feeds what arrives to a Receiver. Non-blocking: `poll()` takes what is waiting.
    port 0 picks a free port (tests): see `.port`. Opening errors raise (at start-up,
    not in a loop); receive errors are counted."""

    def __init__(self, group: str = DEFAULT_GROUP, port: int = DEFAULT_PORT, interface: str = "",
                 receiver: Receiver | None = None) -> None:
        self.group, self.interface = group, interface
        self.receiver = receiver if receiver is not None else Receiver()
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            if hasattr(socket, "SO_REUSEPORT"):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
            sock.bind((group, int(port)))      # Linux: only this group's datagrams on the port
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, _mreqn(group, interface))
            sock.setblocking(False)
        except BaseException:
            sock.close()
            raise
        self._sock = sock
        self.port = sock.getsockname()[1]
        self.received = 0
        self.errors = 0
        self.last_error = ""

    def fileno(self) -> int:
        return self._sock.fileno()

    def recv_datagrams(self, max_n: int = 256) -> list[bytes]:
        """The raw datagrams waiting (up to max_n), never blocking."""
        out: list[bytes] = []
        while len(out) < max_n:
            try:
                data = self._sock.recv(2048)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:
                self.errors += 1
                self.last_error = f"recv: {exc}"
                break
            self.received += 1
            out.append(data)
        return out

    def poll(self, now: float, max_n: int = 256) -> list[FearMessage]:
        """Every waiting datagram through the Receiver: the messages it accepted."""
        accept = self.receiver.accept
        return [m for m in (accept(d, now) for d in self.recv_datagrams(max_n)) if m is not None]

    @property
    def counters(self) -> dict[str, int]:
        return {"received": self.received, "errors": self.errors, **self.receiver.counters}

    def close(self) -> None:
        self._sock.close()

    def __enter__(self) -> "MulticastListener":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
