"""Writes the per-experiment report.md, the index and the results page."""
from __future__ import annotations

import json
import os
import pathlib
import platform
from typing import Sequence

from eeec.amygdala.config import load_config
from eeec.fuzzy import load_model
from eeec.protocol import CONFIG_KEYS, ConfigKey
from sim_bench.campaign import provenance

from . import netlogo, paper, type1
from .common import Context, Outcome
from .report import command_block, table


def _jsonable(value):
    if hasattr(value, "item"):
        return value.item()
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def write_report(outcome: Outcome, ctx: Context) -> pathlib.Path:
    ctx.out.mkdir(parents=True, exist_ok=True)
    path = ctx.out / "report.md"
    body = outcome.render("")
    path.write_text(f"# {outcome.title}\n\n{body}\n\nWall time: {outcome.wall_s:.1f} s "
                    f"with {ctx.jobs} worker process(es).\n", encoding="utf-8")
    (ctx.out / "headline.json").write_text(
        json.dumps(_jsonable(outcome.headline), indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return path


def caveats(outcomes: Sequence[Outcome]) -> str:
    """What a reader must know before quoting the headline numbers: each sentence is printed only
    where the data or the config make it true, with the numbers they give."""
    h = {o.name: o.headline for o in outcomes}
    cfg = load_config()
    out: list[str] = []
    ratio = cfg.rules.accel_high_mps2 / paper.TYPE3B["rule1_accel_mps2"]
    if abs(ratio - 1.0) > 1e-9:
        out.append(f"- **Rule rates.** The driving rules accelerate and decelerate at {cfg.rules.accel_high_mps2:g} / "
                   f"{cfg.rules.accel_low_mps2:g} m/s^2, {ratio:g} times the paper's printed "
                   f"{paper.TYPE3B['rule1_accel_mps2']:g} / {paper.TYPE3B['rule1_decel_mps2']:g} (read as per 30 Hz "
                   "tick; the literal reading ships as `paper-literal-rates.toml`).")
    sonar_m = CONFIG_KEYS[ConfigKey.SONAR_MAX_RANGE_MM].default / 1000.0
    paper_far = max(d for _, d, _, _ in paper.TYPE3A_LEVELS)
    if sonar_m < paper_far:
        out.append(f"- **Sonar range.** Our thalamus reports nothing beyond {sonar_m:g} m (the protocol's "
                   f"`sonar_max_range_mm`, our choice); the paper's sonar saw fear-raising objects at about "
                   f"{paper_far:g} m (figure 14), so fear here cannot rise as early.")
    c = h.get("type3c") or {}
    if c.get("runs") and not c.get("collisions") and c.get("runs_unstoppable_at_appraisal_decel"):
        reps = c["runs_unstoppable_at_appraisal_decel"]
        out.append(f"- **3C's zero collisions** rest on the bench's brake (median peak deceleration "
                   f"{c['bench_max_decel_median_mps2']:.1f} m/s^2) while the appraisal assumes "
                   f"{c['appraisal_decel_mps2']:g} m/s^2: run(s) {', '.join(map(str, reps))} could not have stopped "
                   f"in time at {c['appraisal_decel_mps2']:g} m/s^2 after the measured brake delay.")
    if c.get("runs") and c.get("runs_peak_very_high", c["runs"]) < c["runs"]:
        out.append(f"- **3C's peak level.** Only {c['runs_peak_very_high']} of {c['runs']} runs reach Very High; the "
                   "paper reports Very High at the pedestrian's appearance.")
    b = h.get("type3b") or {}
    if "non_aggressive_runs_with_learned_period" in b and not b["non_aggressive_runs_with_learned_period"]:
        out.append(f"- **3B's calm leader.** In the paper's figure 16 the calm run ends up learned; here that "
                   f"happens in 0 of {b.get('non_aggressive_runs', '?')} non-aggressive runs.")
    if not out:
        return ""
    return "## Read this before quoting a number\n\n" + "\n".join(out) + "\n"


def discrepancies() -> str:
    """Where we cannot match the paper: every number from paper.py, the models, netlogo.py or eq. 2."""
    # Table 1 vs Table 2: the rules where the two models differ, and the cases they decide
    changed = type1.differing_rules()
    missed = type1.missed_rows("paper-table1")
    cases = [t for t in paper.TABLE2 if t[0] in missed]
    rules_txt = ", ".join(f"({i}, {a}) to {theirs}" for i, a, _, theirs in changed)
    ours_txt = ", ".join(sorted({ours for _, _, ours, _ in changed}))
    # Tables 8-10 against the supports of our output terms
    terms = load_model().system("undesirability").output.terms
    pairs = [(f"{lo:g}-{hi:g}", f"{max(0.0, t.a):g}-{min(1.0, t.c):g}")
             for (_, lo, hi), t in zip(paper.LEVEL_RANGES, terms)]
    differ = [(a, b) for a, b in pairs if a != b]
    eg = f" (e.g. {differ[-1][0]} rather than {differ[-1][1]})" if differ else ""
    # "ms" timelines of 6 A and 6 B
    (_, d0, _, t0), (_, d1, _, t1) = paper.TYPE3A_LEVELS[0], paper.TYPE3A_LEVELS[-1]
    lo_v, hi_v = paper.TYPE3B["speed_range_mps"]
    w_lo, w_hi = paper.TYPE3B["aggressive_switch_window_ms"]
    # Tables 11-13
    t11, t12, t13 = paper.TABLE11["rows"], paper.TABLE12["rows"], paper.TABLE13["rows"]
    setups = {r["setup"]: r for r in paper.TABLE7}
    vels = sorted({r[k] for r in paper.TABLE7 for k in ("min_velocity", "max_velocity")})
    mph = netlogo.MPH_PER_SPEED
    s1 = setups[paper.TABLE11["setup"]]
    net1 = (s1["accel_bullet"] - s1["decel_bullet"]) * mph
    flat = [s for s, r in setups.items() if r["accel_bullet"] == r["decel_bullet"] and r["min_velocity"] == min(vels)]
    excess = [tab["rows"][0][1] - setups[tab["setup"]]["separation"] for tab in (paper.TABLE11, paper.TABLE12,
                                                                               paper.TABLE13)]
    quanta = sorted({r[2] for tab in (t11, t12, t13) for r in tab})
    ssd_low = netlogo.ssd_patches(min(vels) / mph)
    t13_ssd = t13[0][0]
    # the largest t whose SSD at the lowest speed still prints as Table 13's value (2 decimals)
    a_term = 1.075 * min(vels) ** 2 / netlogo.SSD_DECEL_FTPS2
    t_max = ((t13_ssd + 0.005) * netlogo.PATCH_FT - a_term) / (1.47 * min(vels))
    cfg = load_config()
    return f"""\
## Where we cannot match the paper, and why

**Table 1 vs Table 2.** The undesirability rules of Table 1 and the validation cases of Table 2
contradict each other for AchGoal = {", ".join(sorted({f"{t[2]:g}" for t in cases}))} (goal fully achieved): Table 1 maps {rules_txt},
yet Table 2 reports {", ".join(f"{t[3]:g}" for t in cases)} ({", ".join(sorted({t[4] for t in cases}))}) for tests {", ".join(str(t[0]) for t in cases)}. No membership
functions satisfy both. The default model changes those {len(changed)} rules to {ours_txt} and reproduces
{type1.rows_within("eeec-table2")} of the {len(paper.TABLE2)} cases within {type1.TOLERANCE:g}; the model with Table 1 as printed misses these {len(missed)}
rows (see Type 1).

**Tables 8-10.** The paper prints one set of five overlapping intervals for all three outputs. They
are close to, but {"not exactly, " if differ else ""}the supports of evenly spaced triangles{eg}; they seem read off
plots. We show the supports, the >= 0.5 intervals and the dominance intervals our membership
functions give.

**"ms" timelines (section 6).** Figures 14-17 and the text give event times in milliseconds (fear
rising from {paper.TYPE3A_LEVELS[0][0]} to {paper.TYPE3A_LEVELS[-1][0]} within {t1 - t0:g} ms while the car covers {d0 - d1:g} m, i.e. about
{(d0 - d1) / ((t1 - t0) / 1000):.0f} m/s, for a prototype driving {lo_v:g}-{hi_v:g} m/s; the car-following switches between {w_lo} and
{w_hi} ms). These cannot be milliseconds of a {lo_v:g}-{hi_v:g} m/s vehicle; they read as log records (one per
sensor frame). Our Type 3 timelines are in seconds of simulated time, the run log's tick being the
sonar frame, and we report the paper's numbers as printed, next to ours, without converting them.

**Tables 11-13 vs the NetLogo world.** Several things in these tables cannot all be true of one
NetLogo run, so we reproduce their mechanism and compare distributions, not rows:
- Table 6's velocity sliders run 0-1 but Table 7 sets them to {", ".join(f"{v:g}" for v in vels)}: the printed values are
  slider x {mph:g} ("mph"); the world has {netlogo.WORLD_PATCHES} x {netlogo.WORLD_PATCHES} patches, not "25".
- The distances are labelled feet but are patches (one patch = {netlogo.PATCH_FT:g} ft): Table 13 never exceeds
  {max(r[1] for r in t13):g} and turns round at half the {netlogo.WORLD_PATCHES}-patch torus, as NetLogo's `distance` does when the
  target gets more than half the world ahead.
- The SSD column says the bullet's speed rises by exactly {net1:g} mph a tick in setup {s1["setup"]} (net
  Acceleration_Bullet - Deceleration_Bullet) and stays at {min(vels):g} mph in setups {", ".join(map(str, flat))}, whatever the
  gap: the bullet does not react to its SSD or its fear. Table 11's distance grows again while the
  bullet is at {max(vels):g} mph (SSD {t11[-1][0]:g}) because it has passed through the target (NetLogo turtles do
  not collide), not because it decelerated, as the text says. A closed-loop "accelerate while the
  gap exceeds the SSD" rule (which we also run) cannot produce Table 11 and Table 12 together.
- The first distance of every table exceeds the separation by {min(excess):.2f}-{max(excess):.2f} patches, more than
  one tick allows when both cars start at {min(vels):g} mph ({min(vels) / mph:g} patch/tick).
- Table 13 is titled "high speed" but prints Speed = {min(vels):g} and an SSD of {t13_ssd:g} where Tables 11-12 give
  {t11[0][0]:g} for {min(vels):g} mph (eq. 2: {ssd_low:.3f}; {t13_ssd:g} needs {netlogo.implied_speed_mph(t13_ssd + 0.005):.1f} mph or less, or t <= {t_max:.2f} s).
- The fear values are quantised ({", ".join(f"{q:g}" for q in quanta)} on a 0-100 scale), as if read from the
  sliders of Tables 8-10; ours are continuous outputs of the fuzzy systems and the fear function.

**Under-specified parameters.** The paper does not give: the brake reaction time t of eq. 2 (we use
{netlogo.REACTION_TIME_S:g} s, the value Table 11's SSD column implies), the tick length ({netlogo.TICK_S:.3f} s follows from 1
patch/tick = {mph:g} mph and 1 patch = {netlogo.PATCH_FT:g} ft), the target's speed limits and initial speed, how the
target draws its random accelerations, how the six FIS inputs are computed from a percept and on
what scales (for the NetLogo road we set them from the world's own sizes and eq. 2, see Type 2), the
fear function f_F combining |Desire|, Likelihood and Ig, the fear threshold (ours {cfg.fear.threshold:g}), the
crisp level boundaries (ours {", ".join(f"{b:g}" for b in cfg.levels.boundaries)}), the rule-iv switch window and count (ours
{cfg.learning.window_s:g} s and {cfg.learning.switch_threshold}), and (for section 6) the prototype's speeds, sonar rate, brake deceleration
and the leader's driving. Our choices are in the amygdala config
(`host/eeec/amygdala/default_config.toml`), the bench scenarios and `sim_bench/studies/netlogo.py`.
"""


COMMIT_LIMIT_BYTES = 1_000_000


def write_gitignore(out: pathlib.Path) -> list[pathlib.Path]:
    """Lists the generated files too big to commit in <out>/.gitignore; returns them."""
    big = sorted(p for p in out.rglob("*") if p.is_file() and p.name != ".gitignore"
                 and p.stat().st_size > COMMIT_LIMIT_BYTES)
    lines = ["# written by `eeec experiment all`: generated files above "
             f"{COMMIT_LIMIT_BYTES // 1_000_000} MB are not committed; the command regenerates them"]
    lines += [p.relative_to(out).as_posix() for p in big]
    (out / ".gitignore").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return big


def write_index(outcomes: Sequence[Outcome], out: pathlib.Path, command: str, total_s: float,
                jobs: int, prov: provenance.Provenance | None = None) -> tuple[pathlib.Path, pathlib.Path]:
    """<out>/index.md (links to the reports) and <out>.md (everything on one page). `prov`: the code
    the outcomes come from (default: this code, whose runs they are)."""
    out.mkdir(parents=True, exist_ok=True)
    machine = f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    times = table(["Experiment", "Wall time (s)", "Report"],
                  [[o.name, f"{o.wall_s:.1f}", f"[{o.name}/report.md]({o.name}/report.md)"] for o in outcomes]
                  + [["all", f"{total_s:.1f}", ""]])
    index = out / "index.md"
    index.write_text(
        "# Experiments\n\n" + command_block(command) + f"\n\nMachine: {machine}; {jobs} worker process(es).\n\n"
        + times + "\n", encoding="utf-8")

    big = write_gitignore(out)
    page = out.parent / f"{out.name}.md"
    prefix = f"{out.name}/"
    # the page holds no wall times and no machine: the same seeds give the same bytes (index.md has both)
    reports = table(["Experiment", "Report"],
                    [[o.name, f"[{prefix}{o.name}/report.md]({prefix}{o.name}/report.md)"] for o in outcomes])
    parts = [
        "# Results: the paper's experiments reproduced",
        "",
        "Generated by `eeec experiment all`; do not edit by hand. Every table and plot below was made by",
        "the command shown with it; the whole page by",
        "",
        command_block(command),
        "",
        # the experiments' runs are this code's: the runner refuses to mix in rows of other code
        provenance.head_line(prov or provenance.current()),
        "",
        f"Wall times and the machine: [{prefix}index.md]({prefix}index.md).",
        "",
        reports,
        "",
        ("Not committed (too big; the command regenerates them): "
         + ", ".join(f"`{out.name}/{p.relative_to(out).as_posix()}` ({p.stat().st_size / 1e6:.1f} MB)" for p in big)
         + ".") if big else "",
        "",
        "## Headline numbers\n",
        "Each experiment's `headline.json` has these and more, machine-readable.\n",
        table(["Experiment", "Statistic", "Ours", "Paper"],
              [[o.name, stat, ours, theirs] for o in outcomes for stat, ours, theirs in o.highlights]),
        "",
    ]
    parts.append(caveats(outcomes))
    parts.append(discrepancies())
    for o in outcomes:
        parts.append(f"## {o.title}\n")
        parts.append(o.render(f"{prefix}{o.name}/"))
        parts.append("")
    page.write_text("\n".join(parts) + "\n", encoding="utf-8")
    return index, page
