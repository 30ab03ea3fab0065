"""`python -m sim_bench.compiled_cli build|status`: the compiled copies of the bench's hot modules
(sim_bench.compiled). `build` never fails the caller: without Cython or a C compiler it says so and
the bench runs interpreted (scripts/setup runs it)."""
from __future__ import annotations

import argparse
import sys

from sim_bench import compiled


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sim_bench.compiled_cli", description=__doc__.splitlines()[0])
    ap.add_argument("action", choices=("build", "status"))
    ap.add_argument("--jobs", type=int, default=2, help="parallel C compiles (default 2)")
    args = ap.parse_args(argv)
    where = compiled.compiled_dir()
    if args.action == "status":
        for name, state in compiled.status().items():
            print(f"{name:32s} {state}")
        return 0
    try:
        built = compiled.build(where, jobs=args.jobs)
    except compiled.CompileError as exc:
        print(f"sim_bench: not compiled ({exc}): the bench runs interpreted, with the same bytes, slower",
              flush=True)
        return 0
    missing = sorted(set(compiled.MODULES) - set(built))
    print(f"sim_bench: {len(built)} of {len(compiled.MODULES)} hot modules compiled into {where}"
          + (f"; interpreted: {', '.join(missing)}" if missing else ""), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
