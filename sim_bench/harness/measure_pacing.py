"""Measures the harness's pacing and CPU use (a measurement, not a test).

    .venv/bin/python sim_bench/harness/measure_pacing.py [--seconds 10] [--speeds 1,0] [ELF BOARD]

Boots the ELF (default: the harness's motor test sketch) at each speed (1 =
real time, 0 = unpaced, for comparison); prints board time against wall time
and the CPU time of the harness process (all its threads) per wall second.
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from sim_bench.avr import AvrBoard  # noqa: E402


def measure(elf: pathlib.Path, board: str, speed: float, seconds: float) -> dict[str, float]:
    with AvrBoard(elf, board, speed=speed) as b:
        s0 = b.stats()
        time.sleep(seconds)
        s1 = b.stats()
    wall = (s1["wall_us"] - s0["wall_us"]) / 1e6
    board_s = (s1["t_us"] - s0["t_us"]) / 1e6
    cpu = (s1["cpu_user_us"] + s1["cpu_sys_us"] - s0["cpu_user_us"] - s0["cpu_sys_us"]) / 1e6
    return {"wall_s": wall, "board_s": board_s, "ratio": board_s / wall,
            "cpu_s": cpu, "cpu_pct": 100 * cpu / wall,
            "sleeps_per_s": (s1["sleeps"] - s0["sleeps"]) / wall,
            "rebases": s1["rebases"] - s0["rebases"], "max_lag_ms": s1["max_lag_us"] / 1000}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("elf", nargs="?", default=str(HERE / "build" / "testfw" / "motor_test.elf"))
    ap.add_argument("board", nargs="?", default="motor")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--speeds", default="1,0", help="comma-separated --speed values (0 = unpaced)")
    args = ap.parse_args()
    for speed in (float(x) for x in args.speeds.split(",")):
        r = measure(pathlib.Path(args.elf), args.board, speed, args.seconds)
        label = f"speed {speed:g}" if speed else "unpaced"
        print(f"{label:>9}: board {r['board_s']:.3f} s in wall {r['wall_s']:.3f} s "
              f"(ratio {r['ratio']:.4f}); harness CPU {r['cpu_s']:.2f} s = {r['cpu_pct']:.1f} % of a core; "
              f"{r['sleeps_per_s']:.0f} pacing sleeps/s, rebases {r['rebases']:.0f}, "
              f"max lag {r['max_lag_ms']:.1f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
