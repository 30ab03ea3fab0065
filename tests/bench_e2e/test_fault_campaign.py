"""The fault campaign (`eeec faults`) on a small sample: every row a user counts on is there and
means what the page says, and the page is computed from the rows."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from sim_bench import faults as F
from sim_bench.faults_report import headline, report

pytestmark = pytest.mark.slow


def _spec(kind, value=0.0):
    return next(s for s in F.CAMPAIGN if s.kind == kind and (not value or s.value == value))


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    out = tmp_path_factory.mktemp("faults")
    specs = [_spec("close_thalamus"), _spec("sigkill_daemon"), _spec("reset_motor"), _spec("corrupt", 0.001),
             _spec("garbage"), _spec("sonar_dead"), _spec("encoder_lost"), _spec("reorder")]
    tasks = F.tasks_for([1, 2], ["stationary_hazard_10m", "leader_aggressive"], specs)
    rows = F.run_campaign(tasks, out, jobs=2)
    return out, tasks, F.attribute(rows)


def test_every_task_has_a_row_and_a_rerun_resumes_without_running_again(sample):
    out, tasks, rows = sample
    assert len(rows) == len(tasks) and all(r["status"] == "ok" for r in rows)
    again = F.run_campaign(tasks, out, jobs=1, progress=lambda n, total: pytest.fail("ran again"))
    assert len(again) == len(tasks)


def test_the_safety_reactions_hold(sample):
    _, _, rows = sample
    faulted = [r for r in rows if r["kind"] != "none"]
    assert all(r["unsafe_steps"] == 0 for r in faulted)
    assert not [r for r in faulted if r["attributable"]]
    by = {}
    for r in faulted:
        by.setdefault(r["kind"], []).append(r)
    # a lost link brakes at once; a dead daemon within the firmware's 250 ms command timeout
    assert max(r["fault_to_brake_s"] for r in by["close_thalamus"]) < 0.05
    assert max(r["fault_to_brake_s"] for r in by["sigkill_daemon"]) <= 0.250 + 0.005
    assert max(r["fault_to_brake_s"] for r in by["reset_motor"]) < 0.05
    # a dead front sonar: braked, after the median and sonar_loss_s (the page says why it is slower)
    assert all(r["fault_to_brake_s"] is not None and r["fault_to_brake_s"] < 0.6 for r in by["sonar_dead"])
    # faults the system rides through: no safety stop, no failsafe trip
    for kind in ("corrupt", "garbage", "reorder"):
        assert sum(r["false_brake"] for r in by[kind]) == 0, kind
    assert all(r["lost_log_rows"] == 0 for r in faulted)


def test_the_page_is_computed_from_the_rows(sample):
    _, _, rows = sample
    page = report(rows, [], "eeec faults --test", [1, 2])
    h = headline(rows)
    assert f"{h['attributable']} in {h['runs']:,} fault runs" in page
    assert ("**met**" if h["goal_unsafe"] else "**missed**") in page
    for label in {r["fault"] for r in rows if r["kind"] != "none"}:
        assert f"| {label} |" in page
    # a changed row changes the page
    worse = [dict(r, unsafe_steps=5) if r["kind"] == "sigkill_daemon" and r["seed"] == 1 else r for r in rows]
    assert "**missed**" in report(worse, [], "x", [1, 2]).split("## Per fault kind")[0]


def test_bad_input_is_refused_with_a_clear_message(tmp_path):
    p = subprocess.run([sys.executable, "-m", "eeec.cli", "faults", "--kinds", "gremlins", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "gremlins" in p.stderr and "close_thalamus" in p.stderr
    p = subprocess.run([sys.executable, "-m", "eeec.cli", "faults", "--seeds", "5-1", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "--seeds" in p.stderr or "5-1" in p.stderr


def test_a_killed_campaign_keeps_its_rows(tmp_path):
    # a row cut short by a kill is dropped, the rows before it stand
    path = tmp_path / "runs.jsonl"
    path.write_text(json.dumps({"variant": "default", "fault": "x", "scenario": "s", "seed": 1}) + "\n{\"vari")
    assert len(F.load_rows(path)) == 1
