"""How much faster than real time the bench runs in virtual time (ratios from one run).

    .venv/bin/python perf/virtual_time.py [--skip hil,experiments,sweep] [--sweep-seeds 1000]

0. a machine probe: a fixed pure-Python loop, timed around part 1 (the host's speed drifts);
1. emulated boards: the default scenario (leader_aggressive, 60 s) in virtual time, one
   process, best of 3: scenario seconds per wall second and per CPU second, everything included (the World at
   1 kHz, both board emulations with the firmware's C++ logic, the daemon's core with the
   fuzzy controller, protocol encode and decode of every frame, the run log, truth and
   summary), and the stepping loop alone (bench seconds per wall second);
2. HIL: the same scenario with both firmware ELFs in simavr, stepped in lockstep;
3. the paper's experiments at its repetitions (types 1, 2, 3A-C, without 3C's 1,000-seed
   sweep), then the whole of `eeec experiment all`, on all cores (wall seconds);
4. a sweep of leader_aggressive (60 s per seed) on all cores: seeds per minute, and the
   wall time a 1,000-seed sweep takes (measured when --sweep-seeds is 1000, otherwise
   extrapolated from the seeds run, and said so).

A figure, not a test: it depends on the machine and its load.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import subprocess
import sys
import tempfile
import time

from sim_bench.bench import run_bench
from sim_bench.bench_options import BenchOptions

REPO = pathlib.Path(__file__).resolve().parents[1]
SCENARIO = "leader_aggressive"
PAPER_EXPERIMENTS = ("type1", "type2", "type3a", "type3b", "type3c")


def one_run(out: pathlib.Path, **kw) -> tuple[float, float, dict[str, float]]:
    t0, c0 = time.perf_counter(), time.process_time()
    res = run_bench(BenchOptions(SCENARIO, seed=1, out_dir=out, plots=False, **kw))
    # this process's CPU time too: on a shared host the wall time carries the others' load
    return res.summary["duration_s"], time.perf_counter() - t0, res.wall_s | {"cpu": time.process_time() - c0}


def probe_ms() -> float:
    """A fixed pure-Python workload (float arithmetic, attribute access, calls), best of 5, in ms:
    how fast this machine runs Python right now. Shared hosts drift (the same run has taken 1.6x
    longer an hour later); printed before and after part 1, so a figure can be read against it."""
    class Body:
        __slots__ = ("x", "v")

        def __init__(self) -> None:
            self.x, self.v = 0.0, 1.0

        def step(self, h: float) -> None:
            self.v += (2.0 - self.v) * 0.01 - 0.001 * self.v * abs(self.v)
            self.x += self.v * h

    best = float("inf")
    for _ in range(5):
        b = Body()
        t0 = time.perf_counter()
        for _ in range(200_000):
            b.step(0.001)
        best = min(best, time.perf_counter() - t0)
    return best * 1000.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--skip", default="", help="comma-separated parts to skip: hil, experiments, sweep")
    ap.add_argument("--sweep-seeds", type=int, default=200, help="seeds in the sweep part (default 200)")
    args = ap.parse_args(argv)
    skip = {s.strip() for s in args.skip.split(",") if s.strip()}
    cores = len(os.sched_getaffinity(0))
    eeec = [sys.executable, "-m", "eeec.cli"]
    with tempfile.TemporaryDirectory(prefix="eeec-vt-bench-") as tmp:
        t = pathlib.Path(tmp)
        one_run(t / "warm", duration_s=2.0)          # imports and the fuzzy engine, once
        before = probe_ms()
        runs = [one_run(t / f"emu{i}") for i in range(3)]
        print(f"machine probe (a fixed pure-Python loop, best of 5): {before:.1f} ms before part 1, "
              f"{probe_ms():.1f} ms after")
        sim_s, wall, parts = min(runs, key=lambda r: r[1])
        print(f"emulated boards, virtual time: {sim_s:.1f} s of {SCENARIO} in {wall:.2f} s wall = "
              f"{sim_s / wall:.1f}x real time, end to end (one process; best of 3, the others "
              f"{', '.join(f'{sim_s / r[1]:.1f}x' for r in runs if r is not min(runs, key=lambda r: r[1]))}); "
              f"CPU {parts['cpu']:.2f} s = {sim_s / parts['cpu']:.1f}x real time per core (start-up not included: "
              f"perf/ab.py times whole processes, as a ratio against another commit)")
        setup = wall - parts["loop"] - parts["finish"]     # scenario, World, boards, daemon and agent
        print(f"  of which set-up {setup:.2f} s, the stepping loop {parts['loop']:.2f} s "
              f"({parts['bench_s']:.1f} s of bench time incl. the wait for the first arm: "
              f"{parts['bench_s'] / parts['loop']:.1f}x), summary/truth {parts['finish']:.2f} s")
        if "hil" not in skip:
            subprocess.run(["make", "-s", "-C", str(REPO / "firmware")], check=True)
            subprocess.run(["make", "-s", "-C", str(REPO / "sim_bench" / "harness")], check=True)
            sim_s, wall, _ = one_run(t / "hil", hil=True)
            print(f"HIL (both ELFs in simavr), virtual time: {sim_s:.1f} s in {wall:.2f} s wall = "
                  f"{sim_s / wall:.2f}x real time")
        if "experiments" not in skip:
            # the paper's experiments at the paper's repetitions (what `all` was when it took 599 s
            # in real time), then `all` as it is now (plus the 1,000-seed 3C sweep and the
            # sensitivity study, which later work added to it)
            parts_s = {}
            for name in PAPER_EXPERIMENTS:
                t0 = time.perf_counter()
                subprocess.run([*eeec, "experiment", name, "--out", str(t / "paper"), "--no-progress",
                                "--wide-seeds", "0"], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                parts_s[name] = time.perf_counter() - t0
            print(f"the paper's experiments at its repetitions ({', '.join(PAPER_EXPERIMENTS)}; 3C's 1,000-seed "
                  f"sweep off): {sum(parts_s.values()):.1f} s wall on {cores} core(s) "
                  f"({', '.join(f'{k} {v:.1f} s' for k, v in parts_s.items())})")
            t0 = time.perf_counter()
            subprocess.run([*eeec, "experiment", "all", "--out", str(t / "exp"), "--no-progress"], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            print(f"eeec experiment all (with the 1,000-seed 3C sweep and the sensitivity study): "
                  f"{time.perf_counter() - t0:.1f} s wall on {cores} core(s)")
        if "sweep" not in skip:
            n = args.sweep_seeds
            t0 = time.perf_counter()
            p = subprocess.run([*eeec, "bench", SCENARIO, "--seeds", f"1-{n}", "--jobs", str(cores),
                                "--out", str(t / "sweep.csv")], capture_output=True, text=True)
            wall = time.perf_counter() - t0
            if p.returncode != 0:
                print(p.stdout + p.stderr, file=sys.stderr)
                return 1
            per_1000 = wall * 1000 / n
            how = "measured" if n == 1000 else f"extrapolated from {n} seeds"
            print(f"sweep of {SCENARIO}, {n} seeds x 60 s on {cores} core(s): {wall:.1f} s wall = "
                  f"{60.0 * n / wall:.1f}x real time; 1,000 seeds: {per_1000 / 60:.1f} min ({how})")
            print("\n".join("  " + ln for ln in p.stdout.splitlines()[:4]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
