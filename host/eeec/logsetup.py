"""The daemon's operator log, through `logging`: structured records to stderr and optionally a file.

Every record of the `eeec` loggers may carry `extra={"fields": {...}}`; stderr
shows them as key=value after the message (one line per record, UTC time), the
file (--log-file) gets one JSON object per line with the same fields, for tools.
The run log (--log, CSV) is another thing: the per-tick data, docs/runlog.md.

The library never configures logging (the `eeec` logger has a NullHandler, so a
bench run in virtual time prints nothing); the `eeec run` command does.
"""
from __future__ import annotations

import datetime as _dt
import json
import logging
import sys
from typing import Any, TextIO

LEVELS = ("debug", "info", "warning", "error")


def _stamp(record: logging.LogRecord) -> str:
    return _dt.datetime.fromtimestamp(record.created, _dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def _quote(v: Any) -> str:
    text = f"{v:g}" if isinstance(v, float) else str(v)
    return f'"{text}"' if (" " in text or not text) else text


class TextFormatter(logging.Formatter):
    """2026-12-17T15:40:00.123Z WARNING eeec.daemon failsafe: motor board in failsafe: ... t=12.345"""

    def format(self, record: logging.LogRecord) -> str:
        fields = getattr(record, "fields", None) or {}
        extra = " ".join(f"{k}={_quote(v)}" for k, v in fields.items() if k != "event")
        name = fields.get("event")
        msg = record.getMessage()
        head = f"{_stamp(record)} {record.levelname:<7} {record.name} " + (f"{name}: " if name else "")
        line = head + msg + (f"  {extra}" if extra else "")
        if record.exc_info:
            line += "\n" + self.formatException(record.exc_info)
        return line


class JsonFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        out: dict[str, Any] = {"ts": _stamp(record), "level": record.levelname.lower(), "logger": record.name,
                               "msg": record.getMessage()}
        for k, v in (getattr(record, "fields", None) or {}).items():
            out.setdefault(k, v)
        if record.exc_info:
            out["exception"] = self.formatException(record.exc_info)
        return json.dumps(out, default=str)


def setup_logging(level: str = "info", file: str | None = None, stream: TextIO | None = None) -> None:
    """stderr (text) at `level`, and `file` (JSON lines) at the same level; replaces earlier set-ups.
    Raises OSError if the file cannot be opened."""
    root, uv = logging.getLogger("eeec"), logging.getLogger("uvicorn")
    for lg in (root, uv):
        for h in list(lg.handlers):
            if getattr(h, "_eeec_setup", False):
                lg.removeHandler(h)
                h.close()
    lvl = getattr(logging, level.upper())
    handlers: list[logging.Handler] = []
    err = logging.StreamHandler(stream or sys.stderr)
    err.setFormatter(TextFormatter())
    handlers.append(err)
    if file:
        fh = logging.FileHandler(file, encoding="utf-8")
        fh.setFormatter(JsonFormatter())
        handlers.append(fh)
    for h in handlers:
        h.setLevel(lvl)
        h._eeec_setup = True   # type: ignore[attr-defined]
        root.addHandler(h)
        uv.addHandler(h)       # the web server's own records: warnings and errors, same format
    root.setLevel(lvl)
    root.propagate = False
    uv.setLevel(logging.WARNING)
    uv.propagate = False
