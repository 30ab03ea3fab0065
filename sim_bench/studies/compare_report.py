"""docs/comparison.md from a comparison's rows: every number computed here, from the CSV.

The page: how it was run (suite, seeds, wall time), the scaling, the controllers and their
sources, the SUMO cross-check, then one section per design domain (each scenario file names its
domain, sim_bench.domains; issue 22: no headline mixes them): the collisions with their classes,
severity (impact-speed quantiles, a Euro NCAP-style speed-reduction score, pedestrian fatality
risk) and comfort (nuisance brakes, emergency stops per km, jerk, ISO 15622 time) per
controller, a safety-versus-throughput Pareto plot, where EEEC and eeec-plus each lose against the baselines
that ran in that domain, and a table per scenario (collision rate with its 95 % Wilson interval
and the other metrics) with an example time series. Every table is of the shipped system (the
motor board's envelope on); rows with the envelope off add, per domain, "The envelope on and
off" (sim_bench.studies.compare_envelope_report).
"""
from __future__ import annotations

import dataclasses
import os
import pathlib
from typing import Any

from eeec.baselines.catalogue import BASELINES as CATALOGUE
from eeec.baselines.params import source_of
from eeec.controller_registry import controllers
from sim_bench import ncap
from sim_bench.campaign import provenance
from sim_bench.campaign.markdown import table as md_table
from sim_bench import metrics
from sim_bench.campaign.stats import mean, quantile
from sim_bench.domains import DOMAINS
from sim_bench.sonar import FIRMWARE_PING_INTERVAL_S, SonarParams
from sim_bench.studies import compare_envelope_report as env
from sim_bench.studies import definitions, paper
from sim_bench.studies import progress_report as progress
from sim_bench.studies.collision_attribution import margin_figure, section
from sim_bench.studies.compare import CompareResult, cell_stats, domain_of, scenario_for, table

EEEC = "eeec"
# our agents: each domain says where each loses against the baselines (issue 23: eeec-plus's Pareto front)
AGENTS = (EEEC, "eeec-plus")
BASELINES = tuple(CATALOGUE)     # the registry's baselines: what EEEC can lose against


def _f(v: Any, nd: int = 2, unit: str = "") -> str:
    return "-" if v is None else f"{v:.{nd}f}{unit}"


def _span(seeds) -> str:
    return f"1 seed {seeds[0]}" if len(seeds) == 1 else f"{len(seeds)} seeds {seeds[0]}-{seeds[-1]}"


def _rate(st: dict[str, Any]) -> str:
    if not st or not st["runs"]:
        return "-"
    return f"{st['collisions']}/{st['runs']} ({100 * st['rate']:.1f} %, {100 * st['ci_lo']:.1f}-{100 * st['ci_hi']:.1f})"


def _sources() -> dict[str, str]:
    # each baseline's from its data file (its catalogue row names it); eeec-plus's from its own
    out = {name: source_of(b.data).get("citation", "") for name, b in CATALOGUE.items()}
    out["eeec-plus"] = source_of("eeec_plus").get("citation", "") + " (beyond the paper: docs/eeec-plus.md)"
    for name in ("eeec", "eeec-paper-rates", "eeec-table1"):
        out[name] = "the EEEC_Agent paper (../shared/reference/eeec-paper.md); this repository's reading of it"
    return out


def domains_of(res: CompareResult) -> dict[str, list]:
    """domain -> the suite's scenario entries in it, in sim_bench.domains' order."""
    by: dict[str, list] = {}
    for item in res.suite.scenarios:
        by.setdefault(domain_of(item) or "", []).append(item)
    return {d: by[d] for d in [*DOMAINS, ""] if d in by}


def pareto_figure(res: CompareResult, tab, items, path: pathlib.Path, title: str) -> pathlib.Path:
    """Collision rate over the runs of `items` (one domain's scenarios) against throughput (progress,
    progress_report, relative to the best controller's on each scenario, averaged over them)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    suite = res.suite
    fig, ax = plt.subplots(figsize=(7, 5))
    markers = {cond: m for cond, m in zip(suite.sonar, "osD^v")}
    colours = plt.get_cmap("tab10")
    for ci, c in enumerate(suite.controllers):
        for cond in suite.sonar:
            rels, k, n = [], 0, 0
            for item in items:
                st = tab.get((item.id, cond, c))
                best = max((tab[(item.id, cond, o)]["progress_mean"] or 0.0 for o in suite.controllers
                            if (item.id, cond, o) in tab), default=0.0)
                if st and st["runs"] and best > 0:
                    rels.append((st["progress_mean"] or 0.0) / best)
                    k += st["collisions"]
                    n += st["runs"]
            if n:
                ax.scatter(sum(rels) / len(rels), 100.0 * k / n, marker=markers[cond], s=60,
                           color=colours(ci % 10), label=f"{c} ({cond})", alpha=0.85)
    ax.set_xlabel("throughput: progress (distance / scenario duration) / best controller's, averaged over the "
                  "domain's scenarios")
    ax.set_ylabel("collision rate over the domain's runs, %")
    ax.set_title(f"{title}: safety against throughput (better: right and low)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plots(res: CompareResult, tab, fig_dir: pathlib.Path) -> dict[str, str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig_dir.mkdir(parents=True, exist_ok=True)
    out: dict[str, str] = {}
    suite = res.suite
    for domain, items in domains_of(res).items():
        p = pareto_figure(res, tab, items, fig_dir / f"pareto-{domain or 'none'}.png", domain or "no domain")
        out[f"pareto:{domain}"] = p.name
    for item in suite.scenarios:
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
        for c in suite.controllers:
            tr = res.traces.get((item.id, c))
            if not tr:
                continue
            t = [r[0] for r in tr]
            a1.plot(t, [float("nan") if r[1] is None else r[1] for r in tr], lw=1, label=c)
            a2.plot(t, [r[2] for r in tr], lw=1, label=c)
        a1.set_ylabel("true gap, m")
        a2.set_ylabel("ego speed, m/s")
        a2.set_xlabel("scenario time, s")
        a1.set_title(f"{item.id}, seed {suite.seeds[0]}, {next(iter(suite.sonar))} sonar")
        a1.grid(alpha=0.3)
        a2.grid(alpha=0.3)
        a1.legend(fontsize=7, ncol=4)
        fig.tight_layout()
        p = fig_dir / f"example-{item.id}.png"
        fig.savefig(p, dpi=100)
        plt.close(fig)
        out[item.id] = p.name
    return out


def _identical(res: CompareResult) -> dict[str, tuple[int, int]]:
    keyed = {(r["scenario"], r["sonar"], r["seed"], r["controller"]): r for r in res.rows if r.get("status") == "ok"}
    out: dict[str, tuple[int, int]] = {}
    for v in ("eeec-table1", "eeec-paper-rates"):
        same = n = 0
        for (sc, cond, seed, c), r in keyed.items():
            if c != v or (sc, cond, seed, EEEC) not in keyed:
                continue
            e = keyed[(sc, cond, seed, EEEC)]
            n += 1
            same += all(r.get(k) == e.get(k) for k in ("min_gap_m", "final_gap_m", "mean_speed_mps"))
        if n:
            out[v] = (same, n)
    return out


from sim_bench.studies.collision_attribution import (  # noqa: E402
    CLASSES, ORACLE_PHYSICAL, ORACLE_SENSOR, bound_beats_physical, classify)

PAPER_6C = "6c_pedestrian"      # the suite entry that is the paper's section 6 C test


def classes_per_scenario(res: CompareResult) -> list[str]:
    """One row per scenario and sonar condition, one column per controller: collisions as
    total (unavoidable / sensor-limited / decision-limited)."""
    suite = res.suite
    cls = classify(res.rows)
    body = []
    for item in suite.scenarios:
        for cond in suite.sonar:
            cells = []
            for c in suite.controllers:
                ks = [v for k, v in cls.items() if k[0] == item.id and k[1] == cond and k[3] == c]
                hit = [v for v in ks if v != "none"]
                if not ks:
                    cells.append("–")
                elif not hit:
                    cells.append(f"0/{len(ks)}")
                else:
                    cells.append(f"{len(hit)}/{len(ks)} (" + "/".join(str(hit.count(k)) for k in CLASSES) + ")")
            body.append([item.id, cond, *cells])
    return [md_table(["scenario", "sonar", *(f"`{c}`" for c in suite.controllers)], body), ""]


SIDE = "eeec-side"


def side_intrusion(res: CompareResult) -> list[str]:
    """`eeec-side` against `eeec`, run for run (same scenario, sonar and seed): collisions either
    way, the runs one avoided and the other did not, hard brakes and first brakes (a brake where
    the other drove on is a false brake where nobody crossed)."""
    suite = res.suite
    if SIDE not in suite.controllers or EEEC not in suite.controllers:
        return []
    keyed = {(r["scenario"], r["sonar"], int(float(r["seed"])), r["controller"]): r
             for r in res.rows if r.get("status") == "ok"}
    body = []
    for item in suite.scenarios:
        for cond in suite.sonar:
            pairs = [(keyed[k], keyed[(*k[:3], SIDE)]) for k in keyed
                     if k[0] == item.id and k[1] == cond and k[3] == EEEC and (*k[:3], SIDE) in keyed]
            if not pairs:
                continue
            n = len(pairs)
            off = sum(int(a["collision"] or 0) for a, _ in pairs)
            on = sum(int(b["collision"] or 0) for _, b in pairs)
            gained = sum(1 for a, b in pairs if int(a["collision"] or 0) and not int(b["collision"] or 0))
            lost = sum(1 for a, b in pairs if int(b["collision"] or 0) and not int(a["collision"] or 0))
            hard = [sum(float(r["hard_brakes"] or 0) for r in side) / n for side in zip(*pairs)]
            braking = [sum(1 for r in side if r.get("first_brake_t_s") not in (None, "")) for side in zip(*pairs)]
            body.append([item.id, cond, n, off, on, gained, lost, f"{hard[0]:.2f} / {hard[1]:.2f}",
                         f"{braking[0]} / {braking[1]}"])
    return [md_table(["scenario", "sonar", "pairs", "collisions `eeec`", "collisions `eeec-side`",
                      "avoided only with it", "hit only with it", "hard brakes / run, off / on",
                      "runs braking, off / on"], body), ""]


def classes_of(res: CompareResult) -> bool:
    return ORACLE_PHYSICAL in res.suite.controllers and ORACLE_SENSOR in res.suite.controllers


def _paper_6c(res: CompareResult, fig_dir: pathlib.Path, tag: str = "") -> list[str]:
    """The honest figure for the paper's 6 C: classes with Wilson intervals beside the paper's row and
    the paper's sample size, the stopping-margin quantiles and their distribution."""
    suite, seeds = res.suite, res.suite.seeds
    n_paper = int(paper_6c_row()[2])
    small = (f"; the first rows are seeds {seeds[0]}-{seeds[n_paper - 1]} alone, the paper's sample size"
             if len(seeds) > n_paper else "")
    item = next(i for i in suite.scenarios if i.id == PAPER_6C)
    L = [f"### The paper's 6 C over {len(seeds)} seeds ({definitions.setup_of(item.scenario, item.duration_s)})\n",
         f"The paper ran its pedestrian test {n_paper} times and reports no collision. Here the same test "
         f"(`{PAPER_6C}`) over seeds {seeds[0]}-{seeds[-1]}, classed as above{small}. Stopping margin: the "
         "ground-truth closest approach of the runs without contact (5th percentile and median).\n"]
    for cond in suite.sonar:
        fig_name = f"margins-{PAPER_6C}{tag}-{cond}.png"
        margin_figure(res.rows, PAPER_6C, cond, suite.controllers, fig_dir / fig_name,
                      title=f"{PAPER_6C}, {cond} sonar, seeds {seeds[0]}-{seeds[-1]}")
        if len(suite.sonar) > 1:
            L.append(f"{cond} sonar:\n")
        L.extend(section(res.rows, PAPER_6C, cond, suite.controllers, seeds, paper_row=paper_6c_row(),
                         figure=f"![stopping margins]({fig_dir.name}/{fig_name})"))
    return L


def paper_6c_row() -> list[str]:
    """The paper's own sample for 6 C: its repetitions; it reports no collision ("each time")."""
    n = paper.TYPE3C["reps"]
    return ["the paper, section 6 C", "EEEC_Agent (the prototype)", str(n), f"0/{n} (\"each time\" avoided)",
            "–", "–", "–", "–", "–"]


def baselines_present(res: CompareResult, tab, items=None) -> list[str]:
    """The registry's baselines that have rows on `items` (default: every scenario of the suite)."""
    items = res.suite.scenarios if items is None else items
    return [b for b in res.suite.controllers if b in BASELINES and
            any((tab.get((item.id, cond, b)) or {}).get("runs") for item in items for cond in res.suite.sonar)]


def losses(res: CompareResult, tab, items=None, agent: str = EEEC) -> list[str]:
    """Where `agent` (default EEEC) does worse than a baseline on `items` (default: every scenario),
    against the baselines present in those rows, with what the data say about why."""
    lines: list[str] = []
    suite = res.suite
    if agent not in suite.controllers:
        return lines
    name = "EEEC" if agent == EEEC else f"`{agent}`"
    present = baselines_present(res, tab, items)
    for item in (suite.scenarios if items is None else items):
        for cond in suite.sonar:
            e = tab.get((item.id, cond, agent))
            if not e or not e["runs"]:
                continue
            for b in present:
                if (item.id, cond, b) not in tab:
                    continue
                o = tab[(item.id, cond, b)]
                if not o["runs"]:
                    continue
                where = f"**{item.id}, {cond} sonar, against {b}**"
                if e["collisions"] / e["runs"] > o["collisions"] / o["runs"]:
                    sig = "the 95 % intervals do not overlap" if e["ci_lo"] > o["ci_hi"] else \
                        "the 95 % intervals overlap"
                    lines.append(
                        f"- {where}: {name} collides more, {_rate(e)} against {_rate(o)} ({sig}). {name} first "
                        f"braked at a median true TTC of {_f(e['first_brake_ttc_median'])} s, {b} at "
                        f"{_f(o['first_brake_ttc_median'])} s; {name}'s mean impact speed "
                        f"{_f(e['impact_mean'])} m/s.")
                if o["progress_mean"] and e["progress_mean"] is not None and \
                        e["progress_mean"] < 0.95 * o["progress_mean"] and \
                        o["collisions"] / o["runs"] <= e["collisions"] / e["runs"]:
                    lines.append(
                        f"- {where}: {name} is slower, progress {_f(e['progress_mean'])} m/s against "
                        f"{_f(o['progress_mean'])} m/s, with no more collisions for {b}. {name}'s median final gap "
                        f"is {_f(e['final_gap_median'])} m against {_f(o['final_gap_median'])} m and its mean "
                        f"headway {_f(e['headway_mean'])} s against {_f(o['headway_mean'])} s.")
                if e["comfort_mean"] is not None and o["comfort_mean"] is not None and \
                        e["comfort_mean"] > o["comfort_mean"] + 0.1 and \
                        o["collisions"] / o["runs"] <= e["collisions"] / e["runs"]:
                    lines.append(
                        f"- {where}: {name} is harsher, {_f(e['comfort_mean'])} s per run above the ISO 15622 "
                        f"comfort limits against {_f(o['comfort_mean'])} s, {_f(e['hard_mean'])} hard brakes "
                        f"per run against {_f(o['hard_mean'])}, with no more collisions for {b}.")
    return lines


def _ok_rows(res: CompareResult, ids: set[str], cond: str, c: str) -> list[dict[str, Any]]:
    return [r for r in res.rows if r["scenario"] in ids and r["sonar"] == cond and r["controller"] == c
            and r.get("status") == "ok"]


def _q3(xs: list[float]) -> str:
    if not xs:
        return "-"
    text = " / ".join(_f(quantile(xs, q, method="nearest")) for q in (0.5, 0.9, 1.0))
    standing = sum(1 for x in xs if x < metrics.MOVING_MPS)
    # a contact below walking pace is most often the ego standing and the object walking into it
    return text + (f" ({standing} below {metrics.MOVING_MPS:g} m/s)" if standing else "")


def severity_cells(res: CompareResult, ids: set[str], cond: str, c: str,
                   nuisance: dict[tuple[str, str, str], tuple[int, int]],
                   durations: dict[str, float] | None = None) -> dict[str, Any]:
    """One controller's severity and comfort over one domain's scenarios under one sonar condition,
    from the rows (sim_bench.metrics); `durations`: progress_report.scenario_durations of the suite."""
    durations = progress.scenario_durations(res.suite) if durations is None else durations
    ok = _ok_rows(res, ids, cond, c)
    hits = [r for r in ok if int(r["collision"] or 0)]
    impacts = [float(r["impact_speed_mps"]) for r in hits if r.get("impact_speed_mps") is not None]
    scores = [x for x in (metrics.ncap_score(r) for r in ok) if x is not None]
    risks = [metrics.fatality_risk(r) for r in ok]
    weighted = [x for x in risks if x is not None]
    k_nuis = n_nuis = 0
    for sc in ids:
        k, n = nuisance.get((sc, cond, c), (0, 0))
        k_nuis, n_nuis = k_nuis + k, n_nuis + n
    stops = sum(int(r.get("emergency_stops") or 0) for r in ok)
    dist = sum(float(r.get("distance_m") or 0.0) for r in ok)
    have_stops = any(r.get("emergency_stops") is not None for r in ok)
    return {
        "runs": len(ok), "collisions": len(hits), "impact": _q3(impacts),
        "ncap": mean(scores), "risk_per_100": None if not weighted else 100.0 * sum(weighted) / len(weighted),
        "unweighted": sum(1 for r in hits if metrics.fatality_risk(r) is None),
        "nuisance": (k_nuis, n_nuis), "stops_per_km": metrics.per_full_scale_km(stops, dist) if have_stops else None,
        "hard": mean([float(r["hard_brakes"]) for r in ok if r.get("hard_brakes") is not None]),
        "jerk_rms": mean([float(r["rms_jerk_mps3"]) for r in ok if r.get("rms_jerk_mps3") is not None]),
        "jerk_peak": quantile([float(r["max_jerk_mps3"]) for r in ok if r.get("max_jerk_mps3") is not None], 0.95,
                              method="nearest"),
        "iso": mean([float(r["comfort_violation_s"]) for r in ok if r.get("comfort_violation_s") is not None]),
        "progress": progress.mean_progress(ok, durations),
    }


def _classes_cell(cls, ids: set[str], cond: str, c: str) -> str:
    got = [v for k, v in cls.items() if k[0] in ids and k[1] == cond and k[3] == c]
    if not got:
        return "-"
    return " / ".join(str(got.count(k)) for k in CLASSES) + (f" ({got.count(None)} unclassified)" if None in got else "")


def domain_section(res: CompareResult, tab, domain: str, items, fig_dir: pathlib.Path, figs: dict[str, str],
                   durations: dict[str, float] | None = None) -> list[str]:
    """One design domain: its safety and severity table, its comfort table, its Pareto plot, where
    EEEC and eeec-plus each lose against the baselines that ran in it, its per-scenario class table."""
    suite = res.suite
    ids = {item.id for item in items}
    title = DOMAINS.get(domain, "Scenarios without a domain")
    L = [f"## {title}\n", f"Scenarios: {', '.join(f'`{i.id}`' for i in items)}. Every figure of this section "
         "is over these scenarios' rows alone.\n"]
    with_classes = classes_of(res)
    cls = classify(res.rows) if with_classes else {}
    nuisance = metrics.nuisance_runs(res.rows) if ORACLE_PHYSICAL in suite.controllers else {}
    durations = progress.scenario_durations(suite) if durations is None else durations
    for cond in suite.sonar:
        cells = {c: severity_cells(res, ids, cond, c, nuisance, durations) for c in suite.controllers}
        # a controller whose runs all raised stays: its errors are counted
        ran = {r["controller"] for r in res.rows if r["scenario"] in ids and r["sonar"] == cond}
        cells = {c: v for c, v in cells.items() if c in ran}
        if not cells:
            continue
        L.append(f"### {cond} sonar: safety and severity\n")
        body = []
        for c, v in cells.items():
            st = cell_stats(_ok_rows(res, ids, cond, c))
            risk = "-" if v["risk_per_100"] is None else f"{v['risk_per_100']:.2f}"
            if v["unweighted"]:
                risk += f" ({v['unweighted']} vehicle hit(s) unweighted)"
            row = [f"`{c}`", _rate(st)]
            if with_classes:
                row.append(_classes_cell(cls, ids, cond, c))
            row += [v["impact"], "-" if v["ncap"] is None else f"{100 * v['ncap']:.1f} %", risk]
            body.append(row)
        head = ["controller", "collisions (rate, 95 % CI)"]
        if with_classes:
            head.append("unavoidable / sensor-limited / decision-limited")
        head += ["impact m/s p50 / p90 / max", "NCAP-style score", "pedestrian fatality risk / 100 runs"]
        L.append(md_table(head, body))
        L.append("")
        L.append(f"### {cond} sonar: comfort and throughput\n")
        body = []
        for c, v in cells.items():
            k, n = v["nuisance"]
            body.append([f"`{c}`", f"{k}/{n}" if n else "-", _f(v["stops_per_km"]), _f(v["hard"]), _f(v["jerk_rms"], 1),
                         _f(v["jerk_peak"], 1), _f(v["iso"]), _f(v["progress"]),
                         sum(1 for r in res.rows if r["scenario"] in ids and r["sonar"] == cond
                             and r["controller"] == c and r.get("status") != "ok")])
        L.append(md_table(["controller", "nuisance-brake runs", "emergency stops / full-scale km", "hard brakes / run",
                           "RMS jerk m/s^3", "peak jerk p95 m/s^3", "ISO 15622 s / run", progress.LABEL,
                           "errors"], body))
        L.append("")
    key = f"pareto:{domain}"
    if key in figs:
        L.append(f"![Pareto, {domain or 'no domain'}]({fig_dir.name}/{figs[key]})\n")
    if with_classes:
        L.append("Collisions per scenario, out of runs, and in brackets unavoidable / sensor-limited / "
                 "decision-limited:\n")
        sub_res = CompareResult(dataclasses.replace(suite, scenarios=tuple(items)), res.csv_path, res.rows)
        L.extend(classes_per_scenario(sub_res))
    present = baselines_present(res, tab, items)
    for agent in (a for a in AGENTS if a in suite.controllers):
        L.append(f"### Where {'EEEC' if agent == EEEC else f'`{agent}`'} loses in this domain\n")
        if not present:
            L.append("- No baseline ran in this domain: there is nothing to lose against.\n")
        else:
            lost = losses(res, tab, items, agent)
            L.extend(lost if lost else [f"- Nowhere in these runs against {', '.join(f'`{b}`' for b in present)}, by "
                                        "these rules: more collisions, or 5 % slower or harsher with no more "
                                        "collisions for the baseline."])
            L.append("")
    return L


ENVELOPE_TEXT = (
    "The same scenarios, sonar and seeds with the motor board's safety envelope on (the shipped system, as in the "
    "tables above) and off (`--envelope off`: the host alone decides what reaches the motor, "
    "`BenchOptions.envelope = False`), run for run: each controller over the pairs of runs both sides made without "
    "error. A cell of two values is *on / off*. Nuisance-brake runs are counted against the physical oracle's runs with the "
    "envelope {reference}; **envelope braked** the runs in which the motor board's envelope braked on its own "
    "(Event envelope_clip with a braking rule: front stale, stopping distance, object vanished). The envelope "
    "*saves* a controller where it has fewer collisions with it, *costs it speed* where its progress with it is "
    "lower by more than {cost:g} %.\n")


def envelope_section(full: CompareResult, items, durations: dict[str, float] | None = None) -> list[str]:
    """One design domain's "The envelope on and off": per sonar condition and controller, its runs with
    the envelope on against the same runs with it off (compare_envelope_report), a table and the words."""
    suite = full.suite
    ids = {item.id for item in items}
    if env.sides_of(r for r in full.rows if r["scenario"] in ids) != ("on", "off"):
        return []
    L = ["### The envelope on and off\n"]
    durations = progress.scenario_durations(suite) if durations is None else durations
    intro = None
    for cond in suite.sonar:
        cells, left = env.on_off_cells(full.rows, ids, cond, suite.controllers, durations)
        if not cells and not left:
            continue
        if intro is None:
            ref = next((v["reference"] for v in cells.values()), "off")
            intro = ENVELOPE_TEXT.format(reference=ref, cost=100 * env.SPEED_COST)
            L.append(intro)
        L.append(f"{cond} sonar:\n")
        body = []
        for c, v in cells.items():
            on, off = v["on"], v["off"]
            body.append([f"`{c}`", v["pairs"], _rate(on["stats"]), _rate(off["stats"]), f"{v['avoided']} / {v['hit']}",
                         f"{_f(on['stats']['impact_mean'])} / {_f(off['stats']['impact_mean'])}",
                         f"{_f(on['progress'])} / {_f(off['progress'])}",
                         env.nuisance_text(on["nuisance"], off["nuisance"]),
                         f"{_f(on['stops_per_km'])} / {_f(off['stops_per_km'])}",
                         f"{'-' if on['braked'] is None else on['braked']} / "
                         f"{'-' if off['braked'] is None else off['braked']}"])
        if body:
            L.append(md_table(["controller", "pairs", "collisions on (rate, 95 % CI)", "collisions off (rate, 95 % CI)",
                               "avoided only with it / hit only with it", "mean impact m/s", progress.LABEL,
                               "nuisance-brake runs", "emergency stops / full-scale km", "runs the envelope braked"],
                              body))
            L.append("")
            L.extend(env.verdict(c, v) for c, v in cells.items())
            line = env.summary_line(cells)
            if line:
                L += ["", line]
            L.append("")
        for c, why in left.items():
            L.append(f"- Left out: `{c}`: {why}.")
        if left:
            L.append("")
    return L if intro is not None else []


SEVERITY_TEXT = (
    "Severity and comfort, from the rows (`sim_bench/metrics.py` defines each one): **impact m/s** the "
    "ground-truth closing speed at the first contact, median / 90th percentile / largest over the collisions; "
    "**NCAP-style score** the mean over the runs of a Euro NCAP-style speed-reduction score (1 for a run without "
    "a collision, else (v_test - v_impact) / v_test, v_test the approach speed), after the AEB rule of the Euro "
    "NCAP Assessment Protocol - Safety Assist v9.0.1 (2019) as we read it, without its colour bands and "
    "per-speed weights; **pedestrian fatality risk** the expected deaths per 100 runs by Rosen & Sander's "
    "(2009, Accident Analysis & Prevention 41(3)) logistic curve of impact speed, the platform's impact speed "
    "scaled to full scale first (v / K, K = " + f"{ncap.K:g}" + "); vehicle hits get no weight (no occupant curve "
    "applies to this bench) and are counted apart; **nuisance-brake runs** runs with a hard brake (> 4 m/s^2) "
    "on a scenario, sonar and seed where the physical oracle, which knows every path, never braked, out of the "
    "runs with such a twin; **emergency stops** hard brakes that end at a standstill, per km of full-scale "
    "distance (the platform's metres / K); **jerk** from the 10 Hz acceleration; " + progress.DEFINITION + ". "
    "String stability and "
    "throughput on the ring are properties of a traffic of many vehicles, not of these single-vehicle runs: "
    "they are on [docs/traffic.md](traffic.md) (`eeec sumo`).\n")


def write_report(res: CompareResult, md_path: str | os.PathLike, command: str = "",
                 crosscheck: list[dict[str, Any]] | None = None,
                 also: list[CompareResult] | None = None) -> pathlib.Path:
    """`also`: other comparisons' results (load_result) whose paper-6C figure the page shows too.
    The tables are of one envelope side (on, the shipped system, when it ran); with both sides each
    domain adds the envelope on and off."""
    md = pathlib.Path(md_path)
    fig_dir = md.parent / (md.stem + "-figures")
    full = res
    shown = env.shipped_side(full)
    res = env.side_result(full, shown)
    # another comparison's 6 C on the same side as this page's tables, when it has it
    also = [env.side_result(o, shown if shown in env.sides_of(o.rows) else env.shipped_side(o)) for o in also or ()]
    suite = res.suite
    durations = progress.scenario_durations(suite)       # each scenario file read once per page
    tab = progress.add_to_table(table(res), res.rows, durations)
    figs = _plots(res, tab, fig_dir)
    ok = [r for r in res.rows if r.get("status") == "ok"]
    seeds = suite.seeds
    L: list[str] = []
    # one code behind every row, the --also comparisons' included (ProvenanceError names both)
    prov = provenance.combine([(str(r.csv_path), r.provenance or provenance.single([], str(r.csv_path)))
                               for r in [full, *also]], str(md))
    sides = env.sides_of(full.rows) or (shown,)
    full_ok = [r for r in full.rows if r.get("status") == "ok"]
    L.append(f"# {suite.title}\n")
    off_seeds = full.suite.seeds_of("off")
    if "off" in sides and "on" in sides and off_seeds != seeds:
        seed_text = f"{_span(seeds)} with the envelope on, {_span(off_seeds)} with it off"
    else:
        seed_text = f"{len(seeds)} seeds {seeds[0]}-{seeds[-1]}"
    L.append(f"Generated by `{command or 'eeec compare'}` from `{res.csv_path.name}` "
             f"({len(full.rows)} runs: {len(suite.controllers)} controllers x {len(suite.scenarios)} scenarios x "
             f"{len(suite.sonar)} sonar conditions x envelope {' and '.join(sides)} x {seed_text}; "
             f"{len(full.rows) - len(full_ok)} errors). {provenance.head_line(prov)} Every "
             "number below is computed from that file; nothing is typed in by hand.\n")
    if shown == "on":
        line = "Every table below is of the shipped system: the motor board's safety envelope on."
        if "off" in sides:
            line += (" Each design domain's section \"The envelope on and off\" sets the same runs with it off (the "
                     "host alone) beside them.")
    else:
        line = ("Every table below is of the host alone: the motor board's safety envelope off (`--envelope off`), "
                "not the shipped system.")
    L.append(line + "\n")
    inv = res.invocations or ([{"ran": res.ran, "wall_s": res.wall_s, "jobs": res.jobs}] if res.ran else [])
    ran = sum(i["ran"] for i in inv)
    wall = sum(i["wall_s"] for i in inv)
    if ran:
        per = wall / ran
        jobs = sorted({i["jobs"] for i in inv})
        line = (f"Wall time: {wall / 60:.1f} min for {ran} runs on {'/'.join(map(str, jobs))} worker "
                f"process(es) ({len(inv)} invocation(s)), {per:.3f} s per run.")
        if suite.target:
            runs_goal, minutes = suite.target
            need = runs_goal * per / 60
            line += (f" The suite's goal is {runs_goal} runs in {minutes:g} min or less; at the measured rate they "
                     f"take {need:.1f} min: {'within' if need <= minutes else 'over'} the goal.")
        L.append(line + "\n")
    front_cycle = 3 * FIRMWARE_PING_INTERVAL_S   # the round robin front, left, right
    L.extend(definitions.standing_section(res.rows, suite.controllers, list(suite.sonar)))
    L.append("## How the scenarios are scaled\n")
    L.append(f"The platform is a 1:10 car at 0-3 m/s. Euro NCAP's Car-to-Car Rear scenarios (`sim_bench/ncap.py`) "
             f"are scaled by K = {ncap.K:g}: speeds and distances x K, times and accelerations unchanged. "
             f"50 km/h becomes {ncap.speed(50):.2f} m/s and the 12 m CCRb gap {12 * ncap.K:.1f} m. TTCs and "
             "time headways, which the controllers and the sensors respond to, stay as in the protocol; "
             "decelerations stay physical, since friction does not shrink with the car. The price: the "
             "kinematics are not similar, a target braking at -6 m/s^2 from "
             f"{ncap.speed(50):.2f} m/s stops in {ncap.speed(50) / 6:.2f} s, not the protocol's "
             f"{50 / 3.6 / 6:.2f} s. The alternative (speeds x K, distances x K^2, time x K) keeps the kinematics "
             f"but starts every run at TTC {ncap.START_TTC_S * ncap.K:.1f} s, which leaves a controller about "
             f"{ncap.START_TTC_S * ncap.K / front_cycle:.0f} front-sonar readings (one every {front_cycle:.3f} s) "
             "for the whole test. The baselines' parameters follow the same rule (data files in "
             "`host/eeec/baselines/data/`).\n")
    if any(item.scenario.startswith("comparison/cp") for item in suite.scenarios):
        near, far = ncap.CP["cpna"], ncap.CP["cpfa"]
        L.append(f"The Car-to-Pedestrian crossing tests scale the same way: CPNA, an adult from the nearside (the "
                 f"right kerb) at {near[1]:g} km/h ({ncap.speed(near[1]):.3f} m/s) starting {near[2]:g} m "
                 f"({near[2] * ncap.K:.2f} m) from the ego's path, and CPFA, from the farside at {far[1]:g} km/h "
                 f"({ncap.speed(far[1]):.3f} m/s) from {far[2]:g} m ({far[2] * ncap.K:.2f} m); the dummy "
                 f"{ncap.EPTA_WIDTH_M:g} x {ncap.EPTA_DEPTH_M:g} m becomes {ncap.EPTA_WIDTH_M * ncap.K:.2f} x "
                 f"{ncap.EPTA_DEPTH_M * ncap.K:.2f} m. Unbraked, the ego meets it at TTC {ncap.CP_START_TTC_S:g} s "
                 "with its centre at " + ", ".join(f"{int(f * 100)}" for f in ncap.CP_IMPACT_FRACTIONS) +
                 " % of the ego's width from the side it comes from. The protocol runs CPNA-25, CPNA-75 and "
                 "CPFA-50; the other three complete the grid. The start and acceleration distances are the "
                 "protocol's as we know them: the protocol document could not be consulted offline "
                 "(`sim_bench/ncap.py`). Like every controller here, the ego drives itself: it is not held at "
                 "the test speed by a robot driver until it brakes, so it may reach the line earlier or later "
                 "than the unbraked timing.\n")
    base = SonarParams()
    conds = []
    for cond, keys in suite.sonar.items():
        if keys:
            conds.append(f"**{cond}**: " + ", ".join(f"{k} {v:g} (default {getattr(base, k):g})"
                                                     for k, v in keys.items()))
        else:
            conds.append(f"**{cond}**: the scenario's own sonar (dropout {base.dropout_prob:g}, noise "
                         f"{base.noise_sd_m * 1000:g} mm + {base.noise_rel * 100:g} % of range, no ghost echoes)")
    L.append("Sonar conditions: " + "; ".join(conds) + ".\n")
    L.append("Metrics come from the ground truth, never from what a controller believes "
             "(`sim_bench/metrics.py` defines each one).\n")
    L.append("## Controllers\n")
    src = _sources()
    L.append(md_table(["controller", "what", "source"],
                      [[f"`{c}`", controllers()[c.partition(":")[0]].description, src.get(c.partition(":")[0], "")]
                       for c in suite.controllers]))
    L.append("")
    L.append("The fuzzy TTC controller is our own design after Milanes et al.'s idea: the 2012 paper's own "
             "tables could not be checked (`host/eeec/baselines/data/fuzzy_ttc_model.toml`).\n")
    if crosscheck:
        L.append("## Cross-check against SUMO\n")
        L.append("SUMO's own followers and ours behind the same 60 s stop-and-go leader "
                 "(`python -m sim_bench.studies.sumo_xcheck`):\n")
        L.append(md_table(["model", "steps", "step", "RMS speed difference", "max difference"],
                       [[r["model"], r["steps"], f"{r['step_s']:g} s", f"{r['rms_speed_mps']:.2e} m/s",
                         f"{r['max_abs_speed_mps']:.2e} m/s"] for r in crosscheck]))
        L.append("")
    if classes_of(res):
        L.append("## How collisions are classed\n")
        L.append("Each collision, against the two oracles on the same scenario, sonar and seed: **unavoidable** "
                 "(the physical oracle, with true positions and paths and the tyre limit, collided too), "
                 "**sensor-limited** (the physical oracle avoided it, the sensor bound with the same sonar did not: it "
                 "brakes in full from the first front echo on, the earliest any controller on this sonar can act, so "
                 "no controller braking on it could have avoided the collision), **decision-limited** (the sensor "
                 "bound avoided it). The sensor bound, `oracle-sensor-bound` (`sim_bench/oracles.py`), replaces the "
                 "old last-moment sensor oracle, which braked only inside its stopping distance and so could call an "
                 "avoidable collision sensor-limited (issue 22). The classes are given per design domain below.\n")
        beaten = bound_beats_physical(res.rows)
        if beaten:
            L.append(f"On {len(beaten)} scenario, sonar and seed(s) the sensor bound avoided a collision the physical "
                     "oracle had (it brakes only for a conflict within its prediction horizon): there \"unavoidable\" "
                     "is too strong. " + ", ".join(f"{sc} {cond} seed {seed}" for sc, cond, seed in beaten[:20])
                     + (" and more" if len(beaten) > 20 else "") + ".\n")
    L.append("## Results by design domain\n")
    L.append("Each scenario file names its design domain (`domain = ...`, `sim_bench/domains.py`); each domain "
             "is judged on its own, with its own tables, Pareto plot and losses, and no figure on this page adds "
             "runs of two domains together.\n")
    L.append(SEVERITY_TEXT)
    groups = domains_of(res)
    for domain, items in groups.items():
        L.extend(domain_section(res, tab, domain, items, fig_dir, figs, durations))
        L.extend(envelope_section(full, items, durations))
        if classes_of(res) and any(item.id == PAPER_6C for item in items):
            L.extend(_paper_6c(res, fig_dir))
    for other in also:
        if classes_of(other) and any(item.id == PAPER_6C for item in other.suite.scenarios):
            side = other.suite.envelope[0]
            note = "" if side == shown else f", envelope {side}: not the side of the tables above"
            L.append(f"## The paper's 6 C over more seeds (suite `{other.suite.name}`{note})\n")
            L.append(f"From `{other.csv_path.as_posix()}`, the rows of `eeec compare --suite {other.suite.name}`:\n")
            L.extend(_paper_6c(other, fig_dir, tag=f"-{other.suite.name}"))
    side = side_intrusion(res)
    if side:
        L.append("## Side intrusion on and off\n")
        L.append(f"`{SIDE}` is `{EEEC}` with the side-sonar intrusion option (beyond the paper, off by default; "
                 "`docs/appraisal.md` section 11), its side sonars at the front corners. Run for run on the same "
                 "scenario, sonar and seed:\n")
        L.extend(side)
    pairs = _identical(res)
    if pairs:
        L.append("EEEC variants against the default, run for run (same scenario, sonar and seed): " +
                 "; ".join(f"`{v}` ended exactly as `eeec` (min gap, final gap, mean speed) in {k} of {n} runs"
                           for v, (k, n) in pairs.items()) + ".\n")
    L.append("## Per scenario\n")
    L.append("Columns: collisions (rate, 95 % Wilson interval); mean impact speed of the collisions; median min "
             "gap; median min TTC; mean time with TTC < 1.5 s; mean time headway; progress (distance over the "
             "scenario's duration); median max "
             "deceleration; mean RMS jerk; hard brakes (> 4 m/s^2) per run; seconds per run above ISO 15622's "
             "limits; median true TTC at the first brake. Grouped by design domain.\n")
    for domain, items in groups.items():
        L.append(f"### {domain or 'no domain'}\n")
        for item in items:
            desc = scenario_for(item, {}).description
            L.append(f"#### {item.id}\n\n{desc} (`{item.scenario}`)\n")
            for cond in suite.sonar:
                L.append(f"{cond} sonar:\n")
                body = []
                for c in suite.controllers:
                    st = tab.get((item.id, cond, c))
                    if not st:
                        continue
                    body.append([f"`{c}`", _rate(st), _f(st["impact_mean"]), _f(st["min_gap_median"]),
                                 _f(st["min_ttc_median"]), _f(st["ttc15_mean"]), _f(st["headway_mean"]),
                                 _f(st["progress_mean"]), _f(st["decel_median"]), _f(st["jerk_mean"], 1),
                                 _f(st["hard_mean"]), _f(st["comfort_mean"]), _f(st["first_brake_ttc_median"])])
                L.append(md_table(["controller", "collisions", "impact m/s", "min gap m", "min TTC s", "TTC<1.5 s",
                                   "headway s", "progress m/s", "max decel", "jerk", "hard", "ISO s", "brake TTC s"], body))
                L.append("")
            if item.id in figs:
                L.append(f"![{item.id}]({fig_dir.name}/{figs[item.id]})\n")
    md.parent.mkdir(parents=True, exist_ok=True)
    md.write_text("\n".join(L) + "\n")
    return md


__all__ = ["write_report", "losses", "baselines_present", "domain_section", "domains_of", "envelope_section",
           "severity_cells"]
