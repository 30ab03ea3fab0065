"""The paper's Table 2 validation cases (section 4.1 a) against the shipped models."""
from __future__ import annotations

import pytest

from .conftest import TABLE2, TABLE2_TOL


@pytest.mark.parametrize("backend", ["fast", "skfuzzy"])
@pytest.mark.parametrize("row", TABLE2, ids=[f"test{r[0]}" for r in TABLE2])
def test_default_model_reproduces_table2(engines, backend, row):
    _, imp, ach, printed = row
    got = engines(backend).evaluate("undesirability", imp, ach)
    assert abs(got - printed) <= TABLE2_TOL, f"Table 2 test {row[0]}: got {got:.4f}, paper {printed}"


@pytest.mark.parametrize("backend", ["fast", "skfuzzy"])
def test_literal_table1_misses_exactly_the_fully_achieved_goal_rows(engines, backend):
    engine = engines(backend, "paper-table1")
    errors = {n: engine.evaluate("undesirability", imp, ach) - printed for n, imp, ach, printed in TABLE2}
    missed = {n for n, e in errors.items() if abs(e) > TABLE2_TOL}
    # AchGoal = 1 (VHAG) with MImpG/HImpG/VHImpG firing: Table 1 prints LUD, VHUD, MUD there
    assert missed == {5, 8, 11, 14}
    assert max(abs(errors[n]) for n in missed) == pytest.approx(0.6736, abs=1e-3)  # row 11


def test_the_two_shipped_models_differ_only_in_three_rules(default_model, table1_model):
    diff = {}
    for name in default_model.systems:
        a = default_model.system(name).rule_table()
        b = table1_model.system(name).rule_table()
        diff.update({(name, *k): (b[k], a[k]) for k in a if a[k] != b[k]})
    assert diff == {
        ("undesirability", "MImpG", "VHAG"): ("LUD", "VLUD"),
        ("undesirability", "HImpG", "VHAG"): ("VHUD", "VLUD"),
        ("undesirability", "VHImpG", "VHAG"): ("MUD", "VLUD"),
    }
