"""The fuzzy model as data (TOML) and its two inference backends.

    from eeec.fuzzy import load_model, make_engine, ModelError
    engine = make_engine(load_model())          # shipped Table-2-consistent model, fast backend
    engine.evaluate("likelihood", 0.2, 0.8)     # -> float; arrays broadcast -> ndarray
"""
from .backends import BACKENDS, make_engine
from .engine import Engine, FearInputs, FisOutputs
from .model import (DEFAULT_MODEL, FORMAT_VERSION, SYSTEM_NAMES, Model, ModelError, Rule, System,
                    Term, Variable, load_model, model_path, parse_model, shipped_models)

__all__ = [
    "BACKENDS", "DEFAULT_MODEL", "FORMAT_VERSION", "SYSTEM_NAMES", "Engine", "FearInputs", "FisOutputs",
    "Model", "ModelError", "Rule", "System", "Term", "Variable", "load_model", "make_engine", "model_path",
    "parse_model", "shipped_models",
]
