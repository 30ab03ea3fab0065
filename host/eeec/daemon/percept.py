"""Percept builder: one SonarReadings frame + the latest wheel speed -> a Percept.

The closing speed is the negative least-squares slope of the front distance
over a short window of board timestamps (board time, not arrival time, so
serial jitter does not turn into speed noise). Only echoes enter the fit. A
reading far from the fitted line's prediction, or the first echo after a clear
road, is a new object (a pedestrian stepping in, the leader changing lanes):
the history restarts from it, and until enough samples exist the obstacle is
assumed stationary, i.e. closing at the ego speed -- the cautious prior for a
sudden object.

Front readings are of three kinds: an echo (status ok, or too_close: a gap of 0), a clear road
(out_of_range: nothing within range -- a valid observation) and a dropout
(no_echo/timeout: the sensor failed to hear). A dropout while an object is
tracked does not make the object vanish: the fitted line's prediction stands
in for it, with lower confidence.

Confidence = echo validity (echoes / (echoes + dropouts) in the window) x
agreement of the reading with the prediction (1 on the line, 1/2 at the
configured tolerance; `new_object_agreement` for an unconfirmed new object;
1/2 for a prediction standing in for a dropout).

With a `tracker` (eeec.tracking, the Kalman tracker a controller asks for with
`closing_estimator = "tracker"`), the closing speed comes from it instead of the fit, fed
with the same readings (echo / clear / dropout); everything else is unchanged.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from eeec.controller import Percept
from eeec.tracking import ClosingSpeedTracker

from .config import PerceptCfg

ECHO, CLEAR, DROPOUT = "echo", "clear", "dropout"


@dataclass(frozen=True)
class SonarFrame:
    """One thalamus frame in SI units; a distance is None unless its echo is valid."""

    board_time_s: float
    front_m: float | None
    left_m: float | None = None
    right_m: float | None = None
    front_fresh: bool = True    # False: the front distance is repeated from an earlier ping
    front_clear: bool = False   # no echo because nothing is within range (not a sensor failure)
    left_fresh: bool = True     # this frame's ping updated the left / right distance
    right_fresh: bool = True


@dataclass(frozen=True)
class PerceptInfo:
    """What the builder knows beyond the Percept (for the log)."""

    closing_from_fit: bool      # False: closing speed from the stationary prior
    predicted_front_m: float | None
    new_object: bool
    held: bool = False          # front_m is the prediction standing in for a dropout
    closing_sigma_mps: float | None = None   # the tracker's doubt about the closing speed (tracker only)


def _fit_slope(samples: list[tuple[float, float]]) -> tuple[float, float]:
    """Least-squares line through (t, d): returns (slope, intercept at t = 0)."""
    n = len(samples)
    mt = sum(t for t, _ in samples) / n
    md = sum(d for _, d in samples) / n
    stt = sum((t - mt) ** 2 for t, _ in samples)
    if stt <= 1e-12:
        return 0.0, md
    std = sum((t - mt) * (d - md) for t, d in samples)
    return std / stt, md - std / stt * mt


CLOSING_ESTIMATORS = ("regression", "tracker")


class PerceptBuilder:
    def __init__(self, cfg: PerceptCfg | None = None, tracker: ClosingSpeedTracker | None = None) -> None:
        self.cfg = cfg or PerceptCfg()
        self.tracker = tracker
        self.reset()

    @classmethod
    def for_estimator(cls, estimator: str, cfg: PerceptCfg | None = None) -> "PerceptBuilder":
        """A builder with the closing-speed estimator a controller asks for (`closing_estimator`)."""
        if estimator not in CLOSING_ESTIMATORS:
            raise ValueError(f"closing_estimator = {estimator!r}: must be one of {', '.join(CLOSING_ESTIMATORS)}")
        return cls(cfg, ClosingSpeedTracker() if estimator == "tracker" else None)

    def reset(self) -> None:
        if self.tracker is not None:
            self.tracker.reset()
        # (board time, kind, distance) over the window, newest last
        self._history: deque[tuple[float, str, float]] = deque()
        self.info = PerceptInfo(False, None, False)
        self._last: tuple[float | None, float, float] = (None, 0.0, 0.0)

    def _valid(self, distance: float | None) -> float | None:
        # 0.0 is an echo: an object in the sonar's blind zone (too_close), a gap of 0
        if distance is None or distance != distance or distance < 0.0:
            return None
        if distance > self.cfg.max_range_m:
            return None
        return distance

    def _echoes(self) -> list[tuple[float, float]]:
        return [(t, d) for t, kind, d in self._history if kind == ECHO]

    def _predict(self, t: float, ego_speed_mps: float) -> float | None:
        pts = self._echoes()
        if len(pts) >= self.cfg.min_samples:
            slope, intercept = _fit_slope(pts)
            return intercept + slope * t
        if pts:
            t_last, d_last = pts[-1]
            return d_last - ego_speed_mps * (t - t_last)   # the stationary-obstacle prior
        return None

    def _repeat(self, frame: SonarFrame, ego_speed_mps: float) -> Percept:
        front, closing, confidence = self._last
        obj = self.tracker.object_speed_mps if self.tracker is not None else None
        if front is not None and obj is not None:
            closing = ego_speed_mps - obj   # the tracked object's speed against the ego's speed now
        elif front is not None and not self.info.closing_from_fit:
            closing = ego_speed_mps  # the stationary prior follows the ego speed
        return Percept(front_m=front, ego_speed_mps=ego_speed_mps, closing_speed_mps=closing,
                       confidence=confidence, left_m=self._valid(frame.left_m),
                       right_m=self._valid(frame.right_m), left_fresh=frame.left_fresh,
                       right_fresh=frame.right_fresh)

    def update(self, frame: SonarFrame, ego_speed_mps: float) -> Percept:
        cfg = self.cfg
        t = frame.board_time_s
        if self._history and t < self._history[-1][0]:
            self._history.clear()      # board clock went backwards: the board rebooted
            if self.tracker is not None:
                self.tracker.reset()
        if not frame.front_fresh and self._history:
            # a repeated reading is no new sample: adding it would flatten the slope
            return self._repeat(frame, ego_speed_mps)
        echo = self._valid(frame.front_m)
        kind = ECHO if echo is not None else CLEAR if frame.front_clear else DROPOUT
        predicted = self._predict(t, ego_speed_mps)
        new_object = False
        if kind == ECHO and (predicted is None or abs(echo - predicted) > cfg.jump_m):
            new_object = True          # first echo after a clear road, or a jump
            self._history.clear()
        self._history.append((t, kind, echo if echo is not None else 0.0))
        while self._history and self._history[0][0] < t - cfg.window_s:
            self._history.popleft()

        echoes = self._echoes()
        dropouts = sum(1 for _, k, _ in self._history if k == DROPOUT)
        validity = len(echoes) / (len(echoes) + dropouts) if echoes or dropouts else 1.0
        held = kind == DROPOUT and bool(echoes) and predicted is not None
        front = echo if kind == ECHO else predicted if held else None
        from_fit = len(echoes) >= cfg.min_samples
        sigma = None
        if self.tracker is not None:
            est = self.tracker.update(t, kind, echo, ego_speed_mps)
            sigma = est.closing_sigma_mps
        if front is None:
            closing = 0.0              # nothing ahead to close on
        elif self.tracker is not None:
            # the tracker coasts longer than the fit window holds a front, so it has a track here;
            # if not, the stationary prior (the cautious one) stands in
            closing = est.closing_mps if est.closing_mps is not None else ego_speed_mps
            from_fit = est.closing_mps is not None and not est.new_object
        elif from_fit:
            closing = -_fit_slope(echoes)[0]
        else:
            closing = ego_speed_mps    # stationary-obstacle prior

        if front is None:
            agreement = 0.0
        elif held:
            agreement = 0.5
        elif new_object:
            agreement = cfg.new_object_agreement
        else:
            err = abs(echo - predicted)
            agreement = 1.0 / (1.0 + (err / cfg.agreement_tolerance_m) ** 2)
        confidence = max(0.0, min(1.0, validity * agreement))
        self.info = PerceptInfo(from_fit, predicted, new_object, held, sigma)
        self._last = (front, closing, confidence)
        return Percept(
            front_m=front,
            ego_speed_mps=ego_speed_mps,
            closing_speed_mps=closing,
            confidence=confidence,
            left_m=self._valid(frame.left_m),
            right_m=self._valid(frame.right_m),
            left_fresh=frame.left_fresh,
            right_fresh=frame.right_fresh,
        )


class EgoSpeed:
    """Ego speed from the motor board's odometer: least-squares slope over a short window.

    The wheel encoder has few ticks per revolution (the prototype: ~16 mm per
    tick), so one 50 ms MotorStatus interval holds only a handful of ticks and
    the board's own wheel speed is quantised to ~0.3 m/s (and a board that
    measures over a shorter interval now and then reports outliers). The slope
    of the odometer against board time over `window_s` is far finer at a small
    lag. Two guards keep the lag small when it matters: an odometer that has
    not moved for `still_s` reads as standing still at once, and when the slope
    of the newest reports (the last three, or as many more as it takes to span
    `SHORT_MIN_SPAN_S`: five at a report every 25 ms) differs from the window's
    by more than `jump_mps` (hard braking, a launch) the window restarts from them.
    The board's wheel speed is used only until three reports have arrived.
    """

    SHORT = 3
    SHORT_MIN_SPAN_S = 0.08   # three reports closer than this say nothing about speed
    MAX_ACCEL_MPS2 = 15.0     # no car changes speed faster (1.5 g): anything beyond is a glitch

    def __init__(self, window_s: float = 0.25, still_s: float = 0.12, jump_mps: float = 0.4) -> None:
        self.window_s, self.still_s, self.jump_mps = window_s, still_s, jump_mps
        self._pts: deque[tuple[float, float]] = deque()
        self.speed_mps = 0.0
        self._t: float | None = None

    def reset(self) -> None:
        self._pts.clear()
        self.speed_mps = 0.0
        self._t = None

    def update(self, board_time_s: float, odometer_m: float, board_speed_mps: float) -> float:
        prev_t, prev_v = self._t, self.speed_mps
        v = self._estimate(board_time_s, odometer_m, board_speed_mps)
        if prev_t is not None and board_time_s > prev_t and v != 0.0:
            limit = self.MAX_ACCEL_MPS2 * (board_time_s - prev_t)
            v = min(max(v, prev_v - limit), prev_v + limit)
        self._t = board_time_s
        self.speed_mps = v
        return v

    def _estimate(self, board_time_s: float, odometer_m: float, board_speed_mps: float) -> float:
        pts = self._pts
        if pts and board_time_s <= pts[-1][0]:
            if board_time_s < pts[-1][0]:
                pts.clear()         # the motor board rebooted
            else:
                return self.speed_mps   # a repeated report (answer to a Request) adds nothing
        if self._t is not None and board_time_s < self._t:
            self._t = None
        pts.append((board_time_s, odometer_m))
        while pts and pts[0][0] < board_time_s - self.window_s:
            pts.popleft()
        if len(pts) < self.SHORT:
            return board_speed_mps if self._t is None else self.speed_mps
        recent = [d for t, d in pts if t >= board_time_s - self.still_s]
        if pts[-1][0] - pts[0][0] >= self.still_s and max(recent) == min(recent):
            return 0.0
        slope, _ = _fit_slope(list(pts))
        last = self._short_tail()
        if last:
            short, _ = _fit_slope(last)
            if abs(short - slope) > self.jump_mps:
                while len(pts) > len(last):
                    pts.popleft()
                slope = short
        return slope

    def _short_tail(self) -> list[tuple[float, float]]:
        """The fewest newest reports, at least SHORT, that span SHORT_MIN_SPAN_S (none: the window
        has no such tail). Counted by time, not by reports, so a faster report rate keeps the guard."""
        pts = self._pts
        newest = pts[-1][0]
        for k in range(self.SHORT, len(pts) + 1):
            if newest - pts[-k][0] >= self.SHORT_MIN_SPAN_S:
                return list(pts)[-k:]
        return []
