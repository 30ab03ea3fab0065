"""Side intrusion (beyond the paper, off by default): side-sonar echoes -> an obstacle ahead.

The paper's agent appraises the front gap only. A pedestrian stepping out from the kerb is
seen by an angled side sonar before it enters the front beam. Per side, the fresh echoes of
the last `window_s` give a range rate by least squares. An object that stands still in the
world closes at about v cos(heading) as the ego drives past (v = ego speed); one that closes
faster by more than `min_excess_mps` is moving toward the ego's path. It then counts as an
obstacle at its distance ahead along the road, r cos(heading), carried forward with the ego's
motion, and stands for `hold_s` after it was last seen (it leaves the side beam as it enters
the front one). The agent appraises min(front gap, intrusion distance): the intrusion feeds
the same Proximity, ImpGoal and AchGoal as a front echo, so fear, levels and rules are the
paper's. No clock of its own: time is the `t` the agent is given.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from .config import IntrusionConfig

SIDES = ("left", "right")


@dataclass(frozen=True)
class Intrusion:
    side: str
    ahead_m: float          # the object's distance ahead of the front bumper, now
    excess_mps: float       # how much faster than the ego's motion its range closes


class SideEchoes:
    """Each side sonar's echoes (t, range) over the last window_s: a fresh echo in range joins its
    side's history; a fresh frame without one clears it (the side is clear, or its echo lost:
    start over)."""

    def __init__(self, max_range_m: float, window_s: float) -> None:
        self.max_range_m, self.window_s = max_range_m, window_s
        self.hist: dict[str, deque[tuple[float, float]]] = {s: deque() for s in SIDES}

    def update(self, t: float, side_m: dict[str, float | None], fresh: dict[str, bool]) -> None:
        for side in SIDES:
            hist = self.hist[side]
            if fresh.get(side, False):
                r = side_m.get(side)
                if r is None or not math.isfinite(r) or r <= 0.0 or r > self.max_range_m:
                    hist.clear()
                else:
                    hist.append((t, r))
            while hist and hist[0][0] < t - self.window_s:
                hist.popleft()


def range_rate(pts) -> float:
    """The least-squares slope of (t, range) points, m/s (0 when they share one time)."""
    n = len(pts)
    mt = sum(t for t, _ in pts) / n
    md = sum(d for _, d in pts) / n
    stt = sum((t - mt) ** 2 for t, _ in pts)
    if stt <= 1e-12:
        return 0.0
    return sum((t - mt) * (d - md) for t, d in pts) / stt


class IntrusionTracker:
    def __init__(self, cfg: IntrusionConfig) -> None:
        self.cfg = cfg
        self._cos = math.cos(math.radians(cfg.side_heading_deg))
        self.reset()

    def reset(self) -> None:
        self._echoes = SideEchoes(self.cfg.max_range_m, self.cfg.window_s)
        self._active: Intrusion | None = None
        self._seen_t = -math.inf
        self._seen_ahead = 0.0
        self._t_prev: float | None = None

    def update(self, t: float, ego_speed_mps: float, side_m: dict[str, float | None],
               fresh: dict[str, bool]) -> Intrusion | None:
        """One tick: the side distances (None: no valid echo) and which of them this frame updated."""
        cfg = self.cfg
        v = max(0.0, ego_speed_mps if math.isfinite(ego_speed_mps) else 0.0)
        dt = 0.0 if self._t_prev is None else max(0.0, t - self._t_prev)
        self._t_prev = t
        self._seen_ahead -= v * dt          # a held intrusion comes closer as the ego drives on
        best: Intrusion | None = None
        self._echoes.update(t, side_m, fresh)
        for side in SIDES:
            hist = self._echoes.hist[side]
            if len(hist) < cfg.min_samples:
                continue
            excess = -range_rate(hist) - v * self._cos
            if excess > cfg.min_excess_mps:
                t_last, r_last = hist[-1]
                ahead = max(0.0, r_last * self._cos - v * (t - t_last))
                if best is None or ahead < best.ahead_m:
                    best = Intrusion(side, ahead, excess)
        if best is not None:
            self._seen_t, self._seen_ahead = t, best.ahead_m
            self._active = best
        elif self._active is not None and t - self._seen_t <= cfg.hold_s:
            a = self._active
            self._active = Intrusion(a.side, max(0.0, self._seen_ahead), a.excess_mps)
        else:
            self._active = None
        return self._active
