"""The effective daemon and controller configuration and where each value came from (what
`eeec config show` prints): the default built into eeec, a shipped file, or the file given."""
from __future__ import annotations

import dataclasses
import inspect
from importlib import resources
from pathlib import Path
from typing import Any

from eeec import tomlfile
from eeec.baselines.params import shipped_path
from eeec.controller_registry import controllers, make_controller, parse_controller
from eeec.daemon.config import ConfigError, flat_items, load_config
from eeec.protocol import CONFIG_KEYS

__all__ = ["daemon_rows", "controller_rows", "toml_keys"]


def toml_keys(path: str | Path | None, text: str | None = None) -> set[str]:
    """The dotted keys (`timeouts.sonar_loss_s`) the TOML file `path` (or the TOML `text`) sets."""
    if path is None and text is None:
        return set()
    data = (tomlfile.parse(text, "the shipped file", ConfigError) if text is not None
            else tomlfile.read_toml(Path(path), str(path), ConfigError))
    out: set[str] = set()

    def walk(d: dict[str, Any], prefix: str) -> None:
        for k, v in d.items():
            if isinstance(v, dict):
                walk(v, f"{prefix}{k}.")
            else:
                out.add(f"{prefix}{k}")
    walk(data, "")
    return out


def daemon_rows(path: str | None) -> list[dict[str, Any]]:
    """The daemon's effective values with config file `path` (None: defaults): key, value, source."""
    cfg = load_config(path)
    in_file = toml_keys(path)
    rows = []
    for key, value in flat_items(cfg):
        if key.startswith("boards."):
            continue
        rows.append({"key": key, "value": value, "source": path if key in in_file else "default"})
    for role in ("thalamus", "motor"):
        given = dict(getattr(cfg.boards, role))
        for k in CONFIG_KEYS:
            name = k.name.lower()
            if name in given:
                rows.append({"key": f"boards.{role}.{name}", "value": given[name], "source": path})
    return rows


def controller_rows(text: str, agent_config: str | None, model: str | None) -> tuple[list[dict[str, Any]], list[str]]:
    """(rows, notes) for the controller `text` (NAME[:FILE])."""
    name, params = parse_controller(text)
    spec = controllers()[name]
    controller = make_controller(text, model, agent_config)
    notes = [f"controller {name}: {spec.description}"]
    rows: list[dict[str, Any]] = []
    cfg = getattr(controller, "config", None)
    if cfg is not None and (spec.eeec or hasattr(cfg, "appraisal")):   # EEEC, or eeec-plus's amygdala
        user = (params if spec.eeec else None) or agent_config
        shipped_default = resources.files("eeec.amygdala").joinpath("default_config.toml")
        if user is not None:
            base_keys, base_src = toml_keys(user), str(user)
        else:
            # which file the controller loaded: its own shipped variant, or default_config.toml
            variant = None
            closure = inspect.getclosurevars(spec.factory).nonlocals
            if closure.get("config_default"):
                variant = resources.files("eeec.amygdala").joinpath(closure["config_default"])
            src_file = variant or shipped_default
            base_keys, base_src = toml_keys(None, src_file.read_text("utf-8")), f"{Path(str(src_file)).name} (shipped)"
        for key, value in flat_items(cfg):
            rows.append({"key": f"agent.{key}", "value": list(value) if isinstance(value, tuple) else value,
                         "source": base_src if key in base_keys else "default"})
        notes.append(f"fuzzy model: {model or 'shipped default (eeec-table2.toml)'}")
    p = getattr(controller, "params", None)
    if p is not None and dataclasses.is_dataclass(p):
        data_name = (getattr(controller, "params_file", None)
                     or inspect.getclosurevars(spec.factory).nonlocals.get("data", name))
        shipped = shipped_path(data_name)
        user_keys = toml_keys(params) if params else set()
        for key, value in flat_items(p):
            rows.append({"key": f"params.{key}", "value": value,
                         "source": params if key in user_keys else f"{Path(shipped).name} (shipped)"})
    return rows, notes
