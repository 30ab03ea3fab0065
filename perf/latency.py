"""Host processing latency per tick: sonar frame received -> motor command written.

Runs one real-time bench scenario (`realtime=True`: the board emulations on
ptys, the real daemon a subprocess, as in production) and reads the daemon's own per-tick measurement (`latency_ms` in
the run log: from the moment the SonarReadings frame is decoded off the
thalamus port, by the link's reader thread, until the MotorCommand has been
written to the motor board's port).

    .venv/bin/python perf/latency.py [--scenario NAME] [--duration S] [--seed N]

Prints p50/p90/p99/max over the run. A figure, not a test: timings depend on the machine.
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import tempfile

import numpy as np

from sim_bench.bench import run_bench
from sim_bench.bench_options import BenchOptions


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default="leader_aggressive")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", help="keep the run here (default: a temporary directory)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="eeec-latency-") as tmp:
        out = pathlib.Path(args.out or tmp)
        res = run_bench(BenchOptions(args.scenario, seed=args.seed, duration_s=args.duration, out_dir=out,
                                     plots=False, realtime=True))
        from eeec.runlog import read_log

        log = read_log(res.log_path)
        lat = log.column("latency_ms")
        running = log.column("daemon_state") == "running"
        lat_run = lat[running & np.isfinite(lat)]
        lat_all = lat[np.isfinite(lat)]
    if lat_all.size == 0:
        print("no ticks logged", file=sys.stderr)
        return 1
    for name, arr in (("all ticks", lat_all), ("running ticks", lat_run)):
        if arr.size == 0:
            continue
        p50, p90, p99 = np.percentile(arr, [50, 90, 99])
        print(f"{name:<14} n={arr.size:<6} p50={p50:.3f} ms  p90={p90:.3f} ms  p99={p99:.3f} ms  "
              f"max={arr.max():.3f} ms")
    print(f"scenario {args.scenario} seed {args.seed} {args.duration:g} s, collision={res.summary['collision']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
