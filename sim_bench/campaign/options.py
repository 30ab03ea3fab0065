"""The command-line options every campaign shares: --jobs N, --dask ADDRESS, --resume-other-code.

A parser helper (argparse types and arguments), not a command: the campaigns' CLIs take it so
that none of them imports another CLI.
"""
from __future__ import annotations

import argparse

from eeec.argtypes import whole_number

from .executors import parse_dask
from .journal import CampaignError


def jobs_type(flag: str = "--jobs"):
    return whole_number(flag, 1, "the worker processes")


def dask_type(text: str) -> str:
    try:
        parse_dask(text)
    except CampaignError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text.strip()


def add_executor_arguments(p: argparse.ArgumentParser, jobs_default: int | None = None,
                           jobs_help: str = "worker processes on this machine (default: all cores)") -> None:
    """--jobs and --dask (one or the other) and --resume-other-code."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--jobs", type=jobs_type(), default=jobs_default, metavar="N", help=jobs_help)
    g.add_argument("--dask", type=dask_type, metavar="ADDRESS",
                   help="run on Dask distributed instead: local:N (a LocalCluster of N worker processes here) "
                        "or tcp://HOST:PORT (a running `dask scheduler` and its `dask worker`s; every worker "
                        "must run this commit). Needs the [dask] extra")
    p.add_argument("--resume-other-code", dest="code_change", action="store_const", const="resume",
                   default="refuse",
                   help="resume a journal written by other code (a changed source file) instead of refusing it; "
                        "its rows are kept, so no page is made of them with the new rows (a page's rows come "
                        "from one code)")
