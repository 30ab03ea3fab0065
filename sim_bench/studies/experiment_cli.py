"""`eeec experiment NAME`: reproduce the paper's experiments as data, plots and reports.

    eeec experiment type2 --reps 10 --jobs 2 --out runs/experiments --seed 1
    eeec experiment all --out docs/results      # also writes docs/results.md

Each experiment writes <out>/<name>/{ticks.csv, summary.csv, *.png, report.md};
`all` also writes <out>/index.md and <out>.md (the page beside the folder).
The runs are tasks of the campaign runner (sim_bench.campaign): on --jobs N local processes or
--dask local:N / tcp://HOST:PORT, the same results either way. While an experiment runs, each
finished run is in <out>/<name>/<experiment>.runs.jsonl: Ctrl-C or a failed run keeps them and
the same command resumes (the journal is removed once every run has finished).
"""
from __future__ import annotations

import argparse
import pathlib
import shlex
import sys
import time

from eeec.argtypes import whole_number
from eeec.controller_registry import controller_arg, controller_help, is_eeec
from sim_bench import commands
from sim_bench.campaign.options import add_executor_arguments

from .common import Context
from .jobs import default_jobs
from .publish import write_index, write_report

EXPERIMENTS = ("type1", "type2", "type3a", "type3b", "type3c", "sensitivity")
DEFAULT_OUT = "runs/experiments"


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "experiment", help=commands.EXPERIMENT.help,
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("name", choices=(*EXPERIMENTS, "all"), help="which experiment")
    p.add_argument("--reps", type=int, default=None,
                   help="repetitions per setup (default: the paper's: 50 for type2, 5/5/10 for type3)")
    add_executor_arguments(p, jobs_help=f"worker processes (default: all cores, here {default_jobs()})")
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    p.add_argument("--seed", type=int, default=1, help="base seed; run i uses a seed derived from it and i")
    p.add_argument("--hil", action="store_true",
                   help="type3: run the real firmware in simavr instead of the board emulations")
    p.add_argument("--realtime", action="store_true",
                   help="type3: bench runs on the wall clock with the daemon as a subprocess (default: virtual "
                        "time, lockstep, all cores)")
    p.add_argument("--keep-runs", action="store_true",
                   help="type3: keep every bench run's folder (run log, ground truth) under <out>/<name>/runs")
    p.add_argument("--controller", default="eeec", type=controller_arg, metavar="NAME[:FILE]",
                   help="type3: the controller on the bench (type1 and type2 test EEEC's own FIS and fear; "
                        f"default eeec). {controller_help()}")
    p.add_argument("--wide-seeds", type=_wide_seeds, default=1000, metavar="N",
                   help="type3c: also run seeds 1..N of the controller and both oracles in virtual time, every "
                        "collision classed unavoidable / sensor-limited / decision-limited (default 1000; "
                        "resumable under OUT/type3c/wide; 0 skips it)")
    p.add_argument("--no-progress", action="store_true", help="no progress output on stderr")
    p.set_defaults(func=main)
    return p


def _module(name: str):
    import importlib
    return importlib.import_module(f"sim_bench.studies.{name}")


def command_line(args: argparse.Namespace, name: str) -> str:
    parts = ["eeec", "experiment", name]
    if args.reps is not None:
        parts += ["--reps", str(args.reps)]
    parts += ["--out", str(args.out), "--seed", str(args.seed)]
    if args.hil:
        parts.append("--hil")
    if args.realtime:
        parts.append("--realtime")
    if args.controller != "eeec":
        parts += ["--controller", args.controller]
    if args.wide_seeds != 1000 and name in ("type3c", "all"):
        parts += ["--wide-seeds", str(args.wide_seeds)]
    return shlex.join(parts)


_wide_seeds = whole_number("--wide-seeds", 0)


def run_one(name: str, args: argparse.Namespace, jobs: int) -> "object":
    out = pathlib.Path(args.out)
    ctx = Context(out=out / name, seed=args.seed, jobs=jobs, dask=args.dask, code_change=args.code_change,
                  reps=args.reps, hil=args.hil,
                  realtime=args.realtime, controller=args.controller, wide_seeds=args.wide_seeds,
                  progress=not args.no_progress, keep_runs=args.keep_runs, command=command_line(args, name))
    t0 = time.monotonic()
    outcome = _module(name).run(ctx)
    outcome.wall_s = time.monotonic() - t0
    write_report(outcome, ctx)
    return outcome


def main(args: argparse.Namespace) -> int:
    jobs = args.jobs or default_jobs()
    if args.reps is not None and args.reps < 1:
        print(f"eeec experiment: --reps {args.reps}: must be at least 1", file=sys.stderr)
        return 2
    if args.realtime and args.dask:
        print("eeec experiment: --realtime --dask: a real-time bench run needs about a core of its own; "
              "run it on --jobs local processes (at most one bench per two cores)", file=sys.stderr)
        return 2
    names = EXPERIMENTS if args.name == "all" else (args.name,)
    if not is_eeec(args.controller):
        eeec_only = [n for n in names if not n.startswith("type3")]
        if eeec_only:
            print(f"eeec experiment: --controller {args.controller}: {', '.join(eeec_only)} test EEEC_Agent's own "
                  "FIS and fear, not a controller on the bench; run type3a, type3b or type3c", file=sys.stderr)
            return 2
    t0 = time.monotonic()
    outcomes = []
    for name in names:
        outcome = run_one(name, args, jobs)
        outcomes.append(outcome)
        print(f"{name}: {outcome.wall_s:.1f} s -> {pathlib.Path(args.out) / name / 'report.md'}",
              file=sys.stderr)
    if args.name == "all":
        total = time.monotonic() - t0
        index, page = write_index(outcomes, pathlib.Path(args.out), command_line(args, "all"), total, jobs)
        print(f"all: {total:.1f} s -> {index}, {page}", file=sys.stderr)
    return 0
