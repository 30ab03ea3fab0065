"""`eeec faults [--seeds 1-90] [--jobs N | --dask ADDR] [--out DIR] [--report FILE] [--readme README.md]`.

The fault campaign (`sim_bench.studies.faults`): every fault kind x the campaign's scenarios x the
seeds, each with its clean twin, in virtual time on --jobs worker processes (default: all
cores); every setting at its minimum and its maximum (`misconfig`, --misconfig-seeds per
case and scenario); all of it with the motor board's envelope on and off (--envelope both,
the default; on or off runs one side); then the same on the sensor and ride-through faults
with the `quick_sensor_loss` daemon variant (--no-variants skips it), and HIL garbage probes
on both firmware ELFs (--hil-probes N per board, 0 skips them). Rows go to the campaign
journal <out>/runs.jsonl as they finish: Ctrl-C keeps them and the same command resumes.
--dask local:N or --dask tcp://HOST:8786 runs the bench runs on Dask distributed. The page
goes to --report (default <out>/reliability.md; the shipped page is docs/reliability.md);
--readme updates the fault campaign's row in the README's figures table.

Exit status: 0, or 1 when a goal is missed or a run crashed (the page says which).
"""
from __future__ import annotations

import argparse
import os
import pathlib
import shlex
import sys
import time

from sim_bench import commands
from sim_bench.campaign import CampaignError
from sim_bench.campaign.provenance import ProvenanceError
from sim_bench.campaign.options import add_executor_arguments
from sim_bench.scenario import ScenarioError, load_scenario
from sim_bench.studies import faults as F
from sim_bench.studies.faults import SCENARIOS
from sim_bench.studies.faults_report import headline, readme_row, update_readme, write_page
from sim_bench.studies.sweep import SweepError, parse_seeds


def _names(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def main(args: argparse.Namespace) -> int:
    try:
        seeds = parse_seeds(args.seeds)
    except SweepError as exc:
        print(f"eeec faults: {exc}", file=sys.stderr)
        return 2
    scenarios = _names(args.scenarios) if args.scenarios else list(F.SCENARIOS)
    try:
        specs, mis_specs = F.select_specs(_names(args.kinds) if args.kinds else None, bool(args.misconfig_seeds))
        for sc in scenarios:
            load_scenario(sc)
    except (ScenarioError, OSError, ValueError) as exc:
        print(f"eeec faults: {exc}", file=sys.stderr)
        return 2
    try:
        off_seeds = parse_seeds(args.envelope_off_seeds) if args.envelope_off_seeds else None
    except SweepError as exc:
        print(f"eeec faults: --envelope-off-seeds: {exc}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out)
    tasks = F.plan_tasks(seeds, scenarios, specs, mis_specs, envelope=args.envelope,
                         misconfig_seeds=args.misconfig_seeds, variants=args.variants, off_seeds=off_seeds)
    if args.hil_seeds:
        tasks += F.hil_tasks(args.hil_seeds, scenarios, specs)
    t0 = time.perf_counter()
    try:
        rows = F.run_campaign(tasks, out, jobs=args.jobs, dask=args.dask, code_change=args.code_change,
                              progress_label=None if args.quiet else "faults")
    except CampaignError as exc:
        print(f"eeec faults: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        rows = F.load_rows(out / "runs.jsonl")
        print(f"eeec faults: interrupted; {len(rows)} rows kept in {out / 'runs.jsonl'}: run the same command "
              f"to resume", file=sys.stderr)
        return 130
    wall = time.perf_counter() - t0
    hil = F.hil_probes(out, args.hil_probes)
    command = "eeec faults " + " ".join(shlex.quote(a) for a in sys.argv[2:]) if len(sys.argv) > 1 else \
        "eeec faults"
    page = pathlib.Path(args.report) if args.report else out / "reliability.md"
    try:
        invocations = write_page(rows, hil, command, seeds, page, out / "runs.jsonl")
    except ProvenanceError as exc:     # rows of two versions of the code: no page of them
        print(f"eeec faults: {exc}", file=sys.stderr)
        return 2
    if args.readme:
        update_readme(pathlib.Path(args.readme), readme_row(rows, hil, command, invocations))
    h = headline(F.attribute(rows))
    where = f"dask {args.dask}" if args.dask else f"{args.jobs} jobs"
    print(f"eeec faults: {h['runs']:,} fault runs ({wall:.0f} s wall, {where}): {h['attributable']} "
          f"collisions attributable to a fault, {h['blind_new_runs']} driven blind by the fault, "
          f"{h['unsafe_runs']} unsafe, fault to brake p99 "
          f"{(h['p99'] or 0) * 1000:.0f} ms, {h['false_brakes']} false brakes, {h['crashes']} crashes -> {page}")
    ok = (h["goal_attributable"] and h["goal_unsafe"] and h["goal_blind"] and h["goal_p99"]
          and h["goal_false_brakes"] and not h["crashes"])
    return 0 if ok else 1


def add_parser(sub) -> None:
    p = sub.add_parser("faults", help=commands.FAULTS.help,
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", default="1-90", help="seeds of every fault kind and scenario (default 1-90)")
    p.add_argument("--scenarios", help=f"comma-separated (default {','.join(SCENARIOS)})")
    p.add_argument("--kinds", help="only these fault kinds (comma-separated): a kind (all its values) or "
                   "KIND@VALUE (one of them, e.g. corrupt@0.01,burst_loss@0.2)")
    add_executor_arguments(p, jobs_default=os.cpu_count() or 1)
    p.add_argument("--out", default="runs/faults", help="rows, probes and the page (default runs/faults)")
    p.add_argument("--report", help="the page (default <out>/reliability.md)")
    p.add_argument("--readme", help="update the fault campaign's row of this README's figures table")
    p.add_argument("--hil-probes", type=int, default=5, help="HIL garbage probes per board (default 5; 0: none)")
    p.add_argument("--hil-seeds", type=int, default=5,
                   help="bench runs with the real ELFs (lockstep simavr) per line fault, reset and scenario "
                        "(default 5; 0: none)")
    p.add_argument("--no-variants", dest="variants", action="store_false",
                   help="skip the quick_sensor_loss daemon variant")
    p.add_argument("--envelope", choices=("both", "on", "off"), default="both",
                   help="the motor board's safety envelope: both (default: every run also with the envelope off, "
                        "the host alone), on, or off")
    p.add_argument("--envelope-off-seeds", metavar="A-B",
                   help="the seeds of the envelope-off side (default: the same as --seeds)")
    p.add_argument("--misconfig-seeds", type=int, default=3, metavar="N",
                   help="the first N seeds for every misconfig case (every setting at its minimum and its "
                        "maximum) and scenario (default 3; 0: none)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=main)
