"""The project's TOML files: one reader, one "shipped name or path" resolver, one key check.

Every module that reads a TOML file (the daemon's config, EEEC's config, the fuzzy models, the
baselines' data files, the bench's scenarios, the comparison suites, the traffic data files...)
reads it here, so a missing file, a file that cannot be read and a file that is not TOML give the
same clear error everywhere, raised as the caller's own error class and naming the file.

A name or a path: a value ending in `.toml`, or naming a file that exists, is a path; anything
else is the name of a shipped file, `<folder>/<name>.toml` (a name may hold a sub-folder:
`comparison/ccrb_12m`).
"""
from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Protocol


class Folder(Protocol):
    """A folder of shipped files: a pathlib.Path or an importlib.resources Traversable."""

    def joinpath(self, *parts: str) -> Any: ...
    def iterdir(self) -> Any: ...


def shipped_names(folder: Folder, recursive: bool = False) -> list[str]:
    """The names of the `.toml` files in `folder` (with recursive, those in its sub-folders too,
    as `sub/name`), sorted."""
    out: list[str] = []

    def walk(d: Any, prefix: str) -> None:
        for p in d.iterdir():
            if p.name.endswith(".toml") and p.is_file():
                out.append(prefix + p.name[:-5])
            elif recursive and p.is_dir() and not p.name.startswith(("_", ".")):
                walk(p, f"{prefix}{p.name}/")

    if folder.is_dir():
        walk(folder, "")
    return sorted(out)


def is_path(name_or_path: str | os.PathLike[str]) -> bool:
    """True when the value names a file (ends in .toml or exists), False for a shipped name."""
    path = Path(name_or_path)
    return path.suffix == ".toml" or path.exists()


def resolve(name_or_path: str | os.PathLike[str], folder: Folder, what: str, error: type[Exception],
            recursive: bool = False) -> Any:
    """The file `name_or_path` means: a path as given, or the shipped file `<folder>/<name>.toml`
    (raises `error` naming the unknown name and the shipped ones)."""
    if is_path(name_or_path):
        return Path(name_or_path)
    name = str(name_or_path)
    file = folder.joinpath(*f"{name}.toml".split("/"))
    if not file.is_file():
        have = ", ".join(shipped_names(folder, recursive))
        raise error(f"{what} {name!r}: no such file or shipped {what} (shipped: {have})")
    return file


def read_text(file: Any, where: str, error: type[Exception]) -> str:
    """The text of `file` (a Path or a Traversable); `error` naming `where` if it cannot be read."""
    try:
        return file.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{where}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{where}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None


def parse(text: str, where: str, error: type[Exception]) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{where}: not valid TOML: {exc}") from None


def read_toml(file: Any, where: str | None = None, error: type[Exception] = ValueError) -> dict[str, Any]:
    """The tables of the TOML file `file`; `error` naming the file (`where`, default its path) if
    it is missing, unreadable or not TOML."""
    where = str(file) if where is None else where
    return parse(read_text(file, where, error), where, error)


def check_keys(table: Mapping[str, Any], known: Iterable[str], where: str, error: type[Exception]) -> None:
    """`error` naming the first key of `table` not in `known` (and the known ones)."""
    names = sorted(known)
    for key in table:
        if key not in names:
            raise error(f"{where}: unknown key {key!r} (known: {', '.join(names)})")


def _bound(x: float) -> str:
    """A bound as written in the declaration: 15.0 stays 15.0, 2 stays 2."""
    return repr(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else str(x)


@dataclass(frozen=True)
class Bounds:
    """A number's allowed range: lo and hi (None: unbounded), each end closed unless `*_open`;
    `integer`: whole numbers only. One text for every loader (`reason`)."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    integer: bool = False
    unit: str = ""     # said after the bound: "must be <= 5000 mm"

    def reason(self, value: Any) -> str | None:
        """Why `value` is refused ("must be ..."), or None when it is a number in range."""
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return "must be a finite number"
        if self.integer and not float(value).is_integer():
            return "must be an integer"
        if self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo):
            return f"must be {'>' if self.lo_open else '>='} {_bound(self.lo)}{self._unit()}"
        if self.hi is not None and (value >= self.hi if self.hi_open else value > self.hi):
            return f"must be {'<' if self.hi_open else '<='} {_bound(self.hi)}{self._unit()}"
        return None

    def _unit(self) -> str:
        return f" {self.unit}" if self.unit else ""

    def check(self, value: Any, where: str, error: type[Exception]) -> float | int:
        """`value` (an int when `integer`, else a float); `error` "WHERE = VALUE: must be ..."."""
        why = self.reason(value)
        if why:
            raise error(f"{where} = {value!r}: {why}")
        return int(value) if self.integer else float(value)

    def __str__(self) -> str:
        lo = "-inf" if self.lo is None else _bound(self.lo)
        hi = "inf" if self.hi is None else _bound(self.hi)
        return f"{'(' if self.lo_open or self.lo is None else '['}{lo}, {hi}{')' if self.hi_open or self.hi is None else ']'}"


def bounded(default: Any = dataclasses.MISSING, lo: float | None = None, hi: float | None = None, *,
            lo_open: bool = False, hi_open: bool = False, integer: bool = False, doc: str = "",
            **metadata: Any) -> Any:
    """A dataclass field whose value `check_fields` checks against Bounds(lo, hi, ...); `doc` and any
    other `metadata` ride along (a loader's own notes, such as a kind)."""
    meta = {"bounds": Bounds(lo, hi, lo_open, hi_open, integer), "doc": doc, **metadata}
    return dataclasses.field(default=default, metadata=meta)


def bounds_of(f: dataclasses.Field) -> Bounds | None:
    """The Bounds declared on a dataclass field with `bounded`, or None."""
    return f.metadata.get("bounds")


def field_reasons(obj: Any) -> Iterable[tuple[str, Any, str]]:
    """(field name, value, reason) for each `bounded` field of the dataclass instance `obj` out of range."""
    for f in dataclasses.fields(obj):
        bounds = bounds_of(f)
        if bounds is not None:
            value = getattr(obj, f.name)
            why = bounds.reason(value)
            if why:
                yield f.name, value, why


def check_fields(obj: Any, prefix: str, error: type[Exception]) -> None:
    """`error` "PREFIXNAME = VALUE: must be ..." for the first `bounded` field of `obj` out of range."""
    for name, value, why in field_reasons(obj):
        raise error(f"{prefix}{name} = {value!r}: {why}")


def number(value: Any, where: str, error: type[Exception], lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, integer: bool = False, hi_open: bool = False) -> float | int:
    """`value` as a float (an int when `integer`) if it is a finite number (a whole one when
    `integer`) in [lo, hi] ((lo, hi] with lo_open); else `error` "WHERE = VALUE: must be ...",
    naming the key and the value (Bounds.check)."""
    return Bounds(lo, hi, lo_open, hi_open, integer).check(value, where, error)


def value(raw: Any, kind: type, where: str, error: type[Exception], bounds: Bounds | None = None,
          choices: Iterable[str] | None = None) -> Any:
    """A TOML value of type `kind` (bool, int, float or str) checked against `bounds` or `choices`;
    else `error` "WHERE = VALUE: must be ...". An int key takes a TOML integer only; a float key an
    integer or a float (returned as a float)."""
    if kind is bool:
        if not isinstance(raw, bool):
            raise error(f"{where} = {raw!r}: must be true or false")
        return raw
    if kind is str:
        if not isinstance(raw, str):
            raise error(f"{where} = {raw!r}: must be a string")
        names = tuple(choices or ())
        if names and raw not in names:
            raise error(f"{where} = {raw!r}: must be one of {', '.join(names)}")
        return raw
    if kind is int:
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise error(f"{where} = {raw!r}: must be an integer")
        if bounds is not None:
            bounds.check(raw, where, error)
        return raw            # an int stays an int, whatever the bounds are declared with
    if kind is float:
        return (bounds or Bounds()).check(raw, where, error)
    raise TypeError(f"{where}: no TOML check for values of type {kind.__name__}")  # pragma: no cover
