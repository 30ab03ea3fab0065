"""Fixtures for the fuzzy model tests: shipped models, both engines, bad-file writer."""
from __future__ import annotations

import pathlib

import pytest

from eeec.fuzzy import load_model, make_engine, model_path

# Table 2 of the paper: (test no., ImpGoal, AchGoal, Undesirability as printed).
TABLE2 = [
    (1, 0.1, 0.5, 0.25), (2, 0.2, 1.0, 0.08), (3, 0.27, 0.0, 0.52), (4, 0.30, 0.5, 0.31),
    (5, 0.4, 1.0, 0.09), (6, 0.5, 0.0, 0.74), (7, 0.56, 0.5, 0.567), (8, 0.6, 1.0, 0.09),
    (9, 0.8, 0.0, 0.91), (10, 0.85, 0.5, 0.746), (11, 0.79, 1.0, 0.085), (12, 0.96, 0.0, 0.917),
    (13, 0.98, 0.5, 0.747), (14, 1.0, 1.0, 0.08),
]
# "within 0.01" of a value printed with two decimals; the epsilon absorbs float noise (row 6 is 0.75 vs 0.74)
TABLE2_TOL = 0.01 + 1e-9


@pytest.fixture(scope="session")
def default_model():
    return load_model()


@pytest.fixture(scope="session")
def table1_model():
    return load_model(model_path("paper-table1"))


@pytest.fixture(scope="session")
def engines(default_model, table1_model):
    """engines(backend, model="eeec-table2") -> a shared engine (skfuzzy ones are slow to build)."""
    models = {"eeec-table2": default_model, "paper-table1": table1_model}
    cache = {}

    def get(backend: str, model: str = "eeec-table2"):
        if (backend, model) not in cache:
            cache[backend, model] = make_engine(models[model], backend)
        return cache[backend, model]

    return get


@pytest.fixture(scope="session")
def fast(engines):
    return engines("fast")


@pytest.fixture(scope="session")
def reference(engines):
    return engines("skfuzzy")


@pytest.fixture
def write_model(tmp_path):
    """write_model((old, new), ...) -> path of the default model file with each text edit applied once."""
    source = model_path().read_text()

    def write(*edits: tuple[str, str], name: str = "model.toml") -> pathlib.Path:
        text = source
        for old, new in edits:
            assert text.count(old) >= 1, f"edit target not in the default model: {old!r}"
            text = text.replace(old, new, 1)
        path = tmp_path / name
        path.write_text(text)
        return path

    return write
