"""Which code a page's rows come from: the commit and the code fingerprint of every row, one line
in the page's head that names them, and the refusal to put rows of two versions of the code on
one page.

    by_key = row_provenance(journal)                 # key -> Provenance of the session that wrote it
    prov = single([by_key[k] for k in keys], "docs/comparison.md")    # ProvenanceError when mixed
    head_line(prov)      # 'Rows from commit `1f2a6a9c0d3e`, code fingerprint `sha256:0123456789abcdef`.'
    parse_head(text)     # the Provenance a page's head names (None: the page names none)

A row's provenance is the start record of the journal session that wrote it (sim_bench.campaign
.journal): a campaign resumed with --resume-other-code keeps both versions' rows, and the page
made from them is refused, naming both. Rows of several commits with one fingerprint (a commit
that changed no code the fingerprint covers) are the same code: the page names every commit.
The page data next to a page keeps the same two values (`meta`, `from_meta`), so a page made
from that data later (`eeec compare --also DIR`) is checked the same way.
"""
from __future__ import annotations

import os
import pathlib
import re
from collections import Counter
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

from .fingerprint import code_fingerprint, commit
from .journal import read_header, records

SHORT = 16      # hex digits of the fingerprint a page prints: enough to tell two versions apart


class ProvenanceError(ValueError):
    """Rows of different code on one page, or data that names no code; the message says which."""


@dataclass(frozen=True)
class Provenance:
    commit: str          # 12 hex digits (`+changes`: uncommitted edits), several joined by ", "
    fingerprint: str     # "sha256:<hex>" (sim_bench.campaign.fingerprint)

    @property
    def short(self) -> str:
        return short(self.fingerprint)

    def describe(self) -> str:
        return f"commit {self.commit} (code fingerprint {self.short})"


def short(fingerprint: str) -> str:
    algo, _, hexdigits = fingerprint.partition(":")
    return f"{algo}:{hexdigits[:SHORT]}" if hexdigits else fingerprint


def current(root: pathlib.Path | None = None, scope: str = "campaign") -> Provenance:
    """This checkout's commit and the fingerprint of `scope`'s files as they are on disk."""
    if root is None:
        return Provenance(commit(), code_fingerprint(scope=scope))
    return Provenance(commit(root), code_fingerprint(root, scope=scope))


def row_provenance(journal: str | os.PathLike) -> dict[str, Provenance]:
    """Each key's provenance: the session (start record; before any, the header) that wrote its last
    record, as `read_outcomes` takes a key's last record."""
    head = read_header(journal)
    now = Provenance(str(head.get("commit")), str(head.get("fingerprint")))
    out: dict[str, Provenance] = {}
    for rec in records(journal):
        if rec.get("event") == "start":
            now = Provenance(str(rec.get("commit")), str(rec.get("fingerprint")))
        elif isinstance(rec.get("key"), str) and "status" in rec:
            out[rec["key"]] = now
    return out


def single(provenances: Iterable[Provenance], where: str) -> Provenance:
    """The one code all these rows come from; ProvenanceError naming both versions (and how many
    rows each) when the fingerprints differ, or when there are no rows to name."""
    counts = Counter(provenances)
    if not counts:
        raise ProvenanceError(f"{where}: no rows, so no commit to name")
    by_fp: dict[str, Counter] = {}
    for p, n in counts.items():
        by_fp.setdefault(p.fingerprint, Counter())[p.commit] += n
    if len(by_fp) > 1:
        parts = [f"{sum(c.values())} rows at commit {', '.join(sorted(c))} (code fingerprint {short(fp)})"
                 for fp, c in sorted(by_fp.items(), key=lambda kv: -sum(kv[1].values()))]
        raise ProvenanceError(f"{where}: rows of different code on one page: {' and '.join(parts)}. Run the "
                              f"campaign again at one commit (another output folder, or remove the old rows)")
    (fp, commits), = by_fp.items()
    return Provenance(", ".join(sorted(commits)), fp)


def combine(parts: Iterable[tuple[str, Provenance]], where: str) -> Provenance:
    """`single` over several sets of rows, each already one code (e.g. a comparison and its --also)."""
    parts = list(parts)
    try:
        return single([p for _, p in parts], where)
    except ProvenanceError:
        names = " and ".join(f"{name}: {p.describe()}" for name, p in parts)
        raise ProvenanceError(f"{where}: rows of different code on one page ({names}). Regenerate them at "
                              f"one commit") from None


HEAD_RE = re.compile(r"Rows from commit `([^`]+)`, code fingerprint `([a-z0-9]+:[0-9a-f]+)`")


def head_line(p: Provenance) -> str:
    """The sentence every generated page's head carries (parse_head reads it back)."""
    many = "s" if ", " in p.commit else ""
    text = f"Rows from commit `{p.commit}`, code fingerprint `{p.short}`"
    return text + (f" (commit{many} of one code: every row comes from it)." if many else
                   " (every row comes from that code).")


def parse_head(text: str, lines: int = 16) -> Provenance | None:
    """The provenance a page's head (its first `lines` lines) names, or None."""
    m = HEAD_RE.search("\n".join(text.splitlines()[:lines]))
    return Provenance(m.group(1), m.group(2)) if m else None


OLD_HEAD_RE = re.compile(r"at commit `([0-9a-f]{7,40})`")


def named_commit(text: str, lines: int = 16) -> str | None:
    """The commit a page of an older version names without a fingerprint ("at commit `C`"), or None."""
    m = OLD_HEAD_RE.search("\n".join(text.splitlines()[:lines]))
    return m.group(1) if m else None


def same_code(named: Provenance, fingerprint: str) -> bool:
    """Whether a fingerprint is the one a page names (a page prints a prefix of it)."""
    return short(fingerprint) == short(named.fingerprint)


def meta(p: Provenance) -> dict[str, str]:
    """The `# key=value` lines of a page's data that keep its provenance."""
    return {"commit": p.commit, "fingerprint": p.fingerprint}


def from_meta(m: Mapping[str, Any], path: str | os.PathLike) -> Provenance:
    """The provenance a page's data keeps; ProvenanceError when it keeps none (data of an older version)."""
    if not m.get("commit") or not m.get("fingerprint"):
        raise ProvenanceError(f"{path}: names no commit and code fingerprint ('# commit=' / '# fingerprint=' "
                              f"lines): rows of an older version; run that campaign again")
    return Provenance(str(m["commit"]), str(m["fingerprint"]))
