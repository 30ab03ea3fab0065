"""Experiments Type 2 (paper sections 4.2, 5.2): the NetLogo car-following study.

The five setups of Table 7, each repeated 50 times (BehaviorSpace) for 100
ticks, in the re-implemented NetLogo world (`netlogo.py`). Fear is computed
by the fuzzy engine through the agent's appraisal, as the NetLogo model got
its fuzzy values from MATLAB through SimConnect.
"""
from __future__ import annotations

import time
from typing import Any

import numpy as np
from scipy import stats

from eeec.amygdala.appraisal import stopping_sight_distance
from eeec.amygdala.config import load_config

from . import netfear, netlogo, paper, plots
from .common import Context, Outcome
from .netfear import NetLogoFear
from .report import command_section, image, link, num, table
from .runner import RunSpec, derive_seed, run_specs
from .tidy import write_csv

NAME = "type2"
TITLE = "Type 2: the NetLogo car-following study (Tables 7, 11-13, figures 9-11)"

# NetLogo speeds are patches/tick; "mph" = 100 x that, so only one of them is stored.
TICK_COLUMNS = ["rule", "setup", "rep", "seed", "tick", "bullet_speed", "target_speed", "ssd", "distance",
                "gap", "fear", "level", "action", "collision"]
SUMMARY_COLUMNS = ["rule", "setup", "rep", "seed", "ticks", "fear_mean", "fear_max", "fear_min",
                   "distance_min", "distance_max", "distance_final", "bullet_mph_max", "collisions",
                   "spearman_rho"]
MAIN_RULE = "netlogo"
SLOW_MPH, FAST_MPH = 20.0, 90.0   # the paper's states cluster at 10 and at 100 mph
MISS_PATCHES = 1.0     # a printed distance our mean run misses by more than this is "not reproduced"

_FEAR: NetLogoFear | None = None   # one per process, built on first use


def _fear() -> NetLogoFear:
    global _FEAR
    if _FEAR is None:
        _FEAR = NetLogoFear()
    return _FEAR


def one_run(spec: RunSpec) -> tuple[list[dict], dict]:
    setup = netlogo.Setup(**spec.params["setup"])
    rule = spec.params["rule"]
    fear = _fear()
    fear.reset()
    rows = netlogo.simulate(setup, spec.seed, fear, ticks=spec.params["ticks"], rule=rule)
    for r in rows:
        r.update(setup=setup.setup, rep=spec.params["rep"], seed=spec.seed)
    fear = np.array([r["fear"] for r in rows])
    dist = np.array([r["distance"] for r in rows])
    rho = _spearman(dist, fear)
    summary = dict(rule=rule, setup=setup.setup, rep=spec.params["rep"], seed=spec.seed, ticks=len(rows),
                   fear_mean=float(fear.mean()), fear_max=float(fear.max()), fear_min=float(fear.min()),
                   distance_min=float(dist.min()), distance_max=float(dist.max()),
                   distance_final=float(dist[-1]), bullet_mph_max=max(r["bullet_mph"] for r in rows),
                   collisions=rows[-1]["collisions"], spearman_rho=rho)
    return rows, summary


def _spearman(x: np.ndarray, y: np.ndarray) -> float:
    if np.ptp(x) == 0 or np.ptp(y) == 0:
        return float("nan")
    return float(stats.spearmanr(x, y).statistic)


def simulate_all(ctx: Context, ticks: int = paper.TICKS) -> tuple[list[dict], list[dict]]:
    """Every rule x setup x repetition. Repetition r of a setup has the same seed under
    both rules (and whatever --reps is), so the rules see the same target."""
    reps = ctx.reps_or(paper.BEHAVIORSPACE_REPS)
    specs = []
    for rule in netlogo.RULES:
        for row in paper.TABLE7:
            setup = netlogo.Setup.from_table7(row)
            for rep in range(1, reps + 1):
                specs.append(RunSpec(len(specs), derive_seed(ctx.seed, f"{NAME}/setup{setup.setup}", rep),
                                     dict(setup=setup.__dict__, rule=rule, rep=rep, ticks=ticks)))
    results = run_specs(one_run, specs, ctx.jobs, NAME, ctx.progress, journal=ctx.out / f"{NAME}.runs.jsonl",
                        dask=ctx.dask, code_change=ctx.code_change)
    ticks_rows = [r for rows, _ in results for r in rows]
    summaries = [s for _, s in results]
    return ticks_rows, summaries


def setup_stats(ticks_rows: list[dict], rule: str) -> dict[int, dict[str, Any]]:
    """Spearman rank correlation of distance and fear over all ticks of a setup's runs."""
    out = {}
    for row in paper.TABLE7:
        s = row["setup"]
        sel = [r for r in ticks_rows if r["setup"] == s and r["rule"] == rule]
        d = np.array([r["distance"] for r in sel])
        f = np.array([r["fear"] for r in sel])
        v = np.array([r["bullet_speed"] for r in sel])
        res = stats.spearmanr(d, f)
        out[s] = dict(rule=rule, n=len(sel), rho=float(res.statistic), p=float(res.pvalue),
                      rho_given_speed=partial_spearman(d, f, v),
                      fear_mean=float(f.mean()), distance_mean=float(d.mean()))
    return out


def partial_spearman(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> float:
    """Spearman correlation of x and y with z held fixed: the partial correlation of the ranks.
    NaN where z explains x or y completely (or one of them never varies)."""
    rx, ry, rz = (stats.rankdata(a) for a in (x, y, z))
    if min(np.ptp(rx), np.ptp(ry), np.ptp(rz)) == 0:
        return float("nan")
    r = np.corrcoef(np.vstack([rx, ry, rz]))
    rxy, rxz, ryz = r[0, 1], r[0, 2], r[1, 2]
    den = (1.0 - rxz ** 2) * (1.0 - ryz ** 2)
    if not np.isfinite(den) or den <= 1e-12:
        return float("nan")
    return float((rxy - rxz * ryz) / np.sqrt(den))


def _by_run(ticks_rows: list[dict], setup: int, key: str, rule: str = MAIN_RULE) -> tuple[np.ndarray, np.ndarray]:
    sel = [r for r in ticks_rows if r["setup"] == setup and r["rule"] == rule]
    reps = sorted({r["rep"] for r in sel})
    t = np.array(sorted({r["tick"] for r in sel}))
    grid = np.full((len(reps), len(t)), np.nan)
    ri = {rep: i for i, rep in enumerate(reps)}
    for r in sel:
        grid[ri[r["rep"]], r["tick"] - 1] = r[key]
    return t, grid


def paper_row_ticks(tab: dict, ticks: int) -> list[int]:
    """The tick each printed row most likely belongs to.

    While the bullet's speed is still changing (Table 11 before 100 mph), the
    speed its SSD implies gives the tick: 10 + 3 (k - 1) mph at tick k. The rows
    after that, and every row of a constant-speed table, are spread evenly over
    the remaining ticks (the paper gives no tick numbers).
    """
    row7 = next(r for r in paper.TABLE7 if r["setup"] == tab["setup"])
    net_mph = netlogo.MPH_PER_SPEED * (row7["accel_bullet"] - row7["decel_bullet"])
    out: list[int] = []
    rest = []
    for k, (ssd, _, _) in enumerate(tab["rows"]):
        v = netlogo.implied_speed_mph(ssd)
        if net_mph > 0 and v < row7["max_velocity"] - 0.5:
            out.append(1 + int(round((v - row7["min_velocity"]) / net_mph)))
        else:
            rest.append(k)
    start = out[-1] + 1 if out else 1
    if net_mph > 0 and rest:      # first row at the top speed: when the speed got there
        start = max(start, 1 + int(np.ceil((row7["max_velocity"] - row7["min_velocity"]) / net_mph)))
    for j, _ in enumerate(rest):
        frac = j / (len(rest) - 1) if len(rest) > 1 else 0.0
        out.append(start + int(round(frac * (ticks - start))))
    return out


def paper_comparison(ticks_rows: list[dict], fear: NetLogoFear) -> dict[str, list[dict]]:
    """Per row of Tables 11-13: theirs, our run 1 at the same relative tick, our mean,
    and our fear for the paper's own state (speed implied by its SSD, its distance)."""
    out = {}
    for tname, tab in paper.FEAR_TABLES.items():
        setup = tab["setup"]
        n = len(tab["rows"])
        rows = []
        t_all, f_all = _by_run(ticks_rows, setup, "fear_x100")
        _, d_all = _by_run(ticks_rows, setup, "distance")
        _, s_all = _by_run(ticks_rows, setup, "ssd")
        ticks = paper_row_ticks(tab, len(t_all))
        for k, (ssd, dist, f) in enumerate(tab["rows"]):
            tick = ticks[k]
            i = tick - 1
            v_mph = netlogo.implied_speed_mph(ssd)
            fear.reset()
            f_state, _ = fear(dist, v_mph / netlogo.MPH_PER_SPEED, 0.0, tick)
            rows.append(dict(table=tname, setup=setup, row=k + 1, tick=tick, paper_ssd=ssd,
                             paper_distance=dist, paper_fear=f, implied_mph=v_mph,
                             ours_ssd=s_all[0, i], ours_distance=d_all[0, i], ours_fear=f_all[0, i],
                             mean_ssd=float(np.nanmean(s_all[:, i])),
                             mean_distance=float(np.nanmean(d_all[:, i])),
                             mean_fear=float(np.nanmean(f_all[:, i])),
                             fear_for_paper_state=100.0 * f_state))
        out[tname] = rows
    return out


def _median_rho(rows: list[dict]) -> str:
    vals = [x["spearman_rho"] for x in rows if np.isfinite(x["spearman_rho"])]
    return num(float(np.median(vals))) if vals else "–"


def _figure_for(setup: int) -> str:
    for tab in paper.FEAR_TABLES.values():
        if tab["setup"] == setup:
            return f"figure {tab['figure']}"
    return "no figure in the paper"


def _timeline_figure(ticks_rows: list[dict], row: dict, rule: str, reps: int, path,
                     paper_rows: list[dict] | None = None) -> None:
    s = row["setup"]
    t, fear = _by_run(ticks_rows, s, "fear_x100", rule)
    _, dist = _by_run(ticks_rows, s, "distance", rule)
    fig, ax = plots.figure(size=(7.5, 3.8))
    plots.band(ax, t, fear, "tab:orange", "fear x 100")
    ax.set_xlabel("tick")
    ax.set_ylabel("fear intensity x 100", color="tab:orange")
    ax.set_ylim(0, 100)
    ax2 = ax.twinx()
    plots.band(ax2, t, dist, "tab:grey", "distance")
    ax2.set_ylabel("distance (patches of 100 ft)", color="tab:grey")
    ax2.set_ylim(0, 26)
    if paper_rows:   # the paper's printed rows at the ticks we place them (see "Tables 11-13 beside ours")
        tname = paper_rows[0]["table"]
        ax.scatter([r["tick"] for r in paper_rows], [r["paper_fear"] for r in paper_rows], marker="x", s=28,
                   color="tab:red", zorder=5, label=f"{tname}: fear x 100")
        ax2.scatter([r["tick"] for r in paper_rows], [r["paper_distance"] for r in paper_rows], marker="+", s=40,
                    color="k", zorder=5, label=f"{tname}: distance")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax2.legend(h1 + h2, l1 + l2, fontsize=6, loc="upper left", bbox_to_anchor=(1.08, 1.0), borderaxespad=0.0)
    ax.set_title(f"Setup {s} (separation {row['separation']}, min velocity {row['min_velocity']}, "
                 f"acc./dec. bullet {row['accel_bullet']}/{row['decel_bullet']}), rule {rule!r}: "
                 f"{reps} runs; {_figure_for(s)}", fontsize=8)
    plots.save(fig, path)


def _scatter_figure(ticks_rows: list[dict], st: dict, rule: str, path) -> None:
    fig, axes = plots.figure(1, len(paper.TABLE7), size=(13.0, 3.0), sharey=True)
    for ax, row in zip(axes, paper.TABLE7):
        s = row["setup"]
        sel = [r for r in ticks_rows if r["setup"] == s and r["rule"] == rule]
        ax.scatter([r["distance"] for r in sel], [r["fear_x100"] for r in sel], s=2, alpha=0.15,
                   color="tab:orange", rasterized=True, label="ours, every tick")
        tab = next((tb for tb in paper.FEAR_TABLES.values() if tb["setup"] == s), None)
        if tab:
            ax.scatter([r[1] for r in tab["rows"]], [r[2] for r in tab["rows"]], s=16, marker="x",
                       color="k", label="paper")
        ax.set_title(f"setup {s}: rho = {st[s]['rho']:.2f}", fontsize=8)
        ax.set_xlabel("distance (patches)")
    axes[0].set_ylabel("fear x 100")
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    plots.legend(axes[-1], handles, labels)
    fig.suptitle(f"fear against distance, bullet rule {rule!r}", fontsize=9)
    plots.save(fig, path)


def run(ctx: Context) -> Outcome:
    t0 = time.monotonic()
    out = ctx.out
    out.mkdir(parents=True, exist_ok=True)
    ticks_rows, summaries = simulate_all(ctx)
    files = [write_csv(out / "ticks.csv", ticks_rows, TICK_COLUMNS),
             write_csv(out / "summary.csv", summaries, SUMMARY_COLUMNS)]
    st = {rule: setup_stats(ticks_rows, rule) for rule in netlogo.RULES}
    comp = paper_comparison(ticks_rows, _fear())
    comp_rows = [r for rows in comp.values() for r in rows]
    files.append(write_csv(out / "tables11-13.csv", comp_rows))
    files.append(write_csv(out / "spearman.csv", [dict(setup=s, **v) for rule in netlogo.RULES
                                                  for s, v in st[rule].items()]))
    reps = ctx.reps_or(paper.BEHAVIORSPACE_REPS)
    # agreement of our fear with the paper's for the paper's own states
    theirs = np.array([r["paper_fear"] for r in comp_rows], dtype=float)
    ours_state = np.array([r["fear_for_paper_state"] for r in comp_rows])
    state_rho = float(stats.spearmanr(theirs, ours_state).statistic)
    state_rmse = float(np.sqrt(np.mean((theirs - ours_state) ** 2)))
    # the agreement within a speed stratum: across strata it is inflated by slow states having low
    # fear in both (the paper's and ours) and fast states high fear
    strata: dict[str, dict[str, Any]] = {}
    for name, pick in (("slow", lambda r: r["implied_mph"] < SLOW_MPH), ("fast", lambda r: r["implied_mph"] > FAST_MPH)):
        sel = [r for r in comp_rows if pick(r)]
        a = np.array([r["paper_fear"] for r in sel], dtype=float)
        b = np.array([r["fear_for_paper_state"] for r in sel], dtype=float)
        rho_ = float(stats.spearmanr(a, b).statistic) if len(sel) > 2 and a.std() > 0 and b.std() > 0 else float("nan")
        strata[name] = dict(n=len(sel), rho=rho_)

    for row in paper.TABLE7:
        path = out / f"setup{row['setup']}_fear_distance.png"
        tab_rows = next((rows_ for tname, rows_ in comp.items()
                         if paper.FEAR_TABLES[tname]["setup"] == row["setup"]), None)
        _timeline_figure(ticks_rows, row, MAIN_RULE, reps, path, tab_rows)
        files.append(path)
    for rule in netlogo.RULES:
        path = out / f"fear_vs_distance_{rule}.png"
        _scatter_figure(ticks_rows, st[rule], rule, path)
        files.append(path)

    headline: dict[str, Any] = {f"spearman_setup{s}": v["rho"] for s, v in st[MAIN_RULE].items()}
    headline.update({f"spearman_ssd_rule_setup{s}": v["rho"] for s, v in st["ssd"].items()})
    headline["runs"] = len(summaries)
    headline["all_spearman_negative"] = all(v["rho"] < 0 for v in st[MAIN_RULE].values())
    headline["paper_state_fear_rank_agreement"] = state_rho
    headline["paper_state_fear_rmse_x100"] = state_rmse
    headline["paper_state_fear_rank_agreement_within"] = strata
    headline["collisions_ssd_rule_runs"] = sum(1 for x in summaries if x["rule"] == "ssd" and x["collisions"])
    setups = [r["setup"] for r in paper.TABLE7]

    def of(rule: str, setup: int) -> list[dict]:
        return [x for x in summaries if x["rule"] == rule and x["setup"] == setup]

    # the open-loop bullet passing through the target (NetLogo turtles do not collide)
    headline["pass_through_runs"] = {s_: sum(1 for x in of(MAIN_RULE, s_) if x["collisions"]) for s_ in setups}
    headline["runs_per_setup"] = {s_: len(of(MAIN_RULE, s_)) for s_ in setups}
    # runs whose fear never varies have no rank correlation: the per-run median leaves them out
    headline["runs_without_rho"] = {rule: {s_: sum(1 for x in of(rule, s_) if not np.isfinite(x["spearman_rho"]))
                                           for s_ in setups} for rule in netlogo.RULES}
    # the printed rows our mean run misses by more than MISS_PATCHES
    missed = [r for r in comp_rows if abs(r["mean_distance"] - r["paper_distance"]) > MISS_PATCHES]
    headline["table_rows_not_reproduced"] = [f"{r['table']} row {r['row']}" for r in missed]

    def render(prefix: str) -> str:
        parts = [command_section(ctx.command)]
        parts.append(f"{len(paper.TABLE7)} setups x {reps} repetitions x {paper.TICKS} ticks, for each of the "
                     f"two bullet rules below; tidy data in {link(prefix, 'ticks.csv')} (one row per tick per "
                     f"run) and {link(prefix, 'summary.csv')} (one row per run). Speeds in patches/tick "
                     "(x 100 = the paper's mph), distances in patches (the paper's \"feet\").\n")
        parts.append("### Our reconstruction of the NetLogo model\n")
        parts.append(reconstruction())
        parts.append("\n### Table 7: the setups, and what they gave\n")
        by = {}
        for sm in summaries:
            by.setdefault((sm["rule"], sm["setup"]), []).append(sm)
        rows = []
        for row in paper.TABLE7:
            s = row["setup"]
            cells = [s, row["separation"], row["min_velocity"], row["max_velocity"], row["accel_bullet"],
                     row["decel_bullet"], row["accel_target"], row["decel_target"]]
            for rule in netlogo.RULES:
                sm = by[(rule, s)]
                cells += [num(float(np.mean([x["fear_mean"] for x in sm])) * 100, 1),
                          num(float(np.mean([x["distance_min"] for x in sm])), 2),
                          sum(x["collisions"] > 0 for x in sm)]
            rows.append(cells)
        parts.append(table(["Setup", "Separation", "Min vel.", "Max vel.", "Acc. bullet", "Dec. bullet",
                            "Acc. target", "Dec. target", "netlogo: mean fear x100", "min. distance",
                            "runs passing through", "ssd: mean fear x100", "min. distance",
                            "runs with a collision"], rows))
        parts.append("\n### The paper's claim as a statistic: fear falls as distance grows\n")
        parts.append("Spearman rank correlation between distance and fear over all ticks of all runs of a "
                     "setup (`scipy.stats.spearmanr`); the paper's claim needs it strongly negative.\n")
        srows = []
        for s in st[MAIN_RULE]:
            v, w = st[MAIN_RULE][s], st["ssd"][s]
            nan_m, nan_s = headline["runs_without_rho"][MAIN_RULE][s], headline["runs_without_rho"]["ssd"][s]
            srows.append([s, v["n"], num(v["rho"]), f"{v['p']:.1e}",
                          _median_rho(by[(MAIN_RULE, s)]), nan_m,
                          num(w["rho"]), num(w["rho_given_speed"]), _median_rho(by[("ssd", s)]), nan_s])
        parts.append(table(["Setup", "Ticks", "rho (netlogo rule)", "p", "median rho per run",
                            "runs without a rho", "rho (SSD-driven rule)", "same, speed held fixed",
                            "median rho per run", "runs without a rho"], srows))
        dropped = {s_: n for s_, n in headline["runs_without_rho"][MAIN_RULE].items() if n}
        if dropped:
            parts.append("\nA run whose fear never changes has no rank correlation; the per-run medians leave "
                         "it out: " + ", ".join(f"{n} of {headline['runs_per_setup'][s_]} runs in setup {s_}"
                                                for s_, n in dropped.items()) + " (rule 'netlogo').\n")
        neg = [s_ for s_ in st[MAIN_RULE] if st[MAIN_RULE][s_]["rho"] < 0]
        parts.append("\n" + (f"Under the paper's open-loop bullet the claim holds in every setup." if len(neg) == len(
            st[MAIN_RULE]) else f"Under the paper's open-loop bullet the claim holds in setups "
                               f"{', '.join(map(str, neg)) or 'none'} of {len(st[MAIN_RULE])}.") + " ")
        pos = [s_ for s_ in st["ssd"] if st["ssd"][s_]["rho"] > 0]
        if pos:
            part = [st["ssd"][s_]["rho_given_speed"] for s_ in pos]
            parts.append(f"Under the SSD-driven rule (the bullet's driving follows its SSD; its fear does not steer) "
                         f"rho is positive in setups {', '.join(map(str, pos))}: the bullet rides near its own SSD, so "
                         "the gap grows with the speed, and fear rises with the speed (the Speed input and the SSD). "
                         "With the speed held fixed (partial rank correlation) rho is "
                         + ", ".join(f"{x:.2f}" for x in part) + " there: "
                         + ("the positive sign is the speed's doing, not fear rising with distance."
                            if all(x <= 0 for x in part if np.isfinite(x)) else
                            "distance and fear still rise together at a given speed in part of it.") + "\n")
        for rule in netlogo.RULES:
            parts.append(image(prefix, f"fear_vs_distance_{rule}.png", f"fear against distance, rule {rule}"))
        parts.append("\n### Tables 11-13 beside ours\n")
        s11 = next(r for r in paper.TABLE7 if r["setup"] == paper.TABLE11["setup"])
        net11 = netlogo.MPH_PER_SPEED * (s11["accel_bullet"] - s11["decel_bullet"])
        rising = [r["row"] for r in comp.get("Table 11", [])
                  if r["implied_mph"] < s11["max_velocity"] - 0.5 and net11 > 0]
        rising_txt = (f"Table 11, rows {rising[0]}-{rising[-1]}" if len(rising) > 1 else
                      f"Table 11, row {rising[0]}" if rising else "no row")
        parts.append("The paper's rows are samples of one run without tick numbers. Where the bullet's speed "
                     f"is still rising ({rising_txt}) the speed its SSD implies gives the tick "
                     f"({s11['min_velocity']:g} + {net11:g}(k-1) mph at tick k); the other rows are spread evenly "
                     f"over the remaining ticks up to {paper.TICKS}. We show our repetition 1 at that "
                     "tick, our mean over all repetitions (bullet rule 'netlogo'), and the fear our appraisal "
                     "gives for the paper's own state (the speed its SSD implies, its distance, no closing "
                     "speed). Fear x 100.\n")
        slow = [r for r in comp_rows if r["implied_mph"] < SLOW_MPH]
        fast = [r for r in comp_rows if r["implied_mph"] > FAST_MPH]

        def span(rows_, key):
            vals = [r[key] for r in rows_]
            return f"{min(vals):.0f}-{max(vals):.0f}"

        parts.append(f"For the paper's {len(comp_rows)} states our fear ranks them as the paper does with Spearman "
                     f"rho = {state_rho:.2f} (RMSE {state_rmse:.1f} on the 0-100 scale). At about 10 mph ours spans "
                     f"{span(slow, 'fear_for_paper_state')} where the paper's spans {span(slow, 'paper_fear')}; at "
                     f"100 mph ours spans {span(fast, 'fear_for_paper_state')}, the paper's "
                     f"{span(fast, 'paper_fear')}. Much of that agreement is the split between the slow and the "
                     "fast states; within a stratum: "
                     + "; ".join(f"{k} ({v['n']} states) rho = {v['rho']:.2f}" if np.isfinite(v["rho"]) else
                                 f"{k} ({v['n']} states) no rank correlation (one side never varies)"
                                 for k, v in strata.items()) + ".\n")
        missed_rows = [r for r in comp_rows if abs(r["mean_distance"] - r["paper_distance"]) > MISS_PATCHES]
        if missed_rows:
            parts.append(f"Not reproduced: {len(missed_rows)} of the {len(comp_rows)} printed distances are more than "
                         f"{MISS_PATCHES:g} patch from our mean run at their tick: "
                         + "; ".join(f"{r['table']} row {r['row']} (paper {r['paper_distance']:.2f}, ours "
                                     f"{r['mean_distance']:.2f})" for r in missed_rows) + ".\n")
        for tname, rows_ in comp.items():
            tab = paper.FEAR_TABLES[tname]
            parts.append(f"**{tname}** (setup {tab['setup']}, figure {tab['figure']})\n")
            parts.append(table(
                ["Row", "Tick", "Paper SSD", "Paper distance", "Paper fear", "Implied mph",
                 "Our SSD (rep 1)", "Our distance (rep 1)", "Our fear (rep 1)", "Mean distance",
                 "Mean fear", "Our fear for the paper's state"],
                [[r["row"], r["tick"], num(r["paper_ssd"], 2), num(r["paper_distance"], 2), r["paper_fear"],
                  num(r["implied_mph"], 1), num(r["ours_ssd"], 2), num(r["ours_distance"], 2),
                  num(r["ours_fear"], 1), num(r["mean_distance"], 2), num(r["mean_fear"], 1),
                  num(r["fear_for_paper_state"], 1)] for r in rows_], digits=2))
            parts.append("")
        figs = sorted(tab["figure"] for tab in paper.FEAR_TABLES.values())
        parts.append(f"### Figures {figs[0]}-{figs[-1]}: fear and distance against tick\n")
        with_fig = {tab["setup"]: tab["figure"] for tab in paper.FEAR_TABLES.values()}
        without = [str(r["setup"]) for r in paper.TABLE7 if r["setup"] not in with_fig]
        parts.append(f"Bullet rule 'netlogo'; mean over the {reps} repetitions with the band holding the middle "
                     "80 % of runs (crosses: the paper's printed rows at the ticks placed as above). "
                     + "; ".join(f"setup {s_} is the paper's figure {f}" for s_, f in sorted(with_fig.items()))
                     + (f"; setups {', '.join(without)} have no figure in the paper" if without else "") + ".\n")
        for row in paper.TABLE7:
            parts.append(image(prefix, f"setup{row['setup']}_fear_distance.png",
                               f"setup {row['setup']}: fear and distance against tick"))
        parts.append(f"\nFiles: {link(prefix, 'tables11-13.csv')}, {link(prefix, 'spearman.csv')}.")
        return "\n".join(parts)

    rhos = ", ".join(f"{st[MAIN_RULE][s]['rho']:.2f}" for s in st[MAIN_RULE])
    rhos_ssd = ", ".join(f"{st['ssd'][s]['rho']:.2f}" for s in st["ssd"])
    rhos_part = ", ".join(f"{st['ssd'][s]['rho_given_speed']:.2f}" for s in st["ssd"])
    ssd_lo_mph = min(r["min_velocity"] for r in paper.TABLE7)
    ssd_hi_mph = max(r["max_velocity"] for r in paper.TABLE7)
    through = {s_: n for s_, n in headline["pass_through_runs"].items() if n}
    highlights = [
        ("Runs in which the paper's open-loop bullet drives through the target, by setup",
         ", ".join(f"setup {s_}: {n}/{headline['runs_per_setup'][s_]}" for s_, n in through.items()) or "none",
         "not mentioned (the text says it decelerates)"),
        ("Spearman rho(distance, fear) over all ticks, setups 1-5 (paper's open-loop bullet)", rhos,
         "fear falls as distance grows (no statistic)"),
        ("Same with the SSD-driven rule; and with the speed held fixed (partial)", f"{rhos_ssd}; {rhos_part}", "–"),
        (f"Fear for the paper's {len(comp_rows)} printed states: rank agreement (Spearman) / RMSE x100",
         f"{state_rho:.2f} / {state_rmse:.1f}; within the slow / fast states "
         + " / ".join(f"{v['rho']:.2f}" for v in strata.values()), "1 / 0"),
        (f"SSD at {ssd_lo_mph:g} / {ssd_hi_mph:g} mph (patches), t = {netlogo.REACTION_TIME_S:g} s",
         f"{netlogo.ssd_patches(ssd_lo_mph / netlogo.MPH_PER_SPEED):.2f} / "
         f"{netlogo.ssd_patches(ssd_hi_mph / netlogo.MPH_PER_SPEED):.2f}",
         f"{paper.TABLE11['rows'][0][0]:g} / {paper.TABLE11['rows'][-1][0]:g}"),
    ]
    return Outcome(NAME, TITLE, render, headline, files, time.monotonic() - t0, highlights)


def _span(xs) -> str:
    lo, hi = min(xs), max(xs)
    return f"{lo:.2f}" if abs(hi - lo) < 0.005 else f"{lo:.2f}-{hi:.2f}"


def reconstruction() -> str:
    """How the NetLogo world was rebuilt: every number from netlogo.py, netfear.py, paper.py or eq. 2."""
    t11, t12, t13 = (paper.TABLE11["rows"], paper.TABLE12["rows"], paper.TABLE13["rows"])
    setups = {r["setup"]: r for r in paper.TABLE7}
    vels = sorted({r[k] for r in paper.TABLE7 for k in ("min_velocity", "max_velocity")})
    rates = sorted({r[k] for r in paper.TABLE7 for k in ("accel_bullet", "decel_bullet", "accel_target",
                                                         "decel_target")})
    mph = netlogo.MPH_PER_SPEED
    v_lo, v_hi = min(vels) / mph, max(vels) / mph
    rising = [r for r in t11 if r[0] < t11[-1][0] and r[0] > t11[0][0]]      # Table 11 while it speeds up
    implied = [netlogo.implied_speed_mph(r[0]) for r in rising]
    s1 = setups[paper.TABLE11["setup"]]
    net = (s1["accel_bullet"] - s1["decel_bullet"]) * mph
    half = netlogo.WORLD_PATCHES / 2.0
    sep = {tab["setup"]: setups[tab["setup"]]["separation"] for tab in (paper.TABLE11, paper.TABLE12,
                                                                         paper.TABLE13)}
    excess = [tab["rows"][0][1] - sep[tab["setup"]] for tab in (paper.TABLE11, paper.TABLE12, paper.TABLE13)]
    growth = [max(r[1] for r in tab["rows"]) - tab["rows"][0][1] for tab in (paper.TABLE12, paper.TABLE13)]
    quanta = sorted({r[2] for tab in (t11, t12, t13) for r in tab})
    app = netfear.NETLOGO_APPRAISAL
    # the prototype's appraisal on this road: where AchGoal would reach 1 for the slowest car
    proto = load_config().appraisal
    v_min = netfear.MIN_SPEED * netfear.MPS_PER_SPEED
    need = app["margin_m"] + stopping_sight_distance(v_min, app["reaction_time_s"], app["decel_mps2"])
    proto_full = need * (1.0 + proto.ach_span) / netfear.M_PER_PATCH
    return f"""\
- **World**: NetLogo's default torus, pxcor {netlogo.MIN_PXCOR}..{-netlogo.MIN_PXCOR} ({netlogo.WORLD_PATCHES} patches; the
  paper's "25 patches" is the half-width), one patch = {netlogo.PATCH_FT:g} ft, both AVs on one row, one tick per
  step, {paper.TICKS} ticks.
- **Units**: NetLogo speeds are patches/tick on sliders 0..1 (Table 6), printed x {mph:g} as "mph" in
  Table 7 ({", ".join(f"{v:g}" for v in vels)}); so 1 patch/tick = {mph:g} mph and a tick lasts {netlogo.PATCH_FT:g} ft / {mph:g} mph =
  {netlogo.TICK_S:.3f} s. The rates ({", ".join(f"{r:g}" for r in rates)}) are patches/tick per tick ({", ".join(f"{r * mph:g}" for r in rates)} "mph" per tick).
- **SSD** (eq. 2) with V = {mph:g} x speed in mph, t = {netlogo.REACTION_TIME_S:g} s, a = {netlogo.SSD_DECEL_FTPS2:g} ft/s^2, converted to
  patches (/{netlogo.PATCH_FT:g}). This t is the value that reproduces Table 11's column: {netlogo.ssd_patches(v_lo):.2f} at {min(vels):g} mph and
  {netlogo.ssd_patches(v_hi):.2f} at {max(vels):g} mph (printed: {t11[0][0]:g} and {t11[-1][0]:g}); the middle rows {", ".join(f"{r[0]:g}" for r in rising)} then imply
  {", ".join(f"{v:.1f}" for v in implied)} mph, i.e. {min(vels):g} + {net:g}k mph.
- **Bullet rule 'netlogo'** (the default; what the paper's numbers show): every tick the bullet
  applies both its sliders, speed += Acceleration_Bullet - Deceleration_Bullet, clamped to
  [Min_velocity, Max_velocity]. The paper says so for Table 12 ("a constant value due to an equal
  change in speed caused by both acceleration and deceleration"), and setup {s1["setup"]}'s net {net / mph:+g} per tick
  gives the {min(vels):g} + {net:g}k mph of Table 11. Fear is computed and logged but does not steer (the study
  verifies the fear generation, not the rules). NetLogo turtles pass through each other, and the
  distance is NetLogo's `distance`, the shorter way round the torus (at most {half:g} patches): that is
  why Table 13 turns round at {max(r[1] for r in t13):g} and why Table 11's distance grows again at {max(vels):g} mph (the
  bullet has passed through the target). Passing through is counted in the summary (`collisions`).
- **Bullet rule 'ssd'** (the SSD-driven rule of the project brief, for comparison; fear does not steer it either): accelerate by
  Acceleration_Bullet while the forward gap exceeds the SSD, else decelerate by Deceleration_Bullet;
  distance = forward gap; reaching the target is a collision (the bullet is put at its rear with the
  target's speed).
- **Target**: starts at Min_velocity like the bullet, accelerates or decelerates by its rates on a fair
  coin each tick, within the same limits (Table 6 gives limits only for the bullet). Starting at the
  minimum is what keeps the gaps of Tables 12-13 growing by only {_span(growth)} patches over their
  samples (largest printed distance less the first).
- **Fear**: each tick the bullet's percept (distance x {netfear.M_PER_PATCH:.2f} m, speed x {netfear.MPS_PER_SPEED:.1f} m/s, closing speed =
  the distance's change over the tick, full sensor confidence) goes through the EEEC appraisal, the
  three fuzzy systems (fast backend, default model) and the fear function of `eeec.amygdala`, with
  the appraisal set for this road: eq. 2's t and a, a margin of {app["margin_m"] / netfear.M_PER_PATCH:g} patch(es) (a NetLogo car's
  length), a horizon of {app["horizon_m"] / netfear.M_PER_PATCH:g} patches (the farthest NetLogo's `distance` reaches), Speed = 1 at
  {app["v_ref_mps"] / netfear.MPS_PER_SPEED * mph:g} mph, and `ach_span` = horizon / required gap at {netfear.MIN_SPEED * mph:g} mph - 1 ({app["ach_span"]:.1f}): the
  safety goal counts as fully achieved only at the far side of the world for the slowest car, because
  the paper's fear is still above zero {max(r[1] for r in t12 if r[2] > 0):.0f} patches away at {min(vels):g} mph (with the prototype's
  `ach_span` of {proto.ach_span:g} it would be fully achieved {proto_full:.1f} patches away).
- **Start**: `separation` patches apart. **Seeds**: repetition r of setup s uses a seed derived from
  the base seed, s and r (the same under both rules and whatever --reps is).
- **Not reproduced**: the first distance of every table exceeds the separation by {_span(excess)}
  patches, more than one tick at these speeds allows; Table 13's SSD {t13[0][0]:g} (at most {netlogo.implied_speed_mph(t13[0][0] + 0.005):.1f} mph) at
  "Speed = {min(vels):g}"; the quantised fear values ({", ".join(f"{q:g}" for q in quanta)}).
"""
