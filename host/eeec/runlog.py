"""The run log: one CSV row per sensor tick, plus event rows, flushed as written.

Format (documented in docs/runlog.md): comment lines starting with `#` (the
first is `# eeec-runlog v<N>`, then `# key=value` metadata), one header row,
then data rows. A row whose `event` column is empty is a tick; a row with an
event name (reconnect, failsafe, sonar_lost, ...) is an event and fills only
the time columns and `event_detail`. The generic columns are the same for every
controller; between them and the link counters come the columns the controller
declares (`log_columns`: EEEC's fear internals, an IDM's desired gap, ...). The
reader needs only the generic ones; a controller column it does not know is read
as a number where it is one and as text otherwise.

Every row is flushed at once so a run killed with SIGKILL keeps all it logged.
"""
from __future__ import annotations

import csv
import io
import math
import os
import pathlib
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, TextIO

import numpy as np

FORMAT_NAME = "eeec-runlog"
FORMAT_VERSION = 1

# Generic columns: every controller fills these on a tick row.
TIME_COLUMNS = ["host_time_s", "board_time_s"]
TICK_COLUMNS = [
    "tick",
    "front_m", "front_status", "front_fresh", "left_m", "left_status", "right_m", "right_status",
    "ego_speed_mps", "closing_speed_mps", "confidence",
    "controller", "target_accel_mps2", "brake_request",
    "target_speed_mps", "throttle_permille", "brake_permille", "mode",
    "fear_level_sent", "daemon_state", "motor_failsafe", "latency_ms",
    # the motor board's safety envelope (MotorStatus) and the daemon's own guards (issue 21)
    "envelope_rule", "envelope_gap_mm", "guard", "creep", "speed_unknown", "permanence_gap_m",
]
# EEEC_Agent internals (Decision.details keys); empty for other controllers.
EEEC_COLUMNS = [
    "imp_goal", "ach_goal", "distance_in", "speed_in", "sor", "proximity",
    "undesirability", "likelihood", "ig", "fear_potential", "fear_intensity",
    "level", "level_name", "rule", "learned_mode", "switches_in_window",
]
LINK_COLUMNS = [f"{link}_{counter}" for link in ("thalamus", "motor")
                for counter in ("ok", "crc_errors", "seq_gaps")]
EVENT_COLUMNS = ["event", "event_detail"]
COLUMNS = TIME_COLUMNS + TICK_COLUMNS + EEEC_COLUMNS + LINK_COLUMNS + EVENT_COLUMNS   # an EEEC log
GENERIC_COLUMNS = TIME_COLUMNS + TICK_COLUMNS + LINK_COLUMNS + EVENT_COLUMNS


def columns_for(controller_columns: Iterable[str] | None = None) -> list[str]:
    """The header of a log whose controller declares `controller_columns` (None: EEEC's)."""
    extra = EEEC_COLUMNS if controller_columns is None else list(controller_columns)
    clash = [c for c in extra if c in GENERIC_COLUMNS]
    if clash:
        raise ValueError(f"controller column(s) {clash} clash with the generic run-log columns")
    return TIME_COLUMNS + TICK_COLUMNS + list(dict.fromkeys(extra)) + LINK_COLUMNS + EVENT_COLUMNS

# Columns whose values are text; every other column is numeric (empty = missing).
TEXT_COLUMNS = {"front_status", "left_status", "right_status", "controller", "mode", "daemon_state",
                "motor_failsafe", "level_name", "event", "event_detail", "envelope_rule", "guard", "creep"}
NUMERIC_COLUMNS = [c for c in COLUMNS if c not in TEXT_COLUMNS]
_COLUMN_SET = frozenset(COLUMNS)


class RunLogError(ValueError):
    """A file that is not a run log this reader understands."""


def _fmt(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        if math.isnan(value):
            return ""
        return f"{value:.6g}"
    return str(value)


class RunLogWriter:
    """Writes the run log; `tick()` and `event()` each write and flush one row."""

    def __init__(self, path: str | os.PathLike[str], meta: Mapping[str, Any] | None = None,
                 fsync: bool = False, controller_columns: Iterable[str] | None = None) -> None:
        self.columns = columns_for(controller_columns)
        self._column_set = frozenset(self.columns)
        self.path = pathlib.Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh: TextIO = open(self.path, "w", newline="", encoding="utf-8")
        self._fsync = fsync
        self._fh.write(f"# {FORMAT_NAME} v{FORMAT_VERSION}\n")
        for key, value in (meta or {}).items():
            text = _fmt(value).replace("\n", " ")
            self._fh.write(f"# {key}={text}\n")
        self._csv = csv.writer(self._fh, lineterminator="\n")
        self._csv.writerow(self.columns)
        self._flush()
        self.rows = 0

    def _flush(self) -> None:
        self._fh.flush()
        if self._fsync:
            os.fsync(self._fh.fileno())

    def _write(self, values: Mapping[str, Any]) -> None:
        if not self._column_set.issuperset(values):
            unknown = values.keys() - self._column_set
            raise KeyError(f"unknown run-log column(s): {sorted(unknown)}")
        self._csv.writerow([_fmt(v) for v in map(values.get, self.columns)])
        self._flush()
        self.rows += 1

    def tick(self, values: Mapping[str, Any]) -> None:
        """One sensor tick; `values` maps column names to values (missing = empty)."""
        if values.get("event"):
            raise ValueError("a tick row has no event; use event()")
        self._write(values)

    def event(self, host_time_s: float, name: str, detail: str = "",
              board_time_s: float | None = None) -> None:
        """One event row (reconnect, failsafe, sonar_lost, ...)."""
        if not name:
            raise ValueError("an event needs a name")
        self._write({"host_time_s": host_time_s, "board_time_s": board_time_s,
                     "event": name, "event_detail": detail})

    def close(self) -> None:
        if not self._fh.closed:
            self._flush()
            self._fh.close()

    def __enter__(self) -> "RunLogWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class Event:
    host_time_s: float
    name: str
    detail: str = ""
    board_time_s: float | None = None


@dataclass
class RunLog:
    """A parsed run log: metadata, tick rows (dicts with typed values) and events."""

    version: int
    meta: dict[str, str]
    ticks: list[dict[str, Any]] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    header: list[str] = field(default_factory=list)

    def has(self, name: str) -> bool:
        """Whether the log has this column (an IDM log has no fear columns)."""
        return name in self.header

    def __len__(self) -> int:
        return len(self.ticks)

    def column(self, name: str) -> np.ndarray:
        """A tick column as an array: float with NaN for missing, or object for text."""
        if name not in self.header and name not in COLUMNS:
            raise KeyError(f"no run-log column {name!r}")
        if name in TEXT_COLUMNS or any(isinstance(row.get(name), str) for row in self.ticks):
            return np.array([row.get(name) for row in self.ticks], dtype=object)
        return np.array([np.nan if row.get(name) is None else row[name]
                         for row in self.ticks], dtype=float)

    def time(self) -> np.ndarray:
        """Tick times in seconds from the first tick (host clock)."""
        t = self.column("host_time_s")
        return t - t[0] if len(t) else t


def _parse_value(column: str, text: str) -> Any:
    if text == "":
        return None
    if column in TEXT_COLUMNS:
        return text
    try:
        return float(text)
    except ValueError:
        raise RunLogError(f"column {column!r}: not a number: {text!r}") from None


def _loose(text: str) -> Any:
    if text == "":
        return None
    try:
        return float(text)
    except ValueError:
        return text


def parse_log(lines: Iterable[str]) -> RunLog:
    """Parses run-log text; a truncated last line (a killed run) is dropped."""
    version: int | None = None
    meta: dict[str, str] = {}
    body: list[str] = []
    for line in lines:
        if not body and line.startswith("#"):
            text = line[1:].strip()
            if version is None:
                name, _, ver = text.partition(" v")
                if name != FORMAT_NAME or not ver.isdigit():
                    raise RunLogError(f"not an {FORMAT_NAME} file (first line {line.strip()!r})")
                version = int(ver)
            else:
                key, sep, value = text.partition("=")
                if sep:
                    meta[key.strip()] = value.strip()
            continue
        body.append(line)
    if version is None:
        raise RunLogError(f"not an {FORMAT_NAME} file (no version line)")
    if version > FORMAT_VERSION:
        raise RunLogError(f"run-log version {version} is newer than this reader ({FORMAT_VERSION})")
    log = RunLog(version=version, meta=meta, header=list(COLUMNS))
    if not body:
        return log
    # a SIGKILLed writer can leave a partial last line: keep only whole lines
    if not body[-1].endswith("\n"):
        body = body[:-1]
    reader = csv.reader(io.StringIO("".join(body)))
    header = next(reader, None)
    if header is None:
        return log
    missing = [c for c in ("host_time_s", "event") if c not in header]
    if missing:
        raise RunLogError(f"run-log header lacks column(s) {missing}")
    log.header = list(header)
    # one converter per column, chosen once: text, number, or (a controller's column) a
    # number where it is one, else text
    kinds = [0 if col not in _COLUMN_SET else 1 if col in TEXT_COLUMNS else 2 for col in header]
    for values in reader:
        if len(values) != len(header):
            continue  # torn row
        try:
            row = {col: (None if val == "" else val if kind == 1 else float(val)) if kind else _loose(val)
                   for col, kind, val in zip(header, kinds, values)}
        except ValueError:
            # name the cell (the fast path above does not know which one it was)
            row = {col: _parse_value(col, val) if kind else _loose(val)
                   for col, kind, val in zip(header, kinds, values)}
        if row.get("event"):
            log.events.append(Event(host_time_s=row["host_time_s"], name=row["event"],
                                    detail=row.get("event_detail") or "",
                                    board_time_s=row.get("board_time_s")))
        else:
            log.ticks.append(row)
    return log


def read_log(path: str | os.PathLike[str]) -> RunLog:
    """Reads a run log written by RunLogWriter (or by a killed run)."""
    with open(path, newline="", encoding="utf-8") as fh:
        return parse_log(fh)


def tick_values(decision_details: Mapping[str, Any], columns: Iterable[str] = EEEC_COLUMNS) -> dict[str, Any]:
    """The controller columns of a tick from a Decision's details (unknown keys ignored)."""
    return {k: decision_details.get(k) for k in columns if k in decision_details}
