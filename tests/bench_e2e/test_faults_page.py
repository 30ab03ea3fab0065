"""The fault campaign's library parts the CLI calls: kinds chosen by name, the README's row."""
from __future__ import annotations

import pytest

from sim_bench.studies import faults as F
from sim_bench.studies.faults_report import update_readme


def test_select_specs_by_kind_and_refuses_an_unknown_one():
    specs, mis = F.select_specs(["corrupt"], misconfig=True)
    assert specs and {s.kind for s in specs} == {"corrupt"}
    assert mis == []                                   # misconfig not asked for by name
    _, mis = F.select_specs(["corrupt", "misconfig"], misconfig=True)
    assert mis == list(F.misconfig_specs())
    with pytest.raises(ValueError, match="gremlins.*known:.*corrupt"):
        F.select_specs(["gremlins"], misconfig=False)


def test_select_specs_by_kind_and_value():
    specs, _ = F.select_specs(["corrupt@0.01", "burst_loss@0.2", "reorder"], misconfig=False)
    assert [(s.kind, s.value) for s in specs] == [("corrupt", 0.01), ("burst_loss", 0.2), ("reorder", 0.05)]
    both, _ = F.select_specs(["burst_loss@1", "burst_loss@0.2"], misconfig=False)
    assert {s.value for s in both} == {0.2, 1.0}
    with pytest.raises(ValueError, match=r"corrupt@0.02: not in the campaign \(its values: corrupt@0.001, corrupt@0.01"):
        F.select_specs(["corrupt@0.02"], misconfig=False)
    with pytest.raises(ValueError, match="'corrupt@x': the value after @ must be a number"):
        F.select_specs(["corrupt@x"], misconfig=False)


def test_update_readme_replaces_the_row_or_adds_it_before_the_sumo_row(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("| a | b |\n| fault campaign (`eeec faults`, old) | 1 |\n| our IDM / ACC against SUMO | x |\n")
    update_readme(readme, "| fault campaign (`eeec faults`, new) | 2 |")
    assert readme.read_text() == ("| a | b |\n| fault campaign (`eeec faults`, new) | 2 |\n"
                                  "| our IDM / ACC against SUMO | x |\n")
    readme.write_text("| a | b |\n| our IDM / ACC against SUMO | x |\n")
    update_readme(readme, "| fault campaign (`eeec faults`, new) | 2 |")
    assert readme.read_text() == "| a | b |\n| fault campaign (`eeec faults`, new) | 2 |\n| our IDM / ACC against SUMO | x |\n"
