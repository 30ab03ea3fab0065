"""The README's traffic row, generated from the traffic study's rows (the rows docs/traffic.md is
made from), so that the README cannot say what the page's tables do not (issue 22 part 6: it
said EEEC "passes the leader's drop on unchanged" while the page showed it string-unstable).

    row = readme_row(rows, t2)              # the row of the README's figures table
    update_readme(pathlib.Path("README.md"), row)
"""
from __future__ import annotations

import math
import pathlib
import re
from typing import Any

import numpy as np

from .report import STABLE_STEP_RATIO, group_runs

PATCH_M = 30.48              # a NetLogo patch (Type 2's torus), in metres


def _mean(vals) -> float:
    vals = [v for v in vals if v is not None and math.isfinite(v)]
    return float(np.mean(vals)) if vals else float("nan")


def _sd(rs) -> float:
    return _mean([math.sqrt(r["speed_var_m2ps2"]) for r in rs])


def _q(rs) -> float:
    return _mean([r["throughput_veh_h"] for r in rs])


def string_stability(rs: list[dict[str, Any]]) -> tuple[int, int, float, float]:
    """(string-stable runs, runs, mean max step ratio, mean amplification last / leader) of platoon rows."""
    pl = [r["platoon"] for r in rs]
    stable = sum(1 for p in pl if p["max_step_ratio"] is not None and p["max_step_ratio"] <= STABLE_STEP_RATIO)
    return (stable, len(pl), _mean(p["max_step_ratio"] for p in pl),
            _mean(p["amplification_last"] for p in pl))


def _verdict(stable: int, n: int) -> str:
    if n and stable == n:
        return "string-stable"
    if stable == 0:
        return "string-unstable"
    return f"string-stable in {stable} of {n} runs"


def _platoon(groups) -> str:
    parts = []
    for name, label in (("eeec", "EEEC"), ("eeec+v2v", "with fear expression")):
        rs = groups.get(("platoon", name, 1.0))
        if not rs:
            continue
        k, n, step, amp = string_stability(rs)
        parts.append(f"{label} {_verdict(k, n)} ({k} of {n} runs stable, max step ratio {step:.2f}; the last "
                     f"follower drops {amp:.2f}x the leader's drop)")
    anchors = []
    for name, label in (("sumo:CACC", "SUMO's CACC"), ("sumo:ACC", "ACC")):
        rs = groups.get(("platoon", name, 1.0))
        if rs:
            k, n, step, amp = string_stability(rs)
            anchors.append(f"{label} {k}/{n} stable, {amp:.2f}x")
    if not parts:
        return ""
    return "the platoon: " + "; ".join(parts) + (f" (against {', '.join(anchors)})" if anchors else "")


def _ring(groups, name: str) -> dict[float, list[dict[str, Any]]]:
    return {p: rs for (s, c, p), rs in groups.items() if s == name and c == "eeec"}


def readme_row(rows: list[dict[str, Any]], t2: dict[str, Any] | None = None, workers: int | None = None) -> str:
    """The README's row for the traffic study: every number from these rows and the Type 2 study."""
    groups = group_runs(rows)
    ok = [r for r in rows if "error" not in r]
    core_min = sum(r.get("wall_s", 0.0) for r in ok) / 60.0
    ours = sum(r["collisions_controlled"] for r in ok if str(r["controller"]).startswith("eeec"))
    facts = [f"{ours} collisions of EEEC vehicles"]
    ring = _ring(groups, "ring")
    if 0.0 in ring and len(ring) > 1:
        top = max(ring)
        facts.append(f"the ring at {100 * top:.0f} % EEEC: {_q(ring[top]):.0f} veh/h against {_q(ring[0.0]):.0f} "
                     "with Krauss humans alone")
    idm = _ring(groups, "ring_idm")
    shares = sorted(p for p in idm if p > 0.0)
    if 0.0 in idm and shares:
        few = shares[0]
        s0, sf = _sd(idm[0.0]), _sd(idm[few])
        verb = "damp" if sf < s0 else "do not damp"
        facts.append(f"{100 * few:.0f} % EEEC among IDM humans {verb} the phantom jam (speed sd {s0:.2f} -> "
                     f"{sf:.2f} m/s) at {_q(idm[few]):.0f} against {_q(idm[0.0]):.0f} veh/h")
    plat = _platoon(groups)
    if plat:
        facts.append(plat)
    if t2 and t2.get("compare"):
        worst = max(r["max_abs_distance_patches"] for r in t2["compare"])
        facts.append(f"Type 2 in SUMO agrees with the NetLogo re-implementation to {worst * PATCH_M:.2g} m")
    who = f", {workers} workers" if workers else ""
    return (f"| the traffic study (`eeec sumo --report`, {len(ok)} SUMO runs{' + Type 2' if t2 else ''}{who}) | "
            f"{core_min:.0f} min of one core; " + "; ".join(facts) + " — [docs/traffic.md](docs/traffic.md) | "
            "`.venv/bin/eeec sumo --report docs/traffic.md --jobs 2 --readme README.md` |")


_ROW = re.compile(r"^\| the traffic study \(`eeec sumo --report`.*$", re.M)


def update_readme(path: pathlib.Path, row: str) -> None:
    """The traffic study's row of the README's figures table replaced by `row`; a README without
    that row is an error naming the file (the row's place in the table is the README's to choose)."""
    text = path.read_text(encoding="utf-8")
    if not _ROW.search(text):
        raise ValueError(f"{path}: no row starting '| the traffic study (`eeec sumo --report`' to replace")
    path.write_text(_ROW.sub(lambda _m: row, text, count=1), encoding="utf-8")
