"""The comparison page's "The envelope on and off": which rows are which side of the motor board's
envelope, and what the envelope changes for each controller, run for run (the same scenario,
sonar and seed).

    shipped = side_result(res, "on")                     # the rows the page's tables are made of
    cells = on_off_cells(res.rows, ids, "nominal", res.suite.controllers, scenario_durations(res.suite))
    words = verdicts(cells)                              # where it saves a controller, where it costs speed

A controller is set against itself: its runs with the envelope on (the shipped system) and off
(the host alone, `BenchOptions.envelope = False`) on the same scenarios, sonar and seeds, the
pairs both sides ran without error. Nuisance brakes are counted against the physical oracle's
runs with the envelope off where it ran so (it knows every path and no envelope brake moved it),
else with it on. A controller is left out, with the reason, when it has no pairs, or when its
runs with the envelope on carry no envelope counts from the motor board (it did not drive through
the bench's motor board, or its rows predate the counts): the envelope cannot be said to apply.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Iterable, Sequence

from sim_bench import metrics
from sim_bench.studies.compare import ENVELOPE_SIDES, CompareError, CompareResult, cell_stats
from sim_bench.studies.progress_report import mean_progress

ORACLE = "oracle-physical"     # the nuisance-brake reference (sim_bench.metrics.nuisance_runs)
# the envelope costs a controller speed where its progress (progress_report) with the envelope is lower than
# without by more than this fraction (a smaller change is within what one seed's draw moves)
SPEED_COST = 0.01


def side_of(row: dict[str, Any]) -> str:
    """A row's envelope side; a row that names none is refused (unknown is not "on")."""
    side = row.get("envelope")
    if side not in ENVELOPE_SIDES:
        raise CompareError(f"row {row.get('scenario')}|{row.get('sonar')}|{row.get('controller')}|{row.get('seed')}: "
                           f"envelope = {side!r}: must be one of {', '.join(ENVELOPE_SIDES)}")
    return side


def sides_of(rows: Iterable[dict[str, Any]]) -> tuple[str, ...]:
    have = {side_of(r) for r in rows}
    return tuple(s for s in ENVELOPE_SIDES if s in have)


def shipped_side(res: CompareResult) -> str:
    """The side the page's tables show: on (the shipped system) when it ran, else off."""
    sides = sides_of(res.rows)
    return sides[0] if sides else res.suite.envelope[0]


def side_result(res: CompareResult, side: str) -> CompareResult:
    """`res` with the rows of one envelope side only: the functions of the page that key rows by
    scenario, sonar, seed and controller see one run per key."""
    return dataclasses.replace(res, rows=[r for r in res.rows if side_of(r) == side],
                               suite=dataclasses.replace(res.suite, envelope=(side,), seeds=res.suite.seeds_of(side),
                                                         envelope_off_seeds=None))


def _key(r: dict[str, Any]) -> tuple[str, int]:
    return str(r["scenario"]), int(float(r["seed"]))


def _pairs(rows: Sequence[dict[str, Any]], ids: set[str], cond: str, c: str) -> list[tuple[dict, dict]]:
    """(on, off) rows of controller `c`, same scenario and seed, both ok, in the on rows' order."""
    mine = [r for r in rows if r["scenario"] in ids and r["sonar"] == cond and r["controller"] == c
            and r.get("status") == "ok"]
    off = {_key(r): r for r in mine if side_of(r) == "off"}
    return [(r, off[_key(r)]) for r in mine if side_of(r) == "on" and _key(r) in off]


def _hit(r: dict[str, Any]) -> bool:
    return bool(int(r["collision"] or 0))


def _side_cells(side_rows: list[dict[str, Any]], reference: list[dict[str, Any]], cond: str,
                durations: dict[str, float]) -> dict[str, Any]:
    st = cell_stats(side_rows)
    nuis = metrics.nuisance_runs(side_rows, ORACLE, reference=reference)
    k = sum(v[0] for v in nuis.values())
    n = sum(v[1] for v in nuis.values())
    stops = [r.get("emergency_stops") for r in side_rows]
    dist = sum(float(r.get("distance_m") or 0.0) for r in side_rows)
    braked = [r.get("envelope_brakes") for r in side_rows]
    clipped = [r.get("envelope_clips") for r in side_rows]
    return {
        "stats": st, "nuisance": (k, n), "progress": mean_progress(side_rows, durations),
        "stops_per_km": None if any(s is None for s in stops) else metrics.per_full_scale_km(sum(stops), dist),
        "braked": None if any(b is None for b in braked) else sum(1 for b in braked if b > 0),
        "clipped": None if any(x is None for x in clipped) else sum(1 for x in clipped if x > 0),
    }


def on_off_cells(rows: Sequence[dict[str, Any]], ids: set[str], cond: str, controllers: Iterable[str],
                 durations: dict[str, float]) -> tuple[dict[str, dict[str, Any]], dict[str, str]]:
    """Per controller, over its pairs on `ids` (one domain's scenarios) under sonar `cond`: each side's
    statistics (collisions with the Wilson interval and impact: compare.cell_stats), its progress
    (progress_report, over `durations`: scenario id -> duration),
    nuisance-brake runs, emergency stops per full-scale km, runs the envelope braked in; and the
    runs avoided only with the envelope and hit only with it. Second: the controllers left out,
    each with its reason."""
    ref_side = "off" if any(r["controller"] == ORACLE and r["scenario"] in ids and r["sonar"] == cond
                            and r.get("status") == "ok" and side_of(r) == "off" for r in rows) else "on"
    reference = [r for r in rows if r["controller"] == ORACLE and r["sonar"] == cond and side_of(r) == ref_side]
    oracle_ran = any(r["scenario"] in ids and r.get("status") == "ok" for r in reference)
    cells: dict[str, dict[str, Any]] = {}
    left: dict[str, str] = {}
    for c in controllers:
        pairs = _pairs(rows, ids, cond, c)
        if not pairs:
            ran = sides_of(r for r in rows if r["scenario"] in ids and r["sonar"] == cond and r["controller"] == c
                           and r.get("status") == "ok")
            left[c] = (f"ran with the envelope {ran[0]} only" if len(ran) == 1 else
                       "no run without error on either side" if not ran else "no run of the same seed on both sides")
            continue
        on, off = [p[0] for p in pairs], [p[1] for p in pairs]
        if all(r.get("envelope_brakes") is None for r in on):
            left[c] = ("its runs carry no envelope counts from the motor board (it does not drive through the "
                       "bench's motor board, or its rows predate the counts): the envelope cannot be said to apply")
            continue
        cells[c] = {"pairs": len(pairs), "on": _side_cells(on, reference, cond, durations),
                    "off": _side_cells(off, reference, cond, durations),
                    "avoided": sum(1 for a, b in pairs if _hit(b) and not _hit(a)),
                    "hit": sum(1 for a, b in pairs if _hit(a) and not _hit(b)), "reference": ref_side,
                    "oracle_ran": oracle_ran}
    return cells, left


def _rate(st: dict[str, Any]) -> str:
    return f"{st['collisions']}/{st['runs']}"


def _overlap(a: dict[str, Any], b: dict[str, Any]) -> str:
    apart = a["ci_hi"] < b["ci_lo"] or b["ci_hi"] < a["ci_lo"]
    return "the 95 % intervals do not overlap" if apart else "the 95 % intervals overlap"


def speed_change(cell: dict[str, Any]) -> float | None:
    """The relative change of progress the envelope makes, (on - off) / off; None: unknown."""
    v_on, v_off = cell["on"]["progress"], cell["off"]["progress"]
    if v_on is None or v_off is None or v_off <= 0.0:
        return None
    return (v_on - v_off) / v_off


def saves(cell: dict[str, Any]) -> bool:
    return cell["on"]["stats"]["collisions"] < cell["off"]["stats"]["collisions"]


def costs_collisions(cell: dict[str, Any]) -> bool:
    return cell["on"]["stats"]["collisions"] > cell["off"]["stats"]["collisions"]


def costs_speed(cell: dict[str, Any]) -> bool:
    rel = speed_change(cell)
    return rel is not None and rel < -SPEED_COST


def _num(v: float | None, nd: int = 2) -> str:
    return "-" if v is None else f"{v:.{nd}f}"


def _runs(n: int) -> str:
    return f"{n} run" if n == 1 else f"{n} runs"


def nuisance_text(on: tuple[int, int], off: tuple[int, int]) -> str:
    """'k of n / k of n', or '-' with no physical-oracle twin to count against."""
    if not on[1] and not off[1]:
        return "-"
    return f"{on[0]} of {on[1]} / {off[0]} of {off[1]}"


def _impact(v: float | None) -> str:
    return "none (no collision)" if v is None else f"{v:.2f} m/s"


def verdict(c: str, cell: dict[str, Any]) -> str:
    """One controller's line: where the envelope saves it, costs it collisions, costs it speed (and
    by which brakes), or changes neither, from its pairs."""
    on, off = cell["on"], cell["off"]
    n = cell["pairs"]
    parts = []
    if saves(cell) or costs_collisions(cell):
        what = "saves" if saves(cell) else "costs collisions to"
        imp = ""
        if on["stats"]["impact_mean"] is not None or off["stats"]["impact_mean"] is not None:
            imp = (f"; mean impact {_impact(on['stats']['impact_mean'])} with it, "
                   f"{_impact(off['stats']['impact_mean'])} without")
        parts.append(f"the envelope {what} `{c}`: {_rate(on['stats'])} collisions with it against "
                     f"{_rate(off['stats'])} without ({_runs(cell['avoided'])} avoided only with it, "
                     f"{_runs(cell['hit'])} hit only with it; {_overlap(on['stats'], off['stats'])}){imp}")
    rel = speed_change(cell)
    braked = "-" if on["braked"] is None else str(on["braked"])
    nuis = (("no nuisance brakes counted (the physical oracle braked in every one of these runs)"
             if cell["oracle_ran"] else "no nuisance brakes counted (no run of the physical oracle to count them "
                                        "against)")
            if nuisance_text(on["nuisance"], off["nuisance"]) == "-" else
            f"nuisance-brake runs {on['nuisance'][0]}/{on['nuisance'][1]} with it against "
            f"{off['nuisance'][0]}/{off['nuisance'][1]} without")
    brakes = (f"{nuis}, emergency stops {_num(on['stops_per_km'])} against "
              f"{_num(off['stops_per_km'])} per full-scale km; the envelope braked in {braked} of {_runs(n)} and clipped a "
              f"command (any rule: brakes, caps, creep, refusals) in {'-' if on['clipped'] is None else on['clipped']}")
    if costs_speed(cell):
        parts.append(f"it costs `{c}` speed: progress {_num(on['progress'])} m/s with it against "
                     f"{_num(off['progress'])} m/s without ({100 * rel:+.1f} %); its brakes: {brakes}")
    elif not parts:
        moved = "unknown" if rel is None else f"{100 * rel:+.1f} %"
        parts.append(f"for `{c}` the envelope changed no collision count and its progress by {moved} (within "
                     f"{100 * SPEED_COST:g} %: no cost); {brakes}")
    else:
        moved = "unknown" if rel is None else f"{100 * rel:+.1f} %"
        parts.append(f"its progress moved by {moved} (no cost beyond {100 * SPEED_COST:g} %); {brakes}")
    text = "; ".join(parts)
    return f"- {text[0].upper()}{text[1:]}."


def summary_line(cells: dict[str, dict[str, Any]]) -> str:
    """Which controllers the envelope saves, costs collisions, costs speed, or leaves as they were."""
    groups = [("saves", [c for c, v in cells.items() if saves(v)]),
              ("costs collisions to", [c for c, v in cells.items() if costs_collisions(v)]),
              ("costs speed to", [c for c, v in cells.items() if costs_speed(v)]),
              ("changes neither collisions nor speed for", [c for c, v in cells.items() if not saves(v)
                                                            and not costs_collisions(v) and not costs_speed(v)])]
    said = [f"{what} {', '.join(f'`{c}`' for c in names)}" for what, names in groups if names]
    return "In these runs the envelope " + "; it ".join(said) + "." if said else ""


__all__ = ["ORACLE", "SPEED_COST", "costs_collisions", "costs_speed", "nuisance_text", "on_off_cells", "saves",
           "shipped_side",
           "side_of", "side_result", "sides_of", "speed_change", "summary_line", "verdict"]
