"""The code a campaign's rows come from: the commit and a fingerprint of the source files.

The fingerprint is a SHA-256 over the path and bytes of every tracked source file that can
change a row: .py, .c, .cpp, .h and .toml under host/, sim_bench/, firmware/ (not its native
tests) and protocol/,
and pyproject.toml, as they are on disk (an uncommitted edit changes it). Files that only
parse arguments or write pages (`*cli.py`, `*report.py`, `pages.py`, `readme.py`) and the live
view are left out, so rewording a page does not make a half-done campaign refuse to resume, nor
every page stale (`eeec pages`).

Outside a git checkout (a wheel install: sim_bench/ and eeec/ side by side in site-packages)
those folders are walked instead.

That is the "campaign" scope, the code behind every campaign's rows. A page whose rows are not
a campaign's names its own (SCOPES): the mutation page's rows also depend on the tests and on
the mutants, so its scope adds tests/, firmware/test/ and sim_bench/mutation/.
"""
from __future__ import annotations

import functools
import hashlib
import pathlib
import subprocess
from dataclasses import dataclass

ROOT = pathlib.Path(__file__).resolve().parents[2]      # sim_bench/campaign -> the repository
FOLDERS = ("host", "sim_bench", "firmware", "protocol")
INSTALLED = ("sim_bench", "eeec")       # the packages of a wheel install (eeec/_sources: the firmware)
FILES = ("pyproject.toml",)
SUFFIXES = (".py", ".c", ".cpp", ".h", ".toml")
SKIP_DIRS = {"__pycache__", "build", ".pio", ".venv", "node_modules"}
# they shape the pages, the README and the terminal, never a row (pages.py: the list of pages)
SKIP_NAMES = ("cli.py", "report.py", "pages.py", "readme.py")
# the native unit tests check the firmware's logic, never run in a campaign
SKIP_FOLDERS = ("host/eeec/ui/", "sim_bench/mutation/", "firmware/test/")


@dataclass(frozen=True)
class Scope:
    folders: tuple[str, ...]
    skip_folders: tuple[str, ...]


SCOPES = {
    "campaign": Scope(FOLDERS, SKIP_FOLDERS),
    # the mutation page: a mutant's fate is the safety code's and the fast suite's
    "mutation": Scope(FOLDERS + ("tests",), ("host/eeec/ui/",)),     # firmware/test: its C++ suite
}


def _scope(name: str) -> Scope:
    try:
        return SCOPES[name]
    except KeyError:
        raise ValueError(f"fingerprint scope {name!r}: not one of {', '.join(SCOPES)}") from None


def _counts(rel: str, scope: Scope = SCOPES["campaign"]) -> bool:
    if not rel.endswith(SUFFIXES) or rel.endswith(SKIP_NAMES) or rel.startswith(scope.skip_folders):
        return False
    return not SKIP_DIRS.intersection(rel.split("/")[:-1])


def _git(root: pathlib.Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


def source_files(root: pathlib.Path = ROOT, scope: str = "campaign") -> list[str]:
    """The files the fingerprint of `scope` covers, relative to `root`, sorted."""
    sc = _scope(scope)
    top = (_git(root, "rev-parse", "--show-toplevel") or "").strip()
    listed = _git(root, "ls-files", "-z", "--", *sc.folders, *FILES) if top and pathlib.Path(top) == root else None
    if listed is not None:
        names = [n for n in listed.split("\0") if n]
    else:
        folders = [f for f in dict.fromkeys(sc.folders + INSTALLED) if (root / f).is_dir()]
        names = [p.relative_to(root).as_posix() for f in folders for p in (root / f).rglob("*") if p.is_file()]
        names += [f for f in FILES if (root / f).is_file()]
    return sorted(n for n in names if _counts(n, sc) and (root / n).is_file())


def changed_since(rev: str, root: pathlib.Path = ROOT, scope: str = "campaign") -> list[str] | None:
    """The files of `scope` that differ between commit `rev` and the tree on disk (None: git cannot
    tell, e.g. outside a checkout or a commit it does not have): why a page is stale."""
    sc = _scope(scope)
    out = _git(root, "diff", "--name-only", "-z", rev, "--", *sc.folders, *FILES)
    if out is None:
        return None
    return sorted(n for n in out.split("\0") if n and _counts(n, sc))


def fingerprint_now(root: pathlib.Path = ROOT, scope: str = "campaign") -> str:
    """`code_fingerprint`, computed again (not cached): the tree as it is now (`eeec pages`)."""
    return code_fingerprint.__wrapped__(root, scope)


@functools.lru_cache(maxsize=None)
def code_fingerprint(root: pathlib.Path = ROOT, scope: str = "campaign") -> str:
    """`sha256:<hex>` of the source files' paths and bytes (cached: a process's code does not change)."""
    h = hashlib.sha256()
    for rel in source_files(root, scope):
        data = (root / rel).read_bytes()
        h.update(f"{rel}\0{len(data)}\0".encode())
        h.update(data)
    return "sha256:" + h.hexdigest()


@functools.lru_cache(maxsize=None)
def commit(root: pathlib.Path = ROOT) -> str:
    """The checkout's commit (12 hex digits), with `+changes` when tracked files differ; or "unknown"."""
    head = (_git(root, "rev-parse", "--short=12", "HEAD") or "").strip()
    if not head:
        return "unknown"
    dirty = _git(root, "status", "--porcelain", "--untracked-files=no")
    return head + ("+changes" if dirty else "")
