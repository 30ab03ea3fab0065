"""The no-echo bound's trade-off, measured (issue 21: "a front sonar that has returned no echo ...
for longer than a bound limits the speed to creep").

For each bound B (seconds) the motor board's EEEC_NO_ECHO_CREEP_MS and the daemon's
safety.no_echo_creep_s are both set to B: the board's logic is rebuilt with -DEEEC_NO_ECHO_CREEP_MS
into a library of its own (EEEC_FW_LOGIC_LIB, one worker process per bound, since the library is
loaded at import), the daemon gets a config file. Then:
  (a) fault runs: sonar_deaf mid-run and sonar_frozen on the campaign's scenarios: collisions
      the clean twin did not have;
  (b) clean runs on the shipped scenarios with open stretches: collisions, mean speed, distance.

    .venv/bin/python -m sim_bench.studies.no_echo_bound --bounds 10,3,2,1.5,1 --seeds 1-3 --out DIR

Rows go to DIR/rows.jsonl (resumable), the table to stdout.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
from typing import Any

from eeec.runlog import read_log
from sim_bench.bench import run_bench
from sim_bench.bench_options import BenchOptions, Fault
from sim_bench.scenario import load_scenario
from sim_bench.studies.faults import MAX_RUN_S, fault_time

HERE = pathlib.Path(__file__).resolve().parents[2]
FAULT_SCENARIOS = ("stationary_hazard_10m", "leader_aggressive", "comparison/ccrb_12m", "comparison/stop_and_go",
                   "comparison/cpna_50")
CLEAN_SCENARIOS = ("comparison/cpna_50", "comparison/cpfa_25", "comparison/ccrb_12m", "stationary_hazard_10m",
                   "leader_aggressive", "comparison/stop_and_go")
KINDS = (("sonar_deaf", 0.0), ("sonar_frozen", 0.0))
# Event(envelope_clip) details of the envelope's braking rules (EnvelopeRule 1-3: front_stale,
# stopping_distance, object_vanished); the caps and creep only limit the throttle
BRAKING_CLIPS = frozenset(f"envelope_clip detail={n}" for n in (1, 2, 3))


def build_lib(bound_ms: int, out: pathlib.Path) -> pathlib.Path:
    """The board logic's C API library with EEEC_NO_ECHO_CREEP_MS = bound_ms."""
    lib = out / f"lib-{bound_ms}" / "libeeec_fw_logic.so"
    if lib.exists():
        return lib
    lib.parent.mkdir(parents=True, exist_ok=True)
    fw = HERE / "firmware"
    src = sorted((fw / "lib/eeec_logic/src").glob("*.cpp")) + [fw / "lib/eeec_logic/capi/eeec_logic_capi.cpp"]
    inc = ["-I", str(fw / "lib/eeec_logic/src"), "-I", str(fw / "lib/eeec_logic"), "-I", str(HERE / "protocol/generated")]
    cmd = ["g++", "-std=c++11", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", f"-DEEEC_NO_ECHO_CREEP_MS={bound_ms}",
           *inc, *map(str, src), "-o", str(lib)]
    subprocess.run(cmd, check=True)
    return lib


def run_one(kind: str, value: float, scenario: str, seed: int, bound_s: float) -> dict[str, Any]:
    """One bench run (in a worker process started with EEEC_FW_LOGIC_LIB = the bound's library: the
    board logic is loaded when sim_bench.fwlogic is first used)."""
    work = pathlib.Path(tempfile.mkdtemp(prefix="eeec-bound-"))
    try:
        cfg = work / "daemon.toml"
        cfg.write_text(f"[safety]\nno_echo_creep_s = {bound_s!r}\n")
        sc = load_scenario(scenario)
        faults = [] if kind == "none" else [Fault(kind, fault_time(scenario, seed, kind), value, when_driving=True)]
        opts = BenchOptions(sc, seed=seed, duration_s=min(sc.duration_s, MAX_RUN_S), out_dir=work, plots=False,
                            truth_csv=False, faults=faults, daemon_config=cfg)
        res = run_bench(opts)
        truth = res.truth
        events: dict[str, int] = {}
        try:
            for e in read_log(res.log_path).events:
                if e.name in ("permanence", "front_fault", "creep", "stop") or \
                        (e.name == "board_event" and "envelope_clip" in e.detail):
                    key = e.name if e.name != "board_event" else f"envelope_clip {e.detail.split()[-1]}"
                    events[key] = events.get(key, 0) + 1
        except Exception:  # noqa: BLE001 - the counts are extra; a run without a log still counts
            events["log_unreadable"] = 1
        speeds = [s.ego_speed_mps for s in truth]
        return {"bound_s": bound_s, "kind": kind, "scenario": scenario, "seed": seed,
                "collision": int(bool(res.summary["collision"])),
                "mean_speed_mps": round(sum(speeds) / max(1, len(speeds)), 4),
                "distance_m": round(truth[-1].ego_x_m - truth[0].ego_x_m, 3) if truth else 0.0,
                "duration_s": round(truth[-1].t_s, 3) if truth else 0.0, "events": events}
    finally:
        shutil.rmtree(work, ignore_errors=True)


def worker(bound_s: float, seeds: list[int], rows_path: pathlib.Path) -> None:
    done = set()
    if rows_path.exists():
        for line in rows_path.read_text().splitlines():
            r = json.loads(line)
            done.add((r["bound_s"], r["kind"], r["scenario"], r["seed"]))
    plan = [("none", 0.0, sc, s) for sc in CLEAN_SCENARIOS for s in seeds]
    plan += [(k, v, sc, s) for k, v in KINDS for sc in FAULT_SCENARIOS for s in seeds]
    with rows_path.open("a") as f:
        for kind, value, sc, seed in plan:
            if (bound_s, kind, sc, seed) in done:
                continue
            row = run_one(kind, value, sc, seed, bound_s)
            f.write(json.dumps(row) + "\n")
            f.flush()


def table(rows: list[dict[str, Any]]) -> str:
    """Markdown: per bound, the faults' new collisions and the clean runs' cost."""
    rows = list({(r["bound_s"], r["kind"], r["scenario"], r["seed"]): r for r in rows}.values())  # one per run
    clean = {(r["bound_s"], r["scenario"], r["seed"]): r for r in rows if r["kind"] == "none"}
    bounds = sorted({r["bound_s"] for r in rows}, reverse=True)
    head = ["bound", "sonar_deaf mid-run: new collisions", "sonar_frozen: new collisions",
            "clean: collisions, safety brakes"] + [f"clean {sc.split('/')[-1]}: mean speed m/s" for sc in CLEAN_SCENARIOS]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for b in bounds:
        cells = [f"{b:g} s"]
        for kind, _ in KINDS:
            fr = [r for r in rows if r["bound_s"] == b and r["kind"] == kind]
            new = sum(1 for r in fr if r["collision"] and not clean.get((b, r["scenario"], r["seed"]), {}).get("collision"))
            cells.append(f"{new} / {len(fr)}")
        cr = [r for r in rows if r["bound_s"] == b and r["kind"] == "none"]
        brakes = sum(n for r in cr for k, n in r.get("events", {}).items()
                     if k in ("permanence", "front_fault", "stop") or k in BRAKING_CLIPS)
        cells.append(f"{sum(r['collision'] for r in cr)} / {len(cr)}, {brakes}")
        for sc in CLEAN_SCENARIOS:
            v = [r["mean_speed_mps"] for r in cr if r["scenario"] == sc]
            cells.append(f"{sum(v) / len(v):.2f}" if v else "-")
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bounds", default="10,3,2,1.5,1")
    ap.add_argument("--seeds", default="1-3")
    ap.add_argument("--out", default="runs/no-echo-bound")
    ap.add_argument("--worker", type=float, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    lo, _, hi = a.seeds.partition("-")
    seeds = list(range(int(lo), int(hi or lo) + 1))
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows_path = out / "rows.jsonl"
    if a.worker is not None:
        worker(a.worker, seeds, rows_path)
        return 0
    for b in (float(x) for x in a.bounds.split(",")):
        lib = build_lib(round(b * 1000), out)
        env = dict(os.environ, EEEC_FW_LOGIC_LIB=str(lib))
        subprocess.run([sys.executable, "-m", "sim_bench.studies.no_echo_bound", "--worker", repr(b),
                        "--seeds", a.seeds, "--out", str(out)], env=env, check=True)
    rows = [json.loads(x) for x in rows_path.read_text().splitlines()]
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
