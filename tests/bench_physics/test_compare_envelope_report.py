"""docs/comparison.md with the motor board's envelope on and off (hand-built rows, no bench runs):
the tables stay on the shipped system, and each domain's "The envelope on and off" sets each
controller against itself run for run, says where the envelope saves it and where it costs
speed, and leaves out, with the reason, a controller it cannot judge."""
from __future__ import annotations

import re

import pytest

from sim_bench.campaign.provenance import Provenance
from sim_bench.metrics import METRIC_FIELDS
from sim_bench.studies.compare import CompareError, CompareResult, Suite, SuiteScenario, scenario_for
from sim_bench.studies.compare_report import write_report

REAR, CROSS = SuiteScenario("ccrs", "comparison/ccrs"), SuiteScenario("cpna_25", "comparison/cpna_25")
ORACLE = "oracle-physical"


def row(controller, seed, side, scenario="ccrs", collision=0, speed=1.0, impact=None, hard=0, brake=None, stops=0,
        env_brakes=0):
    r = {k: None for k in METRIC_FIELDS}
    r.update(scenario=scenario, sonar="nominal", envelope=side, controller=controller, seed=seed, status="ok",
             error=None, collision=collision, impact_speed_mps=impact, impact_object="target" if collision else None,
             mean_speed_mps=speed, approach_speed_mps=2.0, hard_brakes=hard, first_brake_t_s=brake,
             emergency_stops=stops, distance_m=speed * scenario_for(REAR if scenario == "ccrs" else CROSS, {}).duration_s, comfort_violation_s=0.0, min_gap_m=None if collision else 0.5,
             envelope_clips=env_brakes, envelope_brakes=env_brakes)
    return r


def page_of(tmp_path, controllers, rows, name="page.md"):
    suite = Suite("hand", "hand-built", tuple(controllers), (1, 2), {"nominal": {}}, (REAR, CROSS),
                  envelope=("on", "off"))
    res = CompareResult(suite, tmp_path / "runs.csv", rows, provenance=Provenance("0123456789ab", "sha256:" + "ab" * 32))
    return write_report(res, tmp_path / name).read_text()


def section(page: str, title_start: str, level: str = "##") -> str:
    i = page.index(f"{level} {title_start}")
    j = page.find(f"\n{level} ", i + len(level) + 1)
    return page[i:] if j < 0 else page[i:j]


def rows_of_a_rear_end_domain():
    """eeec: the envelope avoids its seed-1 collision and costs it speed (1.0 against 1.2 m/s), a hard
    brake where nothing needed one; aeb: the same either way; the physical oracle never braked without
    the envelope, and with it braked on seed 1; idm ran with the envelope on only."""
    rows = []
    for s in (1, 2):
        rows.append(row("eeec", s, "on", speed=1.0, hard=int(s == 1), brake=2.0 if s == 1 else None,
                        stops=int(s == 1), env_brakes=int(s == 1)))
        rows.append(row("eeec", s, "off", speed=1.2, collision=int(s == 1), impact=1.5 if s == 1 else None))
        rows.append(row("aeb", s, "on", speed=1.0 - 0.004 * s))
        rows.append(row("aeb", s, "off", speed=1.0))
        rows.append(row(ORACLE, s, "on", brake=1.0 if s == 1 else None, env_brakes=int(s == 1)))
        rows.append(row(ORACLE, s, "off"))
        rows.append(row("idm", s, "on"))
    return rows


def test_the_tables_are_the_shipped_system_and_the_envelope_section_its_runs_against_the_host_alone(tmp_path):
    page = page_of(tmp_path, ("eeec", "aeb", "idm", ORACLE), rows_of_a_rear_end_domain())
    assert "Every table below is of the shipped system: the motor board's safety envelope on." in page
    rear = section(page, "Rear-end")
    safety = rear.split("### nominal sonar: safety and severity")[1].split("###")[0]
    # the domain's table counts the envelope-on runs alone: eeec 0 of 2, not 1 of 4
    assert re.search(r"\| `eeec` \| 0/2 \(0\.0 %", safety) and not re.search(r"\| `eeec` \| \d/4 ", page)
    env = section(rear, "The envelope on and off", "###")
    # pairs, on (rate, CI), off, avoided / hit, impact, progress, nuisance (against the oracle off), stops, braked
    line = next(ln for ln in env.splitlines() if ln.startswith("| `eeec` |"))
    assert re.match(r"\| `eeec` \| 2 \| 0/2 \(0\.0 %, 0\.0-\d+\.\d\) \| 1/2 \(50\.0 %, [\d.]+-[\d.]+\) \| 1 / 0 \| "
                    r"- / 1\.50 \| 1\.00 / 1\.20 \| 1 of 2 / 0 of 2 \| [\d.]+ / 0\.00 \| 1 / 0 \|", line), line
    assert ("- The envelope saves `eeec`: 0/2 collisions with it against 1/2 without (1 run avoided only with it, "
            "0 runs hit only with it; the 95 % intervals overlap); mean impact none (no collision) with it, 1.50 m/s "
            "without; it costs "
            "`eeec` speed: progress 1.00 m/s with it against 1.20 m/s without (-16.7 %); its brakes: nuisance-brake runs "
            "1/2 with it against 0/2 without") in env
    # aeb is 0.6 % slower with it: no cost (the rule is 1 %)
    assert "- For `aeb` the envelope changed no collision count and its progress by -0.6 % (within 1 %: no cost)" in env
    assert ("In these runs the envelope saves `eeec`; it costs speed to `eeec`; it changes neither collisions nor "
            f"speed for `aeb`, `{ORACLE}`.") in env
    assert "- Left out: `idm`: ran with the envelope on only." in env
    # the crossing domain ran nothing: no envelope section there
    assert "The envelope on and off" not in section(page, "Crossing pedestrians")


def test_nuisance_brakes_are_counted_against_the_oracle_without_the_envelope(tmp_path):
    # with the envelope the oracle braked on seed 1: against it, eeec's hard brake there would not count
    env = section(page_of(tmp_path, ("eeec", ORACLE), rows_of_a_rear_end_domain()), "The envelope on and off", "###")
    assert "runs with the envelope off;" in env
    assert re.search(r"\| `eeec` \|[^\n]*\| 1 of 2 / 0 of 2 \|", env)
    oracle_line = next(ln for ln in env.splitlines() if ln.startswith(f"| `{ORACLE}` |"))
    # its own hard-brake-free runs, and the envelope braking it on seed 1
    assert oracle_line.endswith("| 0 of 2 / 0 of 2 | 0.00 / 0.00 | 1 / 0 |"), oracle_line


def test_more_collisions_with_the_envelope_are_said_and_so_is_a_speed_cost_over_one_percent(tmp_path):
    rows = [row("eeec", s, "on", collision=1, impact=0.4, speed=0.98) for s in range(1, 7)]
    rows += [row("eeec", s, "off", speed=1.0) for s in range(1, 7)]
    env = section(page_of(tmp_path, ("eeec",), rows), "The envelope on and off", "###")
    assert "- The envelope costs collisions to `eeec`: 6/6 collisions with it against 0/6 without (0 runs avoided " \
           "only with it, 6 runs hit only with it; the 95 % intervals do not overlap)" in env
    assert "it costs `eeec` speed: progress 0.98 m/s with it against 1.00 m/s without (-2.0 %)" in env
    assert "In these runs the envelope costs collisions to `eeec`; it costs speed to `eeec`." in env
    # no physical oracle ran: no nuisance brakes to count, said so rather than 0 of 0
    assert re.search(r"^\| `eeec` \| 6 \|[^\n]*\| - \| [\d.]+ / [\d.]+ \| 0 / 0 \|$", env, re.M)
    assert "no nuisance brakes counted (no run of the physical oracle to count them against)" in env


def test_a_controller_without_envelope_counts_is_left_out_with_the_reason(tmp_path):
    rows = [dict(row("acc", s, side), envelope_clips=None, envelope_brakes=None)
            for s in (1, 2) for side in ("on", "off")]
    rows += [row("eeec", s, side) for s in (1, 2) for side in ("on", "off")]
    env = section(page_of(tmp_path, ("eeec", "acc"), rows), "The envelope on and off", "###")
    assert "- Left out: `acc`: its runs carry no envelope counts from the motor board (it does not drive " \
           "through the bench's motor board" in env
    assert not re.search(r"^\| `acc` \|", env, re.M) and re.search(r"^\| `eeec` \| 2 \|", env, re.M)


def test_one_side_alone_has_no_envelope_section_and_the_page_says_which_side(tmp_path):
    on = [row("eeec", s, "on") for s in (1, 2)]
    page = page_of(tmp_path, ("eeec",), on)
    assert "The envelope on and off" not in page and "of the shipped system" in page
    off = [row("eeec", s, "off") for s in (1, 2)]
    page = page_of(tmp_path, ("eeec",), off, name="off.md")
    assert "The envelope on and off" not in page
    assert "Every table below is of the host alone: the motor board's safety envelope off" in page


def test_a_row_that_names_no_side_is_refused(tmp_path):
    rows = [row("eeec", 1, "on"), dict(row("eeec", 2, "on"), envelope=None)]
    with pytest.raises(CompareError, match=r"row ccrs\|nominal\|eeec\|2: envelope = None: must be one of on, off"):
        page_of(tmp_path, ("eeec",), rows)


def test_where_the_oracle_braked_in_every_run_no_brake_is_called_a_nuisance_and_clips_are_counted(tmp_path):
    rows = [row(ORACLE, s, side, brake=1.0) for s in (1, 2) for side in ("on", "off")]
    rows += [dict(row("eeec", s, "on", hard=1, brake=1.0, speed=0.9, env_brakes=0), envelope_clips=int(s == 2))
             for s in (1, 2)]
    rows += [row("eeec", s, "off", hard=1, brake=1.0) for s in (1, 2)]
    env = section(page_of(tmp_path, ("eeec", ORACLE), rows), "The envelope on and off", "###")
    assert re.search(r"^\| `eeec` \| 2 \|[^\n]*\| 0\.90 / 1\.00 \| - \|", env, re.M)
    assert ("its brakes: no nuisance brakes counted (the physical oracle braked in every one of these runs), "
            "emergency stops 0.00 against 0.00 per full-scale km; the envelope braked in 0 of 2 runs and clipped a "
            "command (any rule: brakes, caps, creep, refusals) in 1.") in env


def test_fewer_envelope_off_seeds_are_named_in_the_head_and_only_pairs_are_set_against_each_other(tmp_path):
    import dataclasses

    rows = [row("eeec", s, "on") for s in (1, 2, 3)] + [row("eeec", 2, "off", collision=1, impact=1.0)]
    suite = Suite("hand", "hand-built", ("eeec",), (1, 2, 3), {"nominal": {}}, (REAR, CROSS), envelope=("on", "off"),
                  envelope_off_seeds=(2,))
    res = CompareResult(suite, tmp_path / "runs.csv", rows, provenance=Provenance("0123456789ab", "sha256:" + "ab" * 32))
    page = write_report(res, tmp_path / "p.md").read_text()
    assert "x envelope on and off x 3 seeds 1-3 with the envelope on, 1 seed 2 with it off;" in page
    env = section(section(page, "Rear-end"), "The envelope on and off", "###")
    assert re.search(r"^\| `eeec` \| 1 \| 0/1 \(0\.0 %[^|]*\| 1/1 \(100\.0 %", env, re.M)
    # the domain's own table: the three envelope-on runs
    assert re.search(r"\| `eeec` \| 0/3 \(0\.0 %", section(page, "Rear-end"))
    assert dataclasses.replace(suite, envelope_off_seeds=None).seeds_of("off") == (1, 2, 3)
