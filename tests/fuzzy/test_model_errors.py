"""Bad model files are refused with a message naming where and what (system, variable/rule, value)."""
from __future__ import annotations

import pytest

from eeec.fuzzy import ModelError, load_model, model_path

RULE15 = '["MImpG", "VHAG", "VLUD"],'
RULE24 = '["VHImpG", "HAG", "HUD"],'
RULE25 = '["VHImpG", "VHAG", "VLUD"],'
MAG = '{ name = "MAG",  points = [ 0.25, 0.50, 0.75] }'
VHIMPG = '{ name = "VHImpG", points = [ 0.75, 1.00, 1.25] }'
LIMPG = '{ name = "LImpG",  points = [ 0.00, 0.25, 0.50] }'
UNIVERSE = "universe = [0.0, 1.0]"

CASES = {
    "unknown term in a rule": (
        [(RULE15, '["MImpG", "VHAGX", "VLUD"],')],
        ["system 'undesirability'", "rule 15", "unknown term 'VHAGX'", "variable 'AchGoal'",
         "NAG, LAG, MAG, HAG, VHAG"]),
    "unknown output term": (
        [(RULE15, '["MImpG", "VHAG", "VVLUD"],')],
        ["system 'undesirability'", "rule 15", "'VVLUD'", "variable 'Undesirability'"]),
    "triangle with a > b": (
        [(MAG, '{ name = "MAG", points = [0.6, 0.5, 0.75] }')],
        ["system 'undesirability'", "input 2 'AchGoal'", "term 'MAG'", "[0.6, 0.5, 0.75]", "a <= b <= c"]),
    "triangle with b > c": (
        [(MAG, '{ name = "MAG", points = [0.25, 0.8, 0.75] }')],
        ["input 2 'AchGoal'", "term 'MAG'", "[0.25, 0.8, 0.75]"]),
    "zero-width triangle": (
        [(MAG, '{ name = "MAG", points = [0.5, 0.5, 0.5] }')],
        ["term 'MAG'", "[0.5, 0.5, 0.5]", "a < c"]),
    "vertical side inside the universe": (
        [(MAG, '{ name = "MAG", points = [0.25, 0.5, 0.5] }')],
        ["input 2 'AchGoal'", "term 'MAG'", "vertical side at 0.5 inside the universe [0.0, 1.0]"]),
    "peak outside the universe": (
        [(VHIMPG, '{ name = "VHImpG", points = [0.75, 1.1, 1.25] }')],
        ["system 'undesirability'", "input 1 'ImpGoal'", "term 'VHImpG'", "peak 1.1", "universe [0.0, 1.0]"]),
    "terms out of universe order": (
        [(LIMPG, '{ name = "LImpG", points = [0.0, 0.6, 0.7] }')],
        ["input 1 'ImpGoal'", "term 'MImpG'", "peak 0.5", "previous term's peak 0.6"]),
    "gap between terms": (
        [(LIMPG, '{ name = "LImpG", points = [0.0, 0.25, 0.26] }'),
         ('{ name = "MImpG",  points = [ 0.25, 0.50, 0.75] }', '{ name = "MImpG", points = [0.3, 0.5, 0.75] }')],
        ["input 1 'ImpGoal'", "gap between terms 'LImpG' (ends at 0.26) and 'MImpG' (starts at 0.3)"]),
    "duplicate term name": (
        [(LIMPG, '{ name = "VLImpG", points = [0.0, 0.25, 0.5] }')],
        ["input 1 'ImpGoal'", "term 'VLImpG'", "duplicate term name"]),
    "missing rule": (
        [(RULE25, "")],
        ["system 'undesirability'", "missing rule for (VHImpG, VHAG)", "24 of 25", "ImpGoal x AchGoal"]),
    "duplicate rule": (
        [(RULE25, RULE24)],
        ["system 'undesirability'", "rule 25", "duplicate rule for (VHImpG, HAG)", "already given by rule 24"]),
    "rule with two terms": (
        [(RULE15, '["MImpG", "VHAG"],')],
        ["system 'undesirability'", "rule 15", "['MImpG', 'VHAG']",
         "[ImpGoal term, AchGoal term, Undesirability term]"]),
    "unknown system": (
        [("[systems.likelihood]\n", '[systems.fear]\ndescription = "x"\n\n[systems.likelihood]\n')],
        ["unknown system 'fear'", "undesirability, likelihood, ig"]),
    "wrong format_version": (
        [("format_version = 1", "format_version = 2")],
        ["format_version = 2", "not supported", "reads 1"]),
    "universe with lo >= hi": (
        [(UNIVERSE, "universe = [1.0, 0.0]")],
        ["system 'undesirability'", "input 1 'ImpGoal'", "universe [1.0, 0.0] is empty"]),
    "universe not a pair": (
        [(UNIVERSE, "universe = [0.0]")],
        ["input 1 'ImpGoal'", "universe must be [lo, hi]", "[0.0]"]),
    "universe not numbers": (
        [(UNIVERSE, 'universe = [0.0, "one"]')],
        ["input 1 'ImpGoal'", "universe", "must be a finite number", "'one'"]),
    "resolution not dividing the universe": (
        [("resolution = 0.01", "resolution = 0.03")],
        ["input 1 'ImpGoal'", "resolution 0.03 does not divide the universe [0.0, 1.0]"]),
    "non-positive resolution": (
        [("resolution = 0.01", "resolution = 0")],
        ["input 1 'ImpGoal'", "resolution 0.0 must be > 0"]),
    "misspelt key": (
        [('unit = "1"', 'units = "1"')],
        ["input 1 'ImpGoal'", "unknown key 'units'"]),
    "missing key": (
        [("resolution = 0.01\n", "")],
        ["input 1 'ImpGoal'", "missing key 'resolution'"]),
}


@pytest.mark.parametrize("edits,expected", CASES.values(), ids=CASES.keys())
def test_bad_model_file_is_refused_with_a_precise_message(write_model, edits, expected):
    path = write_model(*edits)
    with pytest.raises(ModelError) as err:
        load_model(path)
    message = str(err.value)
    assert message.startswith(f"{path}: ")
    for part in expected:
        assert part in message, f"{part!r} not in {message!r}"


def test_missing_system_is_refused(tmp_path):
    text = model_path().read_text()
    path = tmp_path / "no-ig.toml"
    path.write_text(text[: text.index("[systems.ig]")])
    with pytest.raises(ModelError, match=r"no-ig.toml: missing system 'ig'"):
        load_model(path)


def test_not_toml_is_refused(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("format_version = 1\nname = [unclosed\n")
    with pytest.raises(ModelError, match=r"model file .*broken.toml: not valid TOML"):
        load_model(path)


def test_missing_file_is_refused(tmp_path):
    with pytest.raises(ModelError, match=r"model file .*nowhere.toml: no such file"):
        load_model(tmp_path / "nowhere.toml")


def test_model_error_is_a_value_error():
    assert issubclass(ModelError, ValueError)
