"""The controller registry: `--controller NAME[:params.toml]` -> a Controller, one definition for
`eeec run`, the bench, the experiments, the comparison and SUMO."""
from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from importlib import resources
from importlib.metadata import entry_points
from typing import Any, Callable, Mapping

from eeec.amygdala import ConfigError, EEECAgent
from eeec.amygdala.batch import BatchEEEC
from eeec.amygdala.config import Config as AgentConfig
from eeec.amygdala.config import load_config as load_agent_config
from eeec.baselines.catalogue import BASELINES, Baseline
from eeec.baselines.actuator import load_actuator
from eeec.baselines.params import ParamsError, load_params
from eeec.controller import Controller
from eeec.fuzzy import ModelError, load_model, model_path
from eeec.plus import BatchEEECPlus, EEECPlus, load_plus_params


class ControllerError(ValueError):
    """An unknown controller, or a bad parameter file for one; the message names it."""


@dataclass(frozen=True)
class ControllerSpec:
    name: str
    description: str
    factory: Callable[[str | None, str | None, str | None], Controller]   # (params, model, agent_config)
    eeec: bool = False        # an EEEC_Agent: fear levels, rules and learned periods in its summary
    # its batch twin, which steps every vehicle of a SUMO fleet in one call: (capacity, parameter
    # overrides, the amygdala's config, the platform's full brake in m/s^2) -> an object with
    # reset(slots) and step(front, ego, closing, t, confidence=, ahead_fear=); None: SUMO runs it
    # one Controller per vehicle if it is a baseline, else not at all
    batch: Callable[[int, Mapping[str, Any], AgentConfig, float], Any] | None = None
    # checks parameter overrides (a traffic profile's [controllers.NAME]) without a batch: raises
    # ParamsError naming the key; None: the controller takes none
    check_params: Callable[[Mapping[str, Any]], Any] | None = None


def _eeec(name: str, model_default: str | None = None, config_default: str | None = None):
    def make(params: str | None, model: str | None, agent_config: str | None) -> Controller:
        if params is not None and agent_config is not None:
            raise ControllerError(f"controller {name!r}: give the agent config once, as {name}:FILE or "
                                  "--agent-config FILE, not both")
        config = params if params is not None else agent_config
        if config is None and config_default is not None:
            config = str(resources.files("eeec.amygdala").joinpath(config_default))
        elif config is not None and config_default is not None:
            raise ControllerError(f"controller {name!r} is EEEC with {config_default}; for another agent "
                                  f"config use eeec:FILE")
        try:
            m = load_model(model) if model else load_model(model_path(model_default) if model_default else None)
        except ModelError as exc:
            raise ControllerError(f"controller {name!r}: invalid fuzzy model: {exc}") from None
        try:
            agent = EEECAgent(model=m, config=load_agent_config(config) if config else load_agent_config())
        except ConfigError as exc:
            raise ControllerError(f"controller {name!r}: invalid config: {exc}") from None
        agent.name = name
        return agent
    return make


def _baseline(name: str, b: Baseline):
    def make(params: str | None, model: str | None, agent_config: str | None) -> Controller:
        for flag, value in (("--model", model), ("--agent-config", agent_config)):
            if value is not None:
                raise ControllerError(f"controller {name!r}: {flag} applies to the EEEC controllers only")
        try:
            p = load_params(b.params_class(), b.data, params)
        except ParamsError as exc:
            raise ControllerError(f"controller {name!r}: {exc}") from None
        return b.controller_class()(p)
    return make


def _eeec_plus(params: str | None, model: str | None, agent_config: str | None) -> Controller:
    """eeec-plus: its gap-law parameters from NAME:FILE (over eeec_plus.toml); the amygdala's
    fuzzy model and config from --model / --agent-config, as for EEEC."""
    try:
        p = load_plus_params(params)
    except ParamsError as exc:
        raise ControllerError(f"controller 'eeec-plus': {exc}") from None
    try:
        m = load_model(model) if model else load_model()
    except ModelError as exc:
        raise ControllerError(f"controller 'eeec-plus': invalid fuzzy model: {exc}") from None
    try:
        cfg = load_agent_config(agent_config) if agent_config else load_agent_config()
    except ConfigError as exc:
        raise ControllerError(f"controller 'eeec-plus': invalid config: {exc}") from None
    return EEECPlus(p, config=cfg, model=m)


def _eeec_batch(n: int, over: Mapping[str, Any], config: AgentConfig, brake_mps2: float) -> BatchEEEC:
    return BatchEEEC(n, config=config)     # the platform's brake acts through the driving rules' rates


def _eeec_plus_batch(n: int, over: Mapping[str, Any], config: AgentConfig, brake_mps2: float) -> BatchEEECPlus:
    return BatchEEECPlus(n, load_plus_params(dict(over)), config=config,
                         actuator=load_actuator({"brake_full_mps2": brake_mps2}))


# --controller NAME[:params.toml] -> a Controller; the product's controllers. With those other
# installed packages register (controllers()), the one registry the daemon, the bench, the
# experiments and the comparison use.
CONTROLLERS: dict[str, ControllerSpec] = {s.name: s for s in (
    ControllerSpec("eeec", "EEEC_Agent, shipped defaults (Table-2-consistent model)", _eeec("eeec"), eeec=True,
                   batch=_eeec_batch),
    ControllerSpec("eeec-paper-rates", "EEEC_Agent with the driving rules' rates as printed (m/s^2)",
                   _eeec("eeec-paper-rates", config_default="paper-literal-rates.toml"), eeec=True),
    ControllerSpec("eeec-table1", "EEEC_Agent with Table 1's rules as printed",
                   _eeec("eeec-table1", model_default="paper-table1"), eeec=True),
    ControllerSpec("eeec-side", "EEEC_Agent with the side-sonar intrusion option (beyond the paper; side "
                   "sonars at the front corners)", _eeec("eeec-side", config_default="side-intrusion.toml"), eeec=True),
    ControllerSpec("eeec-plus", "EEEC's appraisal and fear levels setting a gap law (IDM with fear's headway "
                   "and comfortable deceleration), a stopping-distance guard and side-sonar crossing prediction "
                   "(beyond the paper; docs/eeec-plus.md)", _eeec_plus, batch=_eeec_plus_batch,
                   check_params=lambda over: load_plus_params(dict(over))),
)}
# the baselines, in their table's order (eeec/baselines/catalogue.py)
CONTROLLERS.update({name: ControllerSpec(name, b.description, _baseline(name, b))
                    for name, b in BASELINES.items()})


PLUGIN_GROUP = "eeec.controllers"


@functools.lru_cache(maxsize=1)
def _registered() -> tuple[ControllerSpec, ...]:
    """The ControllerSpecs other installed packages register (the bench's oracles: they need its
    ground truth), entry points of the group `eeec.controllers`, loaded on first use."""
    specs = []
    for ep in sorted(entry_points(group=PLUGIN_GROUP), key=lambda e: e.name):
        spec = ep.load()
        if not isinstance(spec, ControllerSpec) or spec.name != ep.name:
            raise ControllerError(f"entry point {ep.name} = {ep.value!r} of {PLUGIN_GROUP}: not a ControllerSpec "
                                  f"named {ep.name!r}")
        specs.append(spec)
    return tuple(specs)


def controllers() -> dict[str, ControllerSpec]:
    """Every known controller by name: the product's, then the registered ones."""
    found = dict(CONTROLLERS)
    for spec in _registered():
        found.setdefault(spec.name, spec)
    return found


def parse_controller(text: str) -> tuple[str, str | None]:
    """NAME or NAME:params.toml -> (name, params path or None); an unknown name is refused."""
    name, sep, params = text.partition(":")
    known = controllers()
    if name not in known:
        raise ControllerError(f"controller {name!r}: unknown (known: {', '.join(known)})")
    if sep and not params:
        raise ControllerError(f"controller {text!r}: a parameter file must follow the ':'")
    return name, (params or None)


def is_eeec(text: str) -> bool:
    return controllers()[parse_controller(text)[0]].eeec


def make_controller(text: str = "eeec", model: str | os.PathLike | None = None,
                    agent_config: str | os.PathLike | None = None) -> Controller:
    name, params = parse_controller(text)
    return controllers()[name].factory(params, str(model) if model else None,
                                     str(agent_config) if agent_config else None)


def controller_arg(text: str) -> str:
    """argparse type of --controller NAME[:params.toml]: the name must be registered."""
    import argparse

    try:
        parse_controller(text)
    except ControllerError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def controller_help() -> str:
    """--controller's help text, naming every known controller."""
    return ("longitudinal controller, NAME or NAME:params.toml (default: eeec; "
            f"known: {', '.join(controllers())})")
