"""Experiments Type 1 (paper section 4.1, 5.1): the three fuzzy systems.

* Table 2: the 14 undesirability validation cases, ours beside the paper's,
  for both rule variants (the default Table-2-consistent model and Table 1
  as printed) and both backends (fast, and scikit-fuzzy as the reference).
* Control surfaces of the three systems: heat-map PNGs and CSV grids.
* Tables 8-10: the level ranges recovered from our output membership
  functions (support, >= 0.5 interval, interval where the term dominates).
"""
from __future__ import annotations

import time
from typing import Any

import numpy as np

from eeec.amygdala.config import load_config
from eeec.fuzzy import BACKENDS, SYSTEM_NAMES, load_model, make_engine, model_path

from . import paper, plots
from .common import Context, Outcome
from .report import command_section, image, link, num, table
from .tidy import write_csv

NAME = "type1"
TITLE = "Type 1: the fuzzy systems (Table 2, control surfaces, Tables 8-10)"
VARIANTS = (("eeec-table2", "default: Table-2-consistent rules"),
            ("paper-table1", "Table 1 exactly as printed"))
SURFACE_STEP = 0.01          # PNG resolution
CSV_EVERY = 2                # CSV grid keeps every 2nd point (step 0.02) to stay small
TERM_GRID = 0.001            # resolution for recovering level ranges
# A Table 2 case is reproduced when |ours - paper| <= TOLERANCE; the paper prints two or three
# decimals, so an error of 0.010000000000000009 (float dust) is within it. The page, the
# headline and the tests all use `within`.
TOLERANCE = 0.01


def within(error: float) -> bool:
    return abs(error) <= TOLERANCE + 1e-9


def missed_rows(variant: str, backend: str = "fast") -> list[int]:
    """Table 2 cases a model does not reproduce within TOLERANCE."""
    model = load_model(model_path(variant))
    engine = make_engine(model, backend)
    return [test for test, imp, ach, theirs, _ in paper.TABLE2
            if not within(float(engine.evaluate("undesirability", imp, ach)) - theirs)]


def rows_within(variant: str, backend: str = "fast") -> int:
    return len(paper.TABLE2) - len(missed_rows(variant, backend))


def differing_rules(a: str = "eeec-table2", b: str = "paper-table1") -> list[tuple[str, str, str, str]]:
    """(ImpGoal term, AchGoal term, consequent in a, consequent in b) where the two models'
    undesirability rule tables differ."""
    ta = load_model(model_path(a)).system("undesirability").rule_table()
    tb = load_model(model_path(b)).system("undesirability").rule_table()
    return [(k[0], k[1], ta[k], tb.get(k, "-")) for k in ta if ta[k] != tb.get(k)]


def _dominant_term(terms, y: float) -> str:
    mu = [t.membership(y) for t in terms]
    return terms[int(np.argmax(mu))].name


def table2_rows() -> list[dict[str, Any]]:
    rows = []
    for variant, _ in VARIANTS:
        model = load_model(model_path(variant))
        out_terms = model.system("undesirability").output.terms
        for backend in BACKENDS:
            engine = make_engine(model, backend)
            for test, imp, ach, theirs, term in paper.TABLE2:
                ours = float(engine.evaluate("undesirability", imp, ach))
                rows.append(dict(variant=variant, backend=backend, test=test, imp_goal=imp,
                                 ach_goal=ach, paper=theirs, ours=ours, error=ours - theirs,
                                 paper_term=term, our_term=_dominant_term(out_terms, ours)))
    return rows


def _intervals(mask: np.ndarray, x: np.ndarray) -> list[tuple[float, float]]:
    """Contiguous runs of True in `mask` as (first x, last x)."""
    out, start = [], None
    for i, m in enumerate(mask):
        if m and start is None:
            start = i
        if start is not None and (not m or i == len(mask) - 1):
            end = i if m else i - 1
            out.append((float(x[start]), float(x[end])))
            start = None
    return out


def _crossing(x: np.ndarray, mu: np.ndarray, winner: np.ndarray, k: int, side: int) -> float:
    """Where term k stops dominating on its lower (side -1) or upper (+1) end: the
    zero of mu[k] - mu[neighbour], interpolated between grid points."""
    idx = np.flatnonzero(winner == k)
    if side < 0:
        if idx[0] == 0:
            return float(x[0])
        i, j = idx[0] - 1, idx[0]
    else:
        if idx[-1] == len(x) - 1:
            return float(x[-1])
        i, j = idx[-1], idx[-1] + 1
    other = winner[i] if side < 0 else winner[j]
    di, dj = mu[k, i] - mu[other, i], mu[k, j] - mu[other, j]
    if di == dj:
        return float(x[i])
    return round(float(x[i] + (x[j] - x[i]) * di / (di - dj)), 6)


def signed(x: float) -> str:
    text = f"{x:+.3f}"
    return "+0.000" if text == "-0.000" else text


def level_rows(model) -> list[dict[str, Any]]:
    """For each output term: support, >= 0.5 interval and dominant interval on [0, 1]."""
    rows = []
    for sname in SYSTEM_NAMES:
        var = model.system(sname).output
        x = np.round(np.arange(var.lo, var.hi + TERM_GRID / 2, TERM_GRID), 6)
        mu = np.array([[t.membership(v) for v in x] for t in var.terms])
        winner = np.argmax(mu, axis=0)
        for k, term in enumerate(var.terms):
            # support and >= 0.5 interval are exact for triangles; dominance from the grid
            support = [(max(term.a, var.lo), min(term.c, var.hi))]
            half = [(max(0.5 * (term.a + term.b), var.lo), min(0.5 * (term.b + term.c), var.hi))]
            dom = [(_crossing(x, mu, winner, k, -1), _crossing(x, mu, winner, k, +1))]
            p_name, p_lo, p_hi = paper.LEVEL_RANGES[k]
            rows.append(dict(system=sname, term=term.name, level=p_name,
                             support_lo=support[0][0], support_hi=support[-1][1],
                             half_lo=half[0][0], half_hi=half[-1][1],
                             dominant_lo=dom[0][0], dominant_hi=dom[-1][1],
                             paper_lo=p_lo, paper_hi=p_hi,
                             paper_table=paper.LEVEL_TABLES[sname]))
    return rows


def surfaces(model, engine) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    grid = np.round(np.arange(0.0, 1.0 + SURFACE_STEP / 2, SURFACE_STEP), 6)
    out = {}
    for sname in SYSTEM_NAMES:
        x1, x2 = np.meshgrid(grid, grid)       # x1 varies along columns
        out[sname] = (grid, grid, np.asarray(engine.evaluate(sname, x1, x2), dtype=float))
    return out


def run(ctx: Context) -> Outcome:
    t0 = time.monotonic()
    out = ctx.out
    out.mkdir(parents=True, exist_ok=True)
    files = []

    t2 = table2_rows()
    files.append(write_csv(out / "table2.csv", t2))
    files.append(write_csv(out / "summary.csv", t2))

    model = load_model()
    engine = make_engine(model, "fast")
    levels = level_rows(model)
    files.append(write_csv(out / "levels.csv", levels))

    surf = surfaces(model, engine)
    paper_model = load_model(model_path("paper-table1"))
    surf_paper = surfaces(paper_model, make_engine(paper_model, "fast"))["undesirability"]
    attainable = {}
    for sname in SYSTEM_NAMES:
        x, y, z = surf[sname]
        sysm = model.system(sname)
        attainable[sname] = (float(z.min()), float(z.max()))
        rows = [dict(system=sname, x1_name=sysm.inputs[0].name, x1=x[j], x2_name=sysm.inputs[1].name,
                     x2=y[i], output=z[i, j])
                for i in range(0, len(y), CSV_EVERY) for j in range(0, len(x), CSV_EVERY)]
        files.append(write_csv(out / f"surface_{sname}.csv", rows))
        fig, ax = plots.figure(size=(5.2, 4.2))
        plots.heatmap(ax, x, y, z, sysm.inputs[0].name, sysm.inputs[1].name,
                      f"{sname} ({model.name}, fast backend)", sysm.output.name)
        files.append(plots.save(fig, out / f"surface_{sname}.png"))
    x, y, z = surf_paper
    fig, axes = plots.figure(1, 2, size=(10.0, 4.2))
    plots.heatmap(axes[0], x, y, z, "ImpGoal", "AchGoal", "undesirability, Table 1 as printed",
                  "Undesirability")
    diff = z - surf["undesirability"][2]
    mesh = axes[1].pcolormesh(x, y, diff, shading="nearest", cmap="coolwarm", vmin=-1, vmax=1)
    axes[1].set_xlabel("ImpGoal")
    axes[1].set_ylabel("AchGoal")
    axes[1].set_title("Table 1 as printed minus default model", fontsize=9)
    fig.colorbar(mesh, ax=axes[1], label="difference")
    for _, imp, ach, _, _ in paper.TABLE2:
        axes[1].plot(imp, ach, "k+", markersize=6)
    files.append(plots.save(fig, out / "surface_undesirability_paper_table1.png"))

    # Table 2 error plot
    fig, ax = plots.figure(size=(7.0, 3.4))
    for variant, label in VARIANTS:
        errs = [r["error"] for r in t2 if r["variant"] == variant and r["backend"] == "fast"]
        ax.plot(range(1, 15), errs, "o-", label=f"{variant} ({label})")
    ax.axhline(0.01, color="grey", ls=":", lw=0.8)
    ax.axhline(-0.01, color="grey", ls=":", lw=0.8)
    ax.set_xticks(range(1, 15))
    ax.set_xlabel("Table 2 test no.")
    ax.set_ylabel("ours - paper")
    ax.set_title("Table 2: undesirability error per test (fast backend)", fontsize=9)
    plots.legend(ax, fontsize=7)
    files.append(plots.save(fig, out / "table2_errors.png"))

    def max_err(variant: str, backend: str = "fast") -> float:
        return max(abs(r["error"]) for r in t2 if r["variant"] == variant and r["backend"] == backend)

    headline = {
        "table2_max_abs_error_default": max_err("eeec-table2"),
        "table2_max_abs_error_default_skfuzzy": max_err("eeec-table2", "skfuzzy"),
        "table2_max_abs_error_paper_table1": max_err("paper-table1"),
        "table2_rows_within_0.01_paper_table1": sum(
            1 for r in t2 if r["variant"] == "paper-table1" and r["backend"] == "fast" and within(r["error"])),
        "table2_rows_within_0.01_default": sum(
            1 for r in t2 if r["variant"] == "eeec-table2" and r["backend"] == "fast" and within(r["error"])),
        "table2_rows_missed_paper_table1": [r["test"] for r in t2 if r["variant"] == "paper-table1"
                                            and r["backend"] == "fast" and not within(r["error"])],
        "table2_rows": len(paper.TABLE2),
    }
    changed = differing_rules()

    fear_boundaries = load_config().levels.boundaries

    def render(prefix: str) -> str:
        parts = [command_section(ctx.command)]
        parts.append("### Table 2: undesirability validation cases\n")
        parts.append(
            f"Error = ours - paper. Max |error|: default model {num(headline['table2_max_abs_error_default'])} "
            f"(fast), {num(headline['table2_max_abs_error_default_skfuzzy'])} (scikit-fuzzy); "
            f"Table 1 as printed {num(headline['table2_max_abs_error_paper_table1'])} "
            f"({headline['table2_rows_within_0.01_paper_table1']}/{headline['table2_rows']} rows within "
            f"{TOLERANCE:g}, |error| <= {TOLERANCE:g}). "
            "The dominant output term of our value is shown beside the term the paper prints.\n")
        by = {(r["variant"], r["backend"], r["test"]): r for r in t2}
        rows = []
        for test, imp, ach, theirs, term in paper.TABLE2:
            d = by[("eeec-table2", "fast", test)]
            s = by[("eeec-table2", "skfuzzy", test)]
            p = by[("paper-table1", "fast", test)]
            rows.append([test, imp, ach, f"{theirs:g} ({term})", f"{num(d['ours'])} ({d['our_term']})",
                         signed(d['error']), signed(s['error']),
                         f"{num(p['ours'])} ({p['our_term']})", signed(p['error'])])
        parts.append(table(["Test", "ImpGoal", "AchGoal", "Paper", "Default", "Error",
                            "Error (skfuzzy)", "Table 1 as printed", "Error"], rows))
        parts.append("\n" + image(prefix, "table2_errors.png", "Table 2 errors per test"))
        missed = headline["table2_rows_missed_paper_table1"]
        if missed and changed:
            cases = [t for t in paper.TABLE2 if t[0] in missed]
            achs = sorted({t[2] for t in cases})
            rules = ", ".join(f"({i}, {a}) -> {theirs} as printed, {ours} here" for i, a, ours, theirs in changed)
            parts.append(f"\nRows {', '.join(map(str, missed))} (AchGoal = {', '.join(f'{x:g}' for x in achs)}) are "
                         f"the ones the rules where the two models differ decide: {rules}. Table 2 reports "
                         + ", ".join(f"{t[3]:g} ({t[4]})" for t in cases) + " for them, so the two tables of the "
                         "paper contradict each other there, and the default model takes Table 2's side (see the "
                         "map of the difference below).\n")
        parts.append("### Control surfaces\n")
        parts.append("Each surface is the crisp output of one Mamdani system (min/min/max, centroid) on a "
                     f"{SURFACE_STEP:g} grid; the CSV grids hold every {CSV_EVERY}nd point (long format).\n")
        for sname in SYSTEM_NAMES:
            lo, hi = attainable[sname]
            parts.append(f"- **{sname}**: attainable output {lo:.3f} .. {hi:.3f} "
                         f"({link(prefix, f'surface_{sname}.csv', 'CSV')})")
        parts.append("")
        for sname in SYSTEM_NAMES:
            parts.append(image(prefix, f"surface_{sname}.png", f"{sname} control surface"))
        parts.append("\n" + image(prefix, "surface_undesirability_paper_table1.png",
                                  "undesirability with Table 1 as printed, and its difference"))
        parts.append("\n### Tables 8-10: level ranges from our membership functions\n")
        und = [r for r in levels if r["system"] == "undesirability"]
        ends = []
        for r in und:
            for side in ("lo", "hi"):
                theirs, ours = r[f"paper_{side}"], r[f"support_{side}"]
                if abs(theirs - ours) > 1e-9:
                    ends.append(f"{r['term']} {side} {theirs:g} vs {ours:.3g}")
        parts.append("The paper prints the same five intervals for all three outputs. Ours are recovered from "
                     "the output terms: the support (membership > 0, clipped to [0, 1]), the interval where "
                     "membership >= 0.5, and the interval where the term is the dominant one. "
                     + (f"The paper's intervals differ from the supports at {len(ends)} of {2 * len(und)} ends "
                        f"(paper vs ours: {', '.join(ends)}): they look read off a plot rather than computed, so "
                        "no set of triangles matches them exactly.\n" if ends else
                        "The paper's intervals are exactly the supports.\n"))
        rows = [[r["system"], r["term"], f"{r['paper_lo']:g}-{r['paper_hi']:g}",
                 f"{r['support_lo']:.3g}-{r['support_hi']:.3g}", f"{r['half_lo']:.3g}-{r['half_hi']:.3g}",
                 f"{r['dominant_lo']:.3g}-{r['dominant_hi']:.3g}"] for r in levels]
        parts.append(table(["System", "Term", "Paper (Tables 8-10)", "Support", "Membership >= 0.5",
                            "Dominant"], rows))
        parts.append(f"\nThe agent classifies its fear intensity into the five levels with crisp boundaries "
                     f"{', '.join(f'{b:g}' for b in fear_boundaries)} (amygdala config `levels.boundaries`: "
                     "the midpoints of the overlaps of the paper's intervals), so every value the paper names "
                     "for a level falls in that level.")
        parts.append(f"\nFiles: {link(prefix, 'table2.csv')}, {link(prefix, 'levels.csv')}, "
                     f"{link(prefix, 'summary.csv')} (= Table 2 rows; Type 1 has no ticks).")
        return "\n".join(p for p in parts if p is not None)

    highlights = [
        ("Table 2: max |error| over the 14 cases, default rules (fast / scikit-fuzzy)",
         f"{headline['table2_max_abs_error_default']:.3f} / {headline['table2_max_abs_error_default_skfuzzy']:.3f}",
         "0 (its own values)"),
        ("Table 2: cases within 0.01 with Table 1 exactly as printed",
         f"{headline['table2_rows_within_0.01_paper_table1']}/{headline['table2_rows']} (max error "
         f"{headline['table2_max_abs_error_paper_table1']:.2f})", f"{headline['table2_rows']}/{headline['table2_rows']} claimed"),
        ("Tables 8-10: level intervals", "term supports " + ", ".join(
            f"{r['support_lo']:.3g}-{r['support_hi']:.3g}" for r in levels if r["system"] == "undesirability"),
         ", ".join(f"{lo:g}-{hi:g}" for _, lo, hi in paper.LEVEL_RANGES)),
    ]
    return Outcome(NAME, TITLE, render, headline, files, time.monotonic() - t0, highlights)
