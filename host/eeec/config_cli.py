"""`eeec config show`: the effective daemon and controller configuration, and where each value came from.

    eeec config show [--config FILE] [--controller NAME[:FILE]] [--agent-config FILE] [--model FILE] [--json]

Takes the same options as `eeec run` and prints every value the daemon and the
controller would run with. Sources: `default` (built into eeec), the shipped
file a value comes from (the EEEC agent's default_config.toml, a baseline's
data/*.toml), or the file given on the command line. Board settings not set in
the daemon config are the boards' own defaults (`eeec run --check` reads them
off the boards).
"""
from __future__ import annotations

import argparse
import dataclasses
import inspect
import json
import sys
from importlib import resources
from pathlib import Path
from typing import Any

from eeec import tomlfile
from eeec.baselines.params import shipped_path
from eeec.controller_registry import (
    ControllerError, controller_arg, controller_help, controllers, make_controller, parse_controller)
from eeec.daemon.config import ConfigError, flat_items, load_config
from eeec.protocol import CONFIG_KEYS


def _toml_keys(path: str | Path | None, text: str | None = None) -> set[str]:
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
    cfg = load_config(path)
    in_file = _toml_keys(path)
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
    if spec.eeec and cfg is not None:
        user = params or agent_config
        shipped_default = resources.files("eeec.amygdala").joinpath("default_config.toml")
        if user is not None:
            base_keys, base_src = _toml_keys(user), str(user)
        else:
            # which file the controller loaded: its own shipped variant, or default_config.toml
            variant = None
            closure = inspect.getclosurevars(spec.factory).nonlocals
            if closure.get("config_default"):
                variant = resources.files("eeec.amygdala").joinpath(closure["config_default"])
            src_file = variant or shipped_default
            base_keys, base_src = _toml_keys(None, src_file.read_text("utf-8")), f"{Path(str(src_file)).name} (shipped)"
        for key, value in flat_items(cfg):
            rows.append({"key": f"agent.{key}", "value": list(value) if isinstance(value, tuple) else value,
                         "source": base_src if key in base_keys else "default"})
        notes.append(f"fuzzy model: {model or 'shipped default (eeec-table2.toml)'}")
    p = getattr(controller, "params", None)
    if p is not None and dataclasses.is_dataclass(p):
        data_name = inspect.getclosurevars(spec.factory).nonlocals.get("data", name)
        shipped = shipped_path(data_name)
        user_keys = _toml_keys(params) if params else set()
        for key, value in flat_items(p):
            rows.append({"key": f"params.{key}", "value": value,
                         "source": params if key in user_keys else f"{Path(shipped).name} (shipped)"})
    return rows, notes


def show(args: argparse.Namespace) -> int:
    try:
        drows = daemon_rows(args.config)
        crows, notes = controller_rows(args.controller, args.agent_config, args.model)
    except (ConfigError, ControllerError, ValueError, OSError) as exc:
        print(f"eeec config show: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps({"daemon": drows, "controller": crows, "notes": notes}, default=str))
        return 0
    print(f"# daemon config ({args.config or 'defaults'}); board settings not listed are the boards' own defaults")
    width = max(len(r["key"]) for r in drows + crows)
    for r in drows:
        print(f"{r['key']:<{width}}  {r['value']!s:<16}  {r['source']}")
    print()
    for n in notes:
        print(f"# {n}")
    for r in crows:
        print(f"{r['key']:<{width}}  {r['value']!s:<16}  {r['source']}")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("config", help="show the effective configuration and where each value came from",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="config_command", required=True)
    s = sub.add_parser("show", help="print the effective daemon and controller configuration with sources")
    s.add_argument("--config", metavar="FILE", help="daemon config TOML (as eeec run --config)")
    s.add_argument("--controller", default="eeec", type=controller_arg, metavar="NAME[:FILE]", help=controller_help())
    s.add_argument("--agent-config", metavar="FILE", help="amygdala config TOML (as eeec run --agent-config)")
    s.add_argument("--model", metavar="FILE", help="fuzzy model TOML (as eeec run --model)")
    s.add_argument("--json", action="store_true", help="one JSON object")
    s.set_defaults(func=show)
