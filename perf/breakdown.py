"""Where one virtual-time bench run's loop time goes, by part: perf_counter around each part's
call (the wrappers cost about 0.2 us a call, counted in the part).

    .venv/bin/python perf/breakdown.py [SCENARIO] [--seed N]

Prints each part's seconds, calls and microseconds per call, and the loop's total (the rest is
the bench step's own code: truth samples, the loop, the fault plan's checks). A figure, not a test.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import defaultdict
from typing import Any, Callable

from sim_bench import bench, boards, emulated_rig, lockstep_daemon, physics_loop, world as world_mod

SPENT: dict[str, list[float]] = defaultdict(lambda: [0.0, 0])


def timed(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    clock = time.perf_counter

    def wrapper(*a: Any, **kw: Any) -> Any:
        t0 = clock()
        try:
            return fn(*a, **kw)
        finally:
            row = SPENT[name]
            row[0] += clock() - t0
            row[1] += 1
    return wrapper


def patch(cls: Any, attr: str, name: str) -> None:
    setattr(cls, attr, timed(name, getattr(cls, attr)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", nargs="?", default="leader_aggressive")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    patch(boards.MotorBoard, "poll", "motor board poll (bytes in)")
    patch(boards.MotorBoard, "poll_quiet", "motor board poll_quiet")
    patch(boards.ThalamusBoard, "poll", "thalamus poll (bytes in)")
    patch(boards.ThalamusBoard, "poll_quiet", "thalamus poll_quiet")
    patch(emulated_rig.EmulatedRig, "poll", "rig.poll (both boards, incl. the above)")
    patch(emulated_rig.EmulatedRig, "feed", "rig.feed (encoder)")
    patch(world_mod.World, "advance_one", "World.advance_one")
    patch(world_mod.World, "advance", "World.advance")
    patch(world_mod.World, "lead", "World.lead")
    patch(lockstep_daemon.LockstepDaemon, "step", "daemon core step")
    patch(physics_loop.BenchLoop, "tick", "BenchLoop.tick (all of a step but the daemon)")
    orig_monitors = bench.monitors

    def monitors(*a: Any) -> Any:
        return timed("monitors (safety watch, driven-blind)", orig_monitors(*a))
    bench.monitors = monitors
    with tempfile.TemporaryDirectory(prefix="eeec-breakdown-") as tmp:
        t0 = time.perf_counter()
        r = bench.run_bench(bench.BenchOptions(args.scenario, seed=args.seed, out_dir=tmp, plots=False))
        total = time.perf_counter() - t0
    loop = r.wall_s["loop"]
    print(f"{args.scenario} seed {args.seed}: run_bench {total:.3f} s, loop {loop:.3f} s, finish "
          f"{r.wall_s['finish']:.3f} s, {r.wall_s['bench_s']:.1f} s of bench time")
    for name, (s, n) in sorted(SPENT.items(), key=lambda kv: -kv[1][0]):
        print(f"  {name:48s} {s:7.3f} s {n:7d} calls {s / max(n, 1) * 1e6:7.1f} us  {s / loop:5.1%} of the loop")
    return 0


if __name__ == "__main__":
    sys.exit(main())
