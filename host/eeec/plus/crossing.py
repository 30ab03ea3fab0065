"""The crossing case: will a walker the corner sonars see be in the lane when the ego gets there?

Each side sonar sits at a front corner, its axis `side_heading_deg` (h) off the nose, its beam
+-`side_half_angle_deg` (alpha). The fresh echoes of the last `side_window_s` give the range rate
r' by least squares. A still object at bearing phi closes at v cos(phi); anywhere in the beam that
is at most v cos(h - alpha): a walker stepping toward the path closes faster, by u sin(h) for a
lateral speed u (on the axis). So

    excess = -r' - v cos h        a mover toward the path when excess > v (cos(h - alpha) - cos h) + noise
    u      = excess / sin h

Where it is, from one range: ahead between r cos(h + alpha) and r cos(h - alpha), beside the
corner between r sin(h - alpha) and r sin(h + alpha). It is in the lane (the ego's width plus
`lane_margin_m` each side) from t_in to t_out, and the ego covers its place from t_a to t_b:

    t_in  = (r sin(h - alpha) - lane_margin) / u - slack
    t_out = (r sin(h + alpha) + width + 2 lane_margin + walker_depth) / u + slack
    t_a   = the time to r cos(h + alpha) accelerating at the gap law's a from v
    t_b   = (r cos(h - alpha) + ego_length) / v        (standing: never)

The walker conflicts when [t_in, t_out] and [t_a, t_b] overlap: it is then an object standing in
the path at r cos(h + alpha) ahead (carried forward with the ego's motion and held `side_hold_s`
after it was last seen: it leaves the side beam as it enters the front one). While the side sonar
still sees it, it stays such an object even when it stops (its range rate then looks like a still
object's): it is released when that side is clear or judges it clear. A walker who will have
cleared the lane, or will not yet have entered it, is not. Time is the `t` given.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from eeec.amygdala.intrusion import SIDES, SideEchoes, range_rate

from .params import EEECPlusParams



@dataclass(frozen=True)
class Crossing:
    side: str
    ahead_m: float            # where it will stand in the path, ahead of the front bumper, now
    lateral_mps: float        # its estimated speed toward the path
    t_in_s: float             # when it enters the lane (from now; slack included)
    t_out_s: float            # when it has left the lane


class CrossingPredictor:
    def __init__(self, p: EEECPlusParams, ego_width_m: float = 0.3) -> None:
        self.p = p
        h, a = math.radians(p.side_heading_deg), math.radians(p.side_half_angle_deg)
        self._cos_h, self._sin_h = math.cos(h), math.sin(h)
        self._cos_near, self._cos_far = math.cos(h + a), math.cos(h - a)
        self._sin_near, self._sin_far = math.sin(h - a), math.sin(h + a)
        self.width = ego_width_m
        self.reset()

    def reset(self) -> None:
        self._echoes = SideEchoes(self.p.side_max_range_m, self.p.side_window_s)
        self._active: Crossing | None = None
        self._seen_t = -math.inf
        self._t_prev: float | None = None

    def judge(self, r: float, excess: float, v: float) -> tuple[bool, Crossing | None]:
        """(a mover toward the path?, its Crossing if it will be in the lane when the ego gets there)."""
        p = self.p
        if excess <= v * (self._cos_far - self._cos_h) + p.side_noise_mps:
            return False, None
        u = excess / self._sin_h
        t_in = (r * self._sin_near - p.lane_margin_m) / u - p.conflict_slack_s
        t_out = ((r * self._sin_far + self.width + 2.0 * p.lane_margin_m + p.walker_depth_m) / u
                 + p.conflict_slack_s)
        ahead = r * self._cos_near
        # the earliest the ego can get there: it may accelerate at the gap law's a (a slowed ego that
        # judged at its own speed would release, accelerate and meet the walker); the latest: at its
        # speed now (standing: never)
        a = p.max_accel_mps2
        t_a = (math.sqrt(v * v + 2.0 * a * ahead) - v) / a
        t_b = (r * self._cos_far + p.ego_length_m) / v if v > p.stop_speed_mps else math.inf
        if t_in <= t_b and t_a <= t_out:
            return True, Crossing("", ahead, u, t_in, t_out)
        return True, None

    def update(self, t: float, ego_speed_mps: float, side_m: dict[str, float | None],
               fresh: dict[str, bool]) -> Crossing | None:
        """One tick: the side ranges (None: no valid echo) and which of them this frame updated."""
        p = self.p
        v = max(0.0, ego_speed_mps if math.isfinite(ego_speed_mps) else 0.0)
        dt = 0.0 if self._t_prev is None else max(0.0, t - self._t_prev)
        self._t_prev = t
        best: Crossing | None = None
        cleared: set[str] = set()          # sides whose mover is judged clear of the ego's path
        self._echoes.update(t, side_m, fresh)
        for side in SIDES:
            hist = self._echoes.hist[side]
            if len(hist) < p.side_min_samples:
                continue
            t_last, r_last = hist[-1]
            excess = -range_rate(hist) - v * self._cos_h
            # the range now: the last echo, less the closing since it was heard
            r_now = max(0.0, r_last - (v * self._cos_h + excess) * (t - t_last))
            mover, hit = self.judge(r_now, excess, v)
            if mover and hit is None:
                cleared.add(side)
            if hit is not None and (best is None or hit.ahead_m < best.ahead_m):
                best = Crossing(side, hit.ahead_m, hit.lateral_mps, hit.t_in_s, hit.t_out_s)
        a = self._active
        if best is not None:
            self._seen_t, self._active = t, best
        elif a is not None and a.side not in cleared and self._echoes.hist[a.side]:
            # the walker stands still (or walks along the beam) but the side sonar still sees it: it
            # stays an object in the path, where its latest echo puts it, until that side is clear
            t_last, r_last = self._echoes.hist[a.side][-1]
            self._seen_t = t_last
            self._active = Crossing(a.side, max(0.0, r_last * self._cos_near - v * (t - t_last)), a.lateral_mps,
                                    a.t_in_s - dt, max(a.t_out_s - dt, p.conflict_slack_s))
        elif (a is not None and a.side not in cleared and t - self._seen_t <= p.side_hold_s
              and a.t_out_s - dt > 0.0):
            # out of the side beam: it stands where it was predicted, coming closer
            self._active = Crossing(a.side, max(0.0, a.ahead_m - v * dt), a.lateral_mps, a.t_in_s - dt,
                                    a.t_out_s - dt)
        else:
            # a mover now judged clear of the ego's path releases at once; else the hold ran out,
            # or the walker has left the lane
            self._active = None
        return self._active
