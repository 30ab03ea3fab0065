"""Paper 6 B: car following behind a human-driven leader (emulated boards, virtual time)."""
from __future__ import annotations

import pytest

from .conftest import hm_switch_times

pytestmark = pytest.mark.slow
SEEDS = (1, 2, 3, 4, 5, 6)
DURATION = 30.0


def check_aggressive_run(run) -> None:
    periods = run.summary["aggressive_periods"]
    # it learned during a phase of frequent High<->Medium switches: the learner's window
    # before the period starts holds several of them
    switches = hm_switch_times(run.rows)
    window = float(run.log.meta.get("learning_window_s", 5.0))
    start = periods[0][0]
    before = [t for t in switches if start - window - 0.5 <= t <= start + 0.2]
    assert len(before) >= 2, f"switches {switches} period {periods[0]}\n" + run.describe()
    # while learned, rule ii holds: rule iii only where fear is High or Very High, or while
    # a brake begun there is held to the stop (rules.hold_brake)
    prev_rule = None
    for r in run.rows:
        if r.get("learned_mode") and r.get("rule") is not None:
            ok = r["rule"] == 2 or (r["rule"] == 3 and (r["level"] >= 3 or prev_rule == 3))
            assert ok, (r, run.describe())
        if r.get("rule") is not None:
            prev_rule = r["rule"]


def test_aggressive_leader_is_learned_in_most_runs_and_rule_ii_holds(bench_run):
    runs = [bench_run("leader_aggressive", seed=s, duration=DURATION) for s in SEEDS]
    for run in runs:
        assert not run.summary["collision"], run.describe()
    learned = [r for r in runs if r.summary["aggressive_periods"]]
    # measured 4 of these 6 and 7 of seeds 1-12, before and after MotorStatus went to 25 ms (which
    # seeds, not how many, changed): the learner's three switches in its window come late in some
    # 30 s runs, or not at all
    assert len(learned) >= len(SEEDS) // 2, [r.describe() for r in runs]
    for run in learned:
        check_aggressive_run(run)


def test_calm_leader_gives_fewer_aggressive_periods(bench_run):
    calm = [bench_run("leader_calm", seed=s, duration=DURATION) for s in SEEDS[:1]]
    aggressive = [bench_run("leader_aggressive", seed=s, duration=DURATION) for s in SEEDS]
    for run in calm:
        assert not run.summary["collision"], run.describe()

    def learned_s(run):
        return sum(b - a for a, b in run.summary["aggressive_periods"])

    calm_mean = sum(learned_s(r) for r in calm) / len(calm)
    aggressive_mean = sum(learned_s(r) for r in aggressive) / len(aggressive)
    assert aggressive_mean > 0
    assert calm_mean < aggressive_mean, (calm_mean, aggressive_mean, [r.describe() for r in calm])
