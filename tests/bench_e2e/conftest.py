"""Bench runs for the acceptance tests: the real daemon on the virtual bench.

Runs are in virtual time (the daemon's core in lockstep with the World and the boards)
unless `realtime=True` (the daemon a subprocess on ptys, the wall clock).
`bench_run(scenario, seed, duration, hil=False, realtime=False, faults=(), daemon_config=None)` runs
once per distinct argument set per session (the calm/aggressive comparison reuses
the aggressive runs) and returns a `Run`: the BenchResult, the daemon's run log,
its tick rows in scenario time (`t_s`) and helpers.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import pytest

from eeec.runlog import RunLog, read_log
from sim_bench.bench import run_bench
from sim_bench.bench_options import BenchOptions, BenchResult, Fault
from sim_bench.summary import scenario_ticks

LEVELS = ["very_low", "low", "medium", "high", "very_high"]


@dataclass
class Run:
    result: BenchResult
    log: RunLog
    rows: list[dict[str, Any]]      # daemon ticks during the scenario, with scenario time t_s
    all_rows: list[dict[str, Any]]  # every tick, with t_s (negative before the start)

    @property
    def summary(self) -> dict[str, Any]:
        return self.result.summary

    @property
    def truth(self):
        return self.result.truth

    def describe(self) -> str:
        s = {k: self.summary.get(k) for k in ("collision", "min_gap_m", "final_gap_m", "final_speed_mps",
                                               "time_at_level_s", "level_order", "aggressive_periods",
                                               "rule_switches", "link", "bench_events")}
        return f"run in {self.result.out_dir}:\n{json.dumps(s, indent=1)}\ndaemon stderr:\n" \
               f"{self.result.daemon_stderr[-1500:]}"


@pytest.fixture(scope="session")
def bench_run(tmp_path_factory):
    cache: dict[tuple, Run] = {}

    def run(scenario: str, seed: int, duration: float, *, hil: bool = False, realtime: bool = False,
            faults: tuple[Fault, ...] = (), daemon_config: str | None = None, elves=None, harness=None,
            rep: int = 0) -> Run:
        # rep: another run of the same arguments (real time does not repeat itself)
        key = (scenario, seed, duration, hil, realtime, faults, daemon_config, rep)
        if key not in cache:
            name = f"{scenario}-s{seed}-{'hil' if hil else 'emu'}{'-rt' if realtime else ''}-{len(cache)}"
            out = tmp_path_factory.mktemp(name.replace("/", "_"))   # comparison/ scenarios
            cfg_path = None
            if daemon_config:
                cfg_path = out / "daemon.toml"
                cfg_path.write_text(daemon_config)
            res = run_bench(BenchOptions(scenario, seed=seed, duration_s=duration, hil=hil, realtime=realtime, out_dir=out,
                                         faults=list(faults), daemon_config=cfg_path, plots=False,
                                         elves=elves, harness=harness))
            log = read_log(res.log_path)
            offset = res.summary.get("log_offset_s", 0.0)
            rows = scenario_ticks(log, offset, res.truth[-1].t_s if res.truth else None)
            all_rows = [{**r, "t_s": r["host_time_s"] + offset} for r in log.ticks]
            cache[key] = Run(res, log, rows, all_rows)
        return cache[key]

    return run


def first_time_at_level(rows: list[dict[str, Any]]) -> dict[str, float]:
    out: dict[str, float] = {}
    for r in rows:
        lv = r.get("level")
        if lv is not None and LEVELS[int(lv)] not in out:
            out[LEVELS[int(lv)]] = r["t_s"]
    return out


def hm_switch_times(rows: list[dict[str, Any]]) -> list[float]:
    """Times of High<->Medium level changes."""
    out = []
    prev = None
    for r in rows:
        lv = r.get("level")
        if lv is None:
            continue
        if prev is not None and {int(prev), int(lv)} == {2, 3}:
            out.append(r["t_s"])
        prev = lv
    return out
