"""What a bench run came to: ground truth from the physics + the daemon's run log.

Safety figures (collision, gaps, TTC, deceleration) come from the World, never
from the daemon's own belief; the fear/rule/learner figures and the link
counters come from the daemon's run log.
"""
from __future__ import annotations

import csv
import math
import operator
import os
from dataclasses import asdict, dataclass, fields
from typing import Any, Iterable, Sequence

import numpy as np

from eeec.runlog import RunLog

LEVEL_KEYS = ["very_low", "low", "medium", "high", "very_high"]
# summary items only an EEEC_Agent's log can give (its fear level, rule and learner columns)
EEEC_SUMMARY_KEYS = ("time_at_level_s", "rule_switches", "aggressive_periods", "level_order", "level_entry")


@dataclass(slots=True)
class TruthSample:   # one per bench step: slots, not frozen
    """The World at one bench step (plus what the motor board drove)."""

    t_s: float                  # scenario time
    ego_x_m: float
    ego_speed_mps: float
    ego_accel_mps2: float       # over the last bench step
    gap_m: float | None         # to the nearest in-path object; None = nothing ahead
    lead_speed_mps: float | None
    ttc_s: float | None
    collided: bool
    pwm_permille: int           # signed duty the motor board drove
    brake: float                # brake output in [0, 1]
    armed: bool                 # motor board out of failsafe


TRUTH_COLUMNS = tuple(f.name for f in fields(TruthSample))
_truth_values = operator.attrgetter(*TRUTH_COLUMNS)     # a sample's fields in column order


def _truth_row(s: TruthSample) -> list[Any]:
    """One truth.csv row: empty for None, 0/1 for bools, floats to 6 significant digits."""
    return ["" if v is None else (int(v) if isinstance(v, bool) else f"{v:.6g}" if isinstance(v, float) else v)
            for v in _truth_values(s)]


def write_truth(samples: Sequence[TruthSample], path: str | os.PathLike[str]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(TRUTH_COLUMNS)
        w.writerows(map(_truth_row, samples))


class TruthStream:
    """truth.csv written as the run goes: `write_new(truth)` appends the samples added since
    the last call (every `stride`-th one) and flushes, so a killed run keeps what it had."""

    def __init__(self, path: str | os.PathLike[str], stride: int = 1) -> None:
        self.stride = max(1, int(stride))
        self._fh = open(path, "w", newline="")
        self._w = csv.writer(self._fh, lineterminator="\n")
        self._w.writerow(TRUTH_COLUMNS)
        self._fh.flush()
        self._next = 0

    def write_new(self, samples: Sequence[TruthSample]) -> None:
        if self._fh is None:
            return
        n = len(samples)
        self._w.writerows([_truth_row(samples[i]) for i in range(self._next, n, self.stride)])
        if n > self._next:
            self._next += -(-(n - self._next) // self.stride) * self.stride
        self._fh.flush()

    def close(self, samples: Sequence[TruthSample] | None = None) -> None:
        if self._fh is None:
            return
        if samples is not None:
            self.write_new(samples)
        self._fh.close()
        self._fh = None


def flag_periods(times: Sequence[float], flags: Sequence[bool]) -> list[list[float]]:
    """[start, end] of every run of set flags (end: the first unset sample, or the last time)."""
    out: list[list[float]] = []
    start: float | None = None
    for t, on in zip(times, flags):
        if on and start is None:
            start = t
        elif not on and start is not None:
            out.append([round(start, 3), round(t, 3)])
            start = None
    if start is not None and times:
        out.append([round(start, 3), round(times[-1], 3)])
    return out


def decelerations(truth: Sequence[TruthSample], window_s: float = 0.05) -> list[float]:
    """Deceleration as the speed drop over ~window_s (robust to one-step spikes)."""
    if not truth:
        return []
    t = np.fromiter((s.t_s for s in truth), float, len(truth))
    v = np.fromiter((s.ego_speed_mps for s in truth), float, len(truth))
    # for each sample, the first one no older than window_s (t_j >= t_i - window_s)
    j = np.searchsorted(t, t - window_s, side="left")
    dt = t - t[j]
    ok = dt >= window_s * 0.5
    a = (v[ok] - v[j[ok]]) / dt[ok]
    return (-a[a < 0]).tolist()


def _num(v: Any) -> float | None:
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)


def _truth_gap_at(truth: Sequence[TruthSample], t: float) -> float | None:
    """The true gap at scenario time t (the last sample at or before it, else the first)."""
    lo, hi = 0, len(truth)
    while lo < hi:
        mid = (lo + hi) // 2
        if truth[mid].t_s <= t:
            lo = mid + 1
        else:
            hi = mid
    if not truth:
        return None
    g = truth[max(lo - 1, 0)].gap_m   # before the first sample (a tick at t = 0): the first one
    return None if g is None else round(g, 4)


def scenario_ticks(log: RunLog, offset_s: float, end_s: float | None = None) -> list[dict[str, Any]]:
    """Tick rows with `t_s` (scenario time = host_time_s + offset_s) inside [0, end_s]."""
    out = []
    for r in log.ticks:
        t = r["host_time_s"] + offset_s
        if t >= 0.0 and (end_s is None or t <= end_s):
            out.append({**r, "t_s": t})
    return out


def summarise(truth: Sequence[TruthSample], log: RunLog | None, *, scenario: str = "", seed: int | None = None,
              mode: str = "emulated", events: Iterable[dict[str, Any]] = (), log_offset_s: float = 0.0,
              impact_speed_mps: float | None = None, impact_object: str | None = None,
              driven_blind: dict[str, Any] | None = None) -> dict[str, Any]:
    """The summary dict printed by `eeec bench` (the --json keys first).

    `impact_speed_mps` / `impact_object`: the World's record of the first contact (the ego's
    speed relative to the object the moment it touched; the truth samples cannot give it, since
    from that step on the ego is held behind the object).

    `log_offset_s` maps the daemon's host_time_s to scenario time; only ticks of the
    scenario (after the start, before the end) count for levels, rules and periods.

    `driven_blind`: the bench's driven-blind count (`sim_bench.driven_blind.DrivenBlindWatch.report`:
    steps, seconds, periods), kept as `summary["driven_blind"]` (virtual time only)."""
    gaps = [s.gap_m for s in truth if s.gap_m is not None]
    ttcs = [s.ttc_s for s in truth if s.ttc_s is not None]
    decels = decelerations(truth)
    collided = any(s.collided for s in truth)
    first_contact = next((s.t_s for s in truth if s.collided), None)

    time_at_level = {k: 0.0 for k in LEVEL_KEYS}
    rule_switches = 0
    aggressive: list[list[float]] = []
    link: dict[str, Any] = {}
    level_order: list[str] = []
    level_entry: dict[str, dict[str, float | None]] = {}
    ticks = 0
    end = truth[-1].t_s if truth else None
    rows = scenario_ticks(log, log_offset_s, end) if log is not None else []
    if rows:
        ticks = len(rows)
        t = [r["t_s"] for r in rows]
        for i, r in enumerate(rows):
            lv = _num(r.get("level"))
            dt = (t[i + 1] - t[i]) if i + 1 < len(rows) else 0.0
            if lv is not None and 0 <= int(lv) < len(LEVEL_KEYS):
                time_at_level[LEVEL_KEYS[int(lv)]] += dt
                name = LEVEL_KEYS[int(lv)]
                if not level_order or level_order[-1] != name:
                    level_order.append(name)
                if name not in level_entry:
                    level_entry[name] = {"t_s": round(t[i], 4), "gap_m": _truth_gap_at(truth, t[i])}
        rules = [_num(r.get("rule")) for r in rows]
        known = [x for x in rules if x is not None]
        rule_switches = sum(1 for a, b in zip(known, known[1:]) if a != b)
        learned = [bool(_num(r.get("learned_mode"))) for r in rows]
        aggressive = flag_periods(t, learned)
    if log is not None and log.ticks:
        last = log.ticks[-1]
        for role in ("thalamus", "motor"):
            link[role] = {k: int(_num(last.get(f"{role}_{k}")) or 0) for k in ("ok", "crc_errors", "seq_gaps")}
    if log is not None:
        counts: dict[str, int] = {}
        for e in log.events:
            counts[e.name] = counts.get(e.name, 0) + 1
        link["events"] = counts
    out = {
        "collision": collided,
        "impact_speed_mps": round(impact_speed_mps, 4) if collided and impact_speed_mps is not None else None,
        "min_gap_m": round(min(gaps), 4) if gaps else None,
        "min_ttc_s": round(min(ttcs), 4) if ttcs else None,
        "max_decel_mps2": round(max(decels), 4) if decels else 0.0,
        "time_at_level_s": {k: round(v, 3) for k, v in time_at_level.items()},
        "rule_switches": rule_switches,
        "aggressive_periods": aggressive,
        "link": link,
        # more context (not in the fixed --json contract, but kept in it)
        "scenario": scenario,
        "seed": seed,
        "mode": mode,
        "duration_s": round(truth[-1].t_s, 3) if truth else 0.0,
        "ticks": ticks,
        "collision_t_s": first_contact,
        "impact_object": impact_object if collided else None,
        "final_speed_mps": round(truth[-1].ego_speed_mps, 4) if truth else None,
        "final_gap_m": (round(truth[-1].gap_m, 4) if truth and truth[-1].gap_m is not None else None),
        "level_order": level_order,
        # the first tick at each level: scenario time and the true gap then (None: nothing ahead)
        "level_entry": level_entry,
        "bench_events": list(events),
    }
    if driven_blind is not None:
        out["driven_blind"] = driven_blind
    if log is not None and not log.has("level"):
        # not an EEEC_Agent: no fear levels, rules or learned periods to report
        for key in EEEC_SUMMARY_KEYS:
            out.pop(key, None)
        out["controller"] = log.meta.get("controller")
    elif log is not None:
        out["controller"] = log.meta.get("controller", "eeec")
    return out


def _collision(s: dict[str, Any]) -> str:
    if not s["collision"]:
        return "no"
    text = f"YES at {s['collision_t_s']:.2f} s"
    if s.get("impact_speed_mps") is not None:
        text += f", hit {s.get('impact_object') or 'an object'} at {s['impact_speed_mps']:.2f} m/s relative speed"
    return text


def format_summary(s: dict[str, Any]) -> str:
    """Human-readable summary for the terminal."""
    def f(v: Any, unit: str = "", nd: int = 2) -> str:
        return "-" if v is None else f"{v:.{nd}f}{unit}"

    lines = [
        f"scenario      {s['scenario']} (seed {s['seed']}, {s['mode']} boards, {s.get('clock', 'real')} time, "
        f"{s['duration_s']:.1f} s, {s['ticks']} ticks)",
        f"collision     {_collision(s)}",
        f"min gap       {f(s['min_gap_m'], ' m')}    final gap {f(s['final_gap_m'], ' m')}    "
        f"final speed {f(s['final_speed_mps'], ' m/s')}",
        f"min TTC       {f(s['min_ttc_s'], ' s')}",
        f"max decel     {f(s['max_decel_mps2'], ' m/s²')}",
    ]
    if s.get("controller"):
        lines.insert(1, f"controller    {s['controller']}")
    if "time_at_level_s" in s:
        lines += [
            "fear levels   " + "  ".join(f"{k.replace('_', ' ')} {v:.1f}s" for k, v in s["time_at_level_s"].items()),
            f"level order   {' -> '.join(s['level_order']) or '-'}",
            f"rule switches {s['rule_switches']}",
            f"aggressive    {len(s['aggressive_periods'])} period(s): "
            + (", ".join(f"{a:.1f}-{b:.1f}s" for a, b in s["aggressive_periods"]) or "none"),
        ]
    link = s.get("link", {})
    for role in ("thalamus", "motor"):
        if role in link:
            c = link[role]
            lines.append(f"link {role:<8} ok {c['ok']}  crc errors {c['crc_errors']}  seq gaps {c['seq_gaps']}")
    if link.get("events"):
        lines.append("daemon events " + ", ".join(f"{k} x{v}" for k, v in sorted(link["events"].items())))
    blind = s.get("driven_blind")
    if blind is not None:
        first = "" if blind["first_t_s"] is None else f", first at {blind['first_t_s']:.2f} s"
        lines.append(f"driven blind  {blind['steps']} steps ({blind['s']:.3f} s){first}: PWM above 0 inside the "
                     f"stopping distance with no fresh front reading showing the object")
    for e in s.get("bench_events", []):
        lines.append(f"bench event   {e.get('t_s', 0):.2f}s {e.get('name')} {e.get('detail', '')}")
    return "\n".join(lines)


__all__ = ["TruthSample", "decelerations", "summarise", "format_summary", "write_truth", "LEVEL_KEYS", "asdict"]
