"""`eeec sumo`: our controllers driving vehicles inside SUMO traffic (docs/traffic.md).

    eeec sumo                                   # the default: Sugiyama's ring, half the vehicles EEEC
    eeec sumo highway --penetration 0.25 --v2v  # one run; summary, trajectories and plots under runs/
    eeec sumo platoon --controller sumo:CACC    # SUMO's own CACC as the controlled vehicles
    eeec sumo type2                             # Table 7 in SUMO against the NetLogo re-implementation
    eeec sumo --report docs/traffic.md --jobs 2 # the whole study and its page
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from eeec.argtypes import number, whole_number
from sim_bench import commands
from sim_bench.campaign import CampaignError
from sim_bench.campaign.provenance import ProvenanceError

from . import type2
from .cosim import RunOptions, run
from .expression import ChannelError, ChannelParams
from .fleet import controller_names
from .profiles import ProfileError, load_profile, profile_names
from .readme import readme_row, update_readme
from .report import write_report
from .run_files import write_run
from .scenarios import ScenarioError, load_scenario, scenario_names
from .suite import TRAFFIC_SCENARIOS, plan, rows_provenance, run_suite
from .sumo_backend import SumoFailed, SumoMissing

DEFAULT_SCENARIO = "ring"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("sumo", help=commands.SUMO.help,
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", nargs="?", help=f"scenario name or TOML file (default: {DEFAULT_SCENARIO})")
    p.add_argument("--controller", default="eeec", metavar="NAME",
                   help=f"what drives the controlled vehicles: {', '.join(controller_names())} (default eeec)")
    p.add_argument("--penetration", type=number("--penetration", 0.0, 1.0), metavar="P",
                   help="share of the vehicles that are ours, 0-1 (default: 0.5 where the scenario sweeps it)")
    p.add_argument("--seed", type=whole_number("--seed", 0), default=1)
    p.add_argument("--duration", type=number("--duration", 0.0, lo_open=True), metavar="S", help="seconds (default: the scenario's)")
    p.add_argument("--v2v", action=argparse.BooleanOptionalAction, default=None,
                   help="fear expression between EEEC vehicles (default: the scenario's [v2v] enabled, off)")
    p.add_argument("--v2v-latency", type=number("--v2v-latency", 0.0, lo_open=True), metavar="S")
    p.add_argument("--v2v-loss", type=number("--v2v-loss", 0.0, 1.0), metavar="P")
    p.add_argument("--backend", choices=("auto", "libsumo", "traci"), default="auto",
                   help="libsumo in-process (fast) or TraCI to a SUMO process (default auto: libsumo if installed)")
    p.add_argument("--gui", action="store_true", help="watch it in sumo-gui (needs a display; uses TraCI)")
    p.add_argument("--out", metavar="DIR", help="output directory (default runs/sumo-<scenario>-<controller>-...)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--list", action="store_true", help="list the shipped scenarios and profiles, and exit")
    p.add_argument("--report", metavar="FILE.md", help="run the whole study and write its page (docs/traffic.md)")
    p.add_argument("--seeds", type=whole_number("--seeds", 1), metavar="N",
                   help="--report: seeds per row (default: each scenario's)")
    p.add_argument("--jobs", type=whole_number("--jobs", 1), default=1, metavar="N", help="--report: worker processes")
    p.add_argument("--resume-other-code", dest="code_change", action="store_const", const="resume",
                   default="refuse", help="--report: resume a journal written by other code instead of refusing it "
                                          "(its rows are kept: the page refuses rows of two versions of the code)")
    p.add_argument("--only", metavar="A,B", help="--report: only these scenarios")
    p.add_argument("--readme", metavar="README.md",
                   help="--report: also replace the README's traffic row with one made from the same rows")
    p.set_defaults(func=main)


def _progress(quiet: bool):
    if quiet:
        return None
    tty = sys.stderr.isatty()
    last = [0.0]

    def show(t: float, total: float) -> None:
        now = time.monotonic()
        if tty:
            sys.stderr.write(f"\r  t = {t:6.1f} / {total:g} s")
            sys.stderr.flush()
        elif now - last[0] > 10.0:
            sys.stderr.write(f"  t = {t:.0f} / {total:g} s\n")
            last[0] = now
    return show


def _print_summary(s: dict) -> None:
    print(f"{s['scenario']} ({s['profile']}), {s['controller']} at {100 * s['penetration']:.0f} % "
          f"({s['controlled']} of {s['vehicles']} vehicles), seed {s['seed']}, {s['duration_s']:g} s, "
          f"V2V {'on' if s['v2v'] else 'off'}, {s['backend']}")
    print(f"  collisions {s['collisions']} (ours behind: {s['collisions_controlled']})")
    print(f"  throughput {s['throughput_veh_h']:.0f} veh/h, mean speed {s['mean_speed_mps']:.2f} m/s, "
          f"speed sd {s['speed_var_m2ps2'] ** 0.5:.2f} m/s, stop-and-go {s['stops_per_veh_h']:.1f} per veh-h")
    for key, who in (("min_ttc_controlled_s", "ours"), ("min_ttc_human_s", "humans")):
        q = s[key]
        if q["n"]:
            print(f"  min TTC, {who}: p5 {q['p5']:.2f} s, median {q['p50']:.2f} s, lowest {q['min']:.2f} s "
                  f"({q['n']} vehicles)")
    if "platoon" in s:
        pl = s["platoon"]
        print(f"  platoon: leader drop {pl['leader_drop_mps']:.2f} m/s, drops "
              + ", ".join(f"{d:.2f}" for d in pl["drops_mps"])
              + f"; amplification {pl['amplification_last']:.2f}, max step ratio {pl['max_step_ratio']:.2f}")
    if "v2v_counters" in s:
        c = s["v2v_counters"]
        print(f"  V2V: sent {c['sent']}, lost {c['lost']}, accepted {c['rx_accepted']}, dropped malformed "
              f"{c['rx_malformed']}, unknown sender {c['rx_unknown_sender']}, duplicate {c['rx_duplicate']}")


def _list() -> int:
    print("scenarios:")
    for n in scenario_names():
        sc = load_scenario(n)
        print(f"  {n:<12} {sc.description}")
    print("profiles:")
    for n in profile_names():
        print(f"  {n:<12} {load_profile(n).description}")
    return 0


def _type2(sc, args) -> int:
    t2 = type2.study(sc.reps, sc.seeds, sc.setups, backend=args.backend)
    rows, closed = t2["compare"], t2["closed_loop"]
    if args.json:
        print(json.dumps({"compare": rows, "closed_loop": closed}, default=float))
        return 0
    print("Type 2 in SUMO against the NetLogo re-implementation (same seeds):")
    for r in rows:
        print(f"  {r['rule']:>7} setup {r['setup']}: max |d distance| {r['max_abs_distance_patches']:.4f} patches, "
              f"max |d fear| {r['max_abs_fear']:.4f}, collisions {r['netlogo_collisions']} / {r['sumo_collisions']}")
    print("EEEC driving the bullet (passenger profile):")
    for s in sc.setups:
        rs = [r for r in closed if r["setup"] == s]
        print(f"  setup {s}: {sum(r['collisions'] for r in rs)} collisions in {len(rs)} runs, min gap "
              f"{min((r['min_gap_m'] for r in rs if r['min_gap_m'] is not None), default=float('nan')):.1f} m")
    return 0


def _report(args) -> int:
    md = Path(args.report)
    out = Path(args.out) if args.out else md.with_suffix("")
    names = tuple(args.only.split(",")) if args.only else TRAFFIC_SCENARIOS + ("platoon", "type2")
    for n in names:
        try:
            load_scenario(n)
        except ScenarioError as exc:
            print(f"eeec sumo: --only: {exc}", file=sys.stderr)
            return 2
    t0 = time.monotonic()
    tasks = plan(args.seeds, tuple(n for n in names if n != "type2"))

    try:
        rows = run_suite(out, tasks, jobs=args.jobs, duration=args.duration, code_change=args.code_change,
                         progress_label=None if args.quiet else "sumo")
    except CampaignError as exc:
        print(f"eeec sumo: {exc}", file=sys.stderr)
        return 2
    t2: dict = {}
    if "type2" in names:
        sc = load_scenario("type2")
        t2 = type2.study_kept(out / "type2.json", args.seeds or sc.reps, args.seeds or sc.seeds, sc.setups,
                              backend=args.backend)
    cmd = "eeec sumo " + " ".join(sys.argv[2:]) if len(sys.argv) > 2 else "eeec sumo --report"
    try:
        prov = rows_provenance(out, tasks, t2)
    except ProvenanceError as exc:     # rows of two versions of the code: no page of them
        print(f"eeec sumo: {exc}", file=sys.stderr)
        return 2
    write_report(rows, t2, md, out, cmd, time.monotonic() - t0, prov=prov)
    if args.readme:
        try:
            update_readme(Path(args.readme), readme_row(rows, t2, args.jobs))
        except (OSError, ValueError) as exc:
            print(f"eeec sumo: --readme: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {args.readme}'s traffic row")
    print(f"wrote {md} ({len(rows)} runs)")
    return 0


def main(args: argparse.Namespace) -> int:
    try:
        if args.list:
            return _list()
        if args.report:
            return _report(args)
        sc = load_scenario(args.scenario or DEFAULT_SCENARIO)
        if sc.kind == "type2":
            return _type2(sc, args)
        if args.controller not in controller_names():
            print(f"eeec sumo: --controller {args.controller!r}: unknown in traffic "
                  f"(known: {', '.join(controller_names())})", file=sys.stderr)
            return 2
        pen = args.penetration
        if pen is None:
            pen = 0.5 if 0.5 in sc.penetrations or len(sc.penetrations) > 2 else max(sc.penetrations)
        v2v = dict(sc.v2v)
        if args.v2v is not None:
            v2v["enabled"] = args.v2v
        if args.v2v_latency is not None:
            v2v["latency_s"] = args.v2v_latency
        if args.v2v_loss is not None:
            v2v["loss"] = args.v2v_loss
        channel = ChannelParams.from_dict(v2v)
        if channel.enabled and args.controller != "eeec":
            print(f"eeec sumo: --v2v: only EEEC vehicles express fear (controller {args.controller!r})",
                  file=sys.stderr)
            return 2
        prog = _progress(args.quiet or args.json)
        res = run(sc, RunOptions(controller=args.controller, penetration=pen, seed=args.seed, v2v=channel,
                                 backend=args.backend, gui=args.gui, duration_s=args.duration, progress=prog))
        if prog is not None and sys.stderr.isatty():
            sys.stderr.write("\n")
        out = Path(args.out) if args.out else Path("runs") / (
            f"sumo-{sc.name}-{args.controller.replace(':', '-')}-p{pen:g}-s{args.seed}" + ("-v2v" if channel.enabled
                                                                                            else ""))
        write_run(out, res, plots=not args.no_plots)
        if args.json:
            print(json.dumps(res.summary, default=float))
        else:
            _print_summary(res.summary)
            print(f"  written to {out}/")
        return 0
    except (ScenarioError, ProfileError, ChannelError) as exc:
        print(f"eeec sumo: {exc}", file=sys.stderr)
        return 2
    except SumoMissing as exc:
        print(f"eeec sumo: {exc}", file=sys.stderr)
        return 3
    except SumoFailed as exc:
        print(f"eeec sumo: {exc}", file=sys.stderr)
        return 4
    except KeyboardInterrupt:
        print("eeec sumo: interrupted", file=sys.stderr)
        return 130
