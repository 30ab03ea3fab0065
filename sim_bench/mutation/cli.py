"""python -m sim_bench.mutation {cpp,py,all,report}: mutation runs over the safety code (the runs
themselves: sim_bench.mutation.runs)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .runs import (DOC, MutationError, collect_py, merge_py, rerun_cpp_survivors, run_cpp, run_py, save,
                   write_report)


def _progress(r, i, n) -> None:
    print(f"[{i}/{n}] {r.status:8s} {r.mutant.id}", flush=True)


def _say(line: str) -> None:
    print(line, flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sim_bench.mutation", description=__doc__)
    ap.add_argument("what", choices=["cpp", "py", "py-collect", "py-merge", "all", "report"],
                    help="py-collect: save the results of a mutmut run stopped early (build/mutation/py); "
                         "py-merge: merge that run into --base with --runs (per function)")
    ap.add_argument("--base", type=Path, help="py-merge: the py.json the runs are merged into")
    ap.add_argument("--runs", type=Path, nargs="*", default=[],
                    help="py-merge: earlier partial runs (py.json or record lists), oldest first")
    ap.add_argument("--jobs", "-j", type=int, default=2, help="mutants run in parallel (default 2)")
    ap.add_argument("--files", nargs="*", help="C++ sources to mutate (default: the safety modules)")
    ap.add_argument("--survivors", action="store_true",
                    help="cpp: run again only the survivors of build/mutation/cpp.json (after adding tests)")
    ap.add_argument("--patterns", nargs="*", help="py: mutmut mutant-name globs to re-run (merged into py.json)")
    ap.add_argument("--doc", type=Path, default=DOC, help=f"report written by all/report (default {DOC})")
    a = ap.parse_args(argv)
    try:
        if a.what == "cpp" and a.survivors:
            print(save("cpp", rerun_cpp_survivors(a.jobs, _progress, _say)))
        elif a.what in ("cpp", "all"):
            print(save("cpp", run_cpp(a.jobs, a.files, _progress)))
        if a.what in ("py", "all"):
            print(save("py", run_py(a.jobs, a.patterns if a.what == "py" else None)))
        if a.what == "py-collect":
            print(save("py", collect_py(a.jobs)))
        if a.what == "py-merge":
            if a.base is None:
                raise SystemExit("py-merge needs --base PY_JSON")
            print(save("py", merge_py(a.base, a.runs, a.jobs)))
    except MutationError as exc:
        raise SystemExit(str(exc)) from None
    if a.what in ("all", "report"):
        write_report(a.doc)
        print(f"report -> {a.doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
