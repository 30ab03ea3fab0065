"""Rule iv: learn that the leader is aggressive (or the traffic busy) from fear switching.

"IF No_of_Switches between High and Medium fear are frequent in a specified
interval of time THEN learn that leading driver is aggressive OR traffic pattern
is busy so select rule no ii."

A switch is a tick-to-tick change between Medium and High-or-Very-High (Very High
counts as High: it is the same side of the brake line). Switches are counted in a
sliding window of `window_s` seconds. When a switch brings the count to
`switch_threshold`, the learner enters learned mode and holds it until `hold_s`
after the last switch that kept the count at the threshold; then it releases.

Time comes only from the caller's `t` (seconds, monotonic): deterministic, no clock.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from .levels import FearLevel

__all__ = ["LearnerState", "TrafficPatternLearner", "learner_side"]


@dataclass(frozen=True)
class LearnerState:
    learned: bool              # leader aggressive / traffic busy: rule ii replaces rule i
    switches_in_window: int    # High<->Medium switches in the last window_s seconds
    switched: bool             # this tick was a switch


def learner_side(level: FearLevel | int) -> int:
    """0 = below Medium, 1 = Medium, 2 = High or Very High: a switch is 1 <-> 2."""
    return 2 if level >= FearLevel.HIGH else (1 if level == FearLevel.MEDIUM else 0)


class TrafficPatternLearner:
    def __init__(self, window_s: float, switch_threshold: int, hold_s: float) -> None:
        self.window_s = float(window_s)
        self.switch_threshold = int(switch_threshold)
        self.hold_s = float(hold_s)
        self._switches: deque[float] = deque()
        self.reset()

    def reset(self) -> None:
        self._switches.clear()
        self._prev_side: int | None = None
        self._last_t: float | None = None
        self._learned_until = -math.inf

    @property
    def learned_until(self) -> float:
        """Time at which learned mode ends (-inf if never entered)."""
        return self._learned_until

    def update(self, level: FearLevel, t: float) -> LearnerState:
        if not math.isfinite(t):
            raise ValueError(f"learner time t = {t!r}: must be finite")
        if self._last_t is not None and t < self._last_t:
            raise ValueError(f"learner time went backwards: t = {t!r} after {self._last_t!r}")
        self._last_t = t
        side = learner_side(level)
        prev = self._prev_side
        switched = (side == 1 and prev == 2) or (side == 2 and prev == 1)   # {side, prev} == {1, 2}
        self._prev_side = side
        horizon = t - self.window_s
        while self._switches and self._switches[0] <= horizon:
            self._switches.popleft()
        if switched:
            self._switches.append(t)
            if len(self._switches) >= self.switch_threshold:
                self._learned_until = t + self.hold_s
        return LearnerState(
            learned=t < self._learned_until,
            switches_in_window=len(self._switches),
            switched=switched,
        )
