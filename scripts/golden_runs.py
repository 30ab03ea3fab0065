"""Golden runs: a few representative `eeec` runs, their outputs byte for byte, to show that a
restructuring changed no behaviour (issue 24, part 7).

    .venv/bin/python scripts/golden_runs.py record DIR      # run them, keep the masked outputs in DIR
    .venv/bin/python scripts/golden_runs.py check DIR       # run them again, compare with DIR
    .venv/bin/python scripts/golden_runs.py diff A B        # compare two recorded folders

Record on the tree before the change, check on the tree after it. Each run's stdout and every
file it writes are kept; what differs from run to run by design is masked first: the build id
(the commit: the emulated boards report it, pages name it), wall times, the output folder, a
campaign journal's code fingerprint and clock times.
PNG plots and gzip files are compared by content (gzip's header holds a time stamp). Exit
status 0 when every output is identical, 1 otherwise (the differing files are listed).
"""
from __future__ import annotations

import argparse
import difflib
import gzip
import hashlib
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile

REPO = pathlib.Path(__file__).resolve().parents[1]

# name -> arguments of `eeec`; "{out}" is the run's own output folder
RUNS: dict[str, list[str]] = {
    "bench-default": ["bench", "--json", "--no-plots", "--quiet", "--out", "{out}"],
    "bench-default-text": ["bench", "--no-plots", "--quiet", "--out", "{out}"],
    "bench-fault": ["bench", "stationary_hazard_10m", "--seed", "3", "--fault", "corrupt@1.5=0.02",
                    "--fault", "sonar_dead@4", "--quiet", "--out", "{out}"],
    "bench-sweep": ["bench", "pedestrian", "--seeds", "1-3", "--jobs", "2", "--duration", "8", "--quiet",
                    "--out", "{out}/sweep.csv"],
    "experiment-type1": ["experiment", "type1", "--jobs", "1", "--no-progress", "--out", "{out}"],
    "experiment-type3a": ["experiment", "type3a", "--reps", "1", "--jobs", "2", "--no-progress", "--out", "{out}"],
    "compare-2seeds": ["compare", "--seeds", "1-2", "--controllers", "eeec,idm", "--scenarios", "6a_hazard,6c_pedestrian",
                       "--jobs", "2", "--quiet", "--out", "{out}"],
    "faults-small": ["faults", "--seeds", "1-1", "--kinds", "corrupt,sonar_dead", "--scenarios", "stationary_hazard_10m",
                     "--hil-probes", "0", "--hil-seeds", "0", "--no-variants", "--misconfig-seeds", "0",
                     "--envelope", "on", "--jobs", "2", "--quiet", "--out", "{out}"],
    "sumo-ring": ["sumo", "ring", "--duration", "180", "--seed", "2", "--no-plots", "--quiet", "--out", "{out}"],
    # the co-simulation's other paths: aggressive brakes and V2V, a scripted leader and a baseline per
    # vehicle, SUMO's own model driving ours, TraCI instead of libsumo
    "sumo-highway-v2v": ["sumo", "highway", "--duration", "240", "--seed", "3", "--v2v", "--no-plots", "--quiet",
                         "--out", "{out}"],
    "sumo-platoon-acc": ["sumo", "platoon", "--controller", "acc", "--seed", "4", "--no-plots", "--quiet",
                         "--out", "{out}"],
    "sumo-ring-sumo-acc": ["sumo", "ring", "--controller", "sumo:ACC", "--duration", "120", "--seed", "5",
                           "--no-plots", "--quiet", "--out", "{out}"],
    "sumo-ring-traci": ["sumo", "ring_idm", "--controller", "idm", "--duration", "60", "--seed", "6", "--backend",
                        "traci", "--no-plots", "--quiet", "--out", "{out}"],
    "approach": ["approach", "--every", "0.5"],
}

_WALL = [
    (re.compile(r'("wall_s"|"elapsed_s"|"cpus"): [0-9.]+'), r"\1: <wall>"),
    (re.compile(r"\b\d+(\.\d+)? s ->"), "<wall> s ->"),
    (re.compile(r"\(\d+ s wall, "), "(<wall> s wall, "),
    (re.compile(r"\b\d+(\.\d+)? (s|min) wall\b"), r"<wall> \2 wall"),
    (re.compile(r"errors, \d+(\.\d+)? min"), "errors, <wall> min"),
    (re.compile(r"^(Wall time:|Measured here:).*$", re.M), r"\1 <wall>"),
    # a campaign journal's header and session records: the code's fingerprint, the commit, the clock
    (re.compile(r'"fingerprint": "sha256:[0-9a-f]+"'), '"fingerprint": "<fingerprint>"'),
    (re.compile(r'"commit": "[^"]*"'), '"commit": "<commit>"'),
    (re.compile(r'"(created|at)": "[0-9T:.+-]+Z?"'), r'"\1": "<time>"'),
    # TraCI's own lines while a loaded machine's SUMO process is still starting
    (re.compile(r"^ Retrying in \d+ seconds\n|^Could not connect to TraCI server at .*\n", re.M), ""),
]


def _commit() -> tuple[str, str]:
    out = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True, check=True)
    full = out.stdout.strip()
    return full, full[:8]


def mask(text: str, out_dir: str, commit: tuple[str, str]) -> str:
    """The text with what differs by design replaced by a fixed token."""
    full, short = commit
    text = text.replace(out_dir, "<out>")
    text = re.sub(r"\bbuild [0-9a-f]{8}\b", "build <build-id>", text)   # the boards' Identify, of any tree
    text = text.replace(full, "<commit>").replace(short, "<commit>")
    build_id = int(short, 16)
    text = re.sub(rf"\b{build_id}\b", "<build-id>", text)
    for rx, repl in _WALL:
        text = rx.sub(repl, text)
    return text


def _rows_sorted(text: str) -> str:
    """Rows in a fixed order: worker processes finish them in any order (the header stays first)."""
    lines = text.splitlines(keepends=True)
    head = 0
    while head < len(lines) and lines[head].startswith("#"):
        head += 1
    head = min(head + 1, len(lines))
    return "".join(lines[:head] + sorted(lines[head:]))


def _kept(path: pathlib.Path, out_dir: str, commit: tuple[str, str]) -> bytes:
    data = path.read_bytes()
    if path.suffix == ".gz":
        data = gzip.decompress(data)
    if path.suffix == ".png":
        return hashlib.sha256(data).hexdigest().encode() + b"\n"
    try:
        text = mask(data.decode(), out_dir, commit)
        if path.name.endswith((".csv", ".csv.gz", ".jsonl")):
            text = _rows_sorted(text)
        return text.encode()
    except UnicodeDecodeError:
        return hashlib.sha256(data).hexdigest().encode() + b"\n"


def record(dest: pathlib.Path, eeec: str, only: list[str] | None) -> None:
    commit = _commit()
    dest.mkdir(parents=True, exist_ok=True)
    for name, argv in RUNS.items():
        if only and name not in only:
            continue
        with tempfile.TemporaryDirectory(prefix="golden-") as tmp:
            out = str(pathlib.Path(tmp) / "out")
            pathlib.Path(out).mkdir()
            cmd = [eeec] + [a.replace("{out}", out) for a in argv]
            # from the repository, as a user runs it (pages name the commit of the working directory)
            res = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=1800)
            keep = dest / name
            if keep.exists():
                shutil.rmtree(keep)
            keep.mkdir()
            (keep / "_stdout").write_text(mask(res.stdout, out, commit))
            (keep / "_exit").write_text(f"{res.returncode}\n")
            for f in sorted(pathlib.Path(out).rglob("*")):
                if f.is_file():
                    target = keep / f.relative_to(out)
                    target.parent.mkdir(parents=True, exist_ok=True)
                    target.write_bytes(_kept(f, out, commit))
            print(f"{name}: exit {res.returncode}, {sum(1 for _ in keep.rglob('*') if _.is_file())} files", flush=True)


def diff(a: pathlib.Path, b: pathlib.Path) -> int:
    names_a = {p.relative_to(a) for p in a.rglob("*") if p.is_file()}
    names_b = {p.relative_to(b) for p in b.rglob("*") if p.is_file()}
    bad = 0
    for rel in sorted(names_a | names_b):
        if rel not in names_a or rel not in names_b:
            print(f"only in {'A' if rel in names_a else 'B'}: {rel}")
            bad += 1
            continue
        da, db = (a / rel).read_bytes(), (b / rel).read_bytes()
        if da != db:
            bad += 1
            print(f"differs: {rel}")
            try:
                lines = list(difflib.unified_diff(da.decode().splitlines(), db.decode().splitlines(), lineterm="", n=0))
                print("\n".join(lines[:20]))
            except UnicodeDecodeError:
                pass
    print(f"{len(names_a | names_b)} files, {bad} differ" if bad else f"{len(names_a)} files, all identical")
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("action", choices=["record", "check", "diff"])
    p.add_argument("dirs", nargs="+", type=pathlib.Path)
    p.add_argument("--eeec", default=str(REPO / ".venv" / "bin" / "eeec"), help="the eeec command to run")
    p.add_argument("--only", default="", help="comma-separated run names (default: all)")
    args = p.parse_args(argv)
    only = [s for s in args.only.split(",") if s] or None
    if args.action == "record":
        record(args.dirs[0], args.eeec, only)
        return 0
    if args.action == "diff":
        return diff(args.dirs[0], args.dirs[1])
    with tempfile.TemporaryDirectory(prefix="golden-check-") as tmp:
        now = pathlib.Path(tmp)
        record(now, args.eeec, only)
        ref = args.dirs[0]
        if only:  # compare just the runs made
            ref_tmp = pathlib.Path(tmp + "-ref")
            for n in only:
                shutil.copytree(ref / n, ref_tmp / n)
            try:
                return diff(ref_tmp, now)
            finally:
                shutil.rmtree(ref_tmp)
        return diff(ref, now)


if __name__ == "__main__":
    sys.exit(main())
