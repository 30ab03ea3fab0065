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

from . import netlogo, paper, plots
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
    results = run_specs(one_run, specs, ctx.jobs, NAME, ctx.progress)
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
        res = stats.spearmanr(d, f)
        out[s] = dict(rule=rule, n=len(sel), rho=float(res.statistic), p=float(res.pvalue),
                      fear_mean=float(f.mean()), distance_mean=float(d.mean()))
    return out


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


def _figure_for(setup: int) -> str:
    for tab in paper.FEAR_TABLES.values():
        if tab["setup"] == setup:
            return f"figure {tab['figure']}"
    return "no figure in the paper"


def _timeline_figure(ticks_rows: list[dict], row: dict, rule: str, reps: int, path) -> None:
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
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=6, loc="upper left")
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
        ax.legend(fontsize=6, loc="upper right")
        ax.set_title(f"setup {s}: rho = {st[s]['rho']:.2f}", fontsize=8)
        ax.set_xlabel("distance (patches)")
    axes[0].set_ylabel("fear x 100")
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

    for row in paper.TABLE7:
        path = out / f"setup{row['setup']}_fear_distance.png"
        _timeline_figure(ticks_rows, row, MAIN_RULE, reps, path)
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
    headline["collisions_ssd_rule_runs"] = sum(1 for x in summaries if x["rule"] == "ssd" and x["collisions"])

    def render(prefix: str) -> str:
        parts = [command_section(ctx.command)]
        parts.append(f"{len(paper.TABLE7)} setups x {reps} repetitions x {paper.TICKS} ticks, for each of the "
                     f"two bullet rules below; tidy data in {link(prefix, 'ticks.csv')} (one row per tick per "
                     f"run) and {link(prefix, 'summary.csv')} (one row per run). Speeds in patches/tick "
                     "(x 100 = the paper's mph), distances in patches (the paper's \"feet\").\n")
        parts.append("### Our reconstruction of the NetLogo model\n")
        parts.append(RECONSTRUCTION)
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
            srows.append([s, v["n"], num(v["rho"]), f"{v['p']:.1e}",
                          num(float(np.nanmedian([x["spearman_rho"] for x in by[(MAIN_RULE, s)]]))),
                          num(w["rho"]), num(float(np.nanmedian([x["spearman_rho"] for x in by[("ssd", s)]])))])
        parts.append(table(["Setup", "Ticks", "rho (netlogo rule)", "p", "median rho per run",
                            "rho (ssd rule)", "median rho per run"], srows))
        parts.append("\nUnder the paper's open-loop bullet the claim holds in every setup. Under the "
                     "closed-loop SSD rule the bullet rides at its own SSD, so the gap grows with the speed "
                     "and so does the fear (the Speed input and the SSD both rise): across ticks, distance "
                     "and fear then move together and the sign can flip. The fear mechanism is the same; what "
                     "differs is which states the driving rule visits.\n")
        for rule in netlogo.RULES:
            parts.append(image(prefix, f"fear_vs_distance_{rule}.png", f"fear against distance, rule {rule}"))
        parts.append("\n### Tables 11-13 beside ours\n")
        parts.append("The paper's rows are samples of one run without tick numbers. Where the bullet's speed "
                     "is still rising (Table 11, rows 1-4) the speed its SSD implies gives the tick (10 + 3(k-1) "
                     "mph at tick k); the other rows are spread evenly over the remaining ticks up to 100. We "
                     "show our repetition 1 at that "
                     "tick, our mean over all repetitions (bullet rule 'netlogo'), and the fear our appraisal "
                     "gives for the paper's own state (the speed its SSD implies, its distance, no closing "
                     "speed). Fear x 100.\n")
        slow = [r for r in comp_rows if r["implied_mph"] < 20]
        fast = [r for r in comp_rows if r["implied_mph"] > 90]

        def span(rows_, key):
            vals = [r[key] for r in rows_]
            return f"{min(vals):.0f}-{max(vals):.0f}"

        parts.append(f"For the paper's {len(comp_rows)} states our fear ranks them as the paper does with Spearman "
                     f"rho = {state_rho:.2f} (RMSE {state_rmse:.1f} on the 0-100 scale). At about 10 mph ours spans "
                     f"{span(slow, 'fear_for_paper_state')} where the paper's spans {span(slow, 'paper_fear')}; at "
                     f"100 mph ours spans {span(fast, 'fear_for_paper_state')}, the paper's "
                     f"{span(fast, 'paper_fear')}.\n")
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
        parts.append("### Figures 9-11: fear and distance against tick\n")
        parts.append(f"Bullet rule 'netlogo'; mean over the {reps} repetitions with the band holding the middle "
                     "80 % of runs. Setups 1, 2 and 5 are the paper's figures 9, 10 and 11; 3 and 4 have no "
                     "figure in the paper.\n")
        for row in paper.TABLE7:
            parts.append(image(prefix, f"setup{row['setup']}_fear_distance.png",
                               f"setup {row['setup']}: fear and distance against tick"))
        parts.append(f"\nFiles: {link(prefix, 'tables11-13.csv')}, {link(prefix, 'spearman.csv')}.")
        return "\n".join(parts)

    rhos = ", ".join(f"{st[MAIN_RULE][s]['rho']:.2f}" for s in st[MAIN_RULE])
    rhos_ssd = ", ".join(f"{st['ssd'][s]['rho']:.2f}" for s in st["ssd"])
    highlights = [
        ("Spearman rho(distance, fear) over all ticks, setups 1-5 (paper's open-loop bullet)", rhos,
         "fear falls as distance grows (no statistic)"),
        ("Same with the closed-loop SSD rule", rhos_ssd, "–"),
        (f"Fear for the paper's {len(comp_rows)} printed states: rank agreement (Spearman) / RMSE x100",
         f"{state_rho:.2f} / {state_rmse:.1f}", "1 / 0"),
        ("SSD at 10 / 100 mph (patches), t = 0.423 s", f"{netlogo.ssd_patches(0.1):.2f} / "
         f"{netlogo.ssd_patches(1.0):.2f}", "0.16 / 10.22"),
    ]
    return Outcome(NAME, TITLE, render, headline, files, time.monotonic() - t0, highlights)


RECONSTRUCTION = """\
- **World**: NetLogo's default torus, pxcor -25..25 (51 patches; the paper's "25 patches" is the
  half-width), one patch = 100 ft, both AVs on one row, one tick per step, 100 ticks.
- **Units**: NetLogo speeds are patches/tick on sliders 0..1 (Table 6), printed x 100 as "mph" in
  Table 7 (10, 60, 100); so 1 patch/tick = 100 mph and a tick lasts 100 ft / 100 mph = 0.682 s. The
  rates (0.03, 0.06) are patches/tick per tick (3 and 6 "mph" per tick).
- **SSD** (eq. 2) with V = 100 x speed in mph, t = 0.423 s, a = 11.2 ft/s^2, converted to patches
  (/100). This t is the value that reproduces Table 11's column: 0.16 at 10 mph and 10.22 at 100 mph;
  the middle rows 2.61, 3.95 and 4.73 then imply 49.0, 61.0 and 67.0 mph, i.e. 10 + 3k mph. With
  speeds in patches/tick inside eq. 2 (or t = 1 s), 0.16 and 10.22 cannot both come out.
- **Bullet rule 'netlogo'** (the default; what the paper's numbers show): every tick the bullet
  applies both its sliders, speed += Acceleration_Bullet - Deceleration_Bullet, clamped to
  [Min_velocity, Max_velocity]. The paper says so for Table 12 ("a constant value due to an equal
  change in speed caused by both acceleration and deceleration"), and net +0.03 per tick gives exactly
  the 10 + 3k mph of Table 11. Fear is computed and logged but does not steer (the study verifies the
  fear generation, not the rules). NetLogo turtles pass through each other, and the distance is
  NetLogo's `distance`, the shorter way round the torus (at most 25.5 patches): that is why Table 13
  turns round at 25.35 and why Table 11's distance grows again at 100 mph (the bullet has passed
  through the target). Passing through is counted in the summary (`collisions`).
- **Bullet rule 'ssd'** (the closed-loop rule of the project brief, for comparison): accelerate by
  Acceleration_Bullet while the forward gap exceeds the SSD, else decelerate by Deceleration_Bullet;
  distance = forward gap; reaching the target is a collision (the bullet is put at its rear with the
  target's speed).
- **Target**: starts at Min_velocity like the bullet, accelerates or decelerates by its rates on a fair
  coin each tick, within the same limits (Table 6 gives limits only for the bullet). Starting at the
  minimum is what keeps the gaps of Tables 12-13 growing by only 10-15 patches in 100 ticks.
- **Fear**: each tick the bullet's percept (distance x 30.48 m, speed x 44.7 m/s, closing speed = the
  distance's change over the tick, full sensor confidence) goes through the EEEC appraisal, the three
  fuzzy systems (fast backend, default model) and the fear function of `eeec.amygdala`, with the
  appraisal set for this road: eq. 2's t and a, a margin of one patch (a NetLogo car's length), a
  horizon of 25 patches (the farthest NetLogo's `distance` reaches), Speed = 1 at 100 mph, and
  `ach_span` = horizon / required gap at 10 mph - 1 (about 20.6): the safety goal counts as fully
  achieved only at the far side of the world for the slowest car, because the paper's fear is still
  above zero 22 patches away at 10 mph (with the prototype's 2.5 it would be 0 beyond 4 patches).
- **Start**: `separation` patches apart. **Seeds**: repetition r of setup s uses a seed derived from
  the base seed, s and r (the same under both rules and whatever --reps is).
- **Not reproduced**: the first distance of every table exceeds the separation by 1.24-1.37 patches,
  more than one tick at these speeds allows; Table 13's SSD 0.15 (9.7 mph) at "Speed = 10"; the
  quantised fear values (6, 16, 26, 36, 49, 66, 76).
"""
