"""Byte digests of a few virtual-time runs (emulated boards), to show that a speed change left the
outputs alone: run it on two trees and diff the printed lines.

    .venv/bin/python perf/digests.py [--hil] > digests.txt

Each line: scenario, seed, faults, the MD5 of run.csv (build id masked: another commit gives
another byte there, not another run), truth.csv and summary.json (its board_counters and the
build id kept as they are). Not a test and not timed: a check for a person to read.
"""
from __future__ import annotations

import argparse
import hashlib
import pathlib
import re
import sys
import tempfile

from sim_bench.bench import run_bench
from sim_bench.bench_options import BenchOptions, Fault

RUNS = [
    ("leader_aggressive", 1, [], None),
    ("leader_aggressive", 7, [], None),
    ("leader_calm", 2, [], None),
    ("stationary_hazard_10m", 2, [], None),
    ("stationary_hazard", 3, [], None),
    ("pedestrian", 3, [], None),
    ("neighbours", 1, [], None),
    ("leader_aggressive", 1, [Fault("burst_loss", 8.0, 0.5)], 20.0),
    ("leader_aggressive", 2, [Fault("reset_motor", 6.0)], 20.0),
    ("stationary_hazard_10m", 1, [Fault("sonar_frozen", 1.0)], None),
    ("leader_calm", 1, [Fault("corrupt", 2.0, 0.01)], 20.0),
]
_BUILD = re.compile(rb"build [0-9a-f]{8}")


def digest(path: pathlib.Path) -> str:
    data = path.read_bytes() if path.exists() else b""
    return hashlib.md5(_BUILD.sub(b"build_id=?", data)).hexdigest()[:12]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hil", action="store_true", help="the first three runs with both ELFs in simavr instead")
    args = ap.parse_args(argv)
    runs = [(s, n, f, 10.0) for s, n, f, _ in RUNS[:3]] if args.hil else RUNS
    with tempfile.TemporaryDirectory(prefix="eeec-digests-") as tmp:
        for i, (scenario, seed, faults, duration) in enumerate(runs):
            out = pathlib.Path(tmp) / str(i)
            r = run_bench(BenchOptions(scenario, seed=seed, out_dir=out, plots=False, faults=faults,
                                       duration_s=duration, hil=args.hil))
            s = r.summary
            print(f"{scenario} seed={seed} faults={','.join(f.kind for f in faults) or '-'} "
                  f"collision={s.get('collision')} min_gap={s.get('min_gap_m')} "
                  f"run={digest(out / 'run.csv')} truth={digest(out / 'truth.csv')} "
                  f"summary={digest(out / 'summary.json')}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
