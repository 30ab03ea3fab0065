"""The comparison pages' throughput measure: progress, the distance a run drove over its
scenario's whole duration, in m/s.

A run ends at its scenario's duration, or earlier once everything in the lane has stood still
for the scenario's `end_when_stopped_s`. A row's own mean speed (`mean_speed_mps`: distance over
the run's own time) therefore flatters a car that stops for good early: its run is short, so the
standing time counts little. Progress counts the rest of the scenario as standing, so two
controllers on one scenario are divided by the same time and the farther one scores higher.

    durations = scenario_durations(res.suite)
    v = mean_progress(rows, durations)           # over the rows that ran without error
"""
from __future__ import annotations

from statistics import fmean
from typing import Any, Iterable

from sim_bench.studies.compare import Suite, scenario_for

# what the pages call it, in one place
LABEL = "progress m/s"
DEFINITION = ("**progress** the distance driven over the scenario's whole duration, in m/s: a run that ends early "
              "because everything stood still counts as standing until the scenario's end (the row's own mean "
              "speed, distance over the run's own time, would flatter a car that stops for good early)")


def scenario_durations(suite: Suite) -> dict[str, float]:
    """suite entry id -> the duration its scenario runs for (the entry's `duration_s`, else the file's)."""
    return {item.id: float(scenario_for(item, {}).duration_s) for item in suite.scenarios}


def progress(row: dict[str, Any], durations: dict[str, float]) -> float | None:
    """One row's progress; None where the row has no distance or its scenario no duration (unknown
    is not zero: the cell leaves the row out rather than count it as standing)."""
    dist = row.get("distance_m")
    dur = durations.get(row["scenario"])
    if dist is None or dur is None or dur <= 0.0:
        return None
    return float(dist) / dur


def mean_progress(rows: Iterable[dict[str, Any]], durations: dict[str, float]) -> float | None:
    """Mean progress over the rows that ran without error; None if none of them has one."""
    vals = [p for p in (progress(r, durations) for r in rows if r.get("status") == "ok") if p is not None]
    return fmean(vals) if vals else None


def add_to_table(tab: dict[tuple[str, str, str], dict[str, Any]], rows: Iterable[dict[str, Any]],
                 durations: dict[str, float]) -> dict[tuple[str, str, str], dict[str, Any]]:
    """`tab` (compare.table: (scenario, sonar, controller) -> statistics) with each cell's
    `progress_mean` added, from the same rows."""
    cells: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for r in rows:
        cells.setdefault((r["scenario"], r["sonar"], r["controller"]), []).append(r)
    return {k: {**st, "progress_mean": mean_progress(cells.get(k, ()), durations)} for k, st in tab.items()}


__all__ = ["DEFINITION", "LABEL", "add_to_table", "mean_progress", "progress", "scenario_durations"]
