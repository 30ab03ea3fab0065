"""The honest figure for a scenario with the two oracles: collisions by class over many seeds.

From comparison rows (dicts with scenario, sonar, controller, seed, collision, min_gap_m,
impact_speed_mps), for one scenario and sonar condition:

  * every collision of every controller classed against the oracles on the same seed:
    unavoidable (the physical oracle collided too), sensor-limited (only the physical oracle
    avoided it: the sensor bound, full brake from the first front echo on, collided too, so no
    controller braking on this sonar could have avoided it), decision-limited (the sensor bound
    avoided it);
  * each class as a rate with its 95 % Wilson interval, over all seeds and over the first
    `small_n` (the paper's sample size), beside the paper's own row;
  * the stopping-margin distribution: the ground-truth closest approach of each run that did
    not collide, and the impact speeds of those that did.

Used by docs/comparison.md and docs/pedestrian.md (sim_bench.studies.compare_report) and by the Type 3C
report on docs/results.md, so both pages say the same from the same kind of rows.
"""
from __future__ import annotations

import pathlib
from typing import Any, Iterable, Sequence
from sim_bench.campaign.markdown import table
from sim_bench.campaign.stats import quantile, wilson

# the sensor bound (sim_bench.oracles.SensorBound); the old last-moment "oracle-sensor" classes nothing
ORACLE_PHYSICAL, ORACLE_SENSOR = "oracle-physical", "oracle-sensor-bound"
CLASSES = ("unavoidable", "sensor-limited", "decision-limited")


def _key(r: dict[str, Any]) -> tuple[str, str, int]:
    return str(r["scenario"]), str(r["sonar"]), int(float(r["seed"]))


def classify(rows: Iterable[dict[str, Any]]) -> dict[tuple[str, str, int, str], str | None]:
    """(scenario, sonar, seed, controller) -> the class of its collision, "none" without one,
    None where an oracle's run on that seed is missing (unclassified)."""
    ok = [r for r in rows if r.get("status", "ok") == "ok"]
    by = {(*_key(r), str(r["controller"])): r for r in ok}
    out: dict[tuple[str, str, int, str], str | None] = {}
    for k, r in by.items():
        if not int(r["collision"] or 0):
            out[k] = "none"
            continue
        phys, sens = by.get((*k[:3], ORACLE_PHYSICAL)), by.get((*k[:3], ORACLE_SENSOR))
        if phys is None or sens is None:
            out[k] = None
        elif int(phys["collision"] or 0):
            out[k] = "unavoidable"
        elif int(sens["collision"] or 0):
            out[k] = "sensor-limited"
        else:
            out[k] = "decision-limited"
    return out


def bound_beats_physical(rows: Iterable[dict[str, Any]]) -> list[tuple[str, str, int]]:
    """(scenario, sonar, seed) where the physical oracle collided and the sensor bound did not: there
    the physical oracle (braking only for a conflict within its horizon) is no limit, and a
    collision classed unavoidable was avoidable by stopping at first sight."""
    ok = {(*_key(r), str(r["controller"])): r for r in rows if r.get("status", "ok") == "ok"}
    return sorted(k[:3] for k, r in ok.items() if k[3] == ORACLE_PHYSICAL and int(r["collision"] or 0)
                  and (b := ok.get((*k[:3], ORACLE_SENSOR))) is not None and not int(b["collision"] or 0))


def class_cells(rows: Sequence[dict[str, Any]], scenario: str, sonar: str, controllers: Sequence[str],
                seeds: Iterable[int] | None = None) -> dict[str, dict[str, Any]]:
    """controller -> runs, collisions, per class count and Wilson interval, for one scenario."""

    keep = None if seeds is None else set(seeds)
    cls = classify(rows)
    out: dict[str, dict[str, Any]] = {}
    for c in controllers:
        ks = [k for k in cls if k[0] == scenario and k[1] == sonar and k[3] == c and (keep is None or k[2] in keep)]
        cell: dict[str, Any] = {"runs": len(ks), "collisions": sum(1 for k in ks if cls[k] != "none"),
                                "unclassified": sum(1 for k in ks if cls[k] is None)}
        for name in CLASSES:
            cell[name] = sum(1 for k in ks if cls[k] == name)
        for name in ("collisions",) + CLASSES:
            cell[f"{name}_ci"] = wilson(cell[name], cell["runs"])
        out[c] = cell
    return out


def rate(k: int, n: int, ci: tuple[float, float]) -> str:
    if n == 0:
        return "–"
    return f"{k}/{n} ({100 * k / n:.1f} %, {100 * ci[0]:.1f}-{100 * ci[1]:.1f})"


def margins(rows: Sequence[dict[str, Any]], scenario: str, sonar: str, controller: str,
            seeds: Iterable[int] | None = None) -> tuple[list[float], list[float]]:
    """(closest approach of every run without a collision, impact speed of every collision)."""
    keep = None if seeds is None else set(seeds)
    gaps, impacts = [], []
    for r in rows:
        if (str(r["scenario"]), str(r["sonar"]), str(r["controller"])) != (scenario, sonar, controller):
            continue
        if r.get("status", "ok") != "ok" or (keep is not None and int(float(r["seed"])) not in keep):
            continue
        if int(r["collision"] or 0):
            if r.get("impact_speed_mps") not in (None, ""):
                impacts.append(float(r["impact_speed_mps"]))
        elif r.get("min_gap_m") not in (None, ""):
            gaps.append(float(r["min_gap_m"]))
    return gaps, impacts


def _q(xs: list[float], q: float) -> float | None:
    return quantile(xs, q, method="nearest")


def margin_figure(rows: Sequence[dict[str, Any]], scenario: str, sonar: str, controllers: Sequence[str],
                  path: pathlib.Path, title: str = "") -> pathlib.Path:
    """Left: the cumulative distribution of the stopping margin (closest approach, runs without a
    collision); right: the impact speeds of the collisions. One line per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(9.0, 3.6), gridspec_kw={"width_ratios": [2, 1]})
    for c in controllers:
        gaps, impacts = margins(rows, scenario, sonar, c)
        n = len(gaps) + len(impacts)
        if not n:
            continue
        s = sorted(gaps)
        # the curve starts at the collision share: those runs had no margin at all
        ys = [(len(impacts) + i + 1) / n for i in range(len(s))]
        line, = ax.step([0.0] + s, [len(impacts) / n] + ys, where="post", lw=1.1,
                        label=f"{c} ({len(impacts)}/{n} collided)")
        if impacts:
            bx.hist(impacts, bins=12, range=(0.0, 3.2), histtype="step", lw=1.1, color=line.get_color())
    ax.set_xlabel("closest approach without contact (m)")
    ax.set_ylabel("share of runs at or below")
    ax.set_xlim(left=0.0)
    ax.set_ylim(0.0, 1.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.3), ncol=2, borderaxespad=0.0)   # below: off the data
    bx.set_xlabel("impact speed (m/s)")
    bx.set_ylabel("collisions")
    bx.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return path


def section(rows: Sequence[dict[str, Any]], scenario: str, sonar: str, controllers: Sequence[str],
            seeds: Sequence[int], small_n: int = 10, paper_row: list[str] | None = None,
            figure: str | None = None) -> list[str]:
    """Markdown lines: the class table (the paper's row, the paper's sample size, all seeds) and
    the margin quantiles; every number from `rows`."""
    seeds = sorted(seeds)
    small = seeds[:small_n]
    wide = class_cells(rows, scenario, sonar, controllers)
    few = class_cells(rows, scenario, sonar, controllers, small)
    body: list[list[Any]] = [list(paper_row)] if paper_row else []
    samples = [(f"seeds {seeds[0]}-{seeds[-1]}", wide, None)]
    if len(seeds) > small_n:      # the paper's sample size, apart, when the sweep is larger
        samples.insert(0, (f"seeds {small[0]}-{small[-1]} (the paper's sample size)", few, small))
    for label, cells, which in samples:
        for c in controllers:
            cell = cells[c]
            if not cell["runs"]:
                continue
            gaps, impacts = margins(rows, scenario, sonar, c, which)
            p5, p50 = _q(gaps, 0.05), _q(gaps, 0.5)
            marg = "–" if p5 is None else f"{p5:.2f} / {p50:.2f}"
            imp = f"{sum(impacts) / len(impacts):.2f}" if impacts else "–"
            body.append([label, f"`{c}`", cell["runs"], rate(cell["collisions"], cell["runs"], cell["collisions_ci"]),
                         *(rate(cell[k], cell["runs"], cell[f"{k}_ci"]) for k in CLASSES), marg, imp])
    L = [table(["sample", "controller", "runs", "collisions", *CLASSES, "margin p5 / p50 m", "impact mean m/s"], body),
         ""]
    unclassified = sum(wide[c]["unclassified"] for c in controllers)
    if unclassified:
        L.append(f"{unclassified} collision(s) could not be classed: an oracle's run on that seed is missing.\n")
    if figure:
        L.append(figure)
        L.append("")
    return L


__all__ = ["CLASSES", "bound_beats_physical", "classify", "class_cells", "margins", "margin_figure", "section", "rate"]
