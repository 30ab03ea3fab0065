"""`eeec compare`: one row per run, a report computed from the rows, resume, bad input, a
controller that raises."""
from __future__ import annotations

import csv
import re
import subprocess
import sys

import pytest

from eeec import controller_registry
from eeec.controller import Decision
from sim_bench.studies.compare import CompareError, load_suite, run_compare
from sim_bench.studies.compare_report import write_report

pytestmark = pytest.mark.slow


def eeec(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "eeec.cli", *args], capture_output=True, text=True, timeout=900)


def rows(path) -> list[dict[str, str]]:
    return list(csv.DictReader(ln for ln in path.read_text().splitlines() if not ln.startswith("#")))


def test_compare_writes_rows_and_a_report_from_them_and_resumes(tmp_path):
    out = tmp_path / "cmp"
    args = ["compare", "--controllers", "eeec,aeb", "--scenarios", "ccrs", "--seeds", "1-3", "--jobs", "2",
            "--out", str(out), "--quiet"]
    p = eeec(*args)
    assert p.returncode == 0, p.stderr
    got = rows(out / "runs.csv")
    assert len(got) == 2 * 1 * 2 * 3            # controllers x scenarios x sonar conditions x seeds
    assert {(r["controller"], r["sonar"]) for r in got} == {(c, s) for c in ("eeec", "aeb")
                                                          for s in ("nominal", "noisy")}
    assert all(r["status"] == "ok" and r["mean_speed_mps"] for r in got)
    page = (out / "comparison.md").read_text()
    for c in ("eeec", "aeb"):
        for s in ("nominal", "noisy"):
            k = sum(int(r["collision"]) for r in got if r["controller"] == c and r["sonar"] == s)
            # the per-scenario table's collision cell is computed from these rows
            assert re.search(rf"\| `{c}` \| {k}/3 \(", page), (c, s, k)
    assert (out / "comparison-figures" / "pareto-rear-end.png").stat().st_size > 1000   # ccrs: rear-end
    assert (out / "comparison-figures" / "example-ccrs.png").exists()
    again = eeec(*args)
    assert again.returncode == 0 and "0 run now, 12 resumed" in again.stdout


class Exploding:
    name = "exploding"

    def reset(self) -> None:
        pass

    def step(self, percept, t) -> Decision:
        if t > 2.0:
            raise RuntimeError("controller bug")
        from eeec.controller import Command
        return Decision(Command(accel_mps2=0.0))


def test_a_controller_that_raises_is_that_runs_error_and_the_rest_goes_on(tmp_path, monkeypatch):
    monkeypatch.setitem(controller_registry.CONTROLLERS, "exploding",
                        controller_registry.ControllerSpec("exploding", "raises", lambda p, m, a: Exploding()))
    suite = load_suite().narrowed(controllers=["exploding", "idm"], scenarios=["ccrs"], sonar=["nominal"],
                                  seeds=[1, 2])
    res = run_compare(suite, tmp_path, jobs=1)
    by = {(r["controller"], r["seed"]): r for r in res.rows}
    assert by[("idm", 1)]["status"] == "ok" and by[("idm", 2)]["status"] == "ok"
    assert by[("exploding", 1)]["status"] == "error" and "controller bug" in by[("exploding", 1)]["error"]
    # its traceback is in the campaign journal, under the run's key
    from sim_bench.campaign import read_outcomes

    failed = read_outcomes(tmp_path / "runs.jsonl")["ccrs|nominal|exploding|1"]
    assert failed.status == "error" and "RuntimeError: controller bug" in failed.traceback
    write_report(res, tmp_path / "r.md")
    # the summary row: no ok runs to rate, and its two errors counted
    assert re.search(r"\| `exploding` \| - \|.*\| 2 \|", (tmp_path / "r.md").read_text())


def test_bad_input_names_what_is_wrong(tmp_path):
    p = eeec("compare", "--controllers", "eeec,pid", "--seeds", "1")
    assert p.returncode == 2 and "'pid'" in p.stderr
    p = eeec("compare", "--scenarios", "nowhere", "--seeds", "1")
    assert p.returncode == 2 and "'nowhere'" in p.stderr
    empty = tmp_path / "empty.toml"
    empty.write_text('controllers = ["idm"]\nscenarios = []\n')
    with pytest.raises(CompareError, match="empty suite"):
        load_suite(empty)
    bad = tmp_path / "bad.toml"
    bad.write_text('controllers = ["idm"]\n[sonar.noisy]\nghosts = 1\n[[scenarios]]\nid = "a"\nscenario = "pedestrian"\n')
    with pytest.raises(CompareError, match="sonar.noisy.ghosts"):
        load_suite(bad)
    params = tmp_path / "p.toml"
    params.write_text("delta = -1\n")
    p = eeec("compare", "--controllers", f"idm:{params}", "--seeds", "1", "--scenarios", "ccrs")
    assert p.returncode == 2 and "delta = -1" in p.stderr
    bad.write_text('controllers = ["idm"]\ntarget = { runs = 0, minutes = 5 }\n[[scenarios]]\nid = "a"\nscenario = "pedestrian"\n')
    with pytest.raises(CompareError, match=r"target = .*must be \{ runs = N > 0, minutes = M > 0 \}"):
        load_suite(bad)


def test_the_crossing_page_classes_collisions_and_sets_side_intrusion_against_the_paper_agent(tmp_path):
    """Seed 9106 of 6C (the issue's collision) and seed 3, every controller of the crossing suite:
    the page's class table and its on/off table are the rows' numbers."""
    import dataclasses

    from sim_bench.studies import collision_attribution

    suite = dataclasses.replace(load_suite("crossing").narrowed(scenarios=["6c_pedestrian"]), seeds=(3, 9106))
    res = run_compare(suite, tmp_path, jobs=2)
    assert all(r["status"] == "ok" for r in res.rows)
    by = {(r["controller"], r["seed"]): r for r in res.rows}
    assert by[("eeec", 9106)]["collision"] and not by[("eeec-side", 9106)]["collision"]
    cls = collision_attribution.classify(res.rows)
    assert cls[("6c_pedestrian", "nominal", 9106, "eeec")] in ("sensor-limited", "decision-limited")
    page = write_report(res, tmp_path / "crossing.md").read_text()
    on_off = next(ln for ln in page.splitlines() if ln.startswith("| 6c_pedestrian | nominal | 2 |"))
    # pairs, collisions off, collisions on, avoided only with it, hit only with it
    assert on_off.startswith("| 6c_pedestrian | nominal | 2 | 1 | 0 | 1 | 0 |"), on_off
    assert "## Side intrusion on and off" in page and "### The paper's 6 C over 2 seeds" in page
    assert (tmp_path / "crossing-figures" / "margins-6c_pedestrian-nominal.png").exists()
    # another comparison's rows (here: the same) shown beside, as docs/comparison.md shows docs/pedestrian's
    from sim_bench.studies.compare import load_result

    other = load_result(tmp_path)
    assert other.suite.name == "crossing" and other.suite.seeds == (3, 9106)
    page2 = write_report(res, tmp_path / "c2.md", also=[other]).read_text()
    assert "## The paper's 6 C over more seeds (suite `crossing`)" in page2
    with pytest.raises(CompareError, match="no runs.csv"):
        load_result(tmp_path / "nowhere")
