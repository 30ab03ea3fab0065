"""The mutation runs over the safety code, as `python -m sim_bench.mutation` starts them: run the
C++ or Python mutants (all, a few files or patterns, the survivors again), collect or merge a
mutmut run, keep the results in build/mutation/{cpp,py}.json and write the report page."""
from __future__ import annotations

import datetime as dt
import json
import subprocess
import time
from pathlib import Path
from typing import Callable

from sim_bench.campaign.fingerprint import fingerprint_now
from sim_bench.campaign.provenance import Provenance, ProvenanceError, combine

from . import cpp_run, py_run, report
from . import py_merge

REPO = Path(__file__).resolve().parents[2]
OUT = REPO / "build" / "mutation"
DOC = REPO / "docs" / "safety-mutation.md"


def commit_id() -> str:
    p = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short=12", "HEAD"], capture_output=True, text=True)
    dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip()
    return (p.stdout.strip() or "unknown") + ("+dirty" if dirty else "")


def fingerprint() -> str:
    """The fingerprint of what decides a mutant's fate: the safety code and the tests (scope "mutation")."""
    return fingerprint_now(REPO, "mutation")


def _meta(tool: str, tests: str, jobs: int, seconds: float, commit: str | None = None,
          fp: str | None = None) -> dict:
    return {"commit": commit or commit_id(), "when": dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "tool": tool, "tests": tests, "jobs": jobs, "seconds": round(seconds, 1), "fingerprint": fp or fingerprint()}


MIXED = "mixed"


def _joined(old: dict, fp: str) -> str:
    """A partial run's fingerprint merged into the results it updates: one code, or MIXED (no page)."""
    return fp if old.get("fingerprint") == fp else MIXED


def provenance_of(cpp: dict | None, py: dict | None, where: str) -> Provenance:
    """The one code behind the page's results; ProvenanceError when they are of two (a partial run
    or merge at other code, or the C++ and Python runs at different code): run `all` again."""
    parts = [(name, res) for name, res in (("cpp", cpp), ("py", py)) if res is not None]
    for name, res in parts:
        fp = res.get("fingerprint")
        if not fp or fp == MIXED:
            why = "names no code fingerprint" if not fp else "mixes results of two versions of the code"
            raise ProvenanceError(f"{where}: build/mutation/{name}.json {why} (commit {res.get('commit')}): "
                                  f"run `python -m sim_bench.mutation all` at one commit")
    return combine([(f"build/mutation/{name}.json", Provenance(str(res["commit"]), str(res["fingerprint"])))
                    for name, res in parts], where)


Progress = Callable[..., None]   # progress(result, i, n) after each mutant


class MutationError(ValueError):
    """A mutation run that cannot start (no earlier results to take survivors from...)."""


def run_cpp(jobs: int, files: list[str] | None, progress: Progress | None = None) -> dict:
    srcs = [REPO / f for f in files] if files else None
    commit, fp = commit_id(), fingerprint()   # the tree the mutants are listed from
    selected = cpp_run.list_mutants(srcs)
    t0 = time.monotonic()
    results = cpp_run.run(selected, jobs=jobs, progress=progress)
    res = _meta("own driver (sim_bench/mutation/cpp_mutants.py)", "native doctest suite firmware/test/test_logic (-O0)",
                jobs, time.monotonic() - t0, commit, fp)
    res["mutants"] = [r.as_dict() for r in results]
    old = load("cpp")
    if files and old is not None:
        # a partial run replaces the results of its files only; the rest keep their commit
        done = {m["path"] for m in res["mutants"]}
        res["mutants"] = [m for m in old["mutants"] if m["path"] not in done] + res["mutants"]
        res["commit"] = f"{old['commit']} ({', '.join(sorted(p.rsplit('/', 1)[-1] for p in done))} at {res['commit']})"
        res["seconds"] = old["seconds"]
        res["fingerprint"] = _joined(old, fp)
    return res


def rerun_cpp_survivors(jobs: int, progress: Progress | None = None,
                        say: Callable[[str], None] = lambda line: None) -> dict:
    """Runs again only the mutants that survived in build/mutation/cpp.json (after new tests):
    a killed mutant stays killed when tests are only added. Each must still be the same change
    of the same source line (else it is left as it was, and the count of those is printed)."""
    old = load("cpp")
    if old is None:
        raise MutationError("cpp --survivors: no build/mutation/cpp.json to take the survivors from")
    commit, fp = commit_id(), fingerprint()
    want = {m["id"]: m for m in old["mutants"] if m["status"] == "survived"}
    sources = {}
    selected = []
    for m in cpp_run.list_mutants(sorted({cpp_run.REPO / r["path"] for r in want.values()})):
        rec = want.get(m.id)
        if rec is None:
            continue
        src = sources.setdefault(m.path, (cpp_run.REPO / m.path).read_text())
        if m.mutated_line(src) == rec["mutated_line"]:
            selected.append(m)
    say(f"re-running {len(selected)} of {len(want)} survivors ({len(want) - len(selected)} no longer match the source)")
    results = {r.mutant.id: r.as_dict() for r in cpp_run.run(selected, jobs=jobs, progress=progress)}
    res = dict(old)
    res["mutants"] = [results.get(m["id"], m) for m in old["mutants"]]
    res["commit"] = f"{old['commit']} (its survivors re-run at {commit})"
    res["fingerprint"] = _joined(old, fp)
    return res


def run_py(jobs: int, patterns: list[str] | None = None) -> dict:
    t0 = time.monotonic()
    commit, fp = commit_id(), fingerprint()
    old = load("py") if patterns else None
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "py-commit.txt").write_text(commit)   # for py-collect, if this run is stopped
    recs = py_run.run(patterns=patterns, jobs=jobs)
    import importlib.metadata as md
    res = _meta(f"mutmut {md.version('mutmut')}", py_run.tests_label(), jobs, time.monotonic() - t0, commit, fp)
    res["mutants"] = recs
    if old is not None:
        # a selective run replaces the results of its mutants only
        done = {m["id"] for m in recs}
        res["mutants"] = [m for m in old["mutants"] if m["id"] not in done] + recs
        res["commit"], res["seconds"] = old["commit"], old["seconds"]
        res["fingerprint"] = _joined(old, fp)
        res["note"] = "; ".join(x for x in (old.get("note"), f"{len(recs)} mutants ({' '.join(patterns)}) "
                                            f"re-run at {commit}") if x)
    return res


def collect_py(jobs: int) -> dict:
    """The results of a mutmut run already in the scratch directory (finished or stopped early)."""
    import importlib.metadata as md
    started = (py_run.SCRATCH / "pyproject.toml").stat().st_mtime
    marker = OUT / "py-commit.txt"
    commit = marker.read_text().strip() if marker.exists() else None
    res = _meta(f"mutmut {md.version('mutmut')}", py_run.tests_label(), jobs, time.time() - started, commit)
    res["mutants"] = py_run.collect(py_run.default_patterns())
    done = sum(1 for m in res["mutants"] if m["status"] != "not_checked")
    if done < len(res["mutants"]):
        res["note"] = (f"stopped early: {done} of {len(res['mutants'])} mutants run in {res['seconds'] / 60:.0f} min "
                       "(the rest are counted under 'not run')")
    return res


def merge_py(base_path: Path, run_paths: list[Path], jobs: int) -> dict:
    """BASE (a py.json) with the runs in RUN files (py.json or lists of records, oldest first) and
    the mutmut run in the scratch directory (newest), merged per function (py_merge)."""
    import importlib.metadata as md

    base = json.loads(base_path.read_text())
    runs = []
    for p in run_paths:
        d = json.loads(p.read_text())
        runs.append(d["mutants"] if isinstance(d, dict) else d)
    current = py_run.collect(py_run.default_patterns())
    runs.append([r for r in current if r["status"] != "not_checked"])
    base_commit = base["commit"].split()[0]
    changed = py_merge.changed_since(base_commit)
    # a re-run mutant of a changed function finds its old twin by its diff: killed ones too
    scratch = runs[-1]
    need = [r["id"] for r in scratch if not r.get("diff") and py_merge.function_of(r["id"]) in changed]
    diffs = py_run.diffs_of(need)
    for r in scratch:
        if diffs.get(r["id"]):
            r["diff"] = diffs[r["id"]]
    recs, kept = py_merge.merge(base["mutants"], runs, current, changed)
    marker = OUT / "py-commit.txt"
    commit = marker.read_text().strip() if marker.exists() else commit_id()
    res = _meta(f"mutmut {md.version('mutmut')}", py_run.tests_label(), jobs, base["seconds"], commit)
    res["mutants"] = recs
    n_new = sum(len(r) for r in runs)
    res["commit"] = f"{base['commit']} (merged with {n_new} mutants run at {commit})"
    res["fingerprint"] = _joined(base, res["fingerprint"])
    res["note"] = "; ".join(x for x in (
        base.get("note"),
        f"merged per function with {n_new} mutant results of later runs (sim_bench/mutation/py_merge.py)",
        ("functions changed since whose results are still those at " + base_commit + ": " +
         ", ".join(f.split(".")[-1].replace("ǁ", ".").lstrip("x.") for f in kept)) if kept else "") if x)
    return res


def write_report(doc: Path) -> None:
    """The report page from build/mutation/{cpp,py}.json and notes.md."""
    notes = Path(__file__).with_name("notes.md")
    cpp, py = load("cpp"), load("py")
    prov = provenance_of(cpp, py, str(doc))
    doc.write_text(report.render(cpp, py, notes.read_text() if notes.exists() else "", prov=prov))


def save(name: str, res: dict) -> str:
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / f"{name}.json").write_text(json.dumps(res, indent=1, ensure_ascii=False))
    k, s, o, sc = report.score(res["mutants"])
    return f"{name}: {k} killed, {s} survived, {o} invalid/other, score {sc:.1%} -> {OUT / (name + '.json')}"


def load(name: str) -> dict | None:
    p = OUT / f"{name}.json"
    return json.loads(p.read_text()) if p.exists() else None
