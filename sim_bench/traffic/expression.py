"""Fear expressed to neighbours in traffic (paper step 6a): a simulated V2V channel.

Every EEEC vehicle broadcasts its fear each step as the same datagram the vehicle sends by
UDP multicast (`eeec.v2v`: a FearBroadcast protocol frame, CRC, schema hash, sequence
number). The channel delays each datagram by `latency_s`, loses it with probability `loss`,
and can corrupt bits (`corrupt_prob`) or carry datagrams of a vehicle nobody knows
(`rogue_per_s`), so the receivers' drop counters are exercised. The vehicle directly
behind the sender (the only neighbour whose gap it concerns) decodes it through its own
`eeec.v2v.Receiver`; a message older than `max_age_s` is not used. The follower's agent
takes the sender's fear intensity as `Percept.ahead_fear` (the Likelihood floor,
amygdala config `[expression]`).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields
from typing import Any, Mapping

import numpy as np
from eeec import tomlfile
from eeec.v2v import FearMessage, Receiver, encode

__all__ = ["ChannelParams", "ChannelError", "V2VMedium"]

ROGUE_ID = 0xDEADBEEF     # a vehicle id no scenario gives


class ChannelError(ValueError):
    """A bad V2V channel parameter: names the key and the value."""


@dataclass(frozen=True)
class ChannelParams:
    enabled: bool = False
    latency_s: float = 0.1        # one 10 Hz step: DSRC/C-V2X end to end is well under this
    loss: float = 0.05            # share of datagrams lost
    max_age_s: float = 0.5        # a message older than this is not used
    corrupt_prob: float = 0.0     # share of delivered datagrams with one bit flipped
    rogue_per_s: float = 0.0      # datagrams per second from an unknown sender, per receiver

    _RANGES = {"latency_s": tomlfile.Bounds(0.0, 10.0), "loss": tomlfile.Bounds(0.0, 1.0),
               "max_age_s": tomlfile.Bounds(0.0, 60.0), "corrupt_prob": tomlfile.Bounds(0.0, 1.0),
               "rogue_per_s": tomlfile.Bounds(0.0, 1000.0)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "ChannelParams":
        names = {f.name for f in fields(cls)}
        out: dict[str, Any] = {}
        for k, v in data.items():
            if k not in names:
                raise ChannelError(f"v2v.{k}: unknown key (known: {', '.join(sorted(names))})")
            if k == "enabled":
                if not isinstance(v, bool) and v not in (0, 1):
                    raise ChannelError(f"v2v.enabled = {v!r}: must be true or false")
                out[k] = bool(v)
                continue
            out[k] = cls._RANGES[k].check(v, f"v2v.{k}", ChannelError)
        return cls(**out)


class V2VMedium:
    """The channel between the EEEC vehicles of one run (sender and receiver ids are SUMO ids)."""

    def __init__(self, params: ChannelParams, step_s: float, rng: np.random.Generator) -> None:
        self.params = params
        self.step_s = step_s
        self.rng = rng
        # what is sent in a step is read by the follower at the start of a later step: a latency of
        # k steps (rounded; at least one, the stepped simulation's shortest) is k - 1 steps in the queue
        self.delay_steps = max(0, int(round(params.latency_s / step_s)) - 1)
        self._queue: deque[list[tuple[str, bytes]]] = deque([[] for _ in range(self.delay_steps + 1)])
        self._numbers: dict[str, int] = {}      # SUMO id -> V2V vehicle id
        self._seq: dict[str, int] = {}
        self._receivers: dict[str, Any] = {}
        self._known: set[int] = set()
        self._Receiver = Receiver
        self.sent = self.lost = self.delivered = self.corrupted = self.rogue = self.stale = 0

    def join(self, sumo_id: str) -> int:
        """A vehicle that expresses and listens; returns its V2V vehicle id."""
        if sumo_id not in self._numbers:
            num = len(self._numbers) + 1
            self._numbers[sumo_id] = num
            self._seq[sumo_id] = 0
            self._known.add(num)
            rx = self._Receiver(own_id=num)
            rx.known = self._known        # one set of the run's ids, shared, grown as vehicles join
            self._receivers[sumo_id] = rx
        return self._numbers[sumo_id]

    def send(self, t: float, sumo_id: str, level: int, intensity: float, speed_mps: float, braking: bool) -> None:
        seq = self._seq[sumo_id]
        self._seq[sumo_id] = (seq + 1) & 0xFFFF
        msg = FearMessage(vehicle_id=self._numbers[sumo_id], seq=seq, t_s=t, level=int(level),
                          intensity=min(1.0, max(0.0, float(intensity))), speed_mps=max(0.0, float(speed_mps)),
                          braking=bool(braking))
        self.sent += 1
        self._queue[-1].append((sumo_id, encode(msg)))

    def deliver(self, t: float, follower_of: Mapping[str, str]) -> None:
        """End of a step: datagrams whose latency has passed reach the follower of their sender
        (`follower_of`: sender SUMO id -> the id of the vehicle directly behind it)."""
        due = self._queue.popleft()
        self._queue.append([])
        p = self.params
        for sender, data in due:
            if p.loss > 0.0 and self.rng.random() < p.loss:
                self.lost += 1
                continue
            rx_id = follower_of.get(sender)
            if rx_id is None or rx_id not in self._receivers:
                continue
            if p.corrupt_prob > 0.0 and self.rng.random() < p.corrupt_prob:
                bit = int(self.rng.integers(0, 8 * len(data)))
                b = bytearray(data)
                b[bit // 8] ^= 1 << (bit % 8)
                data = bytes(b)
                self.corrupted += 1
            self.delivered += 1
            self._receivers[rx_id].accept(data, t)
        if p.rogue_per_s > 0.0:
            lam = p.rogue_per_s * self.step_s
            for rx in self._receivers.values():
                for _ in range(int(self.rng.poisson(lam))):
                    self.rogue += 1
                    rx.accept(encode(FearMessage(vehicle_id=ROGUE_ID, seq=self.rogue & 0xFFFF, t_s=t, level=4,
                                                 intensity=1.0, speed_mps=0.0, braking=True)), t)

    def ahead_fear(self, t: float, sumo_id: str, leader_id: str | None) -> float:
        """The fear intensity the vehicle ahead expressed, if fresh; NaN otherwise."""
        rx = self._receivers.get(sumo_id)
        num = self._numbers.get(leader_id) if leader_id is not None else None
        if rx is None or num is None:
            return math.nan
        m = rx.latest(num)
        if m is None:
            return math.nan
        if t - m.t_s > self.params.max_age_s:
            self.stale += 1
            return math.nan
        return m.intensity

    def counters(self) -> dict[str, int]:
        rx = {"accepted": 0, "malformed": 0, "unknown_sender": 0, "own": 0, "duplicate": 0}
        for r in self._receivers.values():
            for k, v in r.counters.items():
                rx[k] = rx.get(k, 0) + v
        return {"sent": self.sent, "lost": self.lost, "delivered": self.delivered, "corrupted": self.corrupted,
                "rogue_sent": self.rogue, "stale_unused": self.stale, **{f"rx_{k}": v for k, v in rx.items()}}
