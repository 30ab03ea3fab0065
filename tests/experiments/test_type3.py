"""Type 3 through the full stack on the bench (board emulations, real daemon), reduced runs."""
from __future__ import annotations

import csv
import json

import pytest

from eeec.amygdala.config import load_config
from sim_bench.studies.type3 import level_climb_monotone, periods

pytestmark = pytest.mark.slow


def _summary(out):
    with (out / "summary.csv").open() as fh:
        return list(csv.DictReader(fh))


def test_level_climb_monotone():
    assert level_climb_monotone([0, 0, 2, 3, 3, 2, 1])          # climbs, then falls after the peak
    assert level_climb_monotone([0, 3, 2])
    assert not level_climb_monotone([0, 2, 1, 3])               # stepped down before the peak
    assert level_climb_monotone([])


def test_periods_of_a_flag():
    rows = [dict(t_s=t, f=f) for t, f in [(0, 0), (1, 1), (2, 1), (3, 0), (4, 1)]]
    assert periods(rows, "f") == [(1, 3), (4, 4)]


def test_type3a_fear_climbs_in_order_and_no_collision(tmp_path, run_experiment):
    out = run_experiment("type3a", tmp_path, "--reps", "1", "--seed", "1")
    (run,) = _summary(out)
    assert run["collision"] == "0"
    assert run["level_climb_monotone"] == "1"
    # fear rose to the brake level before the hazard and the ego stopped short of it
    assert run["peak_level"] in ("High", "Very High")
    assert 0.0 < float(run["stop_gap_m"]) < float(run["initial_distance_m"])
    assert float(run["gap_at_very_low_m"]) >= float(run["gap_at_medium_m"]) >= float(run["gap_at_high_m"])
    with (out / "ticks.csv").open() as fh:
        ticks = list(csv.DictReader(fh))
    assert len(ticks) > 100 and {t["level_name"] for t in ticks} >= {"Very Low", "High"}
    report = (out / "report.md").read_text()
    # the table's gaps are the summary's, formatted as the page formats them
    row = next(ln for ln in report.splitlines() if ln.startswith(f"| {run['rep']} | {run['seed']} |"))
    for key in ("gap_at_low_m", "gap_at_medium_m", "stop_gap_m"):
        assert f" {float(run[key]):.2f} |" in row, (key, row)
    # the by-value sentence is the runs' peak fear and where it was reached
    assert f"peak fear {float(run['peak_fear']):.2f}-{float(run['peak_fear']):.2f}" in report
    assert f"gaps of {float(run['gap_at_peak_fear_m']):.2f}-{float(run['gap_at_peak_fear_m']):.2f} m" in report
    # the paper's row comes from paper.py, and claims no collision figure the paper does not give
    from sim_bench.studies import paper

    paper_row = next(ln for ln in report.splitlines() if ln.startswith("| paper |"))
    assert "not reported" in paper_row
    assert f"| {paper.TYPE3A_START_GAP_M[0]:g}-{paper.TYPE3A_START_GAP_M[1]:g} |" in paper_row
    assert (out / "fear_distance_vs_time.png").stat().st_size > 10_000


def test_type3b_learns_the_aggressive_leader_and_not_the_calm_one(tmp_path, run_experiment):
    """The distinction the page claims, over three repetitions per leader: aggressive runs learn,
    calm runs never do. Since issue 21 (no_target kept as unknown, the worst plausible speed when the
    encoder is silent) the agent keeps more distance (min gap 1.58-1.67 m against 1.29-1.41 m before)
    and sees fewer High<->Medium switches: at seed 1, 1 of 3 aggressive runs learns (3 of 3 before);
    docs/results.md still shows the older numbers until it is regenerated (session note)."""
    out = run_experiment("type3b", tmp_path, "--reps", "3", "--seed", "1", "--jobs", "2")
    runs = _summary(out)
    by = {arm: [r for r in runs if r["arm"] == arm] for arm in ("aggressive", "non-aggressive")}
    assert len(by["aggressive"]) == 3 and len(by["non-aggressive"]) == 3
    threshold = load_config().learning.switch_threshold
    learned = [r for r in by["aggressive"] if int(r["learned_periods"]) >= 1]
    assert learned, by["aggressive"]
    assert all(int(r["high_medium_switches"]) >= threshold for r in learned), learned
    # the aggressive leader makes more High<->Medium switches than the calm one, run for run summed
    assert sum(int(r["high_medium_switches"]) for r in by["aggressive"]) > \
        sum(int(r["high_medium_switches"]) for r in by["non-aggressive"])
    for r in by["non-aggressive"]:
        assert int(r["learned_periods"]) == 0, r
    assert all(r["collision"] == "0" for r in runs)
    headline = json.loads((out / "headline.json").read_text())
    assert headline["aggressive_runs_with_learned_period"] == len(learned)
    assert headline["non_aggressive_runs_with_learned_period"] == 0
    assert (out / "aggressive_timeline.png").exists() and (out / "non-aggressive_timeline.png").exists()


def test_type3c_brakes_for_the_pedestrian(tmp_path, run_experiment):
    out = run_experiment("type3c", tmp_path, "--reps", "1", "--seed", "1", "--wide-seeds", "0")
    (run,) = _summary(out)
    assert run["collision"] == "0"
    assert run["brake_command_delay_s"] != "", run
    assert 0.0 <= float(run["brake_command_delay_s"]) < 1.0     # from stepping out, sensing included
    assert float(run["standstill_delay_s"]) < 3.0
    assert float(run["stopping_margin_m"]) > 0.0
    headline = json.loads((out / "headline.json").read_text())
    assert headline["runs_braking"] == 1


@pytest.mark.hil
def test_type3c_with_hil_runs_the_real_firmware(tmp_path, run_experiment, firmware_elves, avr_harness):
    out = run_experiment("type3c", tmp_path, "--reps", "1", "--seed", "1", "--hil")
    (run,) = _summary(out)
    assert run["mode"] == "hil" and run["clock"] == "virtual"
    assert run["collision"] == "0" and float(run["stopping_margin_m"]) > 0.0
    assert 0.0 <= float(run["brake_command_delay_s"]) < 1.0


@pytest.mark.hil
def test_type3c_realtime_hil_path_still_runs_the_paced_firmware(tmp_path, run_experiment, firmware_elves,
                                                                avr_harness):
    out = run_experiment("type3c", tmp_path, "--reps", "1", "--seed", "1", "--hil", "--realtime")
    (run,) = _summary(out)
    assert run["mode"] == "hil" and run["clock"] == "real"
    assert run["collision"] == "0" and float(run["stopping_margin_m"]) > 0.0
    assert "--realtime" in (out / "report.md").read_text()


def test_type3c_wide_sweep_classes_every_collision_and_the_page_says_what_the_rows_say(tmp_path, run_experiment):
    """--wide-seeds N: seeds 1..N of the agent and both oracles; the report's class table is
    computed from the sweep's rows, and a changed row changes the page."""
    import csv

    from sim_bench.studies import collision_attribution
    from sim_bench.studies.compare import _read_rows

    out = run_experiment("type3c", tmp_path, "--reps", "1", "--seed", "1", "--wide-seeds", "6", "--jobs", "2")
    _, rows = _read_rows(out / "wide" / "runs.csv")
    assert {(r["controller"], int(r["seed"])) for r in rows} == {
        (c, s) for c in ("eeec", "oracle-physical", "oracle-sensor-bound") for s in range(1, 7)}
    headline = json.loads((out / "headline.json").read_text())
    cells = collision_attribution.class_cells(rows, "6c_pedestrian", "nominal", ["eeec", "oracle-physical", "oracle-sensor-bound"])
    for c, cell in cells.items():
        assert headline["wide"][c]["collisions"] == cell["collisions"]
        assert cell["collisions"] == sum(cell[k] for k in collision_attribution.CLASSES) + cell["unclassified"]
    # the physical oracle is the limit: nothing it avoids is unavoidable for another controller
    assert cells["eeec"]["unavoidable"] <= cells["oracle-physical"]["collisions"]
    report = (out / "report.md").read_text()
    line = next(ln for ln in report.splitlines() if ln.startswith("| seeds 1-6 | `eeec` |"))
    assert f"| {cells['eeec']['runs']} | {cells['eeec']['collisions']}/6 " in line
    assert (out / "wide_margins.png").exists()
    # the page is computed: one eeec row turned into a collision shows up in the section
    flipped = [dict(r) for r in rows]
    for r in flipped:
        if r["controller"] == "eeec" and not int(r["collision"]):
            r.update(collision=1, impact_speed_mps=1.0, min_gap_m=0.0)
            break
    before = collision_attribution.section(rows, "6c_pedestrian", "nominal", ["eeec"], list(range(1, 7)))
    after = collision_attribution.section(flipped, "6c_pedestrian", "nominal", ["eeec"], list(range(1, 7)))
    assert before != after


def test_the_same_seed_writes_the_same_report(tmp_path, run_experiment):
    """Virtual time: a rerun with the same seed gives the same report, byte for byte, but for the
    wall-time line at its end (which the results page does not carry)."""
    a = run_experiment("type3a", tmp_path / "a", "--reps", "2", "--seed", "5", "--jobs", "2")
    b = run_experiment("type3a", tmp_path / "b", "--reps", "2", "--seed", "5", "--jobs", "1")

    def body(out):
        text = (out / "report.md").read_text().replace(str(out.parent), "OUT")
        return [ln for ln in text.splitlines() if not ln.startswith("Wall time:") and "--out" not in ln]
    assert body(a) == body(b)
    assert (a / "summary.csv").read_bytes() == (b / "summary.csv").read_bytes()
    assert (a / "fear_vs_distance.png").read_bytes() == (b / "fear_vs_distance.png").read_bytes()
