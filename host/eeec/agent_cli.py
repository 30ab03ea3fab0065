"""`eeec approach`: run EEEC_Agent on a built-in approach to a stationary hazard.

A vehicle starts `--from` metres before a stationary hazard at `--speed` m/s and
applies the agent's commands with simple kinematics (eeec/approach.py): the brake decelerates at
`--brake-decel` at once; a commanded acceleration is reached with a first-order
lag of `--lag` seconds (the motor board's throttle ramps and the daemon's speed
loop: about 0.5 s on the bench). Prints a table
of time, gap, speed, fear intensity, level and rule: a row every `--every`
seconds and at every change of level or rule. Exit status: 0 when the vehicle
stopped short of the hazard, 1 on a collision, 2 on bad input.
"""
from __future__ import annotations

import argparse
import sys

from eeec.amygdala import EEECAgent
from eeec.argtypes import number
from eeec.controller_registry import ControllerError, controller_arg, controller_help, is_eeec, make_controller

from .approach import Row, simulate


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "approach", help="run EEEC_Agent approaching a stationary hazard",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--speed", type=number("--speed", 0.0), default=2.0, help="initial speed, m/s (default 2)")
    p.add_argument("--from", dest="start", metavar="METRES", type=number("--from", 0.0, lo_open=True), default=12.0,
                   help="initial gap to the hazard, m (default 12)")
    p.add_argument("--controller", default="eeec", type=controller_arg, metavar="NAME[:FILE]", help=controller_help())
    p.add_argument("--config", metavar="PATH", help="amygdala config TOML (default: shipped defaults)")
    p.add_argument("--model", metavar="PATH", help="fuzzy model TOML (default: shipped model)")
    p.add_argument("--backend", choices=("fast", "skfuzzy"), default="fast", help="fuzzy backend (default fast)")
    p.add_argument("--hz", type=number("--hz", 0.0, lo_open=True), default=30.0, help="control tick rate, Hz (default 30)")
    p.add_argument("--brake-decel", type=number("--brake-decel", 0.0, lo_open=True), default=3.0,
                   help="deceleration of the simulated brake, m/s^2 (default 3)")
    p.add_argument("--lag", type=number("--lag", 0.0), default=0.5,
                   help="time constant of the drive's response to an acceleration command, s (default 0.5; 0 = instant)")
    p.add_argument("--every", type=number("--every", 0.0), default=0.25,
                   help="print a row every this many seconds, plus at each level/rule change (default 0.25; 0 = every tick)")
    p.add_argument("--max-time", type=number("--max-time", 0.0, lo_open=True), default=60.0, help="give up after this many seconds (default 60)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    try:
        if is_eeec(args.controller):
            name = args.controller.partition(":")[0]
            agent = make_controller(args.controller, args.model, args.config)
            if args.backend != "fast":   # the reference backend, same model and config
                agent = EEECAgent(agent.config, model=agent.model, backend=args.backend)
                agent.name = name
        else:
            if args.config or args.model:
                raise ControllerError(f"controller {args.controller!r}: --config and --model are EEEC's; "
                                      f"give a parameter file as {args.controller.partition(':')[0]}:FILE")
            agent = make_controller(args.controller)
    except ControllerError as exc:
        print(f"eeec approach: {exc}", file=sys.stderr)
        return 2

    print(f"# {agent.name} approaching a stationary hazard from {args.start:g} m at {args.speed:g} m/s "
          f"({args.hz:g} Hz, brake {args.brake_decel:g} m/s^2, drive lag {args.lag:g} s, backend {args.backend})")
    print(f"{'t_s':>6} {'gap_m':>6} {'v_mps':>6} {'fear':>6}  {'level':<9} rule")
    last: Row | None = None
    printed_at = -1e9
    prev_key = None
    for row in simulate(agent, args.speed, args.start, args.hz, args.brake_decel, args.max_time, args.lag):
        key = (row.level_name, row.rule)
        if key != prev_key or row.t - printed_at >= args.every - 1e-9:
            print(_fmt(row))
            printed_at = row.t
        prev_key, last = key, row
    assert last is not None  # simulate() yields at least one row
    if printed_at != last.t:
        print(_fmt(last))
    sys.stdout.flush()
    if last.gap_m <= 0.0:
        print(f"# COLLISION at t = {last.t:.2f} s, speed {last.speed_mps:.2f} m/s")
        return 1
    state = "stopped" if last.speed_mps == 0.0 else "still moving"
    print(f"# {state} {last.gap_m:.2f} m before the hazard at t = {last.t:.2f} s")
    return 0


def _fmt(r: Row) -> str:
    fear = "     -" if r.fear_intensity is None else f"{r.fear_intensity:6.3f}"
    return (f"{r.t:6.2f} {r.gap_m:6.2f} {r.speed_mps:6.2f} {fear}  "
            f"{r.level_name or '-':<9} {'-' if r.rule is None else r.rule}{' brake' if r.brake else ''}")
