"""Writes the per-experiment report.md, the index and the results page."""
from __future__ import annotations

import json
import os
import pathlib
import platform
from typing import Sequence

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


DISCREPANCIES = """\
## Where we cannot match the paper, and why

**Table 1 vs Table 2.** The undesirability rules of Table 1 and the validation cases of Table 2
contradict each other for AchGoal = 1 (goal fully achieved): Table 1 maps (MImpG, VHAG) to LUD,
(HImpG, VHAG) to VHUD and (VHImpG, VHAG) to MUD, yet Table 2 reports 0.09, 0.085 and 0.08 (VLUD) for
tests 5, 8, 11 and 14. No membership functions satisfy both. The default model changes those three
rules to VLUD and reproduces all 14 cases; the model with Table 1 as printed misses these four rows
(see Type 1).

**Tables 8-10.** The paper prints one set of five overlapping intervals for all three outputs. They
are close to, but not exactly, the supports of evenly spaced triangles (e.g. 0.51-0.9 rather than
0.5-1.0); they seem read off plots. We show the supports, the >= 0.5 intervals and the dominance
intervals our membership functions give.

**"ms" timelines (section 6).** Figures 14-17 and the text give event times in milliseconds (fear
rising from Very Low to Very High within 240 ms while the car covers 8 m, i.e. about 33 m/s, for a
prototype driving 1-3 m/s; the car-following switches between 477 and 1490 ms). These cannot be
milliseconds of a 1-3 m/s vehicle; they read as log records (one per sensor frame). Our Type 3
timelines are in seconds of simulated time, the run log's tick being the sonar frame, and we report
the paper's numbers as printed, next to ours, without converting them.

**Tables 11-13 vs the NetLogo world.** Several things in these tables cannot all be true of one
NetLogo run, so we reproduce their mechanism and compare distributions, not rows:
- Table 6's velocity sliders run 0-1 but Table 7 sets them to 10, 60 and 100: the printed values are
  slider x 100 ("mph"); the world has 51 x 51 patches, not "25".
- The distances are labelled feet but are patches (one patch = 100 ft): Table 13 never exceeds 25.35
  and turns round at half the 51-patch torus, as NetLogo's `distance` does when the target gets more
  than half the world ahead.
- The SSD column says the bullet's speed rises by exactly 3 mph a tick in setup 1 (net
  Acceleration_Bullet - Deceleration_Bullet) and stays at 10 mph in setups 2 and 5, whatever the gap:
  the bullet does not react to its SSD or its fear. Table 11's distance grows again while the bullet
  is at 100 mph (SSD 10.22) because it has passed through the target (NetLogo turtles do not
  collide), not because it decelerated, as the text says. A closed-loop "accelerate while the gap
  exceeds the SSD" rule (which we also run) cannot produce Table 11 and Table 12 together.
- The first distance of every table exceeds the separation by 1.24-1.37 patches, more than one tick
  allows when both cars start at 10 mph (0.1 patch/tick).
- Table 13 is titled "high speed" but prints Speed = 10 and an SSD of 0.15 where Tables 11-12 give
  0.16 for 10 mph (0.15 needs 9.7 mph, or t <= 0.40 s).
- The fear values are quantised (6, 16, 26, 36, 49, 66, 76 on a 0-100 scale), as if read from the
  sliders of Tables 8-10; ours are continuous outputs of the fuzzy systems and the fear function.

**Under-specified parameters.** The paper does not give: the brake reaction time t of eq. 2 (we use
0.423 s, the value Table 11's SSD column implies), the tick length (0.682 s follows from 1 patch/tick =
100 mph and 1 patch = 100 ft), the target's speed limits and initial speed, how the target draws its
random accelerations, how the six FIS inputs are computed from a
percept and on what scales (for the NetLogo road we set them from the world's own sizes and eq. 2, see
Type 2), the fear function f_F combining |Desire|, Likelihood and Ig, the fear threshold, the crisp
level boundaries, the rule-iv switch window and count, and (for section 6) the prototype's speeds,
sonar rate, brake deceleration and the leader's driving. Our choices are in the amygdala config
(`host/eeec/amygdala/default_config.toml`), the bench scenarios and `host/eeec/experiments/netlogo.py`.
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
                jobs: int) -> tuple[pathlib.Path, pathlib.Path]:
    """<out>/index.md (links to the reports) and <out>.md (everything on one page)."""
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
    times_page = table(["Experiment", "Wall time (s)", "Report"],
                       [[o.name, f"{o.wall_s:.1f}", f"[{prefix}{o.name}/report.md]({prefix}{o.name}/report.md)"]
                        for o in outcomes] + [["all", f"{total_s:.1f}", ""]])
    parts = [
        "# Results: the paper's experiments reproduced",
        "",
        "Generated by `eeec experiment all`; do not edit by hand. Every table and plot below was made by",
        "the command shown with it; the whole page by",
        "",
        command_block(command),
        "",
        f"Machine: {machine}; {jobs} worker process(es).",
        "",
        times_page,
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
    parts.append(DISCREPANCIES)
    for o in outcomes:
        parts.append(f"## {o.title}\n")
        parts.append(o.render(f"{prefix}{o.name}/"))
        parts.append(f"\nWall time: {o.wall_s:.1f} s.\n")
    page.write_text("\n".join(parts) + "\n", encoding="utf-8")
    return index, page
