"""Protocol messages <-> the daemon's own small types (SI units, plain strings).

The only module of the daemon that knows the generated protocol classes, so
the loop reads as control logic and the unit tests can check the conversion.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from eeec import protocol as proto

SCHEMA_HASH: int = proto.SCHEMA_HASH

_MODES = {
    "drive": proto.MotorMode.DRIVE,
    "brake": proto.MotorMode.BRAKE,
    "emergency_stop": proto.MotorMode.EMERGENCY_STOP,
    "rearm": proto.MotorMode.REARM,
}


_LOWER_NAMES: dict[type, dict[int, str]] = {}   # enum type -> value -> lower-case name


def _name(value: Any, enum_cls: type) -> str:
    """Lower-case enum name; an unknown raw number reads 'unknown(<n>)'."""
    names = _LOWER_NAMES.get(enum_cls)
    if names is None:   # once per enum type: several names per frame are looked up
        names = _LOWER_NAMES[enum_cls] = {m.value: m.name.lower() for m in enum_cls}
    name = names.get(value)
    if name is not None:
        return name
    try:
        return enum_cls(value).name.lower()
    except ValueError:
        return f"unknown({int(value)})"


@dataclass(frozen=True)
class Identity:
    role: str
    version: str
    build_id: int
    schema_hash: int
    reset_cause: str


@dataclass(frozen=True)
class Sonar:
    timestamp_raw: int       # board micros(), wraps at 2^32
    front_m: float
    left_m: float
    right_m: float
    front_status: str
    left_status: str
    right_status: str
    front_fresh: bool
    left_fresh: bool = True
    right_fresh: bool = True
    # time from each sensor's newest reading to this frame (0 = fresh; None = none since boot)
    front_age_s: float | None = 0.0
    left_age_s: float | None = 0.0
    right_age_s: float | None = 0.0
    range_m: float = 0.0     # sonar_max_range_mm in force: nothing is known beyond it (0: not said)
    # the thalamus's own memory: time from the front's newest echo heard (ok, too_close,
    # out_of_range) to this frame; None = no echo since the thalamus powered on
    front_echo_age_s: float | None = None


@dataclass(frozen=True)
class MotorState:
    board_time_raw: int      # board millis(), wraps at 2^32
    speed_mps: float
    applied_permille: int
    brake_applied: bool
    failsafe: bool
    failsafe_reason: str
    command_age_ms: int
    last_command_seq: int
    odometer_m: float = 0.0
    envelope_rule: str = "none"        # the board's safety-envelope rule clipping the request now
    envelope_gap_m: float | None = None  # the front gap the envelope works with (None: unknown)
    front_age_s: float | None = None   # age of the board's newest valid front reading (None: none)


@dataclass(frozen=True)
class BoardEvent:
    code: str
    detail: int


@dataclass(frozen=True)
class ConfigAck:
    key: str
    value: int
    status: str


@dataclass(frozen=True)
class Beat:
    uptime_ms: int


_FRONT, _LEFT, _RIGHT = int(proto.SonarMask.FRONT), int(proto.SonarMask.LEFT), int(proto.SonarMask.RIGHT)
_BRAKE_APPLIED, _FAILSAFE = int(proto.BrakeState.APPLIED), int(proto.FailsafeState.FAILSAFE)
NONE_SINCE_BOOT = 65535   # a u16 age or gap field's "none / unknown"


def _age_s(ms: int) -> float | None:
    ms = int(ms)
    return None if ms >= NONE_SINCE_BOOT else ms / 1000.0


def decode(msg: Any) -> Identity | Sonar | MotorState | BoardEvent | ConfigAck | Beat | None:
    """The daemon's view of one decoded protocol message (None: not of interest)."""
    if isinstance(msg, proto.SonarReadings):
        fresh = int(msg.fresh_mask)
        return Sonar(int(msg.timestamp_us), msg.front_mm / 1000.0, msg.left_mm / 1000.0,
                     msg.right_mm / 1000.0, _name(msg.front_status, proto.SonarStatus),
                     _name(msg.left_status, proto.SonarStatus), _name(msg.right_status, proto.SonarStatus),
                     bool(fresh & _FRONT), bool(fresh & _LEFT), bool(fresh & _RIGHT),
                     _age_s(msg.front_age_ms), _age_s(msg.left_age_ms), _age_s(msg.right_age_ms),
                     msg.range_mm / 1000.0, _age_s(msg.front_echo_age_ms))
    if isinstance(msg, proto.MotorStatus):
        return MotorState(int(msg.board_time_ms), msg.wheel_speed_mm_s / 1000.0, int(msg.applied_permille),
                          int(msg.brake_state) == _BRAKE_APPLIED, int(msg.failsafe_state) == _FAILSAFE,
                          _name(msg.failsafe_reason, proto.FailsafeReason),
                          int(msg.command_age_ms), int(msg.last_command_seq), msg.odometer_mm / 1000.0,
                          _name(msg.envelope_rule, proto.EnvelopeRule),
                          None if int(msg.envelope_gap_mm) >= NONE_SINCE_BOOT else msg.envelope_gap_mm / 1000.0,
                          _age_s(msg.front_age_ms))
    if isinstance(msg, proto.Identify):
        return Identity(_name(msg.role, proto.BoardRole), f"{msg.fw_major}.{msg.fw_minor}.{msg.fw_patch}",
                        int(msg.build_id), int(msg.schema_hash), _name(msg.reset_cause, proto.ResetCause))
    if isinstance(msg, proto.Event):
        return BoardEvent(_name(msg.code, proto.EventCode), int(msg.detail))
    if isinstance(msg, proto.ConfigValue):
        return ConfigAck(_name(msg.key, proto.ConfigKey), int(msg.value), _name(msg.status, proto.ConfigStatus))
    if isinstance(msg, proto.Heartbeat):
        return Beat(int(msg.uptime_ms))
    return None


def motor_command(seq: int, mode: str, throttle_permille: int, brake_permille: int) -> Any:
    throttle = max(-1000, min(1000, int(throttle_permille)))
    brake = max(0, min(255, round(brake_permille * 255 / 1000)))
    if brake_permille > 0 and brake == 0:
        brake = 1
    return proto.MotorCommand(command_seq=seq & 0xFFFF, mode=_MODES[mode], throttle_permille=throttle,
                              brake_level=brake)


def fear_state(level: int, intensity: float) -> Any:
    """FearState for the motor board's fear indicator (level 0..4, intensity 0..1)."""
    permille = 0 if not intensity > 0 else min(1000, round(float(intensity) * 1000))
    return proto.FearState(level=max(0, min(4, int(level))), intensity_permille=permille)


def config_set(key: str, value: int) -> Any:
    return proto.ConfigSet(key=proto.ConfigKey[key.upper()], value=int(value))


def request_identify() -> Any:
    return proto.Request(message_id=proto.Identify.ID)


def heartbeat(uptime_ms: int, rx_ok: int, rx_errors: int, loop_max_us: int) -> Any:
    return proto.Heartbeat(uptime_ms=uptime_ms & 0xFFFFFFFF, rx_ok=rx_ok & 0xFFFF,
                           rx_errors=rx_errors & 0xFFFF, loop_max_us=min(loop_max_us, 0xFFFF),
                           free_ram=0)


def seq_newer_or_equal(a: int, b: int) -> bool:
    """a is b or later in 16-bit sequence arithmetic."""
    return ((a - b) & 0xFFFF) < 0x8000


class Unwrapper:
    """Turns a wrapping board counter into monotonic seconds (a backwards jump = a reboot)."""

    def __init__(self, modulus: int, scale_s: float) -> None:
        self.modulus, self.scale = modulus, scale_s
        self._last: int | None = None
        self._offset = 0

    def unwrap(self, raw: int) -> float:
        if self._last is not None and raw < self._last:
            back = self._last - raw
            if back > self.modulus // 2:
                self._offset += self.modulus    # counter wrapped
            # else: the board restarted; time restarts too (the percept builder resets)
        self._last = raw
        return (raw + self._offset) * self.scale
