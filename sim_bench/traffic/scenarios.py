"""Traffic scenarios as data: `scenarios/<name>.toml`, or a TOML file of the user's.

Kinds: `ring` (Sugiyama's circuit: N vehicles evenly spaced on a ring network), `highway`
(one lane, vehicles entering at a flow, a share of the human drivers aggressive), `platoon`
(a scripted leader and N followers: string stability), `type2` (the paper's Table 7 setups).
Every key is checked; an unknown key or a bad value names the file, the key and the value.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from eeec import tomlfile

from .datafiles import read_toml, shipped
from .expression import ChannelError, ChannelParams
from .networks import NETWORKS, network_path
from .profiles import ProfileError, load_profile

__all__ = ["Scenario", "ScenarioError", "load_scenario", "scenario_names", "KINDS"]

KINDS = ("ring", "highway", "platoon", "type2")


class ScenarioError(ValueError):
    """A bad traffic scenario: the message names the file, the key and the value."""


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    kind: str
    network: str                      # a shipped network name or a .net.xml path
    profile: str = "passenger"
    duration_s: float = 300.0
    warmup_s: float = 0.0
    desired_speed_mps: float = 20.0
    start_speed_mps: float = 0.0
    vehicles: int = 22                # ring
    followers: int = 10               # platoon
    start_gap_m: float = 40.0         # platoon
    flow_veh_h: float = 1500.0        # highway
    detector_m: float = 4000.0        # highway
    penetrations: tuple[float, ...] = (0.0, 0.25, 0.5, 1.0)
    seeds: int = 3
    human: Mapping[str, Any] = field(default_factory=dict)        # SUMO vType attributes over the profile's
    aggressive: Mapping[str, Any] = field(default_factory=dict)   # share, vType attributes, brake manoeuvres
    leader: Mapping[str, Any] = field(default_factory=dict)       # platoon leader's speed drop
    v2v: Mapping[str, Any] = field(default_factory=dict)          # V2V channel defaults (expression.ChannelParams)
    setups: tuple[int, ...] = (1, 2, 3, 4, 5)                     # type2
    reps: int = 50                                                # type2

    def network_file(self) -> Path:
        if self.network in NETWORKS:
            return network_path(self.network)
        return Path(self.network)


_AGGRESSIVE_KEYS = {"share", "tau", "accel", "decel", "sigma", "minGap", "brakes_per_min", "brake_decel_mps2",
                    "brake_drop", "speedFactor"}
_LEADER_KEYS = {"drop_to_mps", "decel_mps2", "at_s", "hold_s", "accel_mps2"}


def scenario_names() -> list[str]:
    return shipped("scenarios")


def _fail(where: str, key: str, value: Any, why: str) -> ScenarioError:
    return ScenarioError(f"{where}: {key} = {value!r}: {why}")


def _num(where: str, key: str, value: Any, lo: float, hi: float | None = None, lo_open: bool = False) -> float:
    return tomlfile.Bounds(lo, hi, lo_open).check(value, f"{where}: {key}", ScenarioError)


def load_scenario(name_or_path: str) -> Scenario:
    data, where, label = read_toml(name_or_path, "scenarios", "scenario", ScenarioError)
    return scenario_from_dict(data, where, label)


def scenario_from_dict(data: Mapping[str, Any], where: str = "scenario", label: str = "custom") -> Scenario:
    known = {f.name: f for f in dataclasses.fields(Scenario) if f.name != "name"}
    for key in data:
        if key not in known:
            raise ScenarioError(f"{where}: unknown key {key!r} (known: {', '.join(sorted(known))})")
    for key in ("kind", "network"):
        if key not in data:
            raise ScenarioError(f"{where}: {key} is missing")
    out: dict[str, Any] = {"name": label, "description": str(data.get("description", ""))}
    kind = data["kind"]
    if kind not in KINDS:
        raise _fail(where, "kind", kind, f"must be one of {', '.join(KINDS)}")
    out["kind"] = kind
    if not isinstance(data["network"], str):
        raise _fail(where, "network", data["network"], "must be a network name or a .net.xml path")
    out["network"] = data["network"]
    if "profile" in data:
        try:
            load_profile(str(data["profile"]))
        except ProfileError as exc:
            raise ScenarioError(f"{where}: profile: {exc}") from None
        out["profile"] = str(data["profile"])
    for key, lo, hi, lo_open in (("duration_s", 0.0, 86_400.0, True), ("warmup_s", 0.0, 86_400.0, False),
                                 ("desired_speed_mps", 0.0, 80.0, True), ("start_speed_mps", 0.0, 80.0, False),
                                 ("start_gap_m", 0.0, 10_000.0, True), ("flow_veh_h", 0.0, 10_000.0, True),
                                 ("detector_m", 0.0, 1e6, True)):
        if key in data:
            out[key] = _num(where, key, data[key], lo, hi, lo_open)
    for key, lo in (("vehicles", 1), ("followers", 1), ("seeds", 1), ("reps", 1)):
        if key in data:
            out[key] = tomlfile.value(data[key], int, f"{where}: {key}", ScenarioError,
                                      tomlfile.Bounds(lo, integer=True))
    if "penetrations" in data:
        ps = data["penetrations"]
        if not isinstance(ps, list) or not ps:
            raise _fail(where, "penetrations", ps, "must be a non-empty list of shares in [0, 1]")
        out["penetrations"] = tuple(_num(where, "penetrations[]", p, 0.0, 1.0) for p in ps)
    if "setups" in data:
        s = data["setups"]
        if not isinstance(s, list) or any(x not in (1, 2, 3, 4, 5) for x in s) or not s:
            raise _fail(where, "setups", s, "must be a list of Table 7 setups (1-5)")
        out["setups"] = tuple(s)
    for key, allowed in (("aggressive", _AGGRESSIVE_KEYS), ("leader", _LEADER_KEYS), ("human", None), ("v2v", None)):
        if key in data:
            table = data[key]
            if not isinstance(table, Mapping):
                raise _fail(where, key, table, "must be a table")
            for k, v in table.items():
                if allowed is not None and k not in allowed:
                    raise ScenarioError(f"{where}: unknown key {key}.{k} (known: {', '.join(sorted(allowed))})")
                if k != "carFollowModel":
                    tomlfile.value(v, float, f"{where}: {key}.{k}", ScenarioError)
            out[key] = dict(table)
    if "share" in out.get("aggressive", {}):
        _num(where, "aggressive.share", out["aggressive"]["share"], 0.0, 1.0)
    if "v2v" in out:
        try:
            ChannelParams.from_dict(out["v2v"])
        except ChannelError as exc:
            raise ScenarioError(f"{where}: {exc}") from None
    sc = Scenario(**out)
    if sc.warmup_s >= sc.duration_s:
        raise _fail(where, "warmup_s", sc.warmup_s, f"must be below duration_s ({sc.duration_s:g})")
    return sc
