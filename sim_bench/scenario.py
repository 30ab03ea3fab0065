"""Scenarios as data: TOML files -> a seeded `World`.

    sc = load_scenario("leader_aggressive")          # a shipped name, or a path to a .toml
    world = sc.build()                                # the file's seed
    world = sc.build(seed=7)                          # repeat 7 of the same test
    sc.draw(seed=7)                                   # just the drawn values (for a run log)
    sc.with_changes({"surface": "icy"})               # a variant, checked like a file

File layout (every key is checked: an unknown key, a wrong type or a bad value is
refused with the key path and the value named):

    name = "stationary_hazard"          # optional, defaults to the file name
    description = "..."
    seed = 1                            # int >= 0
    duration_s = 20.0
    dt_s = 0.001                        # world sub-step
    end_when_stopped_s = 3.0            # optional: end once everything has stood still this long
    surface = "dry"                     # dry | wet | icy | a friction coefficient

    [ego]
    speed_mps = { uniform = [1.0, 3.0] }
    position_m = 0.0
    [ego.vehicle]                       # VehicleParams fields to override
    [sonar]                             # SonarParams fields to override

    [[road_users]]
    kind = "stationary_hazard" | "leader" | "neighbour" | "pedestrian"
    ...                                 # the kind's keys, see _KINDS below

Any number may instead be random, drawn from the seed:
    { uniform = [lo, hi] }   { normal = [mean, sd], clip = [lo, hi] }   { choice = [a, b, ...] }
Each consumer draws from its own stream (SeedSequence(seed, spawn_key=...)), so adding a
road user does not change the others' draws, and sonar noise never shifts the traffic.
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from eeec import tomlfile
from sim_bench.road_users import (
    PROFILES, CrossingPedestrian, DriverProfile, HumanDrivenVehicle, Pedestrian, PedestrianParams, ScriptedVehicle,
    StationaryHazard)
from sim_bench.domains import check_domain
from sim_bench.sonar import SonarArray, SonarParams, default_mounts
from sim_bench.vehicle import ParamError, Vehicle, VehicleParams, surface_mu
from sim_bench.world import World

SCENARIO_DIR = pathlib.Path(__file__).resolve().parent / "scenarios"
DEFAULT_SCENARIO = "leader_aggressive"   # the embedded default of `eeec bench`

# stream keys of SeedSequence(seed, spawn_key=...): stable whatever the file contains
_EGO_STREAM, _SONAR_STREAM, _USER_PARAM_STREAM, _USER_RUN_STREAM = 0, 1, 2, 3


class ScenarioError(ValueError):
    """A bad scenario file; the message names the file, the key and the value."""


def list_scenarios(with_folders: bool = False) -> list[str]:
    """The shipped scenarios' names; `with_folders`: those in sub-folders (`comparison/...`) after them."""
    names = tomlfile.shipped_names(SCENARIO_DIR)
    if with_folders:
        names += [n for n in tomlfile.shipped_names(SCENARIO_DIR, recursive=True) if "/" in n]
    return names


def load_scenario(name_or_path: str | pathlib.Path) -> "Scenario":
    """A shipped scenario by name, or a TOML file by path; checked in full before returning."""
    path = tomlfile.resolve(name_or_path, SCENARIO_DIR, "scenario", ScenarioError, recursive=True)
    raw = tomlfile.read_toml(path, path.name, ScenarioError)
    return Scenario.from_mapping(raw, source=path.name, default_name=path.stem)


# ------------------------------------------------------------------ random values

class _Draw:
    """Resolves a value that may be random; mode 'lo'/'hi' picks the extremes (validation)."""

    def __init__(self, rng: np.random.Generator | None, mode: str, where: Callable[[str], str]) -> None:
        self.rng, self.mode, self.where = rng, mode, where

    def __call__(self, key: str, spec: Any) -> Any:
        if not isinstance(spec, dict):
            return spec
        kinds = [k for k in ("uniform", "normal", "choice") if k in spec]
        extra = set(spec) - {"uniform", "normal", "choice", "clip"}
        if len(kinds) != 1 or extra or ("clip" in spec and "normal" not in spec):
            raise ScenarioError(f"{self.where(key)} = {spec!r}: a random value is one of "
                                "{uniform = [lo, hi]}, {normal = [mean, sd], clip = [lo, hi]}, {choice = [...]}")
        kind = kinds[0]
        arg = spec[kind]
        if kind == "choice":
            if not isinstance(arg, list) or not arg:
                raise ScenarioError(f"{self.where(key)}.choice = {arg!r}: must be a non-empty list")
            if self.mode == "lo":
                return arg[0]
            if self.mode == "hi":
                return arg[-1]
            return arg[int(self.rng.integers(len(arg)))]
        pair = _number_pair(arg, f"{self.where(key)}.{kind}")
        if kind == "uniform":
            lo, hi = pair
            if lo > hi:
                raise ScenarioError(f"{self.where(key)}.uniform = {arg!r}: lo must be <= hi")
            return lo if self.mode == "lo" else hi if self.mode == "hi" else float(self.rng.uniform(lo, hi))
        mean, sd = pair
        if sd < 0:
            raise ScenarioError(f"{self.where(key)}.normal = {arg!r}: sd must be >= 0")
        clip = _number_pair(spec["clip"], f"{self.where(key)}.clip") if "clip" in spec else (-math.inf, math.inf)
        if clip[0] > clip[1]:
            raise ScenarioError(f"{self.where(key)}.clip = {spec['clip']!r}: lo must be <= hi")
        if self.mode in ("lo", "hi"):
            # +-4 sd covers any draw that matters; clipped like a real one
            value = mean - 4 * sd if self.mode == "lo" else mean + 4 * sd
        else:
            value = float(self.rng.normal(mean, sd))
        return min(clip[1], max(clip[0], value))


def _number_pair(value: Any, where: str) -> tuple[float, float]:
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise ScenarioError(f"{where} = {value!r}: must be a list of two numbers")
    return float(value[0]), float(value[1])


# ------------------------------------------------------------------ the schema

_NUM = (int, float)


@dataclass(frozen=True)
class _Key:
    types: tuple[type, ...]
    default: Any = None
    required: bool = False
    bounds: tomlfile.Bounds | None = None   # a number's range (the one text of eeec.tomlfile)
    choices: tuple[str, ...] = ()          # a string's allowed values
    randomisable: bool = True


_POSITIVE = tomlfile.Bounds(0, lo_open=True)
_NON_NEGATIVE = tomlfile.Bounds(0)


_TOP = {
    "name": _Key((str,), randomisable=False),
    "description": _Key((str,), "", randomisable=False),
    "seed": _Key((int,), 0, bounds=_NON_NEGATIVE, randomisable=False),
    "duration_s": _Key(_NUM, 30.0, bounds=_POSITIVE, randomisable=False),
    "dt_s": _Key(_NUM, 0.001, bounds=tomlfile.Bounds(0, 0.1, lo_open=True), randomisable=False),
    "surface": _Key((str, int, float), "dry"),
    # end early once the ego and every road user have stood still this long (None: never)
    "end_when_stopped_s": _Key(_NUM, None, bounds=_POSITIVE, randomisable=False),
    # the design domain the comparison judges it in (sim_bench.domains); None: in no comparison
    "domain": _Key((str,), None, randomisable=False),
    "ego": _Key((dict,), None),
    "sonar": _Key((dict,), None, randomisable=False),
    "road_users": _Key((list,), None, randomisable=False),
}
_EGO = {
    "speed_mps": _Key(_NUM, 0.0, bounds=_NON_NEGATIVE),
    "position_m": _Key(_NUM, 0.0),
    "vehicle": _Key((dict,), None, randomisable=False),
}
_HUMAN = {
    "profile": _Key((str, dict), "calm"),
    "speed_mps": _Key(_NUM + (str,), 2.0),    # a number, or "ego" for the ego's initial speed
    "v_max_mps": _Key(_NUM, 3.0, bounds=_POSITIVE),
    "cruise_mps": _Key(_NUM, None, bounds=_NON_NEGATIVE),
    "length_m": _Key(_NUM, 0.5, bounds=_POSITIVE),
    "width_m": _Key(_NUM, 0.3, bounds=_POSITIVE),
    "name": _Key((str,), None, randomisable=False),
}
_KINDS: dict[str, dict[str, _Key]] = {
    "stationary_hazard": {
        "distance_m": _Key(_NUM, required=True, bounds=_POSITIVE),    # ego front -> hazard
        "length_m": _Key(_NUM, 0.3, bounds=_POSITIVE),
        "width_m": _Key(_NUM, 0.5, bounds=_POSITIVE),
        "lane_offset_m": _Key(_NUM, 0.0),
        "name": _Key((str,), None, randomisable=False),
    },
    "leader": {
        **_HUMAN,
        "gap_m": _Key(_NUM, required=True, bounds=_POSITIVE),         # ego front -> leader rear
        "lane_offset_m": _Key(_NUM, 0.0),
    },
    "neighbour": {
        **_HUMAN,
        "side": _Key((str,), "left", choices=("left", "right")),
        "lane_offset_m": _Key(_NUM, 0.7, bounds=_POSITIVE),           # centre-to-centre, sign from side
        "offset_m": _Key(_NUM, 0.0),     # neighbour front - ego front (> 0: ahead)
    },
    "target": {   # a scripted test target (Euro NCAP CCR targets, cut-out, stop-and-go)
        "gap_m": _Key(_NUM, None, bounds=_POSITIVE),                  # ego front -> target rear ...
        "start_ttc_s": _Key(_NUM, None, bounds=_POSITIVE),            # ... or from the TTC at the start
        "speed_mps": _Key(_NUM, 0.0, bounds=_NON_NEGATIVE),
        "v_max_mps": _Key(_NUM, 3.0, bounds=_POSITIVE),
        "length_m": _Key(_NUM, 0.5, bounds=_POSITIVE),
        "width_m": _Key(_NUM, 0.3, bounds=_POSITIVE),
        "lane_offset_m": _Key(_NUM, 0.0),
        "segments": _Key((list,), None, randomisable=False),         # [[duration_s, accel_mps2], ...]
        "repeat": _Key((bool,), False, randomisable=False),
        "time_scale": _Key(_NUM, 1.0, bounds=_POSITIVE),
        "brake_at_s": _Key(_NUM, None, bounds=_NON_NEGATIVE),
        "decel_mps2": _Key(_NUM, 0.0, bounds=_NON_NEGATIVE),
        "cut_out_at_s": _Key(_NUM, None, bounds=_NON_NEGATIVE),
        "cut_out_lateral_mps": _Key(_NUM, 1.0, bounds=_POSITIVE),
        "cut_out_to_m": _Key(_NUM, 0.7),
        "name": _Key((str,), None, randomisable=False),
    },
    "crossing_pedestrian": {   # Euro NCAP CPNA / CPFA (sim_bench/ncap.py writes the shipped ones)
        "side": _Key((str,), "near", choices=("near", "far")),
        "impact_fraction": _Key(_NUM, 0.5, bounds=tomlfile.Bounds(0.0, 1.0)),
        "impact_ttc_s": _Key(_NUM, 4.0, bounds=_POSITIVE),        # the ego at its start speed meets the line then
        "start_lateral_m": _Key(_NUM, 0.7, bounds=_POSITIVE),     # start, from the ego's centre line
        "walk_speed_mps": _Key(_NUM, 0.278, bounds=_POSITIVE),
        "accel_distance_m": _Key(_NUM, 0.2, bounds=_NON_NEGATIVE),
        "width_m": _Key(_NUM, 0.1, bounds=_POSITIVE),
        "depth_m": _Key(_NUM, 0.06, bounds=_POSITIVE),
        "name": _Key((str,), None, randomisable=False),
    },
    "pedestrian": {
        **{f.name: _Key(_NUM if f.type == "float" else (str,), f.default)
           for f in dataclasses.fields(PedestrianParams)},
        "name": _Key((str,), None, randomisable=False),
    },
}


def _resolve(table: Any, schema: Mapping[str, _Key], where: str, draw: _Draw) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise ScenarioError(f"{draw.where(where)} = {table!r}: must be a table")
    for key in table:
        if key not in schema:
            raise ScenarioError(f"{draw.where(_join(where, key))}: unknown key (known: {', '.join(sorted(schema))})")
    out: dict[str, Any] = {}
    for key, spec in schema.items():
        path = _join(where, key)
        if key not in table:
            if spec.required:
                raise ScenarioError(f"{draw.where(path)}: missing (required)")
            out[key] = spec.default
            continue
        raw = table[key]
        # a table where a value belongs is a random value (the draw explains a malformed one)
        randomised = spec.randomisable and isinstance(raw, dict) and (dict not in spec.types or _is_random(raw))
        value = draw(path, raw) if randomised else raw
        if (isinstance(value, bool) and bool not in spec.types) or not isinstance(value, spec.types):
            raise ScenarioError(f"{draw.where(path)} = {raw!r}: must be {_type_names(spec.types)}")
        if spec.bounds is not None and not isinstance(value, (str, bool)):
            spec.bounds.check(value, draw.where(path), ScenarioError)
        if spec.choices and isinstance(value, str) and value not in spec.choices:
            raise ScenarioError(f"{draw.where(path)} = {value!r}: must be one of {', '.join(spec.choices)}")
        out[key] = float(value) if isinstance(value, int) and float in spec.types else value
    return out


def _type_names(types: tuple[type, ...]) -> str:
    names = {int: "an integer", float: "a number", str: "a string", dict: "a table", list: "a list"}
    if float in types:
        types = tuple(t for t in types if t is not int)
    return " or ".join(names.get(t, t.__name__) for t in types)


def _is_random(raw: Any) -> bool:
    return isinstance(raw, dict) and bool(raw) and set(raw) <= {"uniform", "normal", "choice", "clip"}


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _params(cls: type, table: Any, where: str, draw: _Draw, base: Any = None) -> Any:
    """A parameter dataclass from a TOML table of field overrides (values may be random)."""
    if table is None:
        table = {}
    if not isinstance(table, dict):
        raise ScenarioError(f"{draw.where(where)} = {table!r}: must be a table")
    names = {f.name: f for f in dataclasses.fields(cls)}
    values: dict[str, Any] = {}
    for key, raw in table.items():
        if key not in names:
            raise ScenarioError(f"{draw.where(_join(where, key))}: unknown key (known: {', '.join(sorted(names))})")
        values[key] = draw(_join(where, key), raw)
    try:
        return dataclasses.replace(base, **values) if base is not None else cls(**values)
    except ParamError as exc:
        if exc.param is not None:
            raise ScenarioError(f"{draw.where(_join(where, exc.param))} = {exc.value!r}: {exc.reason}") from None
        raise ScenarioError(f"{draw.where(where)}: {exc}") from None
    except TypeError as exc:
        raise ScenarioError(f"{draw.where(where)}: {exc}") from None


# ------------------------------------------------------------------ the scenario

@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    seed: int
    duration_s: float
    dt_s: float
    source: str
    raw: Mapping[str, Any]
    end_when_stopped_s: float | None = None
    domain: str | None = None

    @classmethod
    def from_mapping(cls, raw: Mapping[str, Any], *, source: str = "<scenario>",
                     default_name: str = "scenario") -> "Scenario":
        where = lambda key: f"{source}: {key}"  # noqa: E731
        top = _resolve(dict(raw), _TOP, "", _Draw(None, "lo", where))
        if top["domain"] is not None and (why := check_domain(top["domain"])):
            raise ScenarioError(f"{where('domain')} = {top['domain']!r}: {why}")
        sc = cls(top["name"] or default_name, top["description"], top["seed"], top["duration_s"], top["dt_s"],
                 source, dict(raw), top["end_when_stopped_s"], top["domain"])
        # every random value at both ends of its range, and one real draw, must build
        for mode in ("lo", "hi"):
            sc._build(sc.seed, mode)
        sc.build()
        return sc

    def with_changes(self, changes: Mapping[str, Any]) -> "Scenario":
        """A copy with some keys replaced (tables merge, e.g. {"surface": "icy",
        "ego": {"vehicle": {"dead_time_s": 0.05}}}; a list such as road_users is replaced whole),
        checked like a file."""
        def merge(base: Any, new: Any) -> Any:
            if isinstance(base, dict) and isinstance(new, dict) and not _is_random(new):
                out = dict(base)
                for k, v in new.items():
                    out[k] = merge(base.get(k), v)
                return out
            return new
        raw = merge(dict(self.raw), dict(changes))
        raw.setdefault("name", self.name)
        return Scenario.from_mapping(raw, source=f"{self.source} (changed)", default_name=self.name)

    def draw(self, seed: int | None = None) -> dict[str, Any]:
        """The concrete values one seed gives (what a run log should record)."""
        return self._build(self.seed if seed is None else seed, "rng")[1]

    def build(self, seed: int | None = None, *, auto_sonar: bool = True) -> World:
        """A fresh World for this scenario; the same seed gives the same traffic and noise."""
        world, drawn = self._build(self.seed if seed is None else seed, "rng", auto_sonar)
        world.drawn = drawn  # type: ignore[attr-defined]
        world.scenario = self  # type: ignore[attr-defined]
        return world

    # -- internals ----------------------------------------------------------------
    def _where(self, key: str) -> str:
        return f"{self.source}: {key}"

    def _build(self, seed: int, mode: str, auto_sonar: bool = True) -> tuple[World, dict[str, Any]]:
        def stream(*key: int) -> np.random.Generator:
            return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))

        draw = _Draw(stream(_EGO_STREAM) if mode == "rng" else None, mode, self._where)
        top = _resolve(dict(self.raw), _TOP, "", draw)
        try:
            mu = surface_mu(top["surface"])
        except ParamError as exc:
            raise ScenarioError(f"{self._where('surface')} = {top['surface']!r}: {str(exc).split(': ', 1)[1]}") from None
        ego_t = _resolve(top["ego"] or {}, _EGO, "ego", draw)
        vparams = _params(VehicleParams, ego_t["vehicle"], "ego.vehicle", draw)
        top_speed = vparams.steady_speed(1.0, mu)
        if ego_t["speed_mps"] > top_speed:
            raise ScenarioError(f"{self._where('ego.speed_mps')} = {ego_t['speed_mps']!r}: above the vehicle's "
                                f"top speed {top_speed:.2f} m/s on this surface")
        ego = Vehicle(vparams, mu=mu, position_m=ego_t["position_m"], speed_mps=ego_t["speed_mps"])
        sparams = _params(SonarParams, top["sonar"], "sonar", draw)
        sonars = SonarArray(sparams, default_mounts(vparams.length_m, vparams.width_m))
        drawn: dict[str, Any] = {"seed": seed, "mu": mu, "ego_speed_mps": ego.v, "road_users": []}

        users_raw = top["road_users"] or []
        users = []
        names: set[str] = set()
        for i, raw in enumerate(users_raw):
            where = f"road_users[{i}]"
            if not isinstance(raw, dict):
                raise ScenarioError(f"{self._where(where)} = {raw!r}: must be a table")
            kind = raw.get("kind")
            if kind not in _KINDS:
                raise ScenarioError(f"{self._where(where + '.kind')} = {kind!r}: must be one of {', '.join(_KINDS)}")
            udraw = _Draw(stream(_USER_PARAM_STREAM, i) if mode == "rng" else None, mode, self._where)
            spec = _resolve({k: v for k, v in raw.items() if k != "kind"}, _KINDS[kind], where, udraw)
            user = self._make_user(kind, spec, where, udraw, ego, mu, stream(_USER_RUN_STREAM, i))
            if user.name in names:
                raise ScenarioError(f"{self._where(where + '.name')} = {user.name!r}: another road user has it")
            names.add(user.name)
            users.append(user)
            drawn["road_users"].append({**{k: v for k, v in spec.items() if not isinstance(v, dict)},
                                        "kind": kind, "name": user.name})
        world = World(ego, users, sonars, sonar_rng=stream(_SONAR_STREAM), dt=top["dt_s"],
                      auto_sonar=auto_sonar, name=self.name)
        return world, drawn

    def _make_target(self, spec: dict[str, Any], where: str, ego: Vehicle, mu: float) -> Any:
        if (spec["gap_m"] is None) == (spec["start_ttc_s"] is None):
            raise ScenarioError(f"{self._where(where)}: give exactly one of gap_m and start_ttc_s")
        if spec["speed_mps"] > spec["v_max_mps"]:
            raise ScenarioError(f"{self._where(where + '.speed_mps')} = {spec['speed_mps']!r}: above v_max_mps "
                                f"{spec['v_max_mps']!r}")
        gap = spec["gap_m"]
        if gap is None:
            closing = ego.v - spec["speed_mps"]
            if closing <= 0.0:
                raise ScenarioError(f"{self._where(where + '.start_ttc_s')}: the ego ({ego.v:g} m/s) is not closing "
                                    f"on the target ({spec['speed_mps']:g} m/s), so no TTC defines the gap")
            gap = spec["start_ttc_s"] * closing
            spec["gap_m"] = gap
        segments = spec["segments"] or []
        if not isinstance(segments, list) or not all(
                isinstance(seg, list) and len(seg) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                                for x in seg) and seg[0] > 0 for seg in segments):
            raise ScenarioError(f"{self._where(where + '.segments')} = {segments!r}: must be a list of "
                                "[duration_s > 0, accel_mps2] pairs")
        if segments and spec["brake_at_s"] is not None:
            raise ScenarioError(f"{self._where(where)}: give segments or brake_at_s, not both")
        return ScriptedVehicle(ego.x + gap + spec["length_m"], spec["speed_mps"], v_max_mps=spec["v_max_mps"],
                               length_m=spec["length_m"], width_m=spec["width_m"], y_m=spec["lane_offset_m"],
                               name=spec["name"] or "target", segments=[(float(d), float(a)) for d, a in segments],
                               repeat=spec["repeat"], time_scale=spec["time_scale"], brake_at_s=spec["brake_at_s"],
                               decel_mps2=spec["decel_mps2"], cut_out_at_s=spec["cut_out_at_s"],
                               cut_out_lateral_mps=spec["cut_out_lateral_mps"], cut_out_to_m=spec["cut_out_to_m"],
                               mu=mu)

    def _make_crossing(self, spec: dict[str, Any], where: str, ego: Vehicle) -> CrossingPedestrian:
        """Near side = the right kerb (y < 0, right-hand traffic), far side = the left. The impact
        point is `impact_fraction` of the ego's width from the side the pedestrian comes from."""
        if ego.v <= 0.0:
            raise ScenarioError(f"{self._where(where)}: a crossing pedestrian is timed on the ego's start speed, "
                                f"which is {ego.v:g} m/s (set ego.speed_mps > 0)")
        w = ego.params.width_m
        sign = -1.0 if spec["side"] == "near" else 1.0         # the side it starts on
        y_start = sign * spec["start_lateral_m"]
        y_impact = sign * (w / 2.0 - spec["impact_fraction"] * w)
        if abs(y_start) <= w / 2.0:
            raise ScenarioError(f"{self._where(where + '.start_lateral_m')} = {spec['start_lateral_m']!r}: "
                                f"must be beyond the ego's half width ({w / 2.0:g} m)")
        t_walk = CrossingPedestrian.travel_time(abs(y_impact - y_start), spec["walk_speed_mps"],
                                                spec["accel_distance_m"])
        t_start = spec["impact_ttc_s"] - t_walk
        if t_start < 0.0:
            raise ScenarioError(f"{self._where(where + '.impact_ttc_s')} = {spec['impact_ttc_s']!r}: the "
                                f"pedestrian needs {t_walk:.2f} s to reach the impact point")
        x_line = ego.x + ego.v * spec["impact_ttc_s"]
        spec["t_start_s"] = round(t_start, 4)
        spec["y_impact_m"] = round(y_impact, 4)
        return CrossingPedestrian(x_line, y_start, -y_start, t_start, spec["walk_speed_mps"],
                                  spec["accel_distance_m"], width_m=spec["width_m"], depth_m=spec["depth_m"],
                                  name=spec["name"] or "pedestrian")

    def _make_user(self, kind: str, spec: dict[str, Any], where: str, draw: _Draw, ego: Vehicle, mu: float,
                   rng: np.random.Generator) -> Any:
        if kind == "stationary_hazard":
            return StationaryHazard(ego.x + spec["distance_m"], length_m=spec["length_m"], width_m=spec["width_m"],
                                    y_m=spec["lane_offset_m"], name=spec["name"] or "hazard")
        if kind == "target":
            return self._make_target(spec, where, ego, mu)
        if kind == "crossing_pedestrian":
            return self._make_crossing(spec, where, ego)
        if kind == "pedestrian":
            params = {k: v for k, v in spec.items() if k != "name"}
            try:
                return Pedestrian(PedestrianParams(**params), name=spec["name"] or "pedestrian")
            except ParamError as exc:
                if exc.param is None:
                    raise ScenarioError(f"{self._where(where)}: {exc}") from None
                raise ScenarioError(f"{self._where(_join(where, exc.param))} = {exc.value!r}: {exc.reason}") from None
        # leader / neighbour: a human-driven car
        profile = spec["profile"]
        if isinstance(profile, str):
            if profile not in PROFILES:
                raise ScenarioError(f"{self._where(where + '.profile')} = {profile!r}: must be one of "
                                    f"{', '.join(PROFILES)} or a table of DriverProfile fields")
            prof = PROFILES[profile]
        else:
            base_name = profile.get("base", "calm")
            if base_name not in PROFILES:
                raise ScenarioError(f"{self._where(where + '.profile.base')} = {base_name!r}: must be one of "
                                    f"{', '.join(PROFILES)}")
            prof = _params(DriverProfile, {k: v for k, v in profile.items() if k != "base"},
                           where + ".profile", draw, base=PROFILES[base_name])
        speed = spec["speed_mps"]
        if isinstance(speed, str):
            if speed != "ego":
                raise ScenarioError(f"{self._where(where + '.speed_mps')} = {speed!r}: must be a number or \"ego\"")
            speed = ego.v
            spec["speed_mps"] = speed
        if not 0.0 <= speed <= spec["v_max_mps"]:
            raise ScenarioError(f"{self._where(where + '.speed_mps')} = {speed!r}: must be in [0, v_max_mps = "
                                f"{spec['v_max_mps']!r}]")
        if kind == "leader":
            x_front = ego.x + spec["gap_m"] + spec["length_m"]
            y = spec["lane_offset_m"]
        else:
            x_front = ego.x + spec["offset_m"]
            y = spec["lane_offset_m"] if spec["side"] == "left" else -spec["lane_offset_m"]
        name = spec["name"] or ("leader" if kind == "leader" else f"neighbour_{spec['side']}")
        return HumanDrivenVehicle(x_front, speed, prof, rng, v_max_mps=spec["v_max_mps"],
                                  cruise_mps=spec["cruise_mps"], mu=mu, length_m=spec["length_m"],
                                  width_m=spec["width_m"], y_m=y, name=name)
