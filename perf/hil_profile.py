"""Where a lockstep HIL run's time goes: the CPU of each process and the traffic per bench step.

    .venv/bin/python perf/hil_profile.py [--duration S] [--scenario NAME] [--seed N]

Runs one `eeec bench --hil` in this process (the rig's methods wrapped, nothing else changed) and
prints: the CPU seconds of the bench process and of each harness (from its `stats` line before it
quits), the board seconds, the share of them each MCU was awake (simavr skips the sleeping
cycles: what is left is the firmware's own work), and per 1 ms step how many gave a board input (a queued command or
host bytes: the sensor feed, the daemon, the other board's UART1) or took an output (UART0/UART1
bytes). A step with neither is one an event horizon could merge into its neighbours; one with
either is where the bench and the boards have to meet. A figure, not a test.
"""
from __future__ import annotations

import argparse
import collections
import json
import resource
import sys
import tempfile
import time
from typing import Any

from sim_bench import avr, hil


def profile(scenario: str, seed: int, duration: float) -> dict[str, Any]:
    counts: collections.Counter[str] = collections.Counter()
    cpu: dict[str, float] = {}
    out_now = {"any": False}
    poll, close = hil.LockstepHilRig.poll, hil.LockstepHilRig.close
    read0, read1 = avr.AvrBoard.read_uart, avr.AvrBoard.read_uart1

    def counted(read, key):
        def wrapper(board):
            data = read(board)
            if data:
                counts[f"{board.board}_{key}_steps"] += 1
                out_now["any"] = True
            return data
        return wrapper

    def poll_counted(rig, now, world):
        boards = [(rig.motor, rig.motor_wire), (rig.thalamus, rig.thalamus_wire)]
        took_input = any(b is not None and (b._outbox or w.to_board) for b, w in boards)
        out_now["any"] = False
        pins = poll(rig, now, world)
        counts["steps"] += 1
        counts["steps_with_input"] += took_input
        counts["steps_with_output"] += out_now["any"]
        counts["steps_with_either"] += took_input or out_now["any"]
        return pins

    def close_measured(rig):
        for b in (rig.motor, rig.thalamus):
            if b is not None and b.alive:
                st = b.stats()
                cpu[f"{b.board}_harness_cpu_s"] = (st["cpu_user_us"] + st["cpu_sys_us"]) / 1e6
                cpu["board_s"] = st["t_us"] / 1e6
                cpu[f"{b.board}_awake_share"] = 1.0 - st.get("asleep_us", 0.0) / max(1.0, st["t_us"])
                counts[f"{b.board}_writes"] = b.writes
        return close(rig)

    avr.AvrBoard.read_uart = counted(read0, "tx")
    avr.AvrBoard.read_uart1 = counted(read1, "tx1")
    hil.LockstepHilRig.poll, hil.LockstepHilRig.close = poll_counted, close_measured
    from eeec.cli import main
    t0 = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="eeec-hil-profile-") as out:
            rc = main(["bench", scenario, "--seed", str(seed), "--hil", "--duration", f"{duration:g}",
                       "--no-plots", "--out", out])
    finally:
        avr.AvrBoard.read_uart, avr.AvrBoard.read_uart1 = read0, read1
        hil.LockstepHilRig.poll, hil.LockstepHilRig.close = poll, close
    wall = time.perf_counter() - t0
    ru = resource.getrusage(resource.RUSAGE_SELF)
    return {"rc": rc, "wall_s": round(wall, 2), "bench_process_cpu_s": round(ru.ru_utime + ru.ru_stime, 2),
            **{k: round(v, 3) for k, v in cpu.items()}, **counts}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=10.0, help="scenario seconds (default 10)")
    ap.add_argument("--scenario", default="leader_aggressive")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    res = profile(args.scenario, args.seed, args.duration)
    print(json.dumps(res, indent=1), file=sys.stderr if res["rc"] else sys.stdout)
    return int(res["rc"] or 0)


if __name__ == "__main__":
    sys.exit(main())
