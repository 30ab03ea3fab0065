"""`eeec compare --envelope on,off` on the real bench: two seeds of one scenario with the motor
board's envelope on and off. Each row says its side; the envelope-off runs have no envelope clip
at all (the host alone), the envelope-on runs count the motor board's clips; the page sets the
two sides against each other."""
from __future__ import annotations

import subprocess
import sys

import pytest

from sim_bench.campaign import read_outcomes
from sim_bench.studies.compare import load_result, load_suite, run_compare
from sim_bench.studies.compare_report import write_report

pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]

CONTROLLER, SCENARIO = "acc", "6c_pedestrian"     # a pair where the envelope brakes on both seeds


def test_a_comparison_on_and_off_has_rows_of_each_side_and_the_off_side_uses_no_envelope(tmp_path):
    suite = load_suite().narrowed(controllers=[CONTROLLER], scenarios=[SCENARIO], sonar=["nominal"], seeds=[1, 2],
                                  envelope=["on", "off"])
    res = run_compare(suite, tmp_path, jobs=2)
    assert all(r["status"] == "ok" for r in res.rows), [r["error"] for r in res.rows]
    by = {(r["envelope"], r["seed"]): r for r in res.rows}
    assert sorted(by) == [("off", 1), ("off", 2), ("on", 1), ("on", 2)]
    for seed in (1, 2):
        on, off = by[("on", seed)], by[("off", seed)]
        # the host alone: the motor board's envelope never clipped a command
        assert off["envelope_clips"] == 0 and off["envelope_brakes"] == 0, off
        assert on["envelope_clips"] is not None and on["envelope_brakes"] is not None
    # the envelope acted on the shipped side (its counts are the motor board's, not a constant 0)
    assert sum(by[("on", s)]["envelope_brakes"] for s in (1, 2)) > 0, [by[("on", s)] for s in (1, 2)]
    keys = set(read_outcomes(tmp_path / "runs.jsonl"))
    assert f"{SCENARIO}|nominal|{CONTROLLER}|1" in keys and f"{SCENARIO}|nominal|{CONTROLLER}|1|envelope=off" in keys
    back = load_result(tmp_path)
    assert [(r["envelope"], r["seed"], r["envelope_brakes"]) for r in back.rows] == \
        [(r["envelope"], r["seed"], r["envelope_brakes"]) for r in res.rows]
    page = write_report(res, tmp_path / "page.md").read_text()
    env = page.split("### The envelope on and off")[1]
    assert f"| `{CONTROLLER}` | 2 |" in env.split("\n## ")[0]


def test_the_cli_refuses_a_bad_envelope_side_by_name(tmp_path):
    p = subprocess.run([sys.executable, "-m", "eeec.cli", "compare", "--envelope", "maybe", "--seeds", "1"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "--envelope 'maybe': must be on or off" in p.stderr


def test_the_cli_refuses_envelope_off_seeds_without_the_off_side(tmp_path):
    p = subprocess.run([sys.executable, "-m", "eeec.cli", "compare", "--envelope-off-seeds", "1-5", "--seeds", "1"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "--envelope-off-seeds: the envelope-off side does not run (--envelope on)" in p.stderr
