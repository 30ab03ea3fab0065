"""Reading the traffic data files: a shipped name (`<folder>/<name>.toml`) or a TOML path."""
from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any


def shipped(folder: str) -> list[str]:
    root = resources.files(__package__).joinpath(folder)
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def read_toml(name_or_path: str, folder: str, what: str, error: type[Exception]) -> tuple[dict[str, Any], str, str]:
    """(data, where, label): `where` names the file in errors, `label` is the name runs carry.
    Any problem raises `error` naming the file (or the unknown name and the shipped ones)."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        where, label = str(path), path.stem
        try:
            text = path.read_text("utf-8")
        except OSError as exc:
            raise error(f"{what} {name_or_path!r}: cannot read: {exc.strerror or exc}") from None
    else:
        names = shipped(folder)
        if name_or_path not in names:
            raise error(f"{what} {name_or_path!r}: unknown (shipped: {', '.join(names)})")
        where, label = f"{folder}/{name_or_path}.toml", name_or_path
        text = resources.files(__package__).joinpath(folder, f"{name_or_path}.toml").read_text("utf-8")
    try:
        return tomllib.loads(text), where, label
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{where}: not valid TOML: {exc}") from None
