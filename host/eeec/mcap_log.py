"""The run log as MCAP, for Foxglove: typed JSON channels written as rows come, and `export`.

Each tick row of the run log is split into a few channels a robotics user plots side by side
(sonar, ego and closing speed, fear inputs and outputs, fuzzy levels and rules, commands, daemon
state, link counters); event rows go to `/eeec/events` as `foxglove.Log` messages, so Foxglove's
Log panel shows them; the bench's ground truth, when given, goes to `/bench/truth`. A column the
channel table does not name (a baseline's own columns, a newer log's) goes to `/eeec/controller`,
so nothing in the CSV is lost. Message times are the run log's `host_time_s` in nanoseconds.

The CSV stays the record: it is flushed row by row. The MCAP mirror is written in small chunks as
the run goes (a killed run keeps all but its last chunk), and `export` rebuilds the whole file from
the CSV (and truth.csv) at any time. Needs the `mcap` package (`pip install 'eeec[foxglove]'`).
"""
from __future__ import annotations

import csv
import json
import math
import os
import pathlib
from typing import Any, Iterable, Mapping

from eeec import runlog

# (topic, schema name, the run-log columns it carries); a column appears in one channel only
CHANNELS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("/eeec/sonar", "eeec.Sonar",
     ("board_time_s", "front_m", "front_status", "front_fresh", "left_m", "left_status", "right_m",
      "right_status")),
    ("/eeec/ego", "eeec.Ego", ("ego_speed_mps", "closing_speed_mps", "confidence")),
    ("/eeec/fear", "eeec.FearAppraisal",
     ("imp_goal", "ach_goal", "distance_in", "speed_in", "sor", "proximity", "undesirability",
      "likelihood", "ig", "fear_potential", "fear_intensity")),
    ("/eeec/levels", "eeec.FearLevels",
     ("level", "level_name", "rule", "learned_mode", "switches_in_window")),
    ("/eeec/command", "eeec.Command",
     ("tick", "controller", "target_accel_mps2", "brake_request", "target_speed_mps",
      "throttle_permille", "brake_permille", "mode", "fear_level_sent")),
    ("/eeec/daemon", "eeec.DaemonState", ("daemon_state", "motor_failsafe", "latency_ms")),
    # the motor board's safety envelope and the daemon's own guards (docs/daemon-safety.md)
    ("/eeec/safety", "eeec.Safety",
     ("envelope_rule", "envelope_gap_mm", "guard", "creep", "speed_unknown", "permanence_gap_m")),
    ("/eeec/link", "eeec.LinkCounters", tuple(runlog.LINK_COLUMNS)),
)
CONTROLLER_TOPIC = "/eeec/controller"   # every other tick column
EVENTS_TOPIC = "/eeec/events"
TRUTH_TOPIC = "/bench/truth"
# foxglove.Log (https://docs.foxglove.dev/docs/visualization/message-schemas/log), as JSON schema
_LOG_SCHEMA = {
    "title": "foxglove.Log", "type": "object",
    "properties": {
        "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
        "level": {"type": "integer", "description": "1 debug, 2 info, 3 warning, 4 error, 5 fatal"},
        "message": {"type": "string"}, "name": {"type": "string"},
        "file": {"type": "string"}, "line": {"type": "integer"},
    },
}
# events an operator must not miss are warnings in the Log panel
_WARNING_EVENTS = ("failsafe", "sonar_lost", "reconnect", "disconnect", "encoder", "emergency", "refused",
                   "envelope", "fault", "silent", "reboot")


class McapUnavailable(RuntimeError):
    """The mcap package is not installed."""


def _writer_module() -> Any:
    try:   # optional dependency: the daemon runs without it
        from mcap.writer import CompressionType, Writer
    except ImportError:
        raise McapUnavailable("MCAP output needs the mcap package: pip install 'eeec[foxglove]'") from None
    return Writer, CompressionType


def check_available() -> None:
    """Raises McapUnavailable before a run that would need it starts."""
    _writer_module()


def _compression(kind: Any) -> Any:
    try:   # optional: zstandard compresses; without it the file is written uncompressed
        import zstandard  # noqa: F401
        return kind.ZSTD
    except ImportError:
        return kind.NONE


def _ns(seconds: float) -> int:
    return int(round(seconds * 1e9))


def _schema(title: str, columns: Iterable[str], text: Iterable[str]) -> bytes:
    text = set(text)
    props = {c: ({"type": ["string", "null"]} if c in text else
                 {"type": ["number", "string", "null"]} if c not in runlog._COLUMN_SET else
                 {"type": ["number", "null"]})
             for c in columns}
    return json.dumps({"title": title, "type": "object", "properties": props}).encode()


def _clean(value: Any) -> Any:
    """A JSON value: NaN and the empty cell are null."""
    if isinstance(value, bool):
        return int(value)   # as the CSV writes it
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _json_default(value: Any) -> Any:
    return float(value)   # numpy scalars


class McapRunLog:
    """Writes run-log rows (the dicts RunLogWriter writes) as MCAP messages."""

    def __init__(self, path: str | os.PathLike[str], columns: Iterable[str],
                 meta: Mapping[str, Any] | None = None, chunk_size: int = 64 * 1024) -> None:
        Writer, kinds = _writer_module()
        self.path = pathlib.Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "wb")
        self._w = Writer(self._fh, chunk_size=chunk_size, compression=_compression(kinds))
        self._w.start(profile="", library="eeec")
        if meta:
            self._w.add_metadata("eeec-runlog", {str(k): str(v) for k, v in meta.items()})
        cols = [c for c in columns if c not in runlog.EVENT_COLUMNS and c != "host_time_s"]
        named = {c for _, _, group in CHANNELS for c in group}
        self._routes: list[tuple[int, tuple[str, ...]]] = []
        for topic, title, group in CHANNELS:
            present = tuple(c for c in group if c in cols)
            if present:
                self._routes.append((self._channel(topic, title, present), present))
        other = tuple(c for c in cols if c not in named)
        if other:
            self._routes.append((self._channel(CONTROLLER_TOPIC, "eeec.ControllerColumns", other), other))
        sid = self._w.register_schema("foxglove.Log", "jsonschema", json.dumps(_LOG_SCHEMA).encode())
        self._events = self._w.register_channel(EVENTS_TOPIC, "json", sid)
        self._truth: int | None = None
        self._seq = 0
        self.closed = False

    def _channel(self, topic: str, title: str, columns: tuple[str, ...]) -> int:
        sid = self._w.register_schema(title, "jsonschema", _schema(title, columns, runlog.TEXT_COLUMNS))
        return self._w.register_channel(topic, "json", sid)

    def _add(self, channel: int, t: int, payload: Mapping[str, Any]) -> None:
        self._seq += 1
        self._w.add_message(channel, log_time=t, publish_time=t, sequence=self._seq,
                            data=json.dumps(payload, separators=(",", ":"), default=_json_default).encode())

    def row(self, values: Mapping[str, Any]) -> None:
        """One run-log row: a tick (split into its channels) or an event."""
        t = _ns(float(values["host_time_s"]))
        name = values.get("event")
        if name:
            level = 3 if any(w in name for w in _WARNING_EVENTS) else 2
            self._add(self._events, t, {"timestamp": {"sec": t // 1_000_000_000, "nsec": t % 1_000_000_000},
                                        "level": level, "name": name,
                                        "message": str(values.get("event_detail") or ""),
                                        "file": "", "line": 0})
            return
        for channel, cols in self._routes:
            self._add(channel, t, {c: _clean(values.get(c)) for c in cols})

    def truth(self, header: list[str], rows: Iterable[list[str]], offset_s: float = 0.0) -> None:
        """The bench's truth.csv rows. Their `t_s` is scenario time; host_time_s + offset_s is
        scenario time (summary.json's log_offset_s), so a truth row goes at t - offset_s."""
        if self._truth is None:
            sid = self._w.register_schema("eeec.BenchTruth", "jsonschema",
                                          _schema("eeec.BenchTruth", header, ()))
            self._truth = self._w.register_channel(TRUTH_TOPIC, "json", sid)
        time_col = header.index("t_s") if "t_s" in header else 0   # truth.csv: t_s first
        for cells in rows:
            if len(cells) != len(header):
                continue   # a torn last row of a killed run
            values = {h: runlog._loose(v) for h, v in zip(header, cells)}
            self._add(self._truth, _ns(float(cells[time_col]) - offset_s), values)

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._w.finish()
            self._fh.close()


def read_truth_rows(path: str | os.PathLike[str]) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return [], []
    return rows[0], rows[1:]


def truth_offset(truth_csv: str | os.PathLike[str]) -> float:
    """summary.json's log_offset_s beside a truth.csv (0 in virtual time, or without one)."""
    summary = pathlib.Path(truth_csv).with_name("summary.json")
    try:
        return float(json.loads(summary.read_text()).get("log_offset_s") or 0.0)
    except (OSError, ValueError, AttributeError):
        return 0.0


def export(run_csv: str | os.PathLike[str], out: str | os.PathLike[str],
           truth_csv: str | os.PathLike[str] | None = None, truth_offset_s: float | None = None) -> dict[str, int]:
    """Writes `out` from a run log (and the bench's truth.csv); returns messages per topic.
    `truth_offset_s`: host_time_s + it = scenario time (default: the summary.json beside truth)."""
    log = runlog.read_log(run_csv)
    w = McapRunLog(out, log.header, meta=log.meta)
    try:
        rows: list[Mapping[str, Any]] = list(log.ticks)
        rows += [{"host_time_s": e.host_time_s, "board_time_s": e.board_time_s, "event": e.name,
                  "event_detail": e.detail} for e in log.events]
        rows.sort(key=lambda r: r["host_time_s"])
        for r in rows:
            w.row(r)
        if truth_csv is not None and pathlib.Path(truth_csv).exists():
            header, truth = read_truth_rows(truth_csv)
            if header:
                w.truth(header, truth, truth_offset(truth_csv) if truth_offset_s is None else truth_offset_s)
    finally:
        w.close()
    return topic_counts(out)


def layout_path() -> pathlib.Path:
    """The Foxglove layout shipped with the package (Foxglove: Layouts > Import from file)."""
    return pathlib.Path(__file__).with_name("foxglove_layout.json")


def topic_counts(path: str | os.PathLike[str]) -> dict[str, int]:
    """Messages per topic of an MCAP file (from its summary)."""
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    if summary is None or summary.statistics is None:
        return {}
    by_id = summary.statistics.channel_message_counts
    return {ch.topic: by_id.get(cid, 0) for cid, ch in summary.channels.items()}
