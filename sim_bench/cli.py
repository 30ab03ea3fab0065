"""`eeec bench [SCENARIO] [--seed N | --seeds A-B [--jobs N]] [--realtime] [--hil] [--duration S] ...`.

Runs a scenario on the virtual bench with the real daemon and prints what
happened: collision (and the impact speed), minimum gap and time-to-collision,
maximum deceleration, time at each fear level, rule switches, learned
aggressive-leader periods, link counters. The run log, the ground truth,
summary.json and the plots go to --out (default
runs/bench-<scenario>-s<seed>-<kind>-<time>/).

Clocks: by default the bench runs in virtual time: the World, the boards and
the daemon's core step in lockstep on the bench's clock, as fast as the CPU
allows, and the same scenario and seed give the same bytes. --realtime runs on
the wall clock with the daemon as a subprocess on the boards' ptys (and, with
--hil, simavr paced to the wall clock), for watching a run and realism tests.

SCENARIO is a shipped name (see --list) or a path to a scenario TOML; without
it the embedded default runs: an aggressive leader in car following.
--hil boots the real firmware ELFs (firmware/build/*.elf) in simavr instead of
the Python board emulations.

--seeds 1-1000 runs a sweep: one virtual-time run per seed on --jobs worker
processes (or on Dask: --dask local:N, --dask tcp://HOST:8786), one CSV row per
seed (--out FILE.csv, default runs/sweep-<scenario>-<controller>-<seeds>[-hil][-d<duration>].csv,
one file per controller, its campaign journal FILE.jsonl beside it), then the aggregate: collision rate
with its 95 % Wilson interval, quantiles of min gap and min TTC. Ctrl-C keeps the
finished rows; the same command resumes.

--ui [HOST:PORT] (with --realtime only: a virtual-time run outruns the wall clock,
so there is nothing to watch live; replay it with `eeec view RUN.csv`) has the
daemon serve the live view (docs/ui.md) on 127.0.0.1:8765 or HOST:PORT while the
run goes. A run shows its progress on stderr (redrawn on a terminal; a line per
tenth otherwise, for runs that take more than a few seconds); --quiet turns it off.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

from eeec.argtypes import number
from eeec.controller_registry import ControllerError, controller_arg, controller_help, make_controller
from eeec.mcap_log import McapUnavailable, check_available
from eeec.paths import runs_dir
from sim_bench import commands
from sim_bench.bench import run_bench, run_seed
from sim_bench.bench_options import BenchOptions, Fault
from sim_bench.rig import BenchError
from sim_bench.campaign.options import add_executor_arguments
from sim_bench.fault_kinds import FAULTS, FAULT_KINDS
from sim_bench.scenario import DEFAULT_SCENARIO, ScenarioError, list_scenarios, load_scenario
from sim_bench.studies.sweep import SweepError, format_aggregate, parse_seeds, run_sweep, sweep_meta
from sim_bench.summary import format_summary

JSON_KEYS = ["collision", "impact_speed_mps", "min_gap_m", "min_ttc_s", "max_decel_mps2", "time_at_level_s",
             "rule_switches", "aggressive_periods", "link"]
EXIT_INTERRUPTED = 130


def _fault(text: str):
    """KIND@SECONDS[=VALUE][+driving], e.g. close_thalamus@5=1.5, sigkill_daemon@6+driving, corrupt@0=0.01.

    +driving: inject at the first moment from SECONDS on that the motor board is driving."""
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


def _conflicts(args: argparse.Namespace) -> str | None:
    """Argument combinations that make no sense, named (None: fine)."""
    if args.ui is not None:
        if args.seeds is not None:
            return "--ui with --seeds: a sweep runs in virtual time, one seed after another; drop --ui"
        if not args.realtime:
            return ("--ui needs --realtime: a virtual-time run goes many times faster than the wall clock, so "
                    "there is nothing to watch live; add --realtime, or replay the run afterwards with "
                    "eeec view RUN.csv")
    if args.seeds is not None:
        if args.seed is not None:
            return "--seed and --seeds: give one seed or a sweep, not both"
        if args.realtime:
            return ("--realtime with --seeds: a sweep runs in virtual time (a real-time sweep would take the "
                    "scenario's duration per seed); drop --realtime")
    elif args.jobs is not None or args.dask is not None:
        return f"{'--jobs' if args.jobs is not None else '--dask'} goes with --seeds (a single run uses one process)"
    return None


def _file_tag(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in text)


def default_sweep_csv(scenario: str, seeds_text: str, hil: bool, duration: float | None,
                      controller: str = "eeec") -> str:
    """The sweep's CSV: one per scenario, controller (with its parameter file), seeds and setup, so that
    sweeping a second controller on the same seeds starts its own file instead of refusing the first's."""
    name = os.path.splitext(os.path.basename(scenario))[0]
    ctrl_name, _, ctrl_file = controller.partition(":")
    ctrl = _file_tag(ctrl_name) + (f"_{_file_tag(os.path.splitext(os.path.basename(ctrl_file))[0])}" if ctrl_file else "")
    extra = ("-hil" if hil else "") + (f"-d{duration:g}" if duration is not None else "")
    return str(runs_dir() / f"sweep-{name}-{ctrl}-{_file_tag(seeds_text)}{extra}.csv")


def main(args: argparse.Namespace) -> int:
    # imported here: `eeec run` builds every sub-command's parser and must start fast
    if args.list:
        _list_scenarios(list_scenarios, load_scenario, ScenarioError)
        return 0
    problem = _conflicts(args)
    if problem:
        print(f"eeec bench: {problem}", file=sys.stderr)
        return 2
    seeds: list[int] | None = None
    if args.seeds is not None:
        try:
            seeds = parse_seeds(args.seeds)
        except SweepError as exc:
            print(f"eeec bench: {exc}", file=sys.stderr)
            return 2
    scenario = args.scenario or DEFAULT_SCENARIO
    try:
        sc = load_scenario(scenario)
    except ScenarioError as exc:
        print(f"eeec bench: {exc}", file=sys.stderr)
        return 2
    try:   # a bad parameter file is refused here, before any run
        make_controller(args.controller)
    except ControllerError as exc:
        print(f"eeec bench: {exc}", file=sys.stderr)
        return 2
    daemon_args: list[str] = []
    if args.ui is not None:
        daemon_args, problem = _ui_args(args)
        if problem:
            print(f"eeec bench: {problem}", file=sys.stderr)
            return 2
    opts = BenchOptions(scenario=scenario, seed=args.seed, duration_s=args.duration, hil=args.hil,
                        realtime=args.realtime, out_dir=None if args.seeds else args.out,
                        faults=args.fault or [], daemon_config=args.daemon_config, plots=not args.no_plots,
                        controller=args.controller, daemon_args=daemon_args, mcap=args.mcap)
    if args.mcap and seeds is not None:
        print("eeec bench: --mcap is for one run, not a sweep (eeec export RUN.csv --mcap OUT for any run)",
              file=sys.stderr)
        return 2
    if args.mcap:
        try:
            check_available()
        except McapUnavailable as exc:
            print(f"eeec bench: {exc}", file=sys.stderr)
            return 3
    if seeds is not None:
        return _sweep(args, opts, sc.name, seeds)
    bar = _RunProgress(f"{sc.name} seed {opts.seed if opts.seed is not None else sc.seed}",
                       enabled=not args.quiet)
    try:
        result = run_bench(opts, progress=bar)
    except ScenarioError as exc:
        print(f"eeec bench: {exc}", file=sys.stderr)
        return 2
    except (BenchError, FileNotFoundError) as exc:
        bar.close()
        print(f"eeec bench: {exc}", file=sys.stderr)
        return 1
    bar.close()
    s = result.summary
    if args.json:
        ordered = {k: s[k] for k in JSON_KEYS if k in s}   # the EEEC items only for EEEC
        ordered.update({k: v for k, v in s.items() if k not in ordered})
        print(json.dumps(ordered))
    else:
        print(format_summary(s))
        print(f"log           {result.log_path}")
        if result.truth_path.exists():
            print(f"truth         {result.truth_path}")
        if result.plots:
            print(f"plots         {result.plots[0].parent}/")
    return 0


def _list_scenarios(list_scenarios, load_scenario, ScenarioError) -> None:
    """Every shipped scenario with its description (the suites' folders too)."""
    names = list_scenarios(with_folders=True)
    width = max(len(n) for n in names)
    for name in names:
        try:
            sc = load_scenario(name)
            text = f"{sc.description or '(no description)'} [{sc.duration_s:g} s]"
        except ScenarioError as exc:
            text = f"(cannot be loaded: {exc})"
        print(f"{name:<{width}}  {text}")


def _ui_args(args: argparse.Namespace) -> tuple[list[str], str | None]:
    """`eeec run` arguments for the live view, the address checked here (a port in use, a remote
    address without --ui-allow-remote) so the bench refuses before it starts anything."""
    # imported here: the live view's server (asyncio) is start-up time a run without --ui never uses
    from eeec.ui.server import UIError, bind, check_remote, is_loopback, new_token, parse_address

    try:
        host, port = parse_address(args.ui)
        check_remote(host, args.ui_allow_remote)
        bind(host, port).close()   # the daemon binds it once it starts; this only checks it is free
    except UIError as exc:
        return [], str(exc)
    shown = f"[{host}]:{port}" if ":" in host else f"{host}:{port}"
    extra = ["--ui", shown]
    token = ""
    if not is_loopback(host):
        extra.append("--ui-allow-remote")
        token = os.environ.get("EEEC_UI_TOKEN") or new_token()
        os.environ["EEEC_UI_TOKEN"] = token    # the daemon subprocess inherits it
    print(f"eeec bench: live view at http://{shown}/" + (f"?token={token}" if token else "")
          + " (served by the daemon once it has started)", file=sys.stderr, flush=True)
    return extra, None


class _RunProgress:
    """Scenario seconds done, on stderr: redrawn in place on a terminal; elsewhere a line per tenth,
    once the run has taken more than PLAIN_AFTER_S of wall time (short runs stay quiet)."""

    PLAIN_AFTER_S = 5.0

    def __init__(self, label: str, stream=None, enabled: bool = True) -> None:
        self.label, self.enabled = label, enabled
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.monotonic()
        self._tenth = -1
        self._drawn = False

    def __call__(self, scenario_s: float, duration_s: float) -> None:
        if not self.enabled or duration_s <= 0:
            return
        frac = max(0.0, min(1.0, scenario_s / duration_s))
        wall = time.monotonic() - self.t0
        if self.tty:
            bar = "#" * int(24 * frac) + "-" * (24 - int(24 * frac))
            self.stream.write(f"\r{self.label} [{bar}] {scenario_s:5.1f}/{duration_s:g} s, {wall:4.0f} s wall ")
            self.stream.flush()
            self._drawn = True
        elif wall >= self.PLAIN_AFTER_S and int(10 * frac) != self._tenth:
            self._tenth = int(10 * frac)
            self.stream.write(f"{self.label}: {scenario_s:.1f}/{duration_s:g} s of scenario time, {wall:.0f} s wall\n")
            self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty and self._drawn:
            self.stream.write("\r" + " " * 72 + "\r")
            self.stream.flush()
            self._drawn = False


def _sweep(args: argparse.Namespace, opts, name: str, seeds: list[int]) -> int:
    import functools

    out = args.out or default_sweep_csv(str(args.scenario or DEFAULT_SCENARIO), args.seeds, args.hil,
                                        args.duration, args.controller)
    meta = sweep_meta(scenario=name, duration_s=args.duration if args.duration is not None else "scenario",
                      boards="hil" if args.hil else "emulated", clock="virtual",
                      faults=" ".join(sorted(f"{f.kind}@{f.at_s:g}={f.value:g}{'+driving' if f.when_driving else ''}"
                                             for f in opts.faults)) or "none",
                      daemon_config=str(args.daemon_config or "default"), controller=args.controller)
    try:
        res = run_sweep(functools.partial(run_seed, opts), seeds, out, jobs=args.jobs or 1, meta=meta,
                        dask=args.dask, code_change=args.code_change)
    except SweepError as exc:
        print(f"eeec bench: {exc}", file=sys.stderr)
        return 2
    agg = res.aggregate()
    if args.json:
        print(json.dumps({"csv": str(res.csv_path), **agg}))
    else:
        print(f"sweep         {name}, {len(res.seeds)} seeds ({res.skipped} resumed, {res.ran} run now)")
        print(format_aggregate(agg))
        print(f"rows          {res.csv_path}")
    if res.interrupted:
        return EXIT_INTERRUPTED
    return 1 if res.errors else 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("bench", help=commands.BENCH.help,
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", nargs="?", help=f"scenario name or TOML path (default: {DEFAULT_SCENARIO})")
    p.add_argument("--hil", action="store_true", help="run the real firmware ELFs in simavr")
    p.add_argument("--realtime", action="store_true",
                   help="wall clock, daemon subprocess on ptys (default: virtual time, lockstep)")
    p.add_argument("--seed", type=int, help="scenario seed (default: the file's)")
    p.add_argument("--seeds", metavar="A-B[,C...]", help="sweep these seeds (e.g. 1-1000): one CSV row each")
    add_executor_arguments(p, jobs_help="worker processes of a sweep (default 1)")
    p.add_argument("--duration", type=number("--duration", 0.0, lo_open=True), metavar="S", help="scenario seconds (default: the file's)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--out", metavar="PATH", help="output directory (log, truth, summary.json, plots); "
                                                 "for a sweep, the CSV file")
    p.add_argument("--daemon-config", metavar="FILE", help="daemon config TOML (eeec run --config)")
    p.add_argument("--controller", default="eeec", type=controller_arg, metavar="NAME[:FILE]", help=controller_help())
    p.add_argument("--fault", action="append", type=_fault, metavar="KIND@S[=V]",
                   help="inject a fault at scenario time S (repeatable); append +driving to wait until the "
                        "motor board is driving. Kinds: " + "; ".join(f"{k}: {v}" for k, v in FAULTS.items()))
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--mcap", action="store_true",
                   help="also write run.mcap for Foxglove (as the run goes, then with the truth)")
    p.add_argument("--list", action="store_true", help="list the shipped scenarios with their descriptions and exit")
    p.add_argument("--ui", nargs="?", const="", default=None, metavar="HOST:PORT",
                   help="with --realtime: the daemon serves the live view (default 127.0.0.1:8765)")
    p.add_argument("--ui-allow-remote", action="store_true",
                   help="allow --ui on an address other than the loopback (a token is printed and required)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=main)
