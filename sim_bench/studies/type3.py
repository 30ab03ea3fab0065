"""Experiments Type 3 (paper section 6): the prototype tests, on the virtual bench.

Every run goes through the full stack: `sim_bench.bench.run_bench` runs the
board emulations (or, with --hil, the real firmware in simavr) and the daemon's
core, in virtual time (lockstep, deterministic, on all cores), or with
--realtime on ptys with `eeec run` as a process on the wall clock. We read its
run log (one tick per sonar frame) and the bench's ground truth, and put both on
the scenario clock.

  type3a  stationary hazard, 5-17 m ahead (figure 14)
  type3b  car following a human-driven leader, aggressive and not (figures 15, 16)
  type3c  a pedestrian steps out in front (figure 17)
"""
from __future__ import annotations

import functools
import math
import pathlib
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from eeec import paths
from eeec.amygdala.config import load_config
from eeec.amygdala.learning import learner_side
from eeec.daemon.config import DaemonConfig
from eeec.protocol import CONFIG_KEYS, ConfigKey
from eeec.runlog import read_log
from sim_bench.bench import run_bench
from sim_bench.bench_options import BenchOptions
from sim_bench.physics_loop import OVERRUN_S
from sim_bench.campaign.stats import wilson
from sim_bench.scenario import load_scenario
from sim_bench.studies import collision_attribution, definitions
from sim_bench.studies.compare import Suite, SuiteScenario, load_suite, run_compare
from sim_bench.studies.compare_report import paper_6c_row
from sim_bench.summary import flag_periods

from . import paper, plots
from .common import Context, Outcome
from .jobs import default_jobs
from .report import command_section, image, link, num, table
from .runner import RunSpec, derive_seed, run_specs
from .scenarios import variant
from .tidy import write_csv

LEVELS = ("Very Low", "Low", "Medium", "High", "Very High")
STOPPED_MPS = 0.02


@dataclass(frozen=True)
class Study:
    name: str
    title: str
    arms: tuple[tuple[str, str], ...]         # (shipped scenario, label)
    reps: int                                 # the paper's repetitions per arm
    duration_s: float                         # kept short: bench runs are real time
    overrides: dict[str, Any] = field(default_factory=dict)


STUDIES = {
    "type3a": Study("type3a", "Type 3 A: stationary road hazard (figure 14)",
                    (("stationary_hazard", "hazard"),), paper.TYPE3A_REPS, 20.0),
    "type3b": Study("type3b", "Type 3 B: car following a human-driven leader (figures 15, 16)",
                    (("leader_aggressive", "aggressive"), ("leader_calm", "non-aggressive")),
                    paper.TYPE3B["reps"], 30.0),
    # The paper's AV "keeps its maximum speed until the sudden appearance of the pedestrian";
    # the shipped scenario starts from rest, so the ego starts near the agent's cruise speed
    # instead (90 % of it: at the cruise speed itself, encoder noise above it makes rule i ask
    # for a small deceleration, which the daemon's speed loop turns into coasting).
    "type3c": Study("type3c", "Type 3 C: sudden pedestrian (figure 17)",
                    (("pedestrian", "pedestrian"),), paper.TYPE3C["reps"], 12.0,
                    overrides={"ego": {"speed_mps": "<cruise>"}}),
}

TICK_COLUMNS = ["arm", "rep", "seed", "t_s", "front_m", "gap_m", "speed_mps", "speed_sensed_mps",
                "closing_speed_mps", "fear", "level", "level_name", "rule", "learned", "switches_in_window",
                "accel_cmd_mps2", "accel_rate_mps2", "decel_rate_mps2", "brake_request", "brake_applied"]


# --------------------------------------------------------------------------- one bench run

@functools.lru_cache(maxsize=1)
def _config():
    """The shipped amygdala config (what the daemon runs): rates, levels, learner."""
    return load_config()


def _rules():
    return _config().rules


def _rates(rule: float | None) -> tuple[float | None, float | None]:
    """Acceleration and deceleration rates a rule selects (the paper's Acceleration/Deceleration
    Vs Time graphs); rule iii is the brake."""
    r = _rules()
    if rule is None or math.isnan(rule):
        return None, None
    rule = int(rule)
    if rule == 1:
        return r.accel_high_mps2, r.decel_low_mps2
    if rule == 2:
        return r.accel_low_mps2, r.decel_high_mps2
    return 0.0, r.brake_decel_mps2


TRUTH_ARRAYS = ("t_truth", "gap_truth", "speed_truth", "brake_truth", "x_truth")


def bench_run(spec: RunSpec) -> dict[str, Any]:
    """Runs one scenario on the bench; returns tidy tick rows, the bench summary and truth extracts."""
    p = spec.params
    keep = p.get("keep_dir")
    tmp = None
    if keep:
        out_dir = pathlib.Path(keep)
    else:
        tmp = tempfile.mkdtemp(prefix="eeec-exp-")
        out_dir = pathlib.Path(tmp)
    try:
        result = run_bench(BenchOptions(scenario=p["scenario"], seed=spec.seed, duration_s=p["duration_s"],
                                        hil=p["hil"], realtime=p.get("realtime", False), out_dir=out_dir,
                                        plots=False, controller=p.get("controller", "eeec"),
                                        daemon_config=p.get("daemon_config"),
                                        # the paper's agent as the paper ran it: the motor board's
                                        # safety envelope (issue 21), which would clip it, is off
                                        envelope=p.get("envelope", False)))
        log = read_log(result.log_path)
        drawn = load_scenario(p["scenario"]).draw(spec.seed)
    finally:
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)
    truth = result.truth
    tt = np.array([s.t_s for s in truth])
    gap = np.array([np.nan if s.gap_m is None else s.gap_m for s in truth])
    speed = np.array([s.ego_speed_mps for s in truth])
    ego_x = np.array([s.ego_x_m for s in truth])
    brake = np.array([s.brake for s in truth])
    collided = np.array([s.collided for s in truth])
    lead = np.array([np.nan if s.lead_speed_mps is None else s.lead_speed_mps for s in truth])
    offset = float(result.summary.get("log_offset_s", 0.0))
    rows = []
    for r in log.ticks:
        t = r["host_time_s"] + offset
        if t < 0 or t > tt[-1]:
            continue
        i = max(0, int(np.searchsorted(tt, t, side="right")) - 1)
        acc, dec = _rates(r.get("rule"))
        rows.append(dict(arm=p["arm"], rep=p["rep"], seed=spec.seed, t_s=t, front_m=r.get("front_m"),
                         gap_m=gap[i], speed_mps=speed[i], speed_sensed_mps=r.get("ego_speed_mps"),
                         closing_speed_mps=r.get("closing_speed_mps"), fear=r.get("fear_intensity"),
                         level=r.get("level"), level_name=r.get("level_name"), rule=r.get("rule"),
                         learned=r.get("learned_mode"), switches_in_window=r.get("switches_in_window"),
                         accel_cmd_mps2=r.get("target_accel_mps2"), accel_rate_mps2=acc, decel_rate_mps2=dec,
                         brake_request=r.get("brake_request"), brake_applied=brake[i]))
    # a 50 Hz extract of the truth for the stopping figures (the full 1 kHz stays with the bench)
    step = max(1, int(round(0.02 / max(1e-6, np.median(np.diff(tt)) if len(tt) > 1 else 0.02))))
    s = result.summary
    return dict(arm=p["arm"], rep=p["rep"], seed=spec.seed, rows=rows, drawn=drawn,
                summary={k: s.get(k) for k in ("collision", "min_gap_m", "min_ttc_s", "max_decel_mps2",
                                               "rule_switches", "aggressive_periods", "ticks", "duration_s",
                                               "collision_t_s", "final_speed_mps", "final_gap_m", "level_order",
                                               "physics_overruns", "mode", "clock", "time_at_level_s")},
                truth=dict(t=tt[::step].tolist(), gap=gap[::step].tolist(), speed=speed[::step].tolist(),
                           brake=brake[::step].tolist(), lead_speed=lead[::step].tolist()),
                first_contact=float(tt[collided][0]) if collided.any() else None,
                t_truth=tt, gap_truth=gap, speed_truth=speed, brake_truth=brake, x_truth=ego_x)


# --------------------------------------------------------------------------- analysis

def _first(rows: list[dict], pred: Callable[[dict], bool]) -> dict | None:
    return next((r for r in rows if pred(r)), None)


def level_climb_monotone(levels: list[float]) -> bool:
    """Up to the first time the peak level is reached, fear never steps down a level."""
    lv = [int(x) for x in levels if x is not None and not math.isnan(x)]
    if not lv:
        return True
    peak = lv.index(max(lv))
    return all(b >= a for a, b in zip(lv[:peak], lv[1:peak + 1]))


def analyse_3a(run: dict) -> dict[str, Any]:
    rows = run["rows"]
    hazard = run["drawn"]["road_users"][0]
    out: dict[str, Any] = dict(arm=run["arm"], rep=run["rep"], seed=run["seed"],
                               initial_distance_m=hazard["distance_m"], initial_speed_mps=run["drawn"]["ego_speed_mps"])
    seen = _first(rows, lambda r: r["front_m"] is not None)
    out["first_echo_gap_m"] = seen["gap_m"] if seen else None
    for k, name in enumerate(LEVELS):
        r = _first(rows, lambda r, k=k: r["level"] is not None and r["level"] >= k)
        out[f"gap_at_{name.lower().replace(' ', '_')}_m"] = r["gap_m"] if (r and k > 0) else (
            rows[0]["gap_m"] if (rows and k == 0) else None)
        out[f"fear_at_{name.lower().replace(' ', '_')}"] = r["fear"] if r else None
    # the stop in front of the hazard: the first standstill once it has been seen (a stall's
    # failsafe stop before that is not the agent's doing; see log_stalls)
    t_seen = seen["t_s"] if seen else math.inf
    stop = _first(rows, lambda r: r["t_s"] >= t_seen and r["speed_mps"] <= STOPPED_MPS)
    out["stop_gap_m"] = stop["gap_m"] if stop else None
    levels = [r["level"] for r in rows if r["level"] is not None]   # none for a controller without fear
    out["peak_level"] = LEVELS[int(max(levels))] if levels else None
    fears = [r for r in rows if r["fear"] is not None and not math.isnan(r["fear"])]
    peak = max(fears, key=lambda r: r["fear"]) if fears else None
    out["peak_fear"] = peak["fear"] if peak else None
    out["gap_at_peak_fear_m"] = peak["gap_m"] if peak else None
    out["level_climb_monotone"] = level_climb_monotone([r["level"] for r in rows if r["level"] is not None])
    out.update(_common(run))
    return out


def _side(level: float | None) -> int:
    """The learner's view of a logged level (no level: below Medium)."""
    if level is None or math.isnan(level):
        return 0
    return learner_side(int(level))


def periods(rows: list[dict], key: str) -> list[tuple[float, float]]:
    """(start, end) of every stretch of rows where `key` is set (the bench summary's rule)."""
    return [tuple(p) for p in flag_periods([r["t_s"] for r in rows], [bool(r[key]) for r in rows])]


def analyse_3b(run: dict) -> dict[str, Any]:
    rows = run["rows"]
    sides = [_side(r["level"]) for r in rows]
    hm = sum(1 for a, b in zip(sides, sides[1:]) if {a, b} == {1, 2})
    learned = periods(rows, "learned")
    rules = [r["rule"] for r in rows if r["rule"] is not None]
    leader = run["drawn"]["road_users"][0]
    out = dict(arm=run["arm"], rep=run["rep"], seed=run["seed"], initial_speed_mps=run["drawn"]["ego_speed_mps"],
               leader_speed_mps=leader["speed_mps"], high_medium_switches=hm, learned_periods=len(learned),
               learned_s=sum(b - a for a, b in learned), first_learned_t_s=learned[0][0] if learned else None,
               rule_switches=sum(1 for a, b in zip(rules, rules[1:]) if a != b),
               brake_ticks=sum(1 for r in rules if r == 3))
    out.update(_common(run))
    return out


def pedestrian_distance(run: dict) -> tuple[float, np.ndarray, np.ndarray]:
    """(appearance time, truth times from then on, distance left to the pedestrian's spot).

    The pedestrian steps out `ahead_m` in front of the ego at `appear_t_s` and keeps
    that spot along the road, so the distance to it follows from the ego's odometry
    even while it is still at the kerb, outside the ego's path (where the World
    reports no in-path gap)."""
    ped = run["drawn"]["road_users"][0]
    t, x = run["t_truth"], run["x_truth"]
    t_app = float(ped["appear_t_s"])
    k = min(int(np.searchsorted(t, t_app)), len(t) - 1)
    return t_app, t[k:], x[k] + ped["ahead_m"] - x[k:]


def analyse_3c(run: dict) -> dict[str, Any]:
    rows = run["rows"]
    ped = run["drawn"]["road_users"][0]
    t, v, brake = run["t_truth"], run["speed_truth"], run["brake_truth"]
    t0, _, dist = pedestrian_distance(run)
    out: dict[str, Any] = dict(arm=run["arm"], rep=run["rep"], seed=run["seed"], appear_t_s=t0,
                               ahead_m=ped["ahead_m"], pedestrian=ped["mode"])
    k = min(int(np.searchsorted(t, t0)), len(t) - 1)
    out["speed_at_appearance_mps"] = float(v[k])
    echo = _first(rows, lambda r: r["t_s"] >= t0 and r["front_m"] is not None)
    out["first_echo_delay_s"] = echo["t_s"] - t0 if echo else None
    cmd = _first(rows, lambda r: r["t_s"] >= t0 and r["rule"] == 3)
    out["brake_command_delay_s"] = cmd["t_s"] - t0 if cmd else None
    applied = np.flatnonzero((t >= t0) & (brake > 0))
    out["brake_applied_delay_s"] = float(t[applied[0]]) - t0 if len(applied) else None
    still = np.flatnonzero((t >= t0) & (v <= STOPPED_MPS))
    out["standstill_delay_s"] = float(t[still[0]]) - t0 if len(still) else None
    # distance left to the pedestrian's spot when the ego stood still (or at the end of the run)
    end = int(still[0]) - k if len(still) else len(dist) - 1
    out["stopping_margin_m"] = float(dist[max(0, min(end, len(dist) - 1))])
    peak = max((r["level"] for r in rows if r["t_s"] >= t0 and r["level"] is not None), default=None)
    out["peak_level"] = LEVELS[int(peak)] if peak is not None else None
    out.update(_common(run))
    return out


STALL_S = 0.25   # a gap between sonar frames this long means the daemon or a board was starved


def _common(run: dict) -> dict[str, Any]:
    s = run["summary"]
    t = [r["t_s"] for r in run["rows"]]
    stalls = sum(1 for a, b in zip(t, t[1:]) if b - a > STALL_S)
    return dict(collision=bool(s.get("collision")), min_gap_m=s.get("min_gap_m"), log_stalls=stalls,
                max_decel_mps2=s.get("max_decel_mps2"), ticks=len(run["rows"]),
                physics_overruns=s.get("physics_overruns"), mode=s.get("mode"), clock=s.get("clock"))


ANALYSE = {"type3a": analyse_3a, "type3b": analyse_3b, "type3c": analyse_3c}


# --------------------------------------------------------------------------- running a study

def _prepare_hil() -> None:
    """--hil needs the firmware ELFs and the simavr harness (incremental make)."""
    for folder in ("firmware", "sim_bench/harness"):
        paths.make(folder)


def bench_jobs(jobs: int, realtime: bool = False) -> int:
    """In virtual time a bench run is one process on one core and its results do not depend on
    the load: --jobs of them. A real-time run needs about a core (1 kHz physics, two board
    emulations, the daemon), and one that is starved stalls its daemon, which then brakes on
    sonar loss: at most one bench per two cores, whatever --jobs asks."""
    if not realtime:
        return max(1, jobs)
    return max(1, min(jobs, default_jobs() // 2))


def _variant_path(ctx: Context, study: Study, scenario: str) -> pathlib.Path:
    """The study's scenario file: the shipped one with the study's overrides (written to OUT/scenarios)."""
    over = {k: ({kk: (round(0.9 * _rules().v_max_mps, 3) if vv == "<cruise>" else vv) for kk, vv in v.items()}
                if isinstance(v, dict) else v) for k, v in study.overrides.items()}
    for k, v in ctx.scenario_overrides.items():
        over[k] = {**over.get(k, {}), **v} if isinstance(v, dict) and isinstance(over.get(k), dict) else v
    return variant(scenario, over, ctx.out / "scenarios", study.name)


def run_study(ctx: Context, study: Study) -> tuple[list[dict], list[dict], list[dict]]:
    reps = ctx.reps_or(study.reps)
    if ctx.hil:
        _prepare_hil()
    specs = []
    for scenario, arm in study.arms:
        path = _variant_path(ctx, study, scenario)
        for rep in range(1, reps + 1):
            keep = str(ctx.out / "runs" / f"{arm}-r{rep}") if ctx.keep_runs else None
            specs.append(RunSpec(len(specs), derive_seed(ctx.seed, f"{study.name}/{scenario}", rep),
                                 dict(scenario=str(path), arm=arm, rep=rep, duration_s=study.duration_s,
                                      hil=ctx.hil, realtime=ctx.realtime, keep_dir=keep,
                                      controller=ctx.controller, daemon_config=ctx.daemon_config)))
    runs = run_specs(bench_run, specs, bench_jobs(ctx.jobs, ctx.realtime), study.name, ctx.progress,
                     journal=ctx.out / f"{study.name}.runs.jsonl", dask=ctx.dask, code_change=ctx.code_change)
    for run in runs:       # the journal keeps them as lists (JSON); the analyses take arrays
        for k in TRUTH_ARRAYS:
            run[k] = np.asarray(run[k])
    ticks = [r for run in runs for r in run["rows"]]
    summaries = [ANALYSE[study.name](run) for run in runs]
    return runs, ticks, summaries


def _by_arm(runs: list[dict], arm: str) -> list[dict]:
    return [r for r in runs if r["arm"] == arm]


def _series(run: dict, key: str) -> tuple[np.ndarray, np.ndarray]:
    t = np.array([r["t_s"] for r in run["rows"]])
    y = np.array([np.nan if r[key] is None else float(r[key]) for r in run["rows"]])
    return t, y


def _mean(values: list, digits: int = 2) -> str:
    vals = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    return num(float(np.mean(vals)), digits) if vals else "–"


# --------------------------------------------------------------------------- type3a

def report_3a(ctx: Context, study: Study, runs, summaries, files) -> tuple[Callable[[str], str], dict]:
    out = ctx.out
    fig, axes = plots.figure(2, 1, size=(7.5, 5.4), sharex=True)
    for i, run in enumerate(runs):
        t, f = _series(run, "fear")
        _, g = _series(run, "gap_m")
        axes[0].plot(t, f, lw=1.0, label=f"rep {run['rep']}")
        axes[1].plot(t, g, lw=1.0)
    bounds = _config().levels.boundaries
    plots.level_bands(axes[0], bounds, LEVELS)
    axes[0].set_ylabel("fear intensity")
    axes[0].set_ylim(0, 1)
    axes[0].legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.12, 1.0), borderaxespad=0.0)
    axes[0].set_title("Fear intensity vs time (bands: the five levels)", fontsize=9)
    sonar = _sonar_range_m()
    axes[1].axhline(sonar, color="tab:blue", lw=0.8, ls="--")
    axes[1].text(0.0, sonar, f" sonar range {sonar:g} m", fontsize=6, va="bottom", color="tab:blue",
                 transform=axes[1].get_yaxis_transform())
    axes[1].set_ylabel("distance to hazard (m)")
    axes[1].set_xlabel("scenario time (s)")
    axes[1].set_title("Distance vs time (ground truth)", fontsize=9)
    files.append(plots.save(fig, out / "fear_distance_vs_time.png"))

    fig, ax = plots.figure(size=(6.5, 3.8))
    for run in runs:
        _, f = _series(run, "fear")
        _, g = _series(run, "gap_m")
        ax.plot(g, f, lw=0.8, marker=".", ms=2, label=f"rep {run['rep']}")
    for name, d, f, _ in paper.TYPE3A_LEVELS:
        ax.plot(d, f, "kx", ms=8)
        ax.annotate(f"paper: {name}", (d, f), fontsize=6, xytext=(3, 3), textcoords="offset points")
    plots.level_bands(ax, bounds, LEVELS)
    ax.axvline(sonar, color="tab:blue", lw=0.8, ls="--", label=f"sonar range ({sonar:g} m)")
    ax.set_xlabel("distance to hazard (m)")
    ax.set_ylabel("fear intensity")
    ax.set_ylim(0, 1)
    ax.invert_xaxis()
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.12, 1.0), borderaxespad=0.0)
    ax.set_title("Fear against distance (ours: lines; paper: crosses; bands: the five levels)", fontsize=9)
    files.append(plots.save(fig, out / "fear_vs_distance.png"))

    keys = [f"gap_at_{n.lower().replace(' ', '_')}_m" for n in LEVELS]
    headline = {
        "collisions": sum(s["collision"] for s in summaries),
        "runs": len(summaries),
        "level_climb_monotone_runs": sum(bool(s["level_climb_monotone"]) for s in summaries),
        "mean_first_echo_gap_m": float(np.mean([s["first_echo_gap_m"] for s in summaries
                                                if s["first_echo_gap_m"] is not None] or [np.nan])),
    }
    for n, k in zip(LEVELS, keys):
        vals = [s[k] for s in summaries if s[k] is not None]
        headline[f"mean_gap_first_{n.lower().replace(' ', '_')}_m"] = float(np.mean(vals)) if vals else None

    def render(prefix: str) -> str:
        parts = _report_head(ctx, study, runs)
        parts.append("### Distance at which each fear level is first reached\n")
        paper_levels = ", ".join(f"{f:g} ({n}) at {d:g} m" for n, d, f, _ in paper.TYPE3A_LEVELS)
        parts.append("Ground-truth gap at the first sonar frame whose fear level is at least the named level "
                     f"(Very Low: the gap at the start). The paper's figure 14 gives one run: {paper_levels}.\n")
        rows = [[s["rep"], s["seed"], num(s["initial_distance_m"], 2), num(s["initial_speed_mps"], 2),
                 num(s["first_echo_gap_m"], 2)] + [num(s[k], 2) for k in keys] +
                [s["peak_level"], num(s["stop_gap_m"], 2), num(s["min_gap_m"], 2), s["level_climb_monotone"],
                 s["collision"], s["log_stalls"]] for s in summaries]
        rows.append(["mean", "", _mean([s["initial_distance_m"] for s in summaries]),
                     _mean([s["initial_speed_mps"] for s in summaries]),
                     _mean([s["first_echo_gap_m"] for s in summaries])] +
                    [_mean([s[k] for s in summaries]) for k in keys] + ["", "", "", "", "", ""])
        at = {n: d for n, d, _, _ in paper.TYPE3A_LEVELS}
        lo, hi = paper.TYPE3A_START_GAP_M
        rows.append(["paper", "", f"{lo:g}-{hi:g}", "–", "–"] + [f"{at[n]:g}" if n in at else "–" for n in LEVELS]
                    + [paper.TYPE3A_LEVELS[-1][0], "–", "–", "yes (1 run shown)", "not reported", "–"])
        parts.append(table(["Rep", "Seed", "Start gap (m)", "Speed (m/s)", "First echo at (m)", "Very Low",
                            "Low", "Medium", "High", "Very High", "Peak level", "Stopped at (m)", "Min gap (m)",
                            "Levels climb in order", "Collision", "Log stalls"], rows))
        peaks = [s for s in summaries if s.get("peak_fear") is not None]
        if peaks:
            name, d_p, f_p, _ = paper.TYPE3A_LEVELS[-1]
            fs = [s["peak_fear"] for s in peaks]
            gs = [s["gap_at_peak_fear_m"] for s in peaks if s["gap_at_peak_fear_m"] is not None]
            parts.append(f"\nBy value rather than by level: peak fear {min(fs):.2f}-{max(fs):.2f} over the "
                         f"{len(peaks)} runs, reached at gaps of {min(gs):.2f}-{max(gs):.2f} m; the paper's "
                         f"peak is {f_p:g} ({name}) at {d_p:g} m. Our level boundaries "
                         f"({', '.join(f'{b:g}' for b in _config().levels.boundaries)}) put "
                         f"{f_p:g} in {LEVELS[sum(1 for b in _config().levels.boundaries if f_p >= b)]}.\n")
        parts.append("\n" + image(prefix, "fear_distance_vs_time.png", "fear and distance against time"))
        parts.append(image(prefix, "fear_vs_distance.png", "fear against distance"))
        parts.append(sonar_note())
        parts.append(_files_text(prefix))
        return "\n".join(parts)

    return render, headline


# --------------------------------------------------------------------------- type3b

LEADER_BRAKE_MPS2 = 1.5    # the leader decelerating harder than this is drawn as a brake event


def _following_figure(arm: str, arm_runs: list[dict], path: pathlib.Path) -> pathlib.Path:
    """One run per panel: the gap to the leader, the leader's brake events, and the acceleration the
    rule commanded against the one the car achieved (from the ground-truth speed, at 50 Hz)."""
    n = max(1, len(arm_runs))
    fig, axes = plots.figure(n, 1, size=(8.5, 1.9 * n + 0.6), sharex=True, squeeze=False)
    for ax, run in zip(axes[:, 0], arm_runs):
        tr = run["truth"]
        t, gap = np.array(tr["t"]), np.array(tr["gap"], float)
        lead = np.array(tr.get("lead_speed", [np.nan] * len(t)), float)
        speed = np.array(tr["speed"], float)
        ax.plot(t, gap, color="tab:grey", lw=1.0, label="gap to the leader (m)")
        if len(t) > 2:
            lead_acc = np.gradient(lead, t)
            braking = np.nan_to_num(lead_acc, nan=0.0) < -LEADER_BRAKE_MPS2
            for a, b in flag_periods(t.tolist(), braking.tolist()):
                ax.axvspan(a, max(b, a + 0.05), color="tab:red", alpha=0.15, lw=0)
        ax.set_ylabel("gap (m)", fontsize=7)
        ax2 = ax.twinx()
        tc, cmd = _series(run, "accel_cmd_mps2")
        ax2.step(tc, cmd, where="post", color="tab:blue", lw=0.8, label="commanded accel (m/s²)")
        if len(t) > 2:
            ax2.plot(t, np.gradient(speed, t), color="tab:orange", lw=0.8, label="achieved accel (m/s²)")
        ax2.set_ylabel("m/s²", fontsize=7)
        ax.set_title(f"rep {run['rep']} (seed {run['seed']}); red: leader braking harder than "
                     f"{LEADER_BRAKE_MPS2:g} m/s²", fontsize=8)
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax2.legend(h1 + h2, l1 + l2, fontsize=6, loc="upper left", bbox_to_anchor=(1.08, 1.0), borderaxespad=0.0)
    axes[-1, 0].set_xlabel("scenario time (s)")
    fig.suptitle(f"{arm} leader, one run per panel", fontsize=9)
    return plots.save(fig, path)


def report_3b(ctx: Context, study: Study, runs, summaries, files) -> tuple[Callable[[str], str], dict]:
    out = ctx.out
    panels = [("fear", "fear intensity"), ("speed_mps", "speed (m/s)"), ("accel_rate_mps2", "acceleration (m/s²)"),
              ("decel_rate_mps2", "deceleration (m/s²)"), ("rule", "rule")]
    for arm_i, (_, arm) in enumerate(study.arms):
        arm_runs = _by_arm(runs, arm)
        fig, axes = plots.figure(len(panels), 1, size=(7.5, 9.0), sharex=True)
        positive_decel = False
        for run in arm_runs:
            for ax, (key, _) in zip(axes, panels):
                t, y = _series(run, key)
                ax.step(t, y, where="post", lw=0.9, label=f"rep {run['rep']}")
                if key == "decel_rate_mps2":
                    positive_decel |= bool(np.any(np.asarray(y, float) > 0))
            for a, b in periods(run["rows"], "learned"):
                axes[-1].axvspan(a, b, color="tab:red", alpha=0.08)
        for ax, (key, label) in zip(axes, panels):
            ax.set_ylabel(label, fontsize=8)
        axes[0].set_ylim(0, 1)
        if positive_decel:   # a controller that never slows gently has nothing to show on a log axis
            axes[3].set_yscale("log")
        axes[-1].set_yticks([1, 2, 3])
        axes[-1].set_xlabel("scenario time (s)")
        axes[0].legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        axes[0].set_title(f"{arm} leader: {len(arm_runs)} runs (red: learned aggressive / busy, rule iv)",
                          fontsize=9)
        files.append(plots.save(fig, out / f"{arm}_timeline.png"))
        files.append(_following_figure(arm, arm_runs, out / f"{arm}_following.png"))

    by = {arm: [s for s in summaries if s["arm"] == arm] for _, arm in study.arms}
    headline: dict[str, Any] = {}
    for arm, ss in by.items():
        key = arm.replace("-", "_")
        headline[f"{key}_high_medium_switches_mean"] = float(np.mean([s["high_medium_switches"] for s in ss]))
        headline[f"{key}_runs_with_learned_period"] = sum(1 for s in ss if s["learned_periods"])
        headline[f"{key}_runs"] = len(ss)
        headline[f"{key}_collisions"] = sum(1 for s in ss if s["collision"])
        headline[f"{key}_min_gap_m"] = min((s["min_gap_m"] for s in ss if s["min_gap_m"] is not None), default=None)

    def render(prefix: str) -> str:
        parts = _report_head(ctx, study, runs)
        parts.append("### Per run\n")
        parts.append("High<->Medium switches: tick-to-tick changes between Medium and High-or-Very-High (what rule "
                     "iv counts); learned periods: stretches in which the learner holds rule ii (leader aggressive "
                     "or traffic busy).\n")
        rows = [[s["arm"], s["rep"], s["seed"], num(s["initial_speed_mps"], 2), num(s["leader_speed_mps"], 2),
                 s["high_medium_switches"], s["learned_periods"], num(s["learned_s"], 1),
                 num(s["first_learned_t_s"], 1), s["rule_switches"], s["brake_ticks"], num(s["min_gap_m"], 2),
                 num(s["max_decel_mps2"], 2), s["collision"]] for s in summaries]
        parts.append(table(["Leader", "Rep", "Seed", "Ego speed (m/s)", "Leader speed (m/s)", "H<->M switches",
                            "Learned periods", "Learned (s)", "First learned at (s)", "Rule switches",
                            "Brake frames", "Min gap (m)", "Max decel (m/s²)", "Collision"], rows))
        parts.append("\n### Per leader, beside the paper\n")
        rows = []
        for arm, ss in by.items():
            rows.append([arm, len(ss), _mean([s["high_medium_switches"] for s in ss], 1),
                         sum(1 for s in ss if s["learned_periods"]), _mean([s["learned_s"] for s in ss], 1),
                         num(min((s["min_gap_m"] for s in ss if s["min_gap_m"] is not None), default=None), 2),
                         sum(1 for s in ss if s["collision"])])
        parts.append(table(["Leader", "Runs", "Mean H<->M switches", "Runs with a learned period",
                            "Mean learned (s)", "Min gap (m)", "Collisions"], rows))
        b = paper.TYPE3B
        (a0, a1), (n0, n1) = b["aggressive_switch_window_ms"], b["non_aggressive_switch_window_ms"]
        parts.append(f"\nThe paper (one run each): with the aggressive leader, frequent High<->Medium switches "
                     f"between \"{a0} and {a1} ms\", after which the AV learned the leader was aggressive and held "
                     f"low acceleration / high deceleration ({b['rule2_accel_mps2']:g} / {b['rule2_decel_mps2']:g} "
                     f"m/s²); with the non-aggressive leader, one switch up to \"{n0} ms\", then many switches "
                     f"between {n0} and {n1} ms and the same learned response. No collisions are reported.\n")
        parts.append(_learning_text(by))
        for _, arm in study.arms:
            parts.append(image(prefix, f"{arm}_timeline.png", f"{arm} leader: fear, speed, rates and rule"))
            parts.append(image(prefix, f"{arm}_following.png", f"{arm} leader: gap, leader's brakes, commanded "
                                                                 "and achieved acceleration, one run per panel"))
        parts.append(sonar_note())
        parts.append(_files_text(prefix))
        return "\n".join(parts)

    return render, headline


def _learning_text(by: dict[str, list[dict]]) -> str:
    """Why rule iv did or did not engage, from the runs themselves."""
    ln, rules = _config().learning, _rules()
    aggr = by.get("aggressive", [])
    learned = sum(1 for s in aggr if s["learned_periods"])
    text = (f"Rule iv engages after {ln.switch_threshold} High<->Medium switches within {ln.window_s:g} s "
            f"(amygdala config `learning`); it did in {learned} of {len(aggr)} runs behind the aggressive leader.")
    if learned < len(aggr):
        v_rec = rules.v_max_mps / rules.accel_high_mps2
        text += (f" Where it did not, the run shows why: a High fear is rule iii, the hardware brake, so the ego "
                 f"stops; it then regains speed at rule i's {rules.accel_high_mps2:g} m/s² (the paper's value; "
                 f"{v_rec:.0f} s from standstill to the {rules.v_max_mps:g} m/s cruise speed) while the leader "
                 "drives on, out of the sonar's range, so each sudden brake the ego is close enough to see gives "
                 "about two switches and the next one rarely comes within the window.")
    return text + "\n"


# --------------------------------------------------------------------------- type3c

WIDE_ID = "6c_pedestrian"
WIDE_ORACLES = ("oracle-physical", "oracle-sensor-bound")


def wide_sweep(ctx: Context, study: Study):
    """Seeds 1..ctx.wide_seeds of the study's scenario for the controller and both oracles, in
    virtual time with the board emulations (sim_bench.studies.compare: one CSV row per run, resumable
    under OUT/wide). None when skipped (--wide-seeds 0, or --realtime / --hil: an oracle needs
    the lockstep World, and a thousand paced runs would take hours)."""
    if ctx.wide_seeds <= 0 or ctx.realtime or ctx.hil:
        return None
    scenario = study.arms[0][0]
    path = _variant_path(ctx, study, scenario)
    controllers = tuple(dict.fromkeys((ctx.controller, *WIDE_ORACLES)))
    suite = Suite(f"{study.name}-wide", f"{study.title} over seeds 1-{ctx.wide_seeds}", controllers,
                  tuple(range(1, ctx.wide_seeds + 1)), {"nominal": {}},
                  (SuiteScenario(WIDE_ID, str(path), duration_s=study.duration_s),),
                  # as the study's own runs: the paper's agent without the motor board's envelope
                  envelope=("off",))
    progress = None
    if ctx.progress:
        import sys

        def progress(done: int, todo: int, row) -> None:
            if done == todo or done % 100 == 0:
                print(f"\r{study.name} wide: {done}/{todo} runs", end="\n" if done == todo else "",
                      file=sys.stderr, flush=True)
    return run_compare(suite, ctx.out / "wide", jobs=max(1, ctx.jobs), progress=progress, dask=ctx.dask,
                       code_change=ctx.code_change)


def wide_setup_note(item: SuiteScenario, rows, controller: str) -> str:
    """Which 6 C these seeds are, against the one docs/pedestrian.md shows (the two differ: issue 22
    part 6), and the collisions with the ego standing still (counted above, shown apart)."""
    suite = load_suite("pedestrian")
    theirs = next(i for i in suite.scenarios if i.id == WIDE_ID)
    n, standing = definitions.split(r for r in rows if r.get("controller") == controller)
    return (f"\nThese seeds run Type 3 C's setup ({definitions.setup_of(item.scenario, item.duration_s)}), not the "
            f"one of the pedestrian page (`eeec compare --suite pedestrian`: "
            f"{definitions.setup_of(theirs.scenario, theirs.duration_s)}); their counts differ for that reason. "
            f"Of `{controller}`'s {n} collisions here, {standing} came with the ego standing still (impact below "
            f"{definitions.STANDSTILL_MPS:g} m/s: counted in the collisions, the same definition on every page).\n")


def report_3c(ctx: Context, study: Study, runs, summaries, files) -> tuple[Callable[[str], str], dict]:
    out = ctx.out
    wide = wide_sweep(ctx, study)
    wide_controllers: tuple[str, ...] = ()
    if wide is not None:
        wide_controllers = wide.suite.controllers
        files.append(wide.csv_path)
        files.append(collision_attribution.margin_figure(wide.rows, WIDE_ID, "nominal", wide_controllers, out / "wide_margins.png",
                                          title=f"Type 3 C over seeds 1-{ctx.wide_seeds}"))
    fig, axes = plots.figure(3, 1, size=(8.5, 7.0), sharex=True)
    colours = plots.plt.get_cmap("tab10")
    for i, (run, s) in enumerate(zip(runs, summaries)):
        c = colours(i % 10)
        t0, td, dist = pedestrian_distance(run)
        t, f = _series(run, "fear")
        axes[0].plot(t - t0, f, lw=0.9, color=c, label=f"rep {run['rep']} ({s['pedestrian']})")
        tt = np.array(run["truth"]["t"]) - t0
        axes[1].plot(tt, run["truth"]["speed"], lw=0.9, color=c)
        axes[2].plot(td[::20] - t0, dist[::20], lw=0.9, color=c)
        if s.get("brake_command_delay_s") is not None:       # the brake command: a tick on the distance
            tb = s["brake_command_delay_s"]
            axes[2].plot([tb], [float(np.interp(tb + t0, td, dist))], marker="v", color=c, ms=5)
        if run.get("first_contact") is not None:
            tc = run["first_contact"] - t0
            axes[2].plot([tc], [float(np.interp(tc + t0, td, dist))], marker="X", color="k", ms=8)
    for ax in axes:
        ax.axvline(0, color="k", lw=0.6, ls="--")
    plots.level_bands(axes[0], _config().levels.boundaries, LEVELS)
    axes[0].set_ylabel("fear intensity")
    axes[0].set_ylim(0, 1)
    axes[0].legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.12, 1.0), borderaxespad=0.0)
    axes[0].set_title("Aligned at the moment the pedestrian steps out (t = 0)", fontsize=9)
    axes[1].set_ylabel("speed (m/s)")
    axes[2].set_ylabel("distance to pedestrian (m)")
    axes[2].set_xlabel("time from appearance (s)")
    axes[2].set_ylim(0.0, 2.5)
    n_hit = sum(1 for r in runs if r.get("first_contact") is not None)
    axes[2].set_title(f"v: brake command; X: collision ({n_hit} of {len(runs)} runs)", fontsize=8)
    axes[2].set_xlim(-3, 5)
    files.append(plots.save(fig, out / "pedestrian_timeline.png"))

    def vals(key):
        return [s[key] for s in summaries if s.get(key) is not None]

    headline = {
        "runs": len(summaries),
        "runs_braking": len(vals("brake_command_delay_s")),
        "collisions": sum(1 for s in summaries if s["collision"]),
        "mean_brake_command_delay_s": float(np.mean(vals("brake_command_delay_s"))) if vals("brake_command_delay_s") else None,
        "max_brake_command_delay_s": max(vals("brake_command_delay_s")) if vals("brake_command_delay_s") else None,
        "mean_standstill_delay_s": float(np.mean(vals("standstill_delay_s"))) if vals("standstill_delay_s") else None,
        "mean_first_echo_delay_s": float(np.mean(vals("first_echo_delay_s"))) if vals("first_echo_delay_s") else None,
        "min_stopping_margin_m": min(vals("stopping_margin_m")) if vals("stopping_margin_m") else None,
    }
    # could the car have stopped with the deceleration the appraisal assumes? (the bench brakes harder)
    a_app = _config().appraisal.decel_mps2
    short = []
    for s_ in summaries:
        v, d, lag = s_.get("speed_at_appearance_mps"), s_.get("ahead_m"), s_.get("brake_command_delay_s")
        if v is not None and d is not None and lag is not None and v * lag + v * v / (2.0 * a_app) > d:
            short.append(s_["rep"])
    headline["appraisal_decel_mps2"] = a_app
    headline["runs_unstoppable_at_appraisal_decel"] = short
    headline["bench_max_decel_median_mps2"] = (float(np.median(vals("max_decel_mps2")))
                                               if vals("max_decel_mps2") else None)
    headline["runs_peak_very_high"] = sum(1 for s_ in summaries if s_.get("peak_level") == "Very High")
    if wide is not None:
        cells = collision_attribution.class_cells(wide.rows, WIDE_ID, "nominal", wide_controllers)
        headline["wide"] = {c: {k: cells[c][k] for k in ("runs", "collisions", *collision_attribution.CLASSES)}
                            for c in wide_controllers}
        headline["wide_seeds"] = ctx.wide_seeds

    def render(prefix: str) -> str:
        parts = _report_head(ctx, study, runs)
        parts.append("### Delays and stopping margin\n")
        parts.append("Times from the moment the pedestrian steps out (ground truth): to the first echo of it, to "
                     "the first sonar frame whose decision is rule iii (brake command), to the motor board's "
                     "brake output, and to standstill; the stopping margin is the distance left to the "
                     "pedestrian's spot when the ego stands still (or at the end of the run). The paper: fear "
                     "jumped from Very Low to Very High at the appearance and the brakes were applied \"with no "
                     "delay\"; collisions were avoided in all 10 runs.\n")
        rows = [[s["rep"], s["seed"], s["pedestrian"], num(s["appear_t_s"], 2), num(s["ahead_m"], 2),
                 num(s["speed_at_appearance_mps"], 2), s.get("peak_level"), num(s.get("first_echo_delay_s"), 3),
                 num(s.get("brake_command_delay_s"), 3), num(s.get("brake_applied_delay_s"), 3),
                 num(s.get("standstill_delay_s"), 2), num(s.get("stopping_margin_m"), 2), s["collision"]]
                for s in summaries]
        rows.append(["mean", "", "", "", _mean(vals("ahead_m")), _mean(vals("speed_at_appearance_mps")), "",
                     _mean(vals("first_echo_delay_s"), 3), _mean(vals("brake_command_delay_s"), 3),
                     _mean(vals("brake_applied_delay_s"), 3), _mean(vals("standstill_delay_s")),
                     _mean(vals("stopping_margin_m")), ""])
        parts.append(table(["Rep", "Seed", "Pedestrian", "Steps out at (s)", "Distance then (m)",
                            "Speed then (m/s)", "Peak level", "To first echo (s)", "To brake command (s)",
                            "To brake output (s)", "To standstill (s)", "Stopping margin (m)", "Collision"], rows))
        unbraked = headline["runs"] - headline["runs_braking"]
        if unbraked:
            parts.append(f"\n{unbraked} of {headline['runs']} runs never braked (rule iii): there the pedestrian "
                         "stepped out beyond the agent's required gap, and those runs show no brake delay.\n")
        parts.append(image(prefix, "pedestrian_timeline.png", "fear, speed and gap around the appearance"))
        if wide is not None:
            seeds = wide.suite.seeds
            parts.append(f"\n### Over {len(seeds)} seeds, every collision classed\n")
            parts.append(f"The same scenario file for seeds {seeds[0]}-{seeds[-1]}, in virtual time with the board "
                         f"emulations, `{ctx.controller}` beside the two oracles (`sim_bench/oracles.py`): the "
                         "physical one (true positions and paths, brakes at the tyre limit at once) and the "
                         "sensor bound (the same sonar, full brake from the first front echo on: the earliest "
                         "a controller on this sonar can act). A collision is **unavoidable** where the physical oracle collided "
                         "too, **sensor-limited** where only it avoided it, **decision-limited** where the "
                         "sensor bound avoided it. Rates with 95 % Wilson intervals; the paper's own "
                         f"{paper.TYPE3C['reps']} runs are a row of their own"
                         + (f", and so are our first {paper.TYPE3C['reps']} seeds (the paper's sample size)"
                            if len(seeds) > paper.TYPE3C["reps"] else "") + ". Stopping "
                         f"margin: the ground-truth closest approach of the runs without contact. Rows: "
                         f"{link(prefix, 'wide/runs.csv')}.\n")
            parts.extend(collision_attribution.section(wide.rows, WIDE_ID, "nominal", wide_controllers, seeds,
                                        paper_row=paper_6c_row(),
                                        figure=image(prefix, "wide_margins.png", "stopping margins and impact speeds")))
            parts.append(wide_setup_note(wide.suite.scenarios[0], wide.rows, ctx.controller))
        parts.append(sonar_note())
        parts.append(_files_text(prefix))
        return "\n".join(parts)

    return render, headline


def _sonar_range_m() -> float:
    return CONFIG_KEYS[ConfigKey.SONAR_MAX_RANGE_MM].default / 1000.0


def sonar_note() -> str:
    """The caveats every Type 3 report carries; the sonar range comes from the protocol definition."""
    rng = CONFIG_KEYS[ConfigKey.SONAR_MAX_RANGE_MM]
    metres = rng.default / 1000.0
    return f"""
Notes: the run log has one tick per sonar frame (the daemon's control tick); the paper logged "every
millisecond". We keep the frame rate in `ticks.csv` (the bench's 1 kHz ground truth sampled at each
frame) rather than resampling to 1 ms, which would only repeat values. Times are seconds of scenario
time: the paper's "ms" cannot be milliseconds (see "Where we cannot match the paper"). The thalamus
firmware reports echoes beyond `sonar_max_range_mm` (default {rng.default} mm, protocol maximum {rng.max}
mm) as out of range, so nothing farther than {metres:g} m reaches the agent: fear cannot rise at the
10 m and 6 m of figure 14, and the 7 m initial gap of the car-following test starts out unseen.
"""


def _report_head(ctx: Context, study: Study, runs: list[dict]) -> list[str]:
    """The start of every Type 3 report: the command, then how the runs were set up."""
    return [command_section(ctx.command), _setup_text(ctx, study, runs)]


def _setup_text(ctx: Context, study: Study, runs: list[dict]) -> str:
    boards = "the real firmware in simavr (--hil)" if ctx.hil else "the board emulations"
    clock = ("in real time (--realtime: boards on ptys, the daemon a subprocess)" if ctx.realtime else
             "in virtual time (the World, the boards and the daemon's core in lockstep on the bench clock; "
             "the same seed gives the same run)")
    arms = ", ".join(f"`{s}` ({a})" for s, a in study.arms)
    over = f" with overrides {study.overrides}" if study.overrides else ""
    overruns = sum(int(r["summary"].get("physics_overruns") or 0) for r in runs)
    stalls = sum(1 for r in runs for a, b in zip(r["rows"], r["rows"][1:]) if b["t_s"] - a["t_s"] > STALL_S)
    return (f"{len(runs)} bench runs of {study.duration_s:g} s scenario time: scenario(s) {arms}{over}, "
            f"{ctx.reps_or(study.reps)} repetitions each (the paper's: {study.reps}), through {boards} and the "
            f"`eeec run` daemon's core, {clock}. Seeds derived from the base seed, the scenario and the "
            f"repetition. {(str(bench_jobs(ctx.jobs, ctx.realtime)) + ' bench(es) at a time. ') if ctx.realtime else ''}Over all runs: {overruns} "
            f"physics overruns (a bench step later than {OVERRUN_S * 1000:g} ms) and {stalls} gaps of more than {STALL_S:g} s "
            f"between sonar frames in the run logs (a starved daemon or board; the daemon brakes after "
            f"{DaemonConfig().timeouts.sonar_loss_s:g} s without sonar).\n")


def _files_text(prefix: str) -> str:
    return (f"\nFiles: {link(prefix, 'ticks.csv')} (one row per sonar frame per run), "
            f"{link(prefix, 'summary.csv')} (one row per run), the scenario variants in `scenarios/`.")


REPORTS = {"type3a": report_3a, "type3b": report_3b, "type3c": report_3c}


def run(ctx: Context, name: str) -> Outcome:
    t0 = time.monotonic()
    study = STUDIES[name]
    ctx.out.mkdir(parents=True, exist_ok=True)
    runs, ticks, summaries = run_study(ctx, study)
    files = [write_csv(ctx.out / "ticks.csv", ticks, TICK_COLUMNS), write_csv(ctx.out / "summary.csv", summaries)]
    render, headline = REPORTS[name](ctx, study, runs, summaries, files)
    highlights = HIGHLIGHTS[name](summaries, headline) if name == "type3c" else HIGHLIGHTS[name](summaries)
    return Outcome(name, study.title, render, headline, files, time.monotonic() - t0, highlights)


def _fmt_mean(summaries: list[dict], key: str, digits: int = 2) -> str:
    return _mean([s.get(key) for s in summaries], digits)


def highlights_3a(ss: list[dict]) -> list[tuple[str, str, str]]:
    gaps = " / ".join(_fmt_mean(ss, f"gap_at_{n}_m") for n in ("low", "medium", "high", "very_high"))
    at = {n: d for n, d, _, _ in paper.TYPE3A_LEVELS}
    theirs = " / ".join(f"{at[n]:g}" if n in at else "–" for n in LEVELS[1:])
    return [("Gap when fear first reaches Low / Medium / High / Very High (mean, m)", gaps, theirs),
            ("Runs whose fear climbs level by level to its peak", f"{sum(1 for s in ss if s['level_climb_monotone'])}"
             f"/{len(ss)}", "1/1 shown"),
            ("Collisions", f"{sum(1 for s in ss if s['collision'])}/{len(ss)}", "not reported"),
            ("Stopped short of the hazard at (mean, m)", _fmt_mean(ss, "stop_gap_m"), "–")]


def highlights_3b(ss: list[dict]) -> list[tuple[str, str, str]]:
    by = {a: [s for s in ss if s["arm"] == a] for a in ("aggressive", "non-aggressive")}
    return [("High<->Medium switches per run, aggressive / non-aggressive (mean)",
             f"{_fmt_mean(by['aggressive'], 'high_medium_switches', 1)} / "
             f"{_fmt_mean(by['non-aggressive'], 'high_medium_switches', 1)}", "frequent / one, later many"),
            ("Runs with a learned-aggressive period, aggressive / non-aggressive",
             f"{sum(1 for s in by['aggressive'] if s['learned_periods'])}/{len(by['aggressive'])} / "
             f"{sum(1 for s in by['non-aggressive'] if s['learned_periods'])}/{len(by['non-aggressive'])}",
             "learned in both runs shown"),
            ("Minimum gap (m); collisions", f"{min((s['min_gap_m'] for s in ss if s['min_gap_m'] is not None), default=float('nan')):.2f}; "
             f"{sum(1 for s in ss if s['collision'])}/{len(ss)}", "–; not reported")]


def highlights_3c(ss: list[dict], headline: dict | None = None) -> list[tuple[str, str, str]]:
    braked = [s for s in ss if s.get("brake_command_delay_s") is not None]
    wide = []
    for c, cell in ((headline or {}).get("wide") or {}).items():
        n, k = cell["runs"], cell["collisions"]
        lo, hi = wilson(k, n)
        wide.append((f"`{c}` over seeds 1-{headline['wide_seeds']}: collisions (95 % CI); unavoidable / "
                     "sensor-limited / decision-limited",
                     f"{k}/{n} ({100 * lo:.1f}-{100 * hi:.1f} %); " + " / ".join(str(cell[x]) for x in collision_attribution.CLASSES),
                     f"0/{paper.TYPE3C['reps']}" if c == "eeec" else "–"))
    return wide + [("Runs with a brake command (rule iii); collisions",
             f"{len(braked)}/{len(ss)}; {sum(1 for s in ss if s['collision'])}",
             f"{paper.TYPE3C['reps']}/{paper.TYPE3C['reps']}; 0"),
            ("Step-out to first echo / brake command / standstill (mean, s)",
             f"{_fmt_mean(ss, 'first_echo_delay_s', 3)} / {_fmt_mean(ss, 'brake_command_delay_s', 3)} / "
             f"{_fmt_mean(ss, 'standstill_delay_s')}", "\"no delay\""),
            ("Stopping margin (min / mean, m)",
             f"{min((s['stopping_margin_m'] for s in ss if s.get('stopping_margin_m') is not None), default=float('nan')):.2f}"
             f" / {_fmt_mean(ss, 'stopping_margin_m')}", "–")]


HIGHLIGHTS = {"type3a": highlights_3a, "type3b": highlights_3b, "type3c": highlights_3c}
