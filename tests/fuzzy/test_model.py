"""The shipped models as data: what they contain and how they serialise."""
from __future__ import annotations

import json

from eeec.fuzzy import SYSTEM_NAMES, load_model, model_path, parse_model, shipped_models

PAPER_TERMS = {
    "ImpGoal": ["VLImpG", "LImpG", "MImpG", "HImpG", "VHImpG"],
    "AchGoal": ["NAG", "LAG", "MAG", "HAG", "VHAG"],
    "Undesirability": ["VLUD", "LUD", "MUD", "HUD", "VHUD"],
    "Distance": ["VLD", "LD", "MD", "HD", "VHD"],
    "Speed": ["VLS", "LS", "MS", "HS", "VHS"],
    "Likelihood": ["VLLH", "LLH", "MLH", "HLH", "VHLH"],
    "SenseOfReality": ["VLSOR", "LSOR", "MSOR", "HSOR", "VHSOR"],
    # universe order: 0 = far away, 1 = touching
    "Proximity": ["NChance", "LChance", "MChance", "Going to", "About to"],
    "Ig": ["VLIG", "LIG", "MIG", "HIG", "VHIG"],
}


def test_shipped_models_are_package_data():
    assert {"eeec-table2", "paper-table1"} <= set(shipped_models())
    assert load_model().source == str(model_path("eeec-table2"))


def test_default_model_has_the_papers_systems_and_terms(default_model):
    assert tuple(default_model.systems) == SYSTEM_NAMES
    for system in default_model.systems.values():
        for var in (*system.inputs, system.output):
            assert list(var.term_names) == PAPER_TERMS[var.name]
            assert var.universe == (0.0, 1.0) and var.unit == "1"
            assert [(t.a, t.b, t.c) for t in var.terms] == [
                (p - 0.25, p, p + 0.25) for p in (0.0, 0.25, 0.5, 0.75, 1.0)]
        assert len(system.rules) == 25


def test_papers_rules_are_kept(default_model):
    lh = default_model.system("likelihood").rule_table()
    assert lh[("VLD", "VLS")] == "MLH" and lh[("VHD", "VHS")] == "MLH" and lh[("MD", "HS")] == "VHLH"
    ig = default_model.system("ig").rule_table()
    assert ig[("VHSOR", "About to")] == "VHIG" and ig[("VLSOR", "NChance")] == "VLIG"
    assert ig[("VHSOR", "NChance")] == "MIG"


def test_to_dict_is_json_and_round_trips(default_model, table1_model):
    for model in (default_model, table1_model):
        text = json.dumps(model.to_dict())
        assert parse_model(json.loads(text), source=model.source) == model
