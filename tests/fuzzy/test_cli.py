"""`eeec fis show` and `eeec fis eval`."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from eeec.fuzzy import make_engine, parse_model
from eeec.fuzzy.cli import main


def _rule_row(out: str, term: str) -> list[str]:
    """The rule-matrix row of `term` (its term-listing line has a=, b=, c=)."""
    return next(line.split() for line in out.splitlines() if line.split()[:1] == [term] and "a=" not in line)


def test_show_prints_systems_terms_and_rule_matrix(capsys):
    assert main(["show"]) == 0
    out = capsys.readouterr().out
    assert "model eeec-table2" in out
    for header in ("system undesirability: ImpGoal, AchGoal -> Undesirability",
                   "system likelihood: Distance, Speed -> Likelihood",
                   "system ig: SenseOfReality, Proximity -> Ig"):
        assert header in out
    assert "About to" in out and "a=0.75" in out
    # rule matrix row of the changed rules: HImpG x VHAG is VLUD in the default model
    assert _rule_row(out, "HImpG") == ["HImpG", "VHUD", "HUD", "HUD", "MUD", "VLUD"]


def test_show_json_is_the_model(capsys, default_model):
    assert main(["show", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["name"] == "eeec-table2" and data["format_version"] == 1
    assert parse_model(data, source=default_model.source) == default_model


def test_show_other_model(capsys):
    from eeec.fuzzy import model_path
    assert main(["show", "--model", str(model_path("paper-table1"))]) == 0
    assert _rule_row(capsys.readouterr().out, "HImpG")[-1] == "VHUD"


@pytest.mark.parametrize("backend", ["fast", "skfuzzy"])
def test_eval_prints_the_crisp_output(capsys, backend, default_model):
    assert main(["eval", "undesirability", "0.1", "0.5", "--backend", backend]) == 0
    assert capsys.readouterr().out.strip() == "0.250000"
    assert main(["eval", "likelihood", "0.2", "0.8", "--backend", backend]) == 0
    want = make_engine(default_model).evaluate("likelihood", 0.2, 0.8)
    assert float(capsys.readouterr().out) == pytest.approx(want, abs=1e-6)


def test_eval_unknown_system_exits_2(capsys):
    assert main(["eval", "fear", "0.1", "0.5"]) == 2
    err = capsys.readouterr().err
    assert "unknown system 'fear'" in err and "Traceback" not in err


@pytest.mark.parametrize("command", [["show"], ["eval", "ig", "0.5", "0.5"]])
def test_bad_model_file_exits_2_naming_the_problem(capsys, write_model, command):
    path = write_model(('["MImpG", "VHAG", "VLUD"],', '["MImpG", "VHAGX", "VLUD"],'))
    assert main([*command, "--model", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "rule 15" in err and "'VHAGX'" in err and "Traceback" not in err


def test_eeec_command_runs_fis_without_traceback(tmp_path):
    ok = subprocess.run([sys.executable, "-m", "eeec.cli", "fis", "eval", "ig", "1.0", "1.0"],
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert float(ok.stdout) == pytest.approx(11 / 12, abs=1e-6)
    bad = subprocess.run([sys.executable, "-m", "eeec.cli", "fis", "show", "--model", str(tmp_path / "none.toml")],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2
    assert "none.toml: no such file" in bad.stderr and "Traceback" not in bad.stderr
