"""The telemetry hub: what the daemon's core publishes for the live view.

The core calls `tick(row)` once per sonar frame, `event(...)` for each event and
`periodic(now, core)` from its periodic work, all on the control thread. None of
them blocks, waits or allocates more than a tuple: a tick is two reference
assignments and one slot of a fixed ring (overwritten after `TRACE_CAP` ticks),
a status snapshot is built at most every `status_period_s`. Nothing is queued
per client: the server (another thread, its own event loop) reads the latest
state when a client is ready for it, so a slow or stalled client only ever
misses intermediate snapshots, and the core never learns that clients exist.
Without a UI the core holds no hub (`DaemonCore.telemetry is None`): one
attribute test per tick.

Thread safety without locks: only the core thread writes; each write is a
single reference store (atomic under the GIL) and the ring's counter is bumped
after its slot is written, so a reader that sees count n can read slots < n.
"""
from __future__ import annotations

import math
from typing import Any

TRACE_CAP = 4096      # ticks kept (at 30 Hz: 136 s, the page shows 30 s)
EVENT_CAP = 256       # events kept
TRACE_WINDOW_S = 30.0


class Ring:
    """A fixed ring of slots; one writer thread, any number of readers."""

    __slots__ = ("cap", "slots", "count")
    MARGIN = 64       # slots a reader leaves to the writer: it holds the newest cap - MARGIN for readers

    def __init__(self, cap: int) -> None:
        self.cap = cap
        self.slots: list[Any] = [None] * cap
        self.count = 0

    def append(self, item: Any) -> None:
        n = self.count
        self.slots[n % self.cap] = item
        self.count = n + 1            # published after the slot: readers never see a stale slot

    def since(self, start: int) -> tuple[list[Any], int]:
        """Items with index >= start (clipped to what is still held) and the next index."""
        end = self.count
        # keep clear of the slots the writer may overwrite while we read
        start = max(start, end - self.cap + self.MARGIN, 0)
        return [self.slots[i % self.cap] for i in range(start, end)], end


class TelemetryHub:
    def __init__(self, status_period_s: float = 0.05, meta: dict[str, Any] | None = None) -> None:
        self.status_period_s = status_period_s
        self.meta: dict[str, Any] = dict(meta or {})
        self.trace = Ring(TRACE_CAP)     # (host_time_s, front_m, ego_speed_mps, fear_intensity, level)
        self.events = Ring(EVENT_CAP)    # (host_time_s, name, detail)
        self.row: dict[str, Any] | None = None     # the last tick row (the core never mutates it again)
        self.status: dict[str, Any] | None = None  # the last status snapshot
        self.last_reconnect: dict[str, Any] | None = None
        self.version = 0                 # bumped by every publication: the server polls it
        self._next_status = -math.inf

    # ------------------------------------------------------------- core side (control thread)
    def tick(self, row: dict[str, Any]) -> None:
        self.trace.append((row.get("host_time_s"), row.get("front_m"), row.get("ego_speed_mps"),
                           row.get("fear_intensity"), row.get("level")))
        self.row = row
        self.version += 1

    def event(self, host_time_s: float, name: str, detail: str) -> None:
        self.events.append((host_time_s, name, detail))
        if name == "reconnect":
            self.last_reconnect = {"t": host_time_s, "detail": detail}
        self.version += 1

    def periodic(self, now: float, core: Any) -> None:
        """A status snapshot from the core's own state, at most every status_period_s."""
        if now < self._next_status:
            return
        self._next_status = now + self.status_period_s
        links = {}
        for role, sup in core.sups.items():
            c = sup.counters()
            ident = sup.identity
            links[role] = {"state": sup.state, "device": sup.device, "connects": sup.connects,
                           "reconnects": max(0, sup.connects - 1), "disconnects": sup.disconnects,
                           "ok": c.ok, "crc_errors": c.crc_errors, "seq_gaps": c.seq_gaps,
                           "other_errors": c.other_errors,
                           "firmware": None if ident is None else ident.version,
                           "build": None if ident is None else f"{ident.build_id:08x}"}
        ms = core.motor_status
        act = core.last_act
        self.status = {
            "t": now - core.started, "state": core.state, "tick": core.tick, "links": links,
            "failsafe": None if ms is None else (ms.failsafe_reason if ms.failsafe else "armed"),
            "emergency": core.emergency_latched, "encoder_fault": core.encoder_fault,
            "mode": None if act is None else act.mode, "fear_level_sent": core.fear_level,
        }
        self.version += 1

    # ------------------------------------------------------------- server side (any thread)
    def snapshot(self) -> dict[str, Any]:
        """The latest state (without the trace), JSON-ready (no NaN)."""
        status = self.status
        events, _ = self.events.since(self.events.count - 30)
        return clean({"row": self.row, "status": status, "last_reconnect": self.last_reconnect,
                      "events": [{"t": t, "name": n, "detail": d} for t, n, d in events],
                      "fps": self._fps(status)})

    def _fps(self, status: dict[str, Any] | None) -> float:
        """Sonar frames per second over the last second (of the daemon's clock)."""
        if status is None:
            return 0.0
        items, _ = self.trace.since(self.trace.count - 200)
        now = status["t"]
        return float(sum(1 for it in items if it[0] is not None and now - 1.0 < it[0] <= now + 0.2))


def clean(value: Any) -> Any:
    """JSON-safe: NaN and infinities as null, tuples as lists."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean(v) for v in value]
    return value
