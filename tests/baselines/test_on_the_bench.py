"""Every controller drives the real bench through the one plug point; the log and the summary
carry what each controller is, and EEEC's items only for EEEC."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from eeec.runlog import EEEC_COLUMNS, read_log
from sim_bench.bench import run_bench
from sim_bench.bench_options import BenchOptions
from sim_bench.summary import EEEC_SUMMARY_KEYS

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("controller", ["idm", "acc", "aeb", "acc-aeb", "fuzzy-ttc"])
def test_a_baseline_stops_for_the_hazard_and_logs_its_own_columns(tmp_path, controller):
    res = run_bench(BenchOptions("stationary_hazard_10m", seed=1, duration_s=12.0, out_dir=tmp_path, plots=False,
                                 controller=controller))
    s = res.summary
    # ACC's gap-closing law (acc-aeb) ends the run still closing in on its standstill gap, slowly
    assert not s["collision"] and s["final_speed_mps"] < (0.2 if controller == "acc-aeb" else 0.1)
    if controller == "acc-aeb":
        assert s["min_gap_m"] > 0.5
    assert s["controller"] == controller
    assert not any(k in s for k in EEEC_SUMMARY_KEYS)
    log = read_log(res.log_path)
    assert log.meta["controller"] == controller
    assert not any(log.has(c) for c in EEEC_COLUMNS)
    assert log.has("accel_cmd_mps2") and log.has("ctrl_state")
    gaps = log.column("gap_m")
    # numbers, read back as numbers (0 is an object in the sonar's blind zone: too_close)
    assert (gaps[~(gaps != gaps)] >= 0).all() and (gaps[~(gaps != gaps)] > 0).any()
    assert len(log.ticks) > 300


def test_eeec_keeps_its_fear_columns_and_summary_items(tmp_path):
    res = run_bench(BenchOptions("stationary_hazard_10m", seed=1, duration_s=6.0, out_dir=tmp_path, plots=False,
                                 controller="eeec-table1"))
    assert all(k in res.summary for k in EEEC_SUMMARY_KEYS)
    log = read_log(res.log_path)
    assert all(log.has(c) for c in EEEC_COLUMNS)
    assert log.meta["controller"] == "eeec-table1"


def test_cli_runs_a_baseline_and_its_json_has_no_fear_keys(tmp_path):
    p = subprocess.run([sys.executable, "-m", "eeec.cli", "bench", "comparison/ccrs", "--seed", "3", "--controller",
                        "acc", "--json", "--no-plots", "--out", str(tmp_path)], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["controller"] == "acc" and "time_at_level_s" not in s and s["collision"] in (True, False)


def test_approach_takes_a_controller():
    p = subprocess.run([sys.executable, "-m", "eeec.cli", "approach", "--controller", "aeb", "--every", "0.5"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode in (0, 1), p.stderr
    assert p.stdout.startswith("# aeb approaching")


def test_a_baseline_run_has_no_fear_plots(tmp_path):
    res = run_bench(BenchOptions("comparison/ccrs", seed=2, out_dir=tmp_path, controller="idm"))
    names = {p.name for p in res.plots}
    assert {"distance.png", "speed.png", "overview.png"} <= names and not names & {"fear.png", "rule.png"}


def test_type3_experiments_take_a_controller_and_type1_refuses_one(tmp_path):
    p = subprocess.run([sys.executable, "-m", "eeec.cli", "experiment", "type3c", "--controller", "aeb", "--reps", "1",
                        "--wide-seeds", "0", "--jobs", "1", "--out", str(tmp_path), "--no-progress"], capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    assert "--controller aeb" in (tmp_path / "type3c" / "report.md").read_text()
    p = subprocess.run([sys.executable, "-m", "eeec.cli", "experiment", "type1", "--controller", "aeb", "--out",
                        str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "type1" in p.stderr
