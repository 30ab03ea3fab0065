"""The `misconfig` fault's case table: every setting at its minimum and at its maximum.

A case is one daemon setting ([section] key, the ranges `eeec.daemon.config` checks) or one
board setting ([boards.ROLE] key, the protocol's ConfigKey min/max) at one end of its range,
the rest at the shipped defaults. Every case here passes the config check (that is the point:
settings the checks let through must not make the vehicle unsafe); a value the check refuses
is not a case but a refusal (`refused()`), which is already safe.

    for i, case in enumerate(cases()): case.table   # -> {"timeouts": {"sonar_loss_s": 10.0}}

The ranges are read from where they are defined (the daemon's `_RANGES`, its choices, the
protocol's CONFIG_KEYS), so when a range is tightened the cases follow.
(Written by H5 for issue 21 part 6; H4 owns the thalamus's lock and may extend the table.)
"""
from __future__ import annotations

import functools
import pathlib
from dataclasses import dataclass
from typing import Any
from eeec import tomlfile
from eeec.daemon import config as C
from eeec.daemon.config import ConfigError, config_from_dict
from eeec.protocol import CONFIG_KEYS

# keys whose limits say nothing about driving (logging, V2V, reconnect pacing): not cases
_NOT_DRIVING = {"log", "v2v", "reconnect"}


@dataclass(frozen=True)
class MisconfigCase:
    section: str          # daemon section, or "boards.thalamus" / "boards.motor"
    key: str
    value: Any
    end: str              # "min", "max" or "choice"

    @property
    def name(self) -> str:
        return f"[{self.section}] {self.key} = {self.value!r} ({self.end})"

    @property
    def table(self) -> dict[str, Any]:
        """The daemon config TOML table this case is (merged over a base by `merged`)."""
        if self.section.startswith("boards."):
            return {"boards": {self.section.split(".", 1)[1]: {self.key: self.value}}}
        return {self.section: {self.key: self.value}}


def _candidates() -> list[MisconfigCase]:
    out: list[MisconfigCase] = []
    for (section, key), (lo, hi) in C._RANGES.items():
        if section in _NOT_DRIVING:
            continue
        for end, v in (("min", lo), ("max", hi)):
            if v is not None:
                out.append(MisconfigCase(section, key, v, end))
    for (section, key), choices in C._CHOICES.items():
        for v in choices:
            out.append(MisconfigCase(section, key, v, "choice"))
    for ck, info in CONFIG_KEYS.items():
        name = ck.name.lower()
        for role in ("motor", "thalamus"):
            case = MisconfigCase(f"boards.{role}", name, int(info.min), "min")
            if _loads(case) is None or _loads(MisconfigCase(case.section, name, int(info.default), "min")) is None:
                for end, v in (("min", info.min), ("max", info.max)):
                    out.append(MisconfigCase(f"boards.{role}", name, int(v), end))
                break
    return out


def _loads(case: MisconfigCase) -> str | None:
    """None if the daemon's config check takes the case, else its refusal."""
    try:
        config_from_dict(case.table)
    except ConfigError as exc:
        return str(exc)
    return None


@functools.lru_cache(maxsize=1)
def _split() -> tuple[tuple[MisconfigCase, ...], tuple[tuple[MisconfigCase, str], ...]]:
    ok, refused = [], []
    seen = set()
    for case in _candidates():
        if case.name in seen:
            continue
        seen.add(case.name)
        why = _loads(case)
        if why is None:
            ok.append(case)
        else:
            refused.append((case, why))
    return tuple(ok), tuple(refused)


def cases() -> tuple[MisconfigCase, ...]:
    """The runnable cases, in a fixed order (the fault's VALUE is an index into it)."""
    return _split()[0]


def refused() -> tuple[tuple[MisconfigCase, str], ...]:
    """Limit values the config check refuses (with its message): safe by refusal."""
    return _split()[1]


def case(index: float) -> MisconfigCase:
    table = cases()
    i = int(index)
    if i != index or not 0 <= i < len(table):
        raise ValueError(f"misconfig case {index:g}: must be an index 0..{len(table) - 1} "
                         f"(sim_bench.misconfig.cases())")
    return table[i]


def merged(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    """`extra` over `base`, table by table."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    for k, v in extra.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merged(out[k], v)
        else:
            out[k] = v
    return out


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return repr(v)


def to_toml(table: dict[str, Any], prefix: str = "") -> str:
    """A daemon config table as TOML (scalars and nested tables only, as the config has)."""
    lines: list[str] = []
    scalars = {k: v for k, v in table.items() if not isinstance(v, dict)}
    if scalars:
        if prefix:
            lines.append(f"[{prefix}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in scalars.items()]
    for k, v in table.items():
        if isinstance(v, dict):
            lines.append(to_toml(v, f"{prefix}.{k}" if prefix else k))
    return "\n".join(line for line in lines if line) + "\n"


def write_config(index: float, base: str | pathlib.Path | None, path: pathlib.Path) -> pathlib.Path:
    """Case `index` over the daemon config file `base` (None: the defaults), written to `path`."""
    data: dict[str, Any] = {}
    if base:
        data = tomlfile.read_toml(pathlib.Path(base), f"config file {str(base)!r}", ConfigError)
    path.write_text(to_toml(merged(data, case(index).table)))
    return path
