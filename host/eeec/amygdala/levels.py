"""Fear intensity -> one of the five levels of Tables 8-10.

The paper's ranges overlap (0-0.24, 0.1-0.5, 0.25-0.73, 0.51-0.9, 0.76-1); the
crisp boundaries are configurable and default to the midpoints of the overlaps,
which put every fear value the paper names in the level it names (docs/appraisal.md).
"""
from __future__ import annotations

from bisect import bisect_right
from enum import IntEnum
from typing import Sequence

__all__ = ["FearLevel", "classify", "LevelTracker"]


class FearLevel(IntEnum):
    VERY_LOW = 0
    LOW = 1
    MEDIUM = 2
    HIGH = 3
    VERY_HIGH = 4

    @property
    def label(self) -> str:
        """The paper's name: 'Very Low' ... 'Very High'."""
        return _LABELS[self]   # made once: the agent logs it on every tick


_LEVELS = tuple(FearLevel)
_LABELS = {level: level.name.replace("_", " ").title() for level in FearLevel}


def classify(intensity: float, boundaries: Sequence[float]) -> FearLevel:
    """Level of `intensity`; a value equal to a boundary belongs to the level above."""
    return _LEVELS[bisect_right(boundaries, intensity)]


class LevelTracker:
    """Classifies a stream of intensities with downward hysteresis.

    A higher level is entered as soon as its boundary is reached (fear must act at
    once); a level is left downwards only when the intensity falls `hysteresis`
    below its lower boundary, so sensor noise near a boundary cannot make the level
    chatter (which would also fool the rule-iv switch counter).
    """

    def __init__(self, boundaries: Sequence[float], hysteresis: float = 0.0) -> None:
        self.boundaries = tuple(boundaries)
        self.hysteresis = float(hysteresis)
        self.level = FearLevel.VERY_LOW

    def reset(self) -> None:
        self.level = FearLevel.VERY_LOW

    def update(self, intensity: float) -> FearLevel:
        raw = classify(intensity, self.boundaries)
        if raw < self.level:
            raw = min(self.level, classify(intensity + self.hysteresis, self.boundaries))
        self.level = raw
        return raw
