"""Controller parameters as data: a shipped TOML file per controller, checked in full.

    p = load_params(IDMParams, "idm")                    # the shipped file
    p = load_params(IDMParams, "idm", "my-idm.toml")     # the shipped file, with keys replaced

The shipped file holds every value and a `[source]` table (the citation); a user file
may replace any parameter. An unknown key, a wrong type or a value out of range is
refused with the file, the key and the value named. The parameter dataclasses declare
only ranges (`param(lo, hi)`): the numbers live in the data files, nowhere else.
"""
from __future__ import annotations

import dataclasses
import os
from importlib import resources
from pathlib import Path
from typing import Any, Mapping, TypeVar

from eeec import tomlfile

T = TypeVar("T")


class ParamsError(ValueError):
    """A bad controller parameter file; the message names the file, the key and the value."""


def param(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False, kind: type = float,
          doc: str = "") -> Any:
    """A field of a parameter dataclass: its range and type (no default: the data file has it)."""
    return tomlfile.bounded(lo=lo, hi=hi, lo_open=lo_open, integer=kind is int, doc=doc, kind=kind)


def shipped_path(name: str) -> Path:
    return Path(str(tomlfile.resolve(name, resources.files("eeec.baselines.data"), "baseline data file",
                                     ParamsError)))


def _read(path: Path) -> dict[str, Any]:
    return tomlfile.read_toml(path, str(path), ParamsError)


def source_of(name: str) -> dict[str, Any]:
    """The `[source]` table of a shipped file (citation, notes)."""
    return dict(_read(shipped_path(name)).get("source", {}))


def _check(cls: type, key: str, value: Any, where: str) -> Any:
    """`value` for the field `key` of `cls`: tomlfile's checks of its kind and range."""
    f = next(f for f in dataclasses.fields(cls) if f.name == key)
    return tomlfile.value(value, f.metadata.get("kind", float), f"{where}: {key}", ParamsError, tomlfile.bounds_of(f))


def _apply(cls: type, values: dict[str, Any], raw: Mapping[str, Any], where: str) -> None:
    names = [f.name for f in dataclasses.fields(cls)]
    for key, value in raw.items():
        if key == "source":
            continue
        if key not in names:
            raise ParamsError(f"{where}: unknown key {key!r} (known: {', '.join(names)})")
        values[key] = _check(cls, key, value, where)


def load_params(cls: type[T], name: str, override: str | os.PathLike | Mapping[str, Any] | None = None) -> T:
    """`cls` filled from the shipped file `name`.toml, then from `override` (a path or a mapping)."""
    shipped = shipped_path(name)
    values: dict[str, Any] = {}
    _apply(cls, values, _read(shipped), str(shipped))
    missing = [f.name for f in dataclasses.fields(cls) if f.name not in values]
    if missing:
        raise ParamsError(f"{shipped}: missing key(s) {', '.join(missing)}")
    if override is not None:
        if isinstance(override, Mapping):
            _apply(cls, values, override, f"{name} parameters")
        else:
            path = Path(override)
            _apply(cls, values, _read(path), str(path))
    obj = cls(**values)
    check = getattr(obj, "check", None)
    if check is not None:
        reason = check()
        if reason:
            raise ParamsError(f"{name} parameters: {reason}")
    return obj


def as_dict(obj: Any) -> dict[str, Any]:
    return dataclasses.asdict(obj)
