"""The receiving side's filter: what a vehicle believes of its neighbours' broadcasts."""
from __future__ import annotations

from typing import Collection

from .codec import FearMessage, V2VError, decode

RESYNC_S = 2.0   # a sender silent (nothing accepted) this long may start its seq anew (it restarted)


class Receiver:
    """Drops and counts what must not be believed: malformed datagrams, unknown senders
    (vehicle_id not in `known`, when given), our own echoes (`own_id`: multicast loops
    back to the sender), and per sender a seq that is not newer than the last accepted
    one in 16-bit serial arithmetic (duplicates, reordered or replayed datagrams).
    A sender that has had nothing accepted for `resync_s` (it restarted, its seq began
    anew) is accepted again whatever its seq. `now` is the caller's clock (s)."""

    __slots__ = ("known", "own_id", "resync_s", "_last", "_at", "_accepted", "_malformed", "_unknown",
                 "_own", "_duplicate", "last_error")

    def __init__(self, known: Collection[int] | None = None, own_id: int | None = None,
                 resync_s: float = RESYNC_S) -> None:
        self.known = None if known is None else frozenset(int(k) for k in known)
        self.own_id = None if own_id is None else int(own_id)
        self.resync_s = float(resync_s)
        self._last: dict[int, FearMessage] = {}
        self._at: dict[int, float] = {}
        self._accepted = self._malformed = self._unknown = self._own = self._duplicate = 0
        self.last_error: str = ""

    def accept(self, data: bytes, now: float) -> FearMessage | None:
        """The datagram's message if it is believed (then also `latest`), else None (counted)."""
        try:
            msg = decode(data)
        except V2VError as exc:
            self._malformed += 1
            self.last_error = exc.detail
            return None
        vid = msg.vehicle_id
        if vid == self.own_id:
            self._own += 1
            return None
        if self.known is not None and vid not in self.known:
            self._unknown += 1
            return None
        last = self._last.get(vid)
        if last is not None and not 0 < ((msg.seq - last.seq) & 0xFFFF) < 0x8000 \
                and now - self._at[vid] < self.resync_s:
            self._duplicate += 1       # the same seq, or behind it: old news
            return None
        self._last[vid] = msg
        self._at[vid] = now
        self._accepted += 1
        return msg

    @property
    def counters(self) -> dict[str, int]:
        return {"accepted": self._accepted, "malformed": self._malformed, "unknown_sender": self._unknown,
                "own": self._own, "duplicate": self._duplicate}

    def latest(self, vehicle_id: int) -> FearMessage | None:
        """The last accepted message of a sender (None: nothing accepted from it)."""
        return self._last.get(vehicle_id)

    def received_at(self, vehicle_id: int) -> float | None:
        """`now` of the last accepted message of a sender (None: none)."""
        return self._at.get(vehicle_id)

    def senders(self) -> list[int]:
        return list(self._last)
