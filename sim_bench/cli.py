"""`eeec bench [SCENARIO] [--hil] [--seed N] [--duration S] [--json] [--out DIR] [--fault F]`.

Runs a scenario on the virtual bench with the real daemon (`eeec run` as a
subprocess on the boards' ptys) and prints what happened: collision, minimum
gap and time-to-collision, maximum deceleration, time at each fear level,
rule switches, learned aggressive-leader periods, link counters. The run log,
the ground truth, summary.json and the plots go to --out (default
runs/bench-<scenario>-s<seed>-<mode>-<time>/).

SCENARIO is a shipped name (see --list) or a path to a scenario TOML; without
it the embedded default runs: an aggressive leader in car following.
--hil boots the real firmware ELFs (firmware/build/*.elf) in simavr instead of
the Python board emulations.
"""
from __future__ import annotations

import argparse
import json
import sys

DEFAULT_SCENARIO = "leader_aggressive"   # the embedded default (sim_bench.bench checks it is the same)
FAULT_KINDS = ("close_thalamus", "sigkill_daemon", "corrupt")

JSON_KEYS = ["collision", "min_gap_m", "min_ttc_s", "max_decel_mps2", "time_at_level_s", "rule_switches",
             "aggressive_periods", "link"]


def _fault(text: str):
    """KIND@SECONDS[=VALUE][+driving], e.g. close_thalamus@5=1.5, sigkill_daemon@6+driving, corrupt@0=0.01.

    +driving: inject at the first moment from SECONDS on that the motor board is driving."""
    from sim_bench.bench import Fault

    try:
        body, plus, flag = text.partition("+")
        if plus and flag != "driving":
            raise ValueError(f"unknown suffix +{flag} (only +driving)")
        kind, _, rest = body.partition("@")
        at, _, value = rest.partition("=")
        return Fault(kind, float(at), float(value) if value else 0.0, when_driving=bool(plus))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--fault {text!r}: {exc} (form KIND@SECONDS[=VALUE], kinds: "
                                         f"{', '.join(FAULT_KINDS)})") from None


def main(args: argparse.Namespace) -> int:
    # imported here: `eeec run` builds every sub-command's parser and must start fast
    from sim_bench.bench import BenchError, BenchOptions, run_bench
    from sim_bench.scenario import ScenarioError, list_scenarios
    from sim_bench.summary import format_summary

    if args.list:
        for name in list_scenarios():
            print(name)
        return 0
    opts = BenchOptions(scenario=args.scenario or DEFAULT_SCENARIO, seed=args.seed, duration_s=args.duration,
                        hil=args.hil, out_dir=args.out, faults=args.fault or [], daemon_config=args.daemon_config,
                        plots=not args.no_plots)
    try:
        result = run_bench(opts)
    except ScenarioError as exc:
        print(f"eeec bench: {exc}", file=sys.stderr)
        return 2
    except (BenchError, FileNotFoundError) as exc:
        print(f"eeec bench: {exc}", file=sys.stderr)
        return 1
    s = result.summary
    if args.json:
        ordered = {k: s[k] for k in JSON_KEYS}
        ordered.update({k: v for k, v in s.items() if k not in ordered})
        print(json.dumps(ordered))
    else:
        print(format_summary(s))
        print(f"log           {result.log_path}")
        print(f"truth         {result.truth_path}")
        if result.plots:
            print(f"plots         {result.plots[0].parent}/")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("bench", help="run a scenario on the virtual bench with the real daemon",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", nargs="?", help=f"scenario name or TOML path (default: {DEFAULT_SCENARIO})")
    p.add_argument("--hil", action="store_true", help="run the real firmware ELFs in simavr")
    p.add_argument("--seed", type=int, help="scenario seed (default: the file's)")
    p.add_argument("--duration", type=float, metavar="S", help="scenario seconds (default: the file's)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--out", metavar="DIR", help="output directory (log, truth, summary.json, plots)")
    p.add_argument("--daemon-config", metavar="FILE", help="daemon config TOML passed to eeec run --config")
    p.add_argument("--fault", action="append", type=_fault, metavar="KIND@S[=V]",
                   help="inject a fault: close_thalamus@S[=reopen_after_s], sigkill_daemon@S, corrupt@S=prob; "
                        "append +driving to wait until the motor board is driving")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--list", action="store_true", help="list the shipped scenarios and exit")
    p.set_defaults(func=main)
