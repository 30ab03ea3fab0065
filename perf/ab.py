"""A/B speed of the virtual-time bench: this tree against another commit, on one or more
interpreters, runs interleaved so that the host's drift hits every variant alike.

    .venv/bin/python perf/ab.py [--rev REV] [--python PY ...] [--runs N] [--hil [--own-firmware]] [--duration S]
                                [--markdown]

Each run is one whole process, as a user starts it: `python -m eeec.cli bench leader_aggressive
--seed 1 --no-plots` (the default 60 s scenario, virtual time, emulated boards; `--hil`: both ELFs
in simavr), interpreter start-up and imports included. Two figures per run, both from the outside:
its wall time, and its CPU time (user + system of the process and its children, from wait4):
on a shared host the wall time carries everyone else's load, the CPU time much less of it, so
"x real time per core" is scenario seconds per CPU second. Variants are every (interpreter, tree)
pair: the working tree and a `git worktree` of REV (default main). An interpreter needs the
project's dependencies (a venv's python; PYTHONPATH selects the tree). Both trees run this tree's
firmware (ELFs, native library, harness), unless `--own-firmware`: then each tree runs its own,
built in it first (EEEC_SOURCE_ROOT), to compare a firmware change in the HIL.

Prints each variant's best and median, and every figure as a ratio against the first variant
(REV on the first interpreter: the current code), best against best; `--markdown` also prints
them as the table docs/performance.md quotes. A figure, not a test.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
SCENARIO = "leader_aggressive"


def one_run(py: str, tree: pathlib.Path, out: pathlib.Path, env: dict[str, str], hil: bool,
            duration: float | None) -> tuple[float, float, float]:
    """(wall s, CPU s, scenario s) of one whole `eeec bench` process."""
    cmd = [py, "-m", "eeec.cli", "bench", SCENARIO, "--seed", "1", "--out", str(out), "--no-plots"]
    if hil:
        cmd.append("--hil")
    if duration is not None:
        cmd += ["--duration", f"{duration:g}"]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=out.parent, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
    if proc.returncode:
        raise RuntimeError(f"{' '.join(cmd)} (PYTHONPATH {env['PYTHONPATH']}): exit {proc.returncode}\n{err[-2000:]}")
    summary = json.loads((out / "summary.json").read_text())
    # the harness processes (HIL) are the bench's children: wait4 counts what they used once they exited
    return wall, usage.ru_utime + usage.ru_stime, float(summary["duration_s"])


def build(tree: pathlib.Path, hil: bool) -> None:
    """The native logic library of `tree`; with `hil` its ELFs and the simavr harness too."""
    subprocess.run(["make", "-s", "-C", str(tree / "firmware"), "native-lib"], check=True)
    if hil:
        subprocess.run(["make", "-s", "-C", str(tree / "firmware")], check=True)
        subprocess.run(["make", "-s", "-C", str(tree / "sim_bench" / "harness")], check=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rev", default="main", help="the commit to compare with (default main)")
    ap.add_argument("--python", action="append", default=None, metavar="PY",
                    help="an interpreter with the dependencies (repeatable; default this one)")
    ap.add_argument("--runs", type=int, default=5, help="runs of each variant (default 5)")
    ap.add_argument("--hil", action="store_true", help="both firmware ELFs in simavr instead of the emulations")
    ap.add_argument("--duration", type=float, default=None, help="scenario seconds (default the scenario's, 60)")
    ap.add_argument("--own-firmware", action="store_true",
                    help="each tree runs its own firmware, native library and harness (default: this tree's)")
    ap.add_argument("--markdown", action="store_true", help="also print the figures as a Markdown table")
    args = ap.parse_args(argv)
    # absolute, not resolved: a venv's python is a symlink that must stay the venv's
    pythons = [os.path.abspath(py) for py in (args.python or [sys.executable])]
    lib = REPO / "firmware" / "build" / "native" / "libeeec_fw_logic.so"
    build(REPO, args.hil)
    with tempfile.TemporaryDirectory(prefix="eeec-ab-") as tmp:
        other = pathlib.Path(tmp) / "rev"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "-q", str(other), args.rev],
                       check=True)
        try:
            trees = {args.rev: other, "this tree": REPO}
            if args.own_firmware:
                build(other, args.hil)
            variants = {f"{py} | {name}": (py, tree) for py in pythons for name, tree in trees.items()}
            walls: dict[str, list[float]] = {k: [] for k in variants}
            cpus: dict[str, list[float]] = {k: [] for k in variants}
            sim_s = 0.0
            for i in range(args.runs):
                for key, (py, tree) in variants.items():
                    # both trees use this tree's firmware (library, ELFs, harness): the firmware is not
                    # what is compared
                    fw = tree if args.own_firmware else REPO
                    env = {"PYTHONPATH": f"{tree}/host:{tree}", "PATH": "/usr/bin:/bin",
                           "EEEC_FW_LOGIC_LIB": str(fw / lib.relative_to(REPO)),
                           "EEEC_SOURCE_ROOT": str(fw), "HOME": os.environ.get("HOME", "/tmp")}
                    out = pathlib.Path(tmp) / f"run-{i}-{len(walls[key])}-{abs(hash(key))}"
                    try:
                        wall, cpu, sim_s = one_run(py, tree, out, env, args.hil, args.duration)
                    except RuntimeError as exc:
                        print(f"{key}: failed\n{exc}", file=sys.stderr)
                        return 1
                    walls[key].append(wall)
                    cpus[key].append(cpu)
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(other)], check=False)
    what = "HIL (both ELFs in simavr)" if args.hil else "emulated boards"
    if args.own_firmware:
        what += ", each tree's own firmware"
    print(f"{SCENARIO} seed 1, {sim_s:g} s, {what}, whole process (start-up included), {args.runs} interleaved runs "
          f"of each; load {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs at the end")
    first = next(iter(walls))
    # the spread: every run's CPU time, and each round's ratio (the first variant's CPU time over
    # this one's, run next to it)
    for key in list(walls)[1:]:
        r = sorted(a / b for a, b in zip(cpus[first], cpus[key]))
        quart = statistics.quantiles(r, n=4) if len(r) >= 4 else None
        print(f"{key}: CPU ratio to the first round by round: median {statistics.median(r):.3f}, range "
              f"{r[0]:.3f}-{r[-1]:.3f}" + (f", quartiles {quart[0]:.3f}-{quart[2]:.3f}" if quart else "")
              + f"; CPU s per run {', '.join(f'{x:.2f}' for x in cpus[key])} (the first: "
              f"{', '.join(f'{x:.2f}' for x in cpus[first])})")
    for key in walls:
        w, c = walls[key], cpus[key]
        print(f"{key}:\n  wall best {min(w):.2f} s = {sim_s / min(w):.1f}x real time, median {statistics.median(w):.2f} s "
              f"({', '.join(f'{x:.2f}' for x in w)}); ratio to the first {min(walls[first]) / min(w):.2f}\n"
              f"  CPU  best {min(c):.2f} s = {sim_s / min(c):.1f}x real time per core, median {statistics.median(c):.2f} s; "
              f"ratio to the first {min(cpus[first]) / min(c):.2f}")
    if args.markdown:
        print(f"\n| variant ({sim_s:g} s, {args.runs} interleaved runs) | CPU best, s | x real time per core | "
              "CPU ratio | CPU median, s | wall best, s | wall ratio |")
        print("|---|---|---|---|---|---|---|")
        for key in walls:
            w, c = walls[key], cpus[key]
            print(f"| {key.split(' | ', 1)[1]} | {min(c):.2f} | {sim_s / min(c):.1f}x | {min(cpus[first]) / min(c):.2f} | "
                  f"{statistics.median(c):.2f} | {min(w):.2f} | {min(walls[first]) / min(w):.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
