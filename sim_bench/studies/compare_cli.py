"""`eeec compare [--controllers A,B,...] [--suite comparison] [--seeds 1-100] [--envelope on,off] [--jobs N | --dask ADDR] [--report F]`.

Runs every controller of the suite on every scenario, with nominal and noisy sonar, on the
same seeds, with the motor board's safety envelope on (the shipped system; --envelope on,off
runs every run again with it off, the host alone, --envelope-off-seeds that side on fewer seeds,
and --envelope off that side alone), in
virtual time on --jobs worker processes (default: all cores), or on Dask
distributed (--dask local:N, or --dask tcp://HOST:8786 for a lab's scheduler and workers:
the same rows). Each run's row goes to the campaign journal --out/runs.jsonl (default
runs/compare-<suite>/), flushed as it is written: Ctrl-C keeps the rows and the same command
resumes; the rows as CSV (runs.csv, in suite order) are written from it. Then the report, one
section per design domain (rear-end, cut-in/cut-out, crossing pedestrians): collisions with their
classes, severity and comfort, a safety-versus-throughput Pareto plot, where EEEC loses against
the baselines that ran there, a table per scenario with collision rates and 95 % Wilson
intervals and an example time series (--report, default
<out>/comparison.md; the shipped page is docs/comparison.md). The tables are of the shipped system
(envelope on); with both sides each domain adds "The envelope on and off": per controller its
collisions, impact and mean speed, nuisance brakes and emergency stops either way, and in words
where the envelope saves it and where it costs speed. --sumo-check adds the
cross-check of the IDM and ACC baselines against SUMO's own models (needs the [sumo] extra).

A run that raises is recorded as that run's error (its traceback in the journal) and the
comparison goes on; the exit status is then 1.
"""
from __future__ import annotations

import argparse
import os
import sys

from eeec.controller_registry import ControllerError, controllers, make_controller
from eeec.paths import runs_dir
from sim_bench import commands
from sim_bench.campaign import default_jobs
from sim_bench.campaign.options import add_executor_arguments
from sim_bench.campaign.provenance import ProvenanceError
from sim_bench.studies.compare import CompareError, load_result, load_suite, run_compare
from sim_bench.studies.compare_report import write_report
from sim_bench.studies.sumo_xcheck import FOLLOWER_TYPES, crosscheck
from sim_bench.studies.sweep import SweepError, parse_seeds


def _names(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def main(args: argparse.Namespace) -> int:
    try:
        suite = load_suite(args.suite)
        seeds = parse_seeds(args.seeds) if args.seeds else None
        suite = suite.narrowed(controllers=_names(args.controllers) if args.controllers is not None else None,
                               seeds=seeds,
                               scenarios=_names(args.scenarios) if args.scenarios is not None else None,
                               sonar=_names(args.sonar) if args.sonar is not None else None,
                               envelope=_names(args.envelope) if args.envelope is not None else None,
                               envelope_off_seeds=parse_seeds(args.envelope_off_seeds)
                               if args.envelope_off_seeds else None)
    except (CompareError, SweepError) as exc:
        print(f"eeec compare: {exc}", file=sys.stderr)
        return 2
    for c in suite.controllers:   # a bad parameter file is refused before any run
        try:
            make_controller(c)
        except ControllerError as exc:
            print(f"eeec compare: {exc}", file=sys.stderr)
            return 2
    try:   # read now, so a wrong --also fails before the runs
        also = [load_result(d) for d in args.also or ()]
    except CompareError as exc:
        print(f"eeec compare: --also: {exc}", file=sys.stderr)
        return 2
    out = args.out or str(runs_dir() / f"compare-{suite.name}")
    jobs = args.jobs or default_jobs()
    where = f"dask {args.dask}" if args.dask else f"{jobs} job(s)"
    per_seed = len(suite.controllers) * len(suite.scenarios) * len(suite.sonar)
    total = per_seed * sum(len(suite.seeds_of(side)) for side in suite.envelope)
    seeds = " + ".join(f"{len(suite.seeds_of(side))} seeds {side}" for side in suite.envelope)
    print(f"compare       {suite.name}: {len(suite.controllers)} controllers x {len(suite.scenarios)} scenarios x "
          f"{len(suite.sonar)} sonar x ({seeds}) = {total} runs, {where} -> {out}", flush=True)
    try:
        res = run_compare(suite, out, jobs=jobs, dask=args.dask, code_change=args.code_change,
                          progress_label=None if args.quiet else "compare")
    except CompareError as exc:
        print(f"eeec compare: {exc}", file=sys.stderr)
        return 2
    cross = None
    if args.sumo_check:
        cross = [crosscheck(m) for m in FOLLOWER_TYPES]
    report = args.report or os.path.join(out, "comparison.md")
    cmd = "eeec compare " + " ".join(a for a in sys.argv[2:]) if len(sys.argv) > 1 and sys.argv[1] == "compare" \
        else "eeec compare"
    try:
        write_report(res, report, command=cmd.strip(), crosscheck=cross, also=also)
    except ProvenanceError as exc:      # rows of two versions of the code: no page of them
        print(f"eeec compare: {exc}", file=sys.stderr)
        return 2
    print(f"runs          {res.ran} run now, {res.resumed} resumed, {len(res.errors)} errors, "
          f"{res.wall_s / 60:.1f} min")
    print(f"rows          {res.csv_path} (journal {res.journal})")
    print(f"report        {report}")
    if res.interrupted:
        return 130
    return 1 if res.errors else 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("compare", help=commands.COMPARE.help,
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--suite", default="comparison", help="suite name or TOML path (default: comparison)")
    p.add_argument("--controllers", metavar="A,B,...",
                   help=f"controllers to run (default: the suite's; known: {', '.join(controllers())})")
    p.add_argument("--scenarios", metavar="A,B,...", help="scenario ids of the suite to run (default: all)")
    p.add_argument("--sonar", metavar="A,B", help="sonar conditions to run (default: all, nominal and noisy)")
    p.add_argument("--seeds", metavar="A-B", help="seeds (default: the suite's, 1-100)")
    p.add_argument("--envelope", metavar="on,off",
                   help="the motor board's safety envelope: on (default: the shipped system), off (the host alone) "
                        "or on,off (both, and the page's section on what the envelope changes)")
    p.add_argument("--envelope-off-seeds", metavar="A-B",
                   help="the seeds of the envelope-off side (default: the same as --seeds; fewer cost less)")
    add_executor_arguments(p)
    p.add_argument("--out", metavar="DIR", help="the journal, rows, example traces (default runs/compare-SUITE)")
    p.add_argument("--also", metavar="DIR", action="append",
                   help="also show the paper-6C figure of another comparison's rows (e.g. docs/pedestrian: "
                        "6C over 1,000 seeds); repeatable")
    p.add_argument("--report", metavar="FILE", help="the Markdown report (default DIR/comparison.md)")
    p.add_argument("--sumo-check", action="store_true", help="add the SUMO cross-check of IDM and ACC")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=main)
