"""The `eeec` command: one sub-command per module, each registering its own parser."""
from __future__ import annotations

import argparse
import importlib
import sys

# name -> module defining `add_parser(subparsers)`; each sets `func` on its parser.
COMMANDS = {
    "fis": "eeec.fuzzy.cli",
    "approach": "eeec.agent_cli",
    "run": "eeec.daemon.cli",
    "boards": "eeec.daemon.boards_cli",
    "plot": "eeec.plot",
    "bench": "sim_bench.cli",
    "experiment": "eeec.experiments.cli",
    "compare": "sim_bench.compare_cli",
    "faults": "sim_bench.faults_cli",
    "sumo": "sim_bench.traffic.cli",
    "v2v": "eeec.v2v.cli",
    "view": "eeec.ui.cli",
    "export": "eeec.export_cli",
    "flash": "eeec.flash_cli",
    "config": "eeec.config_cli",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="eeec", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, modname in COMMANDS.items():
        importlib.import_module(modname).add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
