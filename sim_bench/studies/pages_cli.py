"""`eeec pages`: every generated page of docs/ with the commit and code fingerprint its head names,
and whether the code behind it has changed since (sim_bench.studies.pages)."""
from __future__ import annotations

import argparse
import pathlib
import sys

from sim_bench import commands
from sim_bench.campaign.fingerprint import ROOT
from sim_bench.studies.pages import describe, status


def main(args: argparse.Namespace) -> int:
    root = pathlib.Path(args.root) if args.root else ROOT
    if not (root / "docs").is_dir():
        print(f"eeec pages: {root}: no docs/ folder (run it in a checkout of the repository, or give --root)",
              file=sys.stderr)
        return 2
    found = status(root)
    for s in found:
        print(describe(s, root))
    stale = [s for s in found if s.stale]
    print(f"{len(found) - len(stale)} of {len(found)} pages fresh" + (f", {len(stale)} stale" if stale else ""))
    return 1 if stale and args.check else 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("pages", help=commands.PAGES.help, description=__doc__)
    p.add_argument("--root", metavar="DIR", help="the repository (default: the one this code is in)")
    p.add_argument("--check", action="store_true", help="exit 1 when a page is stale or names no code")
    p.set_defaults(func=main)
