"""Daemon configuration: timeouts, speed-loop gains, motor constant, percept and log options.

A TOML file overrides the defaults section by section; every key is checked
(unknown keys, wrong types and out-of-range values are refused with the key
and the value named), so a typo never silently falls back to a default.
"""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

from eeec import tomlfile
from eeec.protocol import CONFIG_KEYS, ConfigKey

from . import board_rules


# the prototype's limits (sim_bench/vehicle.py, scenarios): a setting beyond them is refused
PLATFORM_TOP_SPEED_MPS = 3.0
PLATFORM_FULL_BRAKE_MPS2 = 7.85


class ConfigError(ValueError):
    """An invalid daemon configuration; the message names the key and the value."""


@dataclass(frozen=True)
class Timeouts:
    # no fresh front measurement (a front ping the sensor answered) for this long -> brake. At
    # most 0.3 s: three front pings (the front is pinged every ~100 ms), 0.9 m at 3 m/s
    sonar_loss_s: float = 0.3
    motor_status_loss_s: float = 0.3  # no MotorStatus for this long -> the motor link is stale (12 reports)
    identify_s: float = 2.0          # time a board gets to answer Identify
    # a link that is up but has sent nothing for this long is dropped and reopened (the boards
    # stream: sonar frames at ~30 Hz, MotorStatus at 40 Hz, a heartbeat every 100 ms)
    link_silence_s: float = 0.5
    # opening a Mega's USB port resets it (DTR) into the stk500v2 bootloader for ~1 s, and any
    # byte sent in that window keeps it there: nothing is written until this has passed (ports
    # that do not reset on open, such as the virtual bench's cables, skip the wait)
    boot_wait_s: float = 1.5
    # the wheel encoder (daemon/encoder.py). No tick for encoder_silence_s while the motor is
    # driven (any level), or while the vehicle rolled at creep speed or more unbraked, makes the
    # speed unknown: it is taken as the worst plausible one. A vehicle that was moving at creep
    # speed or more cannot stop ticking unbraked (a tick is ~16 mm: 53 ms at 0.3 m/s): that is
    # a dead encoder, stopped at once (fault to brake <= encoder_silence_s + one MotorStatus: 0.2 s).
    # Starting from standstill, a throttle of encoder_min_permille or more with no tick for
    # encoder_start_s is one too (the prototype starts in ~0.5 s at 120-260 permille).
    encoder_silence_s: float = 0.15
    encoder_start_s: float = 1.0
    encoder_min_permille: int = 100
    heartbeat_period_s: float = 0.1  # host heartbeat to both boards
    # re-send the current command at least this often. A burst of 0.2 s that loses every byte
    # (a ride-through fault) leaves the motor board up to one period before it and one after it
    # without a command: 0.2 + 2 x 0.02 = 0.24 s stays under its 250 ms command timeout (at 0.05,
    # 14 of 350 campaign runs tripped it); 12 commands per timeout at 1 % corrupted bytes (1 in 7 lost)
    command_period_s: float = 0.02
    # FearState to the motor board's fear indicator: on every level change and at least this
    # often (the firmware shows "stale" after 1 s without one); controllers without a fear
    # level send none
    fear_state_period_s: float = 0.2
    # consecutive fresh front measurements (front pings the sensor answered; side frames do not
    # count) before re-arming after a stop, a reconnect or a thalamus reset. 3 pings (~0.3 s):
    # the thalamus's median window (3) then holds only readings taken after the event, and the
    # percept's closing-speed fit has its 3 samples (min_samples)
    front_pings_to_rearm: int = 3
    # commands the motor firmware must see after a trip before it accepts a rearm
    # (its Failsafe rearm_min_commands, default 3)
    rearm_min_commands: int = 3
    # what a stale link/lost data commands: emergency_stop (PWM off at once, full brake)
    # or brake (full brake level; the motor board never ramps a brake: issue 21)
    loss_brake_mode: str = "emergency_stop"


@dataclass(frozen=True)
class SafetyCfg:
    """The daemon's own envelope: unknown means unknown (docs/daemon-safety.md).

    Platform numbers (the prototype, sim_bench/vehicle.py): top speed 3 m/s, full brake
    ~7.85 m/s^2. Stopping distance = speed x reaction_s + speed^2 / (2 brake_decel_mps2)
    + margin_m: 1.58 m at 3 m/s with the defaults. The motor board's ConfigKey ranges
    (protocol/messages.toml: ramp-down >= 2000 permille/s, command timeout <= 250 ms, range
    2-5 m) are checked with every [boards.*] value."""

    # the deceleration counted on: below the platform's 7.85 m/s^2 full brake (wear, a wet floor)
    # and no more than the motor board's envelope counts on (EEEC_BRAKE_DECEL_MM_S2, 75 %: 5.9)
    brake_decel_mps2: float = 5.8
    # host reaction: a front ping's age (<= 100 ms) + a command's transit and the board's step
    reaction_s: float = 0.2
    margin_m: float = 0.2
    # creep: the speed held while the front sensor hears nothing (no echo since the thalamus
    # powered on or for no_echo_creep_s, by its SonarReadings.front_echo_age_ms), the range in
    # force is short of the stopping distance, or the speed is unknown. 0.3 m/s: stopping
    # distance 0.27 m (mostly margin), a walking-pace touch at worst
    creep_mps: float = 0.3
    # the motor board's creep throttle (EEEC_CREEP_PERMILLE, a test cross-checks it): at or below
    # it a car can roll to a stop on its drag, and the board's own stall check (throttle above
    # EEEC_STALL_PERMILLE for 300 ms with no tick) watches the encoder, so the daemon calls a
    # silent wheel a fault only above it
    creep_permille: int = 150
    # how long "nothing heard" may last before creep. 10 s (the motor board's
    # EEEC_NO_ECHO_CREEP_MS): an open road gives no echo, and the scenarios have open stretches
    # of up to 7.3 s. The price: a front that goes deaf while nothing is in range is not
    # detected for up to this long (30 m at 3 m/s); see docs/daemon-safety.md
    no_echo_creep_s: float = 10.0
    # object permanence: a tracked object that vanishes into no_target/no_echo/timeout can
    # have left the beam only from within this of the range's edge (a leader pulling away at
    # the board's 3.3 m/s speed cap for one 150 ms front-ping interval, plus the thalamus
    # median's 100 ms lag: EEEC_MEDIAN_LAG_MS); from nearer it is
    # dead-reckoned as stationary until an echo (a deaf or covered transducer)
    vanish_leave_m: float = 0.825
    # a sonar whose value stays the same to the millimetre over this many fresh front pings
    # while the odometer moves frozen_travel_m or more contradicts odometry: a fault
    frozen_pings: int = 8
    frozen_travel_m: float = 0.2
    # a front reading the same to the millimetre over this many fresh pings in a row is not
    # trusted before that: its gap is dead-reckoned with the odometer from the first of them (as
    # a vanished object, stationary) until the value changes. The motor board's
    # EEEC_FROZEN_PINGS (a test cross-checks it). 4: the thalamus's median of 3 repeats its middle
    # value (37 % of its outputs at a constant gap on the bench's noise model), so the brake comes
    # only when the gap, less what the run travelled, reaches the stopping distance
    frozen_reckon_pings: int = 4

    def stopping_distance_m(self, speed_mps: float) -> float:
        """Reaction + braking distance + margin at `speed_mps`."""
        v = max(0.0, speed_mps)
        return v * self.reaction_s + v * v / (2.0 * self.brake_decel_mps2) + self.margin_m
@dataclass(frozen=True)
class Reconnect:
    backoff_initial_s: float = 0.1
    backoff_max_s: float = 2.0


@dataclass(frozen=True)
class SpeedLoop:
    # motor constant: steady-state wheel speed per permille of throttle (feedforward)
    motor_mps_per_permille: float = 0.004
    # throttle needed to overcome static friction/drag at any non-zero target speed
    deadband_permille: float = 40.0
    kp_permille_per_mps: float = 250.0
    ki_permille_per_m: float = 150.0
    integrator_limit_permille: float = 300.0
    max_speed_mps: float = 3.0
    throttle_min_permille: int = 0      # 0: never reverse to slow down (coast or brake)
    throttle_max_permille: int = 1000
    # how far the target speed may run ahead of the measured speed (anti-windup)
    max_lead_mps: float = 0.5
    # with no acceleration asked, the target may exceed the measured speed by this much
    hold_tolerance_mps: float = 0.1
    brake_permille: int = 1000         # brake strength for a plain brake request at level 1.0


@dataclass(frozen=True)
class PerceptCfg:
    window_s: float = 0.5             # least-squares window for the closing speed (>= 3 front pings)
    min_samples: int = 3              # fewer valid samples -> closing speed from ego speed
    jump_m: float = 0.6               # a reading this far off the prediction is a new object
    agreement_tolerance_m: float = 0.25  # residual at which agreement has dropped to half
    # agreement of a new object's first echo: the thalamus's median filter has already
    # demanded a majority of pings, so it is good but not yet confirmed evidence
    new_object_agreement: float = 0.8
    max_range_m: float = 10.0         # echoes beyond this are treated as "nothing ahead"
    ego_window_s: float = 0.25        # least-squares window of the odometer for the ego speed
    # the closing-speed estimate: "controller" = the one the controller asks for (the baselines: the
    # Kalman tracker of eeec.tracking; EEEC: the regression fit, as the paper's reading has it),
    # "regression" or "tracker" for every controller (EEEC on the tracker: closing_estimator = "tracker")
    closing_estimator: str = "controller"


@dataclass(frozen=True)
class LogCfg:
    path: str = ""                    # run-log CSV; "" = no log unless --log
    fsync: bool = False               # fsync each row (slower; survives power loss)
    status_period_s: float = 0.2      # live status line refresh (TTY only)


@dataclass(frozen=True)
class V2VCfg:
    """Fear expression to nearby vehicles: FearBroadcast datagrams by UDP multicast (docs/v2v.md)."""

    enabled: bool = False
    group: str = "239.255.70.70"      # IPv4 multicast group (organisation-local scope)
    port: int = 47070
    ttl: int = 1                      # 1: the local link only, no router forwards it
    interface: str = ""               # "" = the OS's choice; an IPv4 address or a name (wlan0)
    vehicle_id: int = 0               # must be set (1..2^32-1, unique nearby) when enabled
    rate_hz: float = 10.0             # broadcasts a second (and one at every level change)


@dataclass(frozen=True)
class BoardSettings:
    """Runtime settings pushed to the boards after they identify (protocol ConfigKey names).

    Names and ranges come from protocol/messages.toml (eeec.protocol.CONFIG_KEYS);
    an empty table leaves the board's own defaults."""

    thalamus: tuple[tuple[str, int], ...] = ()
    motor: tuple[tuple[str, int], ...] = ()


@dataclass(frozen=True)
class DaemonConfig:
    timeouts: Timeouts = field(default_factory=Timeouts)
    reconnect: Reconnect = field(default_factory=Reconnect)
    speed_loop: SpeedLoop = field(default_factory=SpeedLoop)
    percept: PerceptCfg = field(default_factory=PerceptCfg)
    safety: SafetyCfg = field(default_factory=SafetyCfg)
    log: LogCfg = field(default_factory=LogCfg)
    boards: BoardSettings = field(default_factory=BoardSettings)
    v2v: V2VCfg = field(default_factory=V2VCfg)


# (section, key) -> allowed strings
_CHOICES: dict[tuple[str, str], tuple[str, ...]] = {
    ("timeouts", "loss_brake_mode"): ("emergency_stop", "brake"),
    ("percept", "closing_estimator"): ("controller", "regression", "tracker"),
}

# (section, key) -> (minimum, maximum) inclusive; None = unbounded (checked as tomlfile.Bounds)
_RANGES: dict[tuple[str, str], tuple[float | None, float | None]] = {
    # safety timeouts: at most what the platform's stopping distance allows (issue 21 part 4)
    ("timeouts", "sonar_loss_s"): (0.02, 0.3),
    ("timeouts", "motor_status_loss_s"): (0.02, 0.3),
    ("timeouts", "identify_s"): (0.05, 60.0),
    ("timeouts", "link_silence_s"): (0.05, 0.5),
    ("timeouts", "boot_wait_s"): (0.0, 10.0),
    ("timeouts", "encoder_silence_s"): (0.05, 0.3),    # fault to brake <= 300 ms
    ("timeouts", "encoder_start_s"): (0.2, 1.0),
    ("timeouts", "encoder_min_permille"): (1, 1000),   # never off; at most the creep throttle (below)
    ("timeouts", "heartbeat_period_s"): (0.01, 0.5),
    ("timeouts", "command_period_s"): (0.01, 0.24),  # below the firmware's 250 ms failsafe
    ("timeouts", "fear_state_period_s"): (0.02, 0.9),  # below the firmware's 1 s stale display
    ("timeouts", "front_pings_to_rearm"): (3, 10),   # 1 s of front pings: more never arms in a run
    ("timeouts", "rearm_min_commands"): (1, 100),
    ("reconnect", "backoff_initial_s"): (0.01, 10.0),
    ("reconnect", "backoff_max_s"): (0.01, 60.0),
    ("speed_loop", "motor_mps_per_permille"): (1e-6, 1.0),
    ("speed_loop", "deadband_permille"): (0.0, 1000.0),
    ("speed_loop", "kp_permille_per_mps"): (0.0, 1e5),
    ("speed_loop", "ki_permille_per_m"): (0.0, 1e5),
    ("speed_loop", "integrator_limit_permille"): (0.0, 1000.0),
    ("speed_loop", "max_speed_mps"): (0.0, PLATFORM_TOP_SPEED_MPS),
    ("speed_loop", "throttle_min_permille"): (-1000, 0),
    ("speed_loop", "throttle_max_permille"): (0, 1000),
    ("speed_loop", "max_lead_mps"): (0.0, 50.0),
    ("speed_loop", "hold_tolerance_mps"): (0.0, 50.0),
    ("speed_loop", "brake_permille"): (1, 1000),
    ("percept", "window_s"): (0.05, 5.0),
    ("percept", "min_samples"): (2, 100),
    ("percept", "jump_m"): (0.01, 100.0),
    ("percept", "agreement_tolerance_m"): (0.001, 100.0),
    ("percept", "new_object_agreement"): (0.0, 1.0),
    ("percept", "max_range_m"): (0.1, 100.0),   # and at least the stopping distance (below)
    ("percept", "ego_window_s"): (0.05, 5.0),
    ("safety", "brake_decel_mps2"): (1.0, PLATFORM_FULL_BRAKE_MPS2),
    ("safety", "reaction_s"): (0.1, 1.0),
    ("safety", "margin_m"): (0.1, 2.0),
    ("safety", "creep_mps"): (0.05, 0.5),
    ("safety", "creep_permille"): (100, 200),
    ("safety", "no_echo_creep_s"): (0.1, 10.0),
    ("safety", "vanish_leave_m"): (0.0, 0.825),
    ("safety", "frozen_pings"): (3, 20),
    ("safety", "frozen_travel_m"): (0.05, 1.0),
    ("safety", "frozen_reckon_pings"): (2, 8),
    ("log", "status_period_s"): (0.01, 60.0),
    ("v2v", "port"): (1, 65535),
    ("v2v", "ttl"): (0, 255),
    ("v2v", "vehicle_id"): (0, 0xFFFFFFFF),
    ("v2v", "rate_hz"): (0.1, 50.0),
}

# keys that were renamed: an old config file gets told the new name
_RENAMED = {("timeouts", "fresh_frames_to_rearm"): "front_pings_to_rearm (it counts front pings now, "
                                                   "not frames: one front ping is three frames)"}


# an integer key's type is its default's (tomlfile.value takes only a TOML integer there)
_BOUNDS: dict[tuple[str, str], tomlfile.Bounds] = {key: tomlfile.Bounds(lo, hi) for key, (lo, hi) in _RANGES.items()}


def _check_value(section: str, key: str, value: Any, default: Any) -> Any:
    """`value` of the type of its default, in its range or one of its choices (the one text of
    eeec.tomlfile: "[section] key = VALUE: must be ...")."""
    return tomlfile.value(value, type(default), f"[{section}] {key}", ConfigError,
                          _BOUNDS.get((section, key)), _CHOICES.get((section, key)))


def _check_v2v(v: V2VCfg) -> None:
    import ipaddress
    import re

    try:
        group = ipaddress.IPv4Address(v.group)
    except ValueError:
        group = None
    if group is None or not group.is_multicast:
        raise ConfigError(f"[v2v] group = {v.group!r}: expected an IPv4 multicast address (224.0.0.0/4), "
                          f"e.g. 239.255.70.70")
    if v.interface:
        try:
            ipaddress.IPv4Address(v.interface)
        except ValueError:
            if not re.fullmatch(r"[A-Za-z0-9_.:-]{1,15}", v.interface):
                raise ConfigError(f"[v2v] interface = {v.interface!r}: expected \"\" (the OS's choice), "
                                  f"an IPv4 address or an interface name") from None
    if v.enabled and v.vehicle_id == 0:
        raise ConfigError("[v2v] vehicle_id = 0: set this vehicle's id (1..4294967295, unique among the "
                          "vehicles nearby) when enabled = true")


def _boards(table: Any) -> BoardSettings:
    if not isinstance(table, dict):
        raise ConfigError(f"boards = {table!r}: expected tables [boards.thalamus] / [boards.motor]")
    out: dict[str, tuple[tuple[str, int], ...]] = {}
    for role, settings in table.items():
        if role not in ("thalamus", "motor"):
            raise ConfigError(f"[boards.{role}]: unknown board (known: thalamus, motor)")
        if not isinstance(settings, dict):
            raise ConfigError(f"boards.{role} = {settings!r}: expected a table")
        pairs = []
        for key, value in settings.items():
            where = f"[boards.{role}] {key} = {value!r}"
            try:
                info = CONFIG_KEYS[ConfigKey[key.upper()]]
            except KeyError:
                known = ", ".join(k.name.lower() for k in CONFIG_KEYS)
                raise ConfigError(f"{where}: unknown setting (known: {known})") from None
            # the board that takes each key is stated in protocol/messages.toml (the other
            # board answers unknown_key)
            if info.board != role:
                raise ConfigError(f"{where}: not a {role} board setting (the {info.board} board takes it)")
            # the range stated in protocol/messages.toml, in its unit
            value = tomlfile.value(value, int, f"[boards.{role}] {key}", ConfigError,
                                   tomlfile.Bounds(info.min, info.max, integer=True, unit=info.unit))
            pairs.append((key, value))
        out[role] = tuple(pairs)
    problem = board_rules.thalamus_conflict(dict(out.get("thalamus", ())))
    if problem:
        raise ConfigError(f"[boards.thalamus] {problem}")
    return BoardSettings(**out)


def _check_safety(cfg: DaemonConfig) -> None:
    """Settings that pass every range but together leave the vehicle unsafe are refused."""
    sl, sf, to = cfg.speed_loop, cfg.safety, cfg.timeouts
    creep_throttle = sf.creep_mps / sl.motor_mps_per_permille + sl.deadband_permille
    if to.encoder_min_permille > creep_throttle:
        raise ConfigError(f"[timeouts] encoder_min_permille = {to.encoder_min_permille}: above the creep "
                          f"throttle ({creep_throttle:.0f} permille for creep_mps {sf.creep_mps:g}): the encoder "
                          f"check would be off above creep speed")
    need_m = sf.stopping_distance_m(sl.max_speed_mps)
    if cfg.percept.max_range_m < need_m:
        raise ConfigError(f"[percept] max_range_m = {cfg.percept.max_range_m!r}: shorter than the stopping "
                          f"distance at max_speed_mps {sl.max_speed_mps:g} ({need_m:.2f} m): an echo the "
                          f"vehicle must brake for would read as nothing ahead")
    thalamus = dict(cfg.boards.thalamus)
    rng = thalamus.get("sonar_max_range_mm", CONFIG_KEYS[ConfigKey.SONAR_MAX_RANGE_MM].default)
    if rng < need_m * 1000.0:
        raise ConfigError(f"[boards.thalamus] sonar_max_range_mm = {rng}: shorter than the stopping distance "
                          f"at max_speed_mps {sl.max_speed_mps:g} ({need_m * 1000:.0f} mm)")


def config_from_dict(data: dict[str, Any]) -> DaemonConfig:
    """Builds a DaemonConfig from parsed TOML, validating every key."""
    base = DaemonConfig()
    sections = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)}
    updates: dict[str, Any] = {}
    for section, table in data.items():
        if section == "boards":
            updates["boards"] = _boards(table)
            continue
        if section not in sections:
            raise ConfigError(f"unknown section [{section}] (known: {', '.join(sections)})")
        if not isinstance(table, dict):
            raise ConfigError(f"{section} = {table!r}: expected a table [{section}]")
        current = sections[section]
        known = {f.name: getattr(current, f.name) for f in dataclasses.fields(current)}
        changes = {}
        for key, value in table.items():
            if key not in known and (section, key) in _RENAMED:
                raise ConfigError(f"[{section}] {key} = {value!r}: renamed to {_RENAMED[section, key]}")
        tomlfile.check_keys(table, known, f"[{section}]", ConfigError)
        for key, value in table.items():
            changes[key] = _check_value(section, key, value, known[key])
        updates[section] = dataclasses.replace(current, **changes)
    cfg = dataclasses.replace(base, **updates)
    _check_v2v(cfg.v2v)
    _check_safety(cfg)
    rc = cfg.reconnect
    if rc.backoff_max_s < rc.backoff_initial_s:
        raise ConfigError(f"[reconnect] backoff_max_s = {rc.backoff_max_s!r}: "
                          f"below backoff_initial_s = {rc.backoff_initial_s!r}")
    return cfg


def load_config(path: str | os.PathLike[str] | None) -> DaemonConfig:
    """Loads and validates a daemon config file; None = defaults."""
    if path is None:
        return DaemonConfig()
    data = tomlfile.read_toml(Path(path), f"config file {os.fspath(path)!r}", ConfigError)
    try:
        return config_from_dict(data)
    except ConfigError as exc:
        raise ConfigError(f"{os.fspath(path)}: {exc}") from None


def flat_items(obj: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """A (nested) config dataclass as dotted keys and values: `timeouts.sonar_loss_s`, ..."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            yield from flat_items(value, key + ".")
        else:
            yield key, value


def config_changes(cfg: DaemonConfig) -> dict[str, tuple[Any, Any]]:
    """Daemon config values that differ from the defaults: key -> (value, default)."""
    default = dict(flat_items(DaemonConfig()))
    return {k: (v, default.get(k)) for k, v in flat_items(cfg) if v != default.get(k)}
