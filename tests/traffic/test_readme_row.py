"""The README's traffic row is made from the traffic study's rows (issue 22 part 6): the README said
EEEC "passes the leader's drop on unchanged" while traffic.md showed it string-unstable."""
from __future__ import annotations

import json
import pathlib

import pytest

from sim_bench.traffic.readme import readme_row, string_stability, update_readme

REPO = pathlib.Path(__file__).resolve().parents[2]


def _platoon(controller, step, amp, seed):
    return {"scenario": "platoon", "controller": controller, "penetration": 1.0, "seed": seed, "wall_s": 30.0,
            "collisions": 0, "collisions_controlled": 0, "throughput_veh_h": 1000.0, "speed_var_m2ps2": 1.0,
            "platoon": {"max_step_ratio": step, "amplification_last": amp}}


def test_a_string_unstable_platoon_is_called_so_and_a_stable_one_stable():
    rows = [_platoon("eeec", 1.39, 0.99, s) for s in (1, 2, 3)] + [_platoon("sumo:CACC", 1.0, 0.26, s)
                                                                    for s in (1, 2, 3)]
    row = readme_row(rows)
    assert "EEEC string-unstable (0 of 3 runs stable, max step ratio 1.39" in row
    assert "unchanged" not in row and "SUMO's CACC 3/3 stable, 0.26x" in row
    assert string_stability(rows[:3]) == (0, 3, pytest.approx(1.39), pytest.approx(0.99))
    # the same rows with the steps under the bound: the sentence changes with them
    stable = [_platoon("eeec", 1.0, 0.5, s) for s in (1, 2, 3)]
    assert "EEEC string-stable (3 of 3 runs stable" in readme_row(stable)
    mixed = [_platoon("eeec", 1.0, 0.5, 1), _platoon("eeec", 1.2, 0.5, 2)]
    assert "EEEC string-stable in 1 of 2 runs" in readme_row(mixed)


def test_the_row_replaces_the_readmes_and_a_readme_without_it_is_refused(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("| a | b |\n| the traffic study (`eeec sumo --report`, old) | typed by hand |\n| c | d |\n")
    row = readme_row([_platoon("eeec", 1.39, 0.99, 1)])
    update_readme(readme, row)
    assert readme.read_text().splitlines() == ["| a | b |", row, "| c | d |"]
    (tmp_path / "other.md").write_text("# nothing here\n")
    with pytest.raises(ValueError, match="other.md: no row starting"):
        update_readme(tmp_path / "other.md", row)


def test_the_readmes_traffic_row_is_the_one_the_pages_rows_give():
    """README.md's row, as committed, is readme_row of the rows docs/traffic.md shows."""
    lines = [json.loads(ln) for ln in (REPO / "docs" / "traffic" / "runs.jsonl").read_text().splitlines() if ln]
    rows = [ln["row"] if "row" in ln else ln for ln in lines if ln.get("status", "ok") == "ok" and
            ("row" in ln or "scenario" in ln)]
    t2 = json.loads((REPO / "docs" / "traffic" / "type2.json").read_text())
    readme = (REPO / "README.md").read_text().splitlines()
    assert readme_row(rows, t2, 2) in readme
