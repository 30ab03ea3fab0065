"""What `eeec compare --envelope on,off` costs: the same comparison runs with the motor board's
envelope on and off, interleaved (on, off, then off, on: the host's drift hits both sides alike),
each timed by this process's CPU time (the runs are in-process, `compare.run_one`, as a worker
runs them) and its wall time.

    .venv/bin/python perf/compare_envelope.py [--controllers eeec,idm] [--scenarios ccrs,6c_pedestrian]
                                              [--seeds 1-3] [--reps 1]

Prints, per scenario and over all, the median CPU seconds of a run on each side and their ratio,
and what a page's run count costs with both sides against the shipped side alone. A figure, not a
test.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time

from sim_bench import fwlogic
from sim_bench.studies import compare
from sim_bench.studies.sweep import parse_seeds


def timed(spec: tuple) -> tuple[float, float, dict]:
    c0, w0 = time.process_time(), time.perf_counter()
    row = compare.run_one(spec)
    return time.process_time() - c0, time.perf_counter() - w0, row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controllers", default="eeec,idm", help="controllers (default eeec,idm)")
    ap.add_argument("--scenarios", default="6a_hazard,ccrs,cut_out,6c_pedestrian",
                    help="scenario ids of the comparison suite (default 6a_hazard,ccrs,cut_out,6c_pedestrian)")
    ap.add_argument("--seeds", default="1-2", help="seeds (default 1-2)")
    ap.add_argument("--reps", type=int, default=1, help="repetitions of the whole set (default 1)")
    args = ap.parse_args(argv)
    suite = compare.load_suite().narrowed(controllers=args.controllers.split(","),
                                          scenarios=args.scenarios.split(","), sonar=["nominal"],
                                          seeds=parse_seeds(args.seeds))
    fwlogic.build()
    cpu: dict[tuple[str, str], list[float]] = {}
    wall: dict[str, list[float]] = {"on": [], "off": []}
    clips: dict[str, int] = {"on": 0, "off": 0}
    flip = False
    for _ in range(args.reps):
        for item in suite.scenarios:
            for c in suite.controllers:
                for seed in suite.seeds:
                    order = ("off", "on") if flip else ("on", "off")
                    flip = not flip
                    for side in order:
                        spec = (item, "nominal", {}, c, seed, False, side)
                        t_cpu, t_wall, row = timed(spec)
                        cpu.setdefault((item.id, side), []).append(t_cpu)
                        wall[side].append(t_wall)
                        clips[side] += int(row.get("envelope_brakes") or 0)
                        print(f"{item.id:14s} {c:10s} seed {seed:3d} envelope {side:3s}: {t_cpu:6.2f} s CPU, "
                              f"{t_wall:6.2f} s wall, collision {row['collision']}, "
                              f"envelope brakes {row.get('envelope_brakes')}", flush=True)
    print()
    print(f"{'scenario':14s} {'on s':>8s} {'off s':>8s} {'off/on':>7s}  (median CPU s per run)")
    for item in suite.scenarios:
        a, b = statistics.median(cpu[(item.id, "on")]), statistics.median(cpu[(item.id, "off")])
        print(f"{item.id:14s} {a:8.3f} {b:8.3f} {b / a:7.3f}")
    on_all = [x for (sc, side), xs in cpu.items() if side == "on" for x in xs]
    off_all = [x for (sc, side), xs in cpu.items() if side == "off" for x in xs]
    a, b = statistics.median(on_all), statistics.median(off_all)
    print(f"{'all':14s} {a:8.3f} {b:8.3f} {b / a:7.3f}  ({len(on_all)} runs a side; mean CPU s "
          f"{statistics.fmean(on_all):.3f} / {statistics.fmean(off_all):.3f}; wall s {sum(wall['on']):.1f} / "
          f"{sum(wall['off']):.1f})")
    total_on, total_off = sum(on_all), sum(off_all)
    print(f"--envelope on,off costs {(total_on + total_off) / total_on:.2f}x the CPU of the shipped side alone "
          f"(envelope brakes in all: on {clips['on']}, off {clips['off']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
