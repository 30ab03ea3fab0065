"""`eeec config show`: the effective daemon and controller configuration, and where each value came from.

    eeec config show [--config FILE] [--controller NAME[:FILE]] [--agent-config FILE] [--model FILE] [--json]

Takes the same options as `eeec run` and prints every value the daemon and the
controller would run with. Sources: `default` (built into eeec), the shipped
file a value comes from (the EEEC agent's default_config.toml, a baseline's
data/*.toml), or the file given on the command line. Board settings not set in
the daemon config are the boards' own defaults (`eeec run --check` reads them
off the boards).
"""
from __future__ import annotations

import argparse
import json
import sys

from eeec.controller_registry import ControllerError, controller_arg, controller_help
from eeec.daemon.config import ConfigError
from eeec.effective_config import controller_rows, daemon_rows


def show(args: argparse.Namespace) -> int:
    try:
        drows = daemon_rows(args.config)
        crows, notes = controller_rows(args.controller, args.agent_config, args.model)
    except (ConfigError, ControllerError, ValueError, OSError) as exc:
        print(f"eeec config show: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps({"daemon": drows, "controller": crows, "notes": notes}, default=str))
        return 0
    print(f"# daemon config ({args.config or 'defaults'}); board settings not listed are the boards' own defaults")
    width = max(len(r["key"]) for r in drows + crows)
    for r in drows:
        print(f"{r['key']:<{width}}  {r['value']!s:<16}  {r['source']}")
    print()
    for n in notes:
        print(f"# {n}")
    for r in crows:
        print(f"{r['key']:<{width}}  {r['value']!s:<16}  {r['source']}")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("config", help="show the effective configuration and where each value came from",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="config_command", required=True)
    s = sub.add_parser("show", help="print the effective daemon and controller configuration with sources")
    s.add_argument("--config", metavar="FILE", help="daemon config TOML (as eeec run --config)")
    s.add_argument("--controller", default="eeec", type=controller_arg, metavar="NAME[:FILE]", help=controller_help())
    s.add_argument("--agent-config", metavar="FILE", help="amygdala config TOML (as eeec run --agent-config)")
    s.add_argument("--model", metavar="FILE", help="fuzzy model TOML (as eeec run --model)")
    s.add_argument("--json", action="store_true", help="one JSON object")
    s.set_defaults(func=show)
