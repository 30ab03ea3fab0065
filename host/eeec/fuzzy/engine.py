"""One contract for both inference backends.

`make_engine(model, backend)` (`backends.py`) returns an `Engine`; `engine.evaluate(system, x1, x2)`
gives a float for scalar inputs and an ndarray (broadcast shape) for arrays.
Inputs outside a variable's universe are clipped to it (a normalised gap of
1.3 is simply "very high distance"); NaN is refused, since it means the
appraisal lost its percept and a made-up fear would hide that.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from .model import Model, System

class FearInputs(NamedTuple):
    """The six crisp FIS inputs of one fear step (all normalised to their universes)."""

    imp_goal: float
    ach_goal: float
    distance: float
    speed: float
    sense_of_reality: float
    proximity: float


class FisOutputs(NamedTuple):
    undesirability: float | np.ndarray
    likelihood: float | np.ndarray
    ig: float | np.ndarray


class Engine(ABC):
    """Evaluates the three systems of a `Model`."""

    backend: str = ""

    def __init__(self, model: Model) -> None:
        self.model = model

    def evaluate(self, system: str, x1, x2):
        """Crisp output of `system` for inputs (x1, x2); float or ndarray (broadcast)."""
        sys_ = self.model.systems.get(system) or self.model.system(system)
        if isinstance(x1, _SCALARS) and isinstance(x2, _SCALARS) or (np.ndim(x1) == 0 and np.ndim(x2) == 0):
            return self._scalar(sys_, *_clip_scalars(sys_, float(x1), float(x2)))
        a1, a2 = np.broadcast_arrays(np.asarray(x1, dtype=float), np.asarray(x2, dtype=float))
        if np.isnan(a1).any() or np.isnan(a2).any():
            _refuse_nan(sys_, np.isnan(a1).any())
        a1 = np.clip(a1, *sys_.inputs[0].universe)
        a2 = np.clip(a2, *sys_.inputs[1].universe)
        out = self._array(sys_, a1.ravel(), a2.ravel())
        return out.reshape(a1.shape)

    def scalar_function(self, system: str):
        """f(x1, x2) for scalar inputs of one system (clipped, NaN refused; a float for floats): what a
        control loop calls every tick. The fast backend returns a closure over the system's constants."""
        self.model.system(system)  # an unknown system is refused here, not at the first call
        return lambda x1, x2: float(self.evaluate(system, float(x1), float(x2)))

    def evaluate_all(self, imp_goal, ach_goal, distance, speed, sense_of_reality, proximity) -> FisOutputs:
        """All three systems for one fear step (or one batch of steps)."""
        return FisOutputs(self.evaluate("undesirability", imp_goal, ach_goal),
                          self.evaluate("likelihood", distance, speed),
                          self.evaluate("ig", sense_of_reality, proximity))

    @abstractmethod
    def _scalar(self, system: System, x1: float, x2: float) -> float:
        """Inputs already clipped to the universes."""

    @abstractmethod
    def _array(self, system: System, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
        """1-d inputs of equal length, already clipped; returns a 1-d float array."""


_SCALARS = (float, int, np.floating, np.integer)


def _clip_scalars(system: System, v1: float, v2: float) -> tuple[float, float]:
    if v1 != v1 or v2 != v2:
        _refuse_nan(system, v1 != v1)
    lo1, hi1 = system.inputs[0].universe
    lo2, hi2 = system.inputs[1].universe
    return (lo1 if v1 < lo1 else hi1 if v1 > hi1 else v1,
            lo2 if v2 < lo2 else hi2 if v2 > hi2 else v2)


def _refuse_nan(system: System, first: bool) -> None:
    bad = system.inputs[0 if first else 1].name
    raise ValueError(f"system {system.name!r}: input {bad!r} is NaN")

