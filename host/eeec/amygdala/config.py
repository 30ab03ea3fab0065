"""The amygdala's parameters: one frozen dataclass tree, loadable from TOML and validated.

Every number the appraisal, the fear computation, the levels, the driving rules and
the traffic-pattern learner use lives here; `default_config.toml` ships the same
defaults (a test checks they agree) and documents each key.

A user file only needs the keys it changes; everything else keeps its default.
Anything wrong (unknown key, wrong type, out-of-range value, inconsistent level
boundaries) raises `ConfigError` naming the key path and the value.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

from eeec import tomlfile

__all__ = [
    "AppraisalConfig", "FearConfig", "LevelsConfig", "RulesConfig", "LearningConfig", "IntrusionConfig",
    "ExpressionConfig",
    "Config", "ConfigError", "load_config", "config_from_dict", "DEFAULT_CONFIG_NAME",
]

DEFAULT_CONFIG_NAME = "default_config.toml"


class ConfigError(ValueError):
    """An invalid amygdala configuration; the message names the key path and value."""


def _num(default: float, lo: float | None = None, hi: float | None = None,
         lo_open: bool = False, hi_open: bool = False) -> Any:
    """A float field with an allowed range, checked by the loader (tomlfile.Bounds)."""
    return tomlfile.bounded(default, lo, hi, lo_open=lo_open, hi_open=hi_open)


def _int(default: int, lo: int | None = None, hi: int | None = None) -> Any:
    return tomlfile.bounded(default, lo, hi, integer=True)


@dataclass(frozen=True)
class AppraisalConfig:
    """Percept -> the six dimensionless FIS inputs (see docs/appraisal.md)."""

    # Stopping sight distance, eq. 2 in SI units: SSD = v*t_r + v^2 / (2*a).
    reaction_time_s: float = _num(0.5, 0.0, 10.0)
    decel_mps2: float = _num(3.0, 0.0, 20.0, lo_open=True)
    # Standstill margin added to the SSD: the gap that must remain after stopping
    # (> 0, so importance and achievement stay defined at standstill).
    margin_m: float = _num(1.5, 0.0, None, lo_open=True)
    # Gap at which Distance reads 1 (Very High); Proximity falls from 1 at the
    # required gap to 0 ("no chance") this far beyond it.
    horizon_m: float = _num(9.0, 0.0, None, lo_open=True)
    # Speed at which the Speed input reads 1 (Very High).
    v_ref_mps: float = _num(12.0, 0.0, None, lo_open=True)
    # AchGoal rises from 0 at gap = required gap to 1 at gap = (1 + ach_span) * required gap.
    ach_span: float = _num(3.0, 0.0, None, lo_open=True)
    # SenseOfReality = sor_floor + (1 - sor_floor) * confidence.
    sor_floor: float = _num(0.5, 0.0, 1.0)


@dataclass(frozen=True)
class FearConfig:
    """Fear-Potential = f_F(|Desire|, Likelihood, Ig) and the fear threshold."""

    # f_F = phi(U') * phi(L') * phi(Ig') with phi(x) = 1 - (1 - x)^lift: a product
    # (zero when any factor is zero) of concave lifts (slope at most `lift`).
    # lift = 1 is the plain product.
    lift: float = _num(2.0, 1.0, 10.0)
    # Stretch each FIS output onto [0, 1] before combining: the band a centroid gives
    # when only the lowest output term fires reads 0, the highest-term band reads 1.
    stretch_outputs: bool = True
    # Fear-Threshold of the traceability algorithm.
    threshold: float = _num(0.04, 0.0, 1.0, hi_open=True)


@dataclass(frozen=True)
class LevelsConfig:
    """Crisp boundaries between Very Low | Low | Medium | High | Very High."""

    boundaries: tuple[float, ...] = (0.17, 0.375, 0.62, 0.83)
    # A level is left downwards only when the intensity is below its lower boundary
    # by this much (entering a higher level is immediate): stops chatter at a boundary.
    hysteresis: float = _num(0.05, 0.0, 0.2)


@dataclass(frozen=True)
class RulesConfig:
    """Driving rules i-iii and how they become a Command."""

    v_max_mps: float = _num(3.0, 0.0, None, lo_open=True)       # cruise speed
    # The paper's rates (0.05 high, 0.03 low) read as speed changes per 30 Hz control tick
    # (one sonar frame): 1.5 / 0.9 m/s^2. As m/s^2 the prototype could not follow a human
    # driver (docs/appraisal.md section 8; paper-literal-rates.toml).
    accel_high_mps2: float = _num(1.5, 0.0, None, lo_open=True)  # rule i
    accel_low_mps2: float = _num(0.9, 0.0, None, lo_open=True)   # rule ii
    decel_low_mps2: float = _num(0.9, 0.0, None, lo_open=True)   # rule i
    decel_high_mps2: float = _num(1.5, 0.0, None, lo_open=True)  # rule ii
    # Deceleration the hardware brake gives (reported as accel_mps2 under rule iii).
    brake_decel_mps2: float = _num(3.0, 0.0, None, lo_open=True)
    # Rules i/ii track v_max with acceleration (v_max - v) / this, capped by the rule's rates.
    cruise_time_constant_s: float = _num(1.0, 0.0, None, lo_open=True)
    # Between the required gap and a fully achieved safety goal, rules i/ii follow an obstacle
    # whose gap opens faster than this (a leader pulling away), toward its speed; below it
    # (sensor noise on a stationary obstacle) they hold the speed.
    follow_opening_mps: float = _num(0.2, 0.0, None)
    # Below this speed the vehicle counts as stopped (ends a held brake, see hold_brake).
    stop_speed_mps: float = _num(0.02, 0.0, None)
    # Once rule iii brakes, keep braking while still moving inside the required gap,
    # even if fear drops a level as the speed falls (a stop is finished, not abandoned).
    hold_brake: bool = True


@dataclass(frozen=True)
class LearningConfig:
    """Rule iv: the traffic-pattern learner."""

    window_s: float = _num(15.0, 0.0, None, lo_open=True)
    switch_threshold: int = _int(3, 1, None)
    hold_s: float = _num(6.0, 0.0, None)


@dataclass(frozen=True)
class IntrusionConfig:
    """Side-sonar intrusion (beyond the paper; off by default): an object a side sonar sees
    closing on the ego faster than the ego's own motion explains is walking toward its path,
    and counts as an obstacle at its distance ahead before it enters the front beam
    (docs/appraisal.md, "Side intrusion")."""

    enabled: bool = False
    # The side sonars sit at the front corners, their axes this far off the nose (left +, right -).
    # The bench builds the virtual car from this value when the option is on.
    side_heading_deg: float = _num(30.0, 15.0, 90.0)
    # Range-rate excess (m/s) beyond -v cos(heading) that marks an object moving toward the path.
    # A still object anywhere in the beam shows at most v (cos(h - half) - cos h), about 0.3 m/s at
    # 3 m/s for 30 +- 15 deg: the default sits above that.
    min_excess_mps: float = _num(0.35, 0.0, None, lo_open=True)
    window_s: float = _num(0.35, 0.0, 2.0, lo_open=True)          # range-rate fit window
    min_samples: int = _int(2, 2, 20)                              # fresh side pings in the fit
    max_range_m: float = _num(3.0, 0.0, None, lo_open=True)       # side echoes beyond this are ignored
    hold_s: float = _num(0.5, 0.0, 5.0)                            # an intrusion stands this long after it was last seen
    confidence: float = _num(0.8, 0.0, 1.0)                        # the percept confidence an intrusion carries


@dataclass(frozen=True)
class ExpressionConfig:
    """Fear expressed by the vehicle ahead (V2V, paper step 6a; docs/traffic.md): an early
    warning that raises the stretched Likelihood factor to at least `likelihood_weight` x the
    expressed fear intensity. Fear stays a product, so a follower far from its required gap
    (Undesirability, Ig near 0) is not moved by it. Used only when a percept carries one."""

    likelihood_weight: float = _num(1.0, 0.0, 1.0)   # 0 = ignore what the vehicle ahead expresses


@dataclass(frozen=True)
class Config:
    appraisal: AppraisalConfig = field(default_factory=AppraisalConfig)
    fear: FearConfig = field(default_factory=FearConfig)
    levels: LevelsConfig = field(default_factory=LevelsConfig)
    rules: RulesConfig = field(default_factory=RulesConfig)
    learning: LearningConfig = field(default_factory=LearningConfig)
    intrusion: IntrusionConfig = field(default_factory=IntrusionConfig)
    expression: ExpressionConfig = field(default_factory=ExpressionConfig)

    def __post_init__(self) -> None:
        # Checks that involve several keys; the per-key checks run in the loader
        # and again here so a Config built in code is just as safe.
        for section in dataclasses.fields(self):
            _check_section(getattr(self, section.name), section.name)
        _check_cross(self)


# --------------------------------------------------------------------------- loading

def load_config(path: str | Path | None = None) -> Config:
    """Shipped defaults when `path` is None, else the defaults overridden by the file."""
    if path is None:
        data = tomlfile.read_toml(resources.files(__package__).joinpath(DEFAULT_CONFIG_NAME), DEFAULT_CONFIG_NAME,
                                  ConfigError)
    else:
        data = tomlfile.read_toml(Path(path), f"config {path}", ConfigError)
    return config_from_dict(data)


def config_from_dict(data: Mapping[str, Any]) -> Config:
    """Build a Config from a nested mapping (missing keys keep their defaults)."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"config must be a table, got {type(data).__name__}")
    sections: dict[str, Any] = {}
    known = {f.name: f for f in dataclasses.fields(Config)}
    for name, value in data.items():
        if name not in known:
            raise ConfigError(f"unknown key {name!r} (known sections: {', '.join(known)})")
        if not isinstance(value, Mapping):
            raise ConfigError(f"{name} = {value!r}: expected a table [{name}]")
        cls = known[name].default_factory  # type: ignore[misc]
        sections[name] = _build_section(cls, value, name)
    return Config(**sections)


def _build_section(cls: type, data: Mapping[str, Any], prefix: str) -> Any:
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    tomlfile.check_keys(data, fields, prefix, ConfigError)
    for key, value in data.items():
        kwargs[key] = _coerce(fields[key], value, f"{prefix}.{key}")
    return cls(**kwargs)


def _coerce(f: dataclasses.Field, value: Any, path: str) -> Any:
    """Type-check one TOML value against its field; ints are accepted for floats."""
    kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    kinds = {"bool": bool, "int": int, "float": float}
    if kind in kinds:
        return tomlfile.value(value, kinds[kind], path, ConfigError, tomlfile.bounds_of(f))
    if kind.startswith("tuple"):
        if not isinstance(value, list):
            raise ConfigError(f"{path} = {value!r}: must be a list of numbers")
        return tuple(tomlfile.value(item, float, f"{path}[{i}]", ConfigError) for i, item in enumerate(value))
    raise AssertionError(f"unsupported config field type {kind} at {path}")  # pragma: no cover


# --------------------------------------------------------------------------- validation

def _check_section(section: Any, prefix: str) -> None:
    for f in dataclasses.fields(section):
        value = getattr(section, f.name)
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{prefix}.{f.name} = {value!r}: must be a finite number")
    tomlfile.check_fields(section, f"{prefix}.", ConfigError)


def _check_cross(cfg: Config) -> None:
    b = cfg.levels.boundaries
    if len(b) != 4:
        raise ConfigError(f"levels.boundaries = {list(b)!r}: need exactly 4 boundaries for 5 levels")
    for i, x in enumerate(b):
        if not math.isfinite(x) or not 0.0 < x < 1.0:
            raise ConfigError(f"levels.boundaries[{i}] = {x!r}: boundaries must lie strictly between 0 and 1")
        if i and x <= b[i - 1]:
            raise ConfigError(f"levels.boundaries[{i}] = {x!r}: boundaries must increase")
    gap = min(b[i + 1] - b[i] for i in range(3))
    if cfg.levels.hysteresis >= min(b[0], gap):
        raise ConfigError(
            f"levels.hysteresis = {cfg.levels.hysteresis!r}: must be smaller than the narrowest level ({min(b[0], gap):.3g})")
    r = cfg.rules
    if r.accel_high_mps2 < r.accel_low_mps2:
        raise ConfigError(
            f"rules.accel_high_mps2 = {r.accel_high_mps2!r}: must be >= rules.accel_low_mps2 ({r.accel_low_mps2!r})")
    if r.decel_high_mps2 < r.decel_low_mps2:
        raise ConfigError(
            f"rules.decel_high_mps2 = {r.decel_high_mps2!r}: must be >= rules.decel_low_mps2 ({r.decel_low_mps2!r})")
    if r.brake_decel_mps2 < r.decel_high_mps2:
        raise ConfigError(
            f"rules.brake_decel_mps2 = {r.brake_decel_mps2!r}: the brake must decelerate at least as hard as "
            f"rules.decel_high_mps2 ({r.decel_high_mps2!r})")
