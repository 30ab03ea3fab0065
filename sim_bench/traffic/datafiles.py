"""Reading the traffic data files: a shipped name (`<folder>/<name>.toml`) or a TOML path
(the one resolver and reader: eeec.tomlfile)."""
from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

from eeec import tomlfile


def shipped(folder: str) -> list[str]:
    return tomlfile.shipped_names(resources.files(__package__).joinpath(folder))


def read_toml(name_or_path: str, folder: str, what: str, error: type[Exception]) -> tuple[dict[str, Any], str, str]:
    """(data, where, label): `where` names the file in errors, `label` is the name runs carry.
    Any problem raises `error` naming the file (or the unknown name and the shipped ones)."""
    file = tomlfile.resolve(name_or_path, resources.files(__package__).joinpath(folder), what, error)
    if isinstance(file, Path):
        where, label = str(file), file.stem
    else:
        where, label = f"{folder}/{name_or_path}.toml", str(name_or_path)
    return tomlfile.read_toml(file, where, error), where, label
