"""The inference engine of a model, by backend name."""
from __future__ import annotations

from .engine import Engine
from .fast import FastEngine
from .model import Model, ModelError
from .reference import SkfuzzyEngine

__all__ = ["BACKENDS", "make_engine"]

BACKENDS = ("fast", "skfuzzy")


def make_engine(model: Model, backend: str = "fast") -> Engine:
    """An inference engine for `model`: "fast" (default) or "skfuzzy" (the reference; scikit-fuzzy
    itself loads on its first use)."""
    if backend == "fast":
        return FastEngine(model)
    if backend == "skfuzzy":
        return SkfuzzyEngine(model)
    raise ModelError(f"unknown backend {backend!r} (choose from: {', '.join(BACKENDS)})")
