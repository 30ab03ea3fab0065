"""Settings cannot make the vehicle unsafe (issue 21 part 4).

Every setting at its minimum and at its maximum, one at a time with the others at their
defaults (the case table `sim_bench.misconfig.cases()`, shared with the `misconfig` fault
kind: the daemon's [section] keys and the boards' ConfigKeys, their ranges read from where
they are defined), runs the standard scenarios of the fault campaign (`sim_bench.studies.faults.
SCENARIOS`), cut short, one seed each, on the virtual bench. None may collide where the
default-settings twin of the same scenario and seed did not. A limit the config check
refuses is no case but a refusal: the board refuses it too.
"""
from __future__ import annotations

import pytest

from sim_bench import fwlogic
from sim_bench.rig import BenchError
from sim_bench.misconfig import cases, refused, to_toml
from sim_bench.scenario import load_scenario
from sim_bench.studies.faults import SCENARIOS

pytestmark = pytest.mark.slow

SEED = 1
RUN_S = 8.0        # short: the approach, the first stop of the stop-and-go, the crossing


def duration(scenario: str) -> float:
    return min(load_scenario(scenario).duration_s, RUN_S)


def outcome(bench_run, scenario: str, daemon_config: str | None = None):
    """The run, or None when the daemon never armed the motor board (it never drove)."""
    try:
        return bench_run(scenario, SEED, duration(scenario), daemon_config=daemon_config)
    except BenchError as exc:
        if "did not arm" in str(exc):
            return None
        raise


@pytest.fixture(scope="module")
def twins(bench_run):
    runs = {sc: outcome(bench_run, sc) for sc in SCENARIOS}
    assert all(r is not None for r in runs.values()), "the default settings must arm the vehicle"
    return runs


def board_value_taken(run, case) -> bool:
    role = case.section.split(".", 1)[1]
    return any(e.detail == f"{role}: {case.key} = {case.value} (ok)" for e in run.log.events if e.name == "config")


@pytest.mark.parametrize("case", cases(), ids=lambda c: f"{c.section}.{c.key}={c.value}")
def test_a_setting_at_its_limit_adds_no_collision(case, bench_run, twins):
    new = []
    for sc in SCENARIOS:
        run = outcome(bench_run, sc, to_toml(case.table))
        if run is None:
            continue              # never armed: it never drove
        if case.section.startswith("boards."):
            # the board took the value: the run tested the setting, not the default
            assert board_value_taken(run, case), [e.detail for e in run.log.events if e.name == "config"]
        twin = twins[sc].summary
        if run.summary["collision"] and not twin["collision"]:
            new.append(f"{sc}: impact {run.summary.get('impact_speed_mps')} m/s at "
                       f"{run.summary.get('collision_t_s')} s (twin: min gap {twin.get('min_gap_m')} m)")
    assert not new, f"{case.name} collides where the default settings do not: {new}"


def test_the_table_has_every_board_key_at_both_ends():
    board = {(c.key, c.end) for c in cases() if c.section.startswith("boards.")}
    board |= {(c.key, c.end) for c, _ in refused() if c.section.startswith("boards.")}
    for b in (fwlogic.BOARD_THALAMUS, fwlogic.BOARD_MOTOR):
        for name in fwlogic.config_keys(b):
            assert {(name, "min"), (name, "max")} <= board, name


def test_a_board_limit_the_daemon_refuses_is_refused_by_the_board_too():
    # e.g. the shortest ping interval with the default 5 m range: its echo would not fit
    board_refusals = [c for c, _ in refused() if c.section.startswith("boards.")]
    assert board_refusals
    for c in board_refusals:
        role = fwlogic.ThalamusLogic if c.section == "boards.thalamus" else fwlogic.MotorLogic
        logic = role()
        try:
            assert logic.config_set(c.key, c.value) != fwlogic.C["CFG_OK"], c.name
        finally:
            logic.close()
