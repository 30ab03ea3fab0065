"""Platform profiles as data: `profiles/<name>.toml` (prototype, passenger).

A profile says what the vehicle can do (top speed, acceleration, brake limit, actuation
delay, size), what it senses with (the bench's sonar model, or a radar), how SUMO's own
human drivers behave at that scale, and how the controllers are scaled to it: the
amygdala config overrides (`[agent]`: the appraisal's SSD parameters, Distance/Speed
normalisation, the driving rules' rates) and the baselines' parameter overrides
(`[controllers.<name>]`). docs/traffic.md explains the scaling.
"""
from __future__ import annotations

from dataclasses import MISSING, dataclass, fields
from typing import Any, Mapping

from eeec import tomlfile
from eeec.amygdala.config import ConfigError, config_from_dict
from eeec.baselines.catalogue import BASELINES
from eeec.baselines.params import ParamsError, load_params
from eeec.controller_registry import controllers as registry

from .datafiles import read_toml, shipped

__all__ = ["Profile", "VehicleSpec", "SensorSpec", "ProfileError", "load_profile", "profile_names"]


class ProfileError(ValueError):
    """A bad profile: the message names the file, the key and the value."""


def _f(lo: float, hi: float | None = None, lo_open: bool = False) -> Any:
    """A required number field with its range (eeec.tomlfile.Bounds)."""
    return tomlfile.bounded(lo=lo, hi=hi, lo_open=lo_open)


@dataclass(frozen=True)
class VehicleSpec:
    length_m: float = _f(0.0, 30.0, True)
    width_m: float = _f(0.0, 5.0, True)
    v_max_mps: float = _f(0.0, 80.0, True)
    accel_max_mps2: float = _f(0.0, 15.0, True)
    brake_max_mps2: float = _f(0.0, 15.0, True)
    actuation_delay_s: float = _f(0.0, 5.0)
    min_gap_m: float = _f(0.0, 20.0)


@dataclass(frozen=True)
class SensorSpec:
    kind: str                              # "sonar" (the bench's model) or "radar"
    max_range_m: float
    period_s: float
    hold_s: float
    min_range_m: float = 0.02
    noise_sd_m: float = 0.005
    noise_rel: float = 0.002
    dropout_prob: float = tomlfile.bounded(0.01, 0.0, 1.0)   # a share of the pings
    resolution_m: float = 0.001
    range_rate_noise_mps: float = 0.0      # radar only: the closing speed is measured
    closing_tau_s: float = 0.2             # sonar only: the closing speed is filtered from ranges


@dataclass(frozen=True)
class Profile:
    name: str
    description: str
    step_s: float
    vehicle: VehicleSpec
    sensor: SensorSpec
    agent: Mapping[str, Any]               # amygdala config overrides (config_from_dict form)
    human: Mapping[str, Any]               # SUMO vType attributes of the human drivers
    controllers: Mapping[str, Mapping[str, Any]]   # baseline name -> parameter overrides

    def agent_config(self, desired_speed_mps: float | None = None):
        """The amygdala config for this platform (a scenario's desired speed as rule i/ii's cruise)."""
        data = {k: dict(v) for k, v in self.agent.items()}
        if desired_speed_mps is not None:
            data.setdefault("rules", {})["v_max_mps"] = desired_speed_mps
        return config_from_dict(data)

    def controller_overrides(self, name: str, desired_speed_mps: float | None = None) -> dict[str, Any]:
        out = dict(self.controllers.get(name, {}))
        if desired_speed_mps is not None:
            key = BASELINES[name].speed_key() if name in BASELINES else "desired_speed_mps"
            out[key] = desired_speed_mps
        return out


def profile_names() -> list[str]:
    return shipped("profiles")


# a sensor number without a declared range is at least 0
_SENSOR_BOUNDS = tomlfile.Bounds(0.0)


def _section(cls: type, data: Any, where: str, prefix: str) -> Any:
    if not isinstance(data, Mapping):
        raise ProfileError(f"{where}: [{prefix}] = {data!r}: must be a table")
    known = {f.name: f for f in fields(cls)}
    for key in data:
        if key not in known:
            raise ProfileError(f"{where}: unknown key {prefix}.{key} (known: {', '.join(known)})")
    out: dict[str, Any] = {}
    for name, f in known.items():
        if name not in data:
            if f.default is MISSING:   # no default: required
                raise ProfileError(f"{where}: {prefix}.{name} is missing")
            continue
        value = data[name]
        if f.type in ("str", str):
            if not isinstance(value, str):
                raise ProfileError(f"{where}: {prefix}.{name} = {value!r}: must be a string")
            out[name] = value
        else:
            bounds = tomlfile.bounds_of(f) or _SENSOR_BOUNDS
            out[name] = bounds.check(value, f"{where}: {prefix}.{name}", ProfileError)
    return cls(**out)


def load_profile(name_or_path: str) -> Profile:
    """A shipped profile by name, or a profile TOML file."""
    data, where, label = read_toml(name_or_path, "profiles", "profile", ProfileError)
    allowed = {"description", "step_s", "vehicle", "sensor", "agent", "human", "controllers"}
    for key in data:
        if key not in allowed:
            raise ProfileError(f"{where}: unknown key {key!r} (known: {', '.join(sorted(allowed))})")
    for key in ("vehicle", "sensor"):
        if key not in data:
            raise ProfileError(f"{where}: [{key}] is missing")
    vehicle = _section(VehicleSpec, data["vehicle"], where, "vehicle")
    sensor = _section(SensorSpec, data["sensor"], where, "sensor")
    if sensor.kind not in ("sonar", "radar"):
        raise ProfileError(f"{where}: sensor.kind = {sensor.kind!r}: must be 'sonar' or 'radar'")
    if sensor.period_s <= 0.0 or sensor.max_range_m <= sensor.min_range_m:
        raise ProfileError(f"{where}: sensor.period_s = {sensor.period_s!r} / max_range_m = {sensor.max_range_m!r}: "
                           "the period must be > 0 and the range above min_range_m")
    step = tomlfile.Bounds(0.0, 1.0, lo_open=True).check(data.get("step_s", 0.1), f"{where}: step_s", ProfileError)
    agent = data.get("agent", {})
    try:
        config_from_dict(agent)
    except ConfigError as exc:
        raise ProfileError(f"{where}: [agent]: {exc}") from None
    controllers = data.get("controllers", {})
    _check_controllers(controllers, where)
    return Profile(name=label, description=str(data.get("description", "")), step_s=step, vehicle=vehicle,
                   sensor=sensor, agent=agent, human=dict(data.get("human", {})), controllers=controllers)


def _check_controllers(controllers: Any, where: str) -> None:
    """Each [controllers.NAME] table must load over the shipped file of that baseline."""
    if not isinstance(controllers, Mapping):
        raise ProfileError(f"{where}: [controllers] = {controllers!r}: must be a table")
    for name, over in controllers.items():
        spec = registry().get(name)
        if spec is not None and spec.check_params is not None:
            try:
                spec.check_params(dict(over))
            except ParamsError as exc:
                raise ProfileError(f"{where}: controllers.{name}: {exc}") from None
            continue
        if name not in BASELINES:
            takes = [n for n, s in registry().items() if s.check_params is not None]
            raise ProfileError(f"{where}: controllers.{name}: unknown baseline (known: "
                               f"{', '.join([*takes, *BASELINES])})")
        b = BASELINES[name]
        try:
            load_params(b.params_class(), b.data, dict(over))
        except ParamsError as exc:
            raise ProfileError(f"{where}: controllers.{name}: {exc}") from None
