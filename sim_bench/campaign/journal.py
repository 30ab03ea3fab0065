"""The campaign journal: one JSON line per record, the file a campaign resumes from.

    {"journal": "eeec-campaign", "version": 1, "campaign": "compare", "meta": {...},
     "commit": "1f2a6a9c0d3e", "fingerprint": "sha256:...", "created": "2026-12-21T09:40:00Z"}
    {"event": "start", "executor": "processes:2", "commit": ..., "fingerprint": ..., "at": ...}
    {"key": "ccrs|nominal|eeec|1", "status": "ok", "row": {...}}
    {"key": "ccrs|nominal|aeb|1", "status": "error", "error": "RuntimeError: ...", "traceback": "..."}
    {"event": "stop", "ran": 12, "errors": 0, "wall_s": 31.2, "interrupted": false, "at": ...}

The first line is the header: which campaign (its `meta`: what makes two runs the same
campaign, e.g. the suite) and the code (sim_bench.campaign.fingerprint). Then records in
completion order, each written and flushed whole: a killed campaign keeps every finished
row, and a line cut short by the kill is dropped when the journal is opened again. For a key
written twice (an error, then the retry), the last record counts.
"""
from __future__ import annotations

import datetime
import json
import os
import pathlib
from dataclasses import dataclass
from typing import Any, IO, Iterator

FORMAT = "eeec-campaign"
VERSION = 1


class CampaignError(ValueError):
    """A campaign that cannot start or resume; the message names the file and what differs."""


@dataclass(frozen=True)
class Outcome:
    """One task's result: status "ok" with its row, or "error" with the exception and traceback."""
    key: str
    status: str
    row: Any = None
    error: str | None = None
    traceback: str | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def record(self) -> dict[str, Any]:
        if self.ok:
            return {"key": self.key, "status": "ok", "row": self.row}
        return {"key": self.key, "status": self.status, "error": self.error, "traceback": self.traceback}


def now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def _lines(path: pathlib.Path) -> Iterator[dict[str, Any]]:
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if not line.endswith("\n"):
                return                      # cut short by a kill
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(rec, dict):
                yield rec


def read_header(path: str | os.PathLike) -> dict[str, Any]:
    path = pathlib.Path(path)
    try:
        first = next(_lines(path), None)
    except FileNotFoundError:
        raise CampaignError(f"{path}: no such journal") from None
    except UnicodeDecodeError:
        first = None
    if not first or first.get("journal") != FORMAT:
        raise CampaignError(f"{path}: not a campaign journal (its first line is no {FORMAT!r} header)")
    if first.get("version") != VERSION:
        raise CampaignError(f"{path}: journal version {first.get('version')!r}, this code reads {VERSION}")
    return first


def read_outcomes(path: str | os.PathLike) -> dict[str, Outcome]:
    """Every key's last record (header checked, events skipped)."""
    read_header(path)
    out: dict[str, Outcome] = {}
    for rec in _lines(pathlib.Path(path)):
        key = rec.get("key")
        if not isinstance(key, str) or "status" not in rec:
            continue
        out[key] = Outcome(key, str(rec["status"]), rec.get("row"), rec.get("error"), rec.get("traceback"))
    return out


def records(path: str | os.PathLike) -> Iterator[dict[str, Any]]:
    """Every record after the header, in the order written (header checked)."""
    read_header(path)
    lines = _lines(pathlib.Path(path))
    next(lines, None)
    yield from lines


def read_events(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The start and stop records, in order (each session's executor, count and wall time)."""
    read_header(path)
    return [rec for rec in _lines(pathlib.Path(path)) if "event" in rec]


def header(campaign: str, meta: dict[str, Any], commit: str, fingerprint: str) -> dict[str, Any]:
    return {"journal": FORMAT, "version": VERSION, "campaign": campaign, "meta": meta, "commit": commit,
            "fingerprint": fingerprint, "created": now()}


def _json_meta(meta: dict[str, Any]) -> dict[str, Any]:
    # compared as it reads back: a tuple is a list there
    return json.loads(json.dumps(meta, sort_keys=True))


class Journal:
    """An open journal for appending; `Journal.open` checks an existing one against this campaign."""

    def __init__(self, path: pathlib.Path, fh: IO[str], head: dict[str, Any], done: dict[str, Outcome],
                 code_changed: bool, lock: IO[bytes] | None = None) -> None:
        self.path = path
        self.header = head
        self.done = done
        self.code_changed = code_changed
        self._fh = fh
        self._lock = lock

    @classmethod
    def open(cls, path: str | os.PathLike, campaign: str, meta: dict[str, Any], commit: str, fingerprint: str,
             code_change: str = "refuse") -> "Journal":
        """Creates the journal, or opens it to resume. Another campaign's journal is refused; one
        written by other code is refused (`code_change="refuse"`) or resumed with a warning
        record (`"resume"`)."""
        if code_change not in ("refuse", "resume"):
            raise ValueError(f"code_change={code_change!r}: must be 'refuse' or 'resume'")
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = _json_meta(meta)
        lock = _lock(path)
        try:
            if not path.exists() or path.stat().st_size == 0:
                head = header(campaign, meta, commit, fingerprint)
                fh = open(path, "w", encoding="utf-8")
                fh.write(json.dumps(head, sort_keys=True) + "\n")
                fh.flush()
                return cls(path, fh, head, {}, False, lock)
            return cls._resume(path, campaign, meta, commit, fingerprint, code_change, lock)
        except BaseException:
            lock.close()
            raise

    @classmethod
    def _resume(cls, path: pathlib.Path, campaign: str, meta: dict[str, Any], commit: str, fingerprint: str,
                code_change: str, lock: IO[bytes]) -> "Journal":
        head = read_header(path)
        if head.get("campaign") != campaign:
            raise CampaignError(f"{path}: a journal of campaign {head.get('campaign')!r}, not {campaign!r}; "
                                f"use another output folder")
        old = head.get("meta") or {}
        for k in sorted(set(old) | set(meta)):
            if old.get(k) != meta.get(k):
                was = "missing" if k not in old else repr(old[k])
                is_ = "missing" if k not in meta else repr(meta[k])
                raise CampaignError(f"{path} is another {campaign} campaign: {k} is {was} there, {is_} now; "
                                    f"use another output folder or remove it")
        last = [e for e in read_events(path) if e.get("event") == "start"]
        was_fp = last[-1].get("fingerprint") if last else head.get("fingerprint")
        changed = was_fp != fingerprint
        if changed and code_change == "refuse":
            raise CampaignError(
                f"{path}: its rows come from other code (fingerprint {str(was_fp)[:19]}, commit "
                f"{last[-1].get('commit') if last else head.get('commit')}; this code is {fingerprint[:19]}, "
                f"commit {commit}). Resuming would mix rows of two versions: use another output folder, or "
                f"--resume-other-code to go on anyway (the journal records the change; a page refuses rows of two "
                f"versions)")
        done = read_outcomes(path)
        with open(path, "rb+") as raw:       # drop a last line cut short by a kill
            data = raw.read()
            cut = data.rfind(b"\n") + 1
            if cut != len(data):
                raw.truncate(cut)
        fh = open(path, "a", encoding="utf-8")
        return cls(path, fh, head, done, changed, lock)

    def write(self, record: dict[str, Any]) -> None:
        self._fh.write(json.dumps(record, sort_keys=True, allow_nan=True) + "\n")
        self._fh.flush()     # one whole line per record: a kill keeps every finished row

    def event(self, name: str, **fields: Any) -> None:
        self.write({"event": name, "at": now(), **fields})

    def close(self) -> None:
        self._fh.close()
        if self._lock is not None:
            self._lock.close()       # closing releases the lock


def _lock(path: pathlib.Path) -> IO[bytes]:
    """An exclusive lock on the journal for as long as the campaign writes it: two runs appending to
    one journal would interleave their lines. (Opening it to append changes nothing in it.)"""
    import fcntl      # the bench side is POSIX (ptys, simavr)

    fh = open(path, "ab")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise CampaignError(f"{path}: another run is writing this journal; wait for it to end or use another "
                            f"output folder") from None
    return fh
