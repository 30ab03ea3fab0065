"""The firmware's own logic, loaded from the native build through ctypes.

`make -C firmware native-lib` compiles the very C++ classes the Arduino sketches run
(failsafe state machine, comfort ramp, sonar round robin + classification + median
filter, config schemas, wheel speed) into firmware/build/native/libeeec_fw_logic.so
with the C ABI of firmware/lib/eeec_logic/eeec_logic_capi.h. The pty-mode board
emulations call it instead of keeping a Python copy of that logic.

The EEEC_* constants are read from the header at import (one source of truth).
Handles are not thread-safe: use each from one thread.
"""
from __future__ import annotations

import ctypes
import functools
import os
import pathlib
import re
import struct
import threading
from dataclasses import dataclass, fields
from typing import Any

from eeec import paths

# the sources: a checkout or the copy an installed eeec ships; the build: in place or in the user's cache
HEADER = paths.source_root() / "firmware" / "lib" / "eeec_logic" / "eeec_logic_capi.h"
DEFAULT_LIB = paths.firmware_build_dir() / "native" / "libeeec_fw_logic.so"
CAPI_VERSION_EXPECTED = 8


class FwLogicError(RuntimeError):
    """The native firmware library is missing, failed to build or does not match the header."""


def _header_constants() -> dict[str, int]:
    try:
        text = HEADER.read_text()
    except FileNotFoundError:
        raise FwLogicError(f"{HEADER} is missing: the firmware's C API header is needed") from None
    return {m.group(1): int(m.group(2), 0)
            for m in re.finditer(r"^#define\s+EEEC_(\w+)\s+(-?(?:0x[0-9A-Fa-f]+|\d+))\b", text, re.M)}


@functools.lru_cache(maxsize=None)
def build_constant(name: str, header: str = "board_config.h") -> int:
    """A build-time setting of the firmware (#ifndef NAME / #define NAME value in board_config.h,
    or in another header of firmware/lib/eeec_logic/src), for the settings the protocol has no
    ConfigKey for (heartbeat period, wheel um per tick...). Read once per name: the boards ask
    at every heartbeat."""
    path = paths.source_root() / "firmware" / "lib" / "eeec_logic" / "src" / header
    m = re.search(rf"^#define\s+{re.escape(name)}\s+(0x[0-9A-Fa-f]+|\d+)\b", path.read_text(), re.M)
    if m is None:
        raise FwLogicError(f"{path} has no #define {name}")
    return int(m.group(1), 0)


C = _header_constants()   # e.g. C["FS_COMMAND_TIMEOUT"], C["SONAR_OK"], C["BOARD_MOTOR"]
FS_NAMES = {v: k[3:].lower() for k, v in C.items() if k.startswith("FS_")}       # 1 -> "command_timeout"
MODE_NAMES = {v: k[5:].lower() for k, v in C.items() if k.startswith("MODE_")}    # 2 -> "emergency_stop"
SONAR_NAMES = {v: k[6:].lower() for k, v in C.items() if k.startswith("SONAR_") and not k.startswith("SONAR_ACT")}
ENV_NAMES = {v: k[4:].lower() for k, v in C.items() if k.startswith("ENV_")}           # 2 -> "stopping_distance"
# the envelope's rules that brake; the others limit the throttle (caps, creep) or refuse a command
ENV_BRAKING = frozenset(C[f"ENV_{n}"] for n in ("FRONT_STALE", "STOPPING_DISTANCE", "OBJECT_VANISHED"))
BOARD_THALAMUS, BOARD_MOTOR = C["BOARD_THALAMUS"], C["BOARD_MOTOR"]


class _MotorOutput(ctypes.Structure):
    _fields_ = [("applied_permille", ctypes.c_int16), ("pwm_permille", ctypes.c_uint16),
                ("reverse", ctypes.c_uint8), ("brake", ctypes.c_uint8), ("brake_level", ctypes.c_uint8),
                ("armed", ctypes.c_uint8), ("failsafe_reason", ctypes.c_uint8), ("last_reason", ctypes.c_uint8),
                ("mode", ctypes.c_uint8), ("target_permille", ctypes.c_int16), ("trips", ctypes.c_uint16),
                ("command_age_ms", ctypes.c_uint32), ("envelope_rule", ctypes.c_uint8),
                ("envelope_gap_mm", ctypes.c_uint16), ("front_age_ms", ctypes.c_uint16),
                ("last_command_seq", ctypes.c_uint16), ("envelope_speed_mm_s", ctypes.c_uint32)]


# MotorLogic.step reads the struct in one unpack (its fields one by one cost more than the C call):
# the format follows _fields_, the pin levels and `armed` as bools, as MotorOutput has them
_STRUCT_CODES = {ctypes.c_int16: "h", ctypes.c_uint16: "H", ctypes.c_uint8: "B", ctypes.c_uint32: "I"}
_BOOL_FIELDS = ("reverse", "brake", "armed")
_MOTOR_OUTPUT = struct.Struct("@" + "".join("?" if name in _BOOL_FIELDS else _STRUCT_CODES[kind]
                                            for name, kind in _MotorOutput._fields_))
assert _MOTOR_OUTPUT.size == ctypes.sizeof(_MotorOutput), "MotorLogic.step: the unpack format does not fit the struct"


class _FearOutput(ctypes.Structure):
    _fields_ = [("duty_permille", ctypes.c_uint16), ("show", ctypes.c_uint8), ("level", ctypes.c_uint8)]


class _SonarReading(ctypes.Structure):
    _fields_ = [("sensor", ctypes.c_uint8), ("status", ctypes.c_uint8), ("distance_mm", ctypes.c_uint16),
                ("echo_us", ctypes.c_uint32), ("trigger_us", ctypes.c_uint32)]


_lib: ctypes.CDLL | None = None
_lock = threading.Lock()


def library_path() -> pathlib.Path:
    """EEEC_FW_LOGIC_LIB overrides the default build location."""
    return pathlib.Path(os.environ.get("EEEC_FW_LOGIC_LIB", DEFAULT_LIB))


def build() -> pathlib.Path:
    """Runs `make -C firmware native-lib` (incremental) in the build tree (eeec.paths: the checkout,
    or a copy of the shipped sources in the user's cache, made on first use); returns the library's path."""
    try:
        paths.make("firmware", "native-lib")
    except paths.SourcesError as exc:
        raise FwLogicError(str(exc)) from None
    return library_path()


def load(*, rebuild: bool = True) -> ctypes.CDLL:
    """The loaded library (cached); builds it first unless `rebuild` is False and it exists."""
    global _lib
    with _lock:
        if _lib is not None:
            return _lib
        path = library_path()
        if rebuild and "EEEC_FW_LOGIC_LIB" not in os.environ:
            path = build()   # make is incremental: cheap when up to date, and never stale
        if not path.exists():
            raise FwLogicError(f"{path} does not exist (build it with: make -C firmware native-lib)")
        lib = ctypes.CDLL(str(path))
        _declare(lib)
        version = lib.eeec_capi_version()
        if version != C.get("CAPI_VERSION", CAPI_VERSION_EXPECTED) or version != CAPI_VERSION_EXPECTED:
            raise FwLogicError(f"{path}: C API version {version}, header says {C.get('CAPI_VERSION')}, "
                               f"fwlogic.py is written for {CAPI_VERSION_EXPECTED}")
        _lib = lib
        return lib


def _declare(lib: ctypes.CDLL) -> None:
    u8, u16, u32, i16, i32, i = (ctypes.c_uint8, ctypes.c_uint16, ctypes.c_uint32, ctypes.c_int16,
                                 ctypes.c_int32, ctypes.c_int)
    vp, P = ctypes.c_void_p, ctypes.POINTER
    sig: dict[str, tuple[Any, list[Any]]] = {
        "eeec_capi_version": (i, []),
        "eeec_config_key_count": (i, [i]),
        "eeec_config_key_at": (i, [i, i]),
        "eeec_config_key_name": (ctypes.c_char_p, [i, i]),
        "eeec_config_key_lookup": (i, [i, ctypes.c_char_p]),
        "eeec_config_key_spec": (i, [i, i, P(i32), P(i32), P(i32)]),
        "eeec_config_result_name": (ctypes.c_char_p, [i]),
        "eeec_config_status": (i, [i]),
        "eeec_frame_policy": (i, [i, i]),
        "eeec_motor_config_policy": (i, [i, i]),
        "eeec_thalamus_config_policy": (i, [i, i]),
        "eeec_motor_create": (vp, []),
        "eeec_motor_destroy": (None, [vp]),
        "eeec_motor_boot": (None, [vp, u32, u8]),
        "eeec_motor_config_set": (i, [vp, i, i32]),
        "eeec_motor_config_get": (i32, [vp, i]),
        "eeec_motor_command_timeout_ms": (u16, [vp]),
        "eeec_motor_command": (i, [vp, u32, i, i16, i, u16]),
        "eeec_motor_front": (None, [vp, u32, i, u16, u16, u16, i, u16]),
        "eeec_motor_encoder": (None, [vp, u32, i32]),
        "eeec_motor_set_envelope": (None, [vp, i]),
        "eeec_motor_last_command_seq": (u16, [vp]),
        "eeec_motor_step": (None, [vp, u32, P(_MotorOutput)]),
        "eeec_envelope_stopping_distance_mm": (u32, [u32]),
        "eeec_motor_fear_state": (i, [vp, u32, i, i]),
        "eeec_motor_fear_show": (None, [vp, u32, P(_FearOutput)]),
        "eeec_fear_level_duty": (i, [i]),
        "eeec_wheel_speed_mm_s": (i32, [i32, u32, u32]),
        "eeec_sonar_echo_us_to_mm": (u32, [u32, u16]),
        "eeec_sonar_mm_to_echo_us": (u32, [u32, u16]),
        "eeec_sonar_classify": (i, [u32, i, u32, i, u32, u32, u32, u16, u16, u16, P(_SonarReading)]),
        "eeec_thalamus_create": (vp, []),
        "eeec_thalamus_destroy": (None, [vp]),
        "eeec_thalamus_config_set": (i, [vp, i, i32]),
        "eeec_thalamus_config_get": (i32, [vp, i]),
        "eeec_thalamus_params": (None, [vp, P(u32), P(u32), P(u16), P(u16), P(u16)]),
        "eeec_thalamus_poll": (i, [vp, u32, i, u32, i, u32, P(u8), P(_SonarReading)]),
        "eeec_thalamus_motor_status": (None, [vp, i, u32]),
        "eeec_thalamus_vehicle_armed": (i, [vp, u32]),
        "eeec_thalamus_front_echo_age_ms": (u16, [vp, u32]),
    }
    for name, (res, args) in sig.items():
        try:
            fn = getattr(lib, name)
        except AttributeError:
            raise FwLogicError(f"libeeec_fw_logic lacks {name}() (header and library out of step?)") from None
        fn.restype, fn.argtypes = res, args


def _u32(t: int) -> int:
    return int(t) & 0xFFFFFFFF


# ------------------------------------------------------------------ config schemas

@dataclass(frozen=True)
class ConfigKeySpec:
    key: int
    name: str
    min: int
    max: int
    default: int


def config_keys(board: int) -> dict[str, ConfigKeySpec]:
    """The firmware's config schema of a board (BOARD_THALAMUS / BOARD_MOTOR), by key name.
    Key numbers are the protocol's ConfigKey values."""
    lib = load()
    out: dict[str, ConfigKeySpec] = {}
    for index in range(lib.eeec_config_key_count(board)):
        k = lib.eeec_config_key_at(board, index)
        lo, hi, de = ctypes.c_int32(), ctypes.c_int32(), ctypes.c_int32()
        if k < 0 or lib.eeec_config_key_spec(board, k, ctypes.byref(lo), ctypes.byref(hi), ctypes.byref(de)) != 0:
            continue
        name = (lib.eeec_config_key_name(board, k) or b"").decode()
        out[name] = ConfigKeySpec(k, name, lo.value, hi.value, de.value)
    return out


def config_result_name(result: int) -> str:
    return (load().eeec_config_result_name(result) or b"").decode()


def config_status(result: int) -> int:
    """The protocol ConfigStatus a board answers for a C["CFG_*"] result (the firmware's mapping)."""
    return int(load().eeec_config_status(result))


def frame_policy(sender: int, msg_id: int) -> int:
    """C["POLICY_*"]: whether a valid frame may act on a board (the firmware's link policy)."""
    return int(load().eeec_frame_policy(int(sender), int(msg_id)))


def motor_config_policy(key: int, armed: bool) -> int:
    """C["POLICY_*"]: whether a motor setting may change now (locked safety keys while armed)."""
    return int(load().eeec_motor_config_policy(int(key), 1 if armed else 0))


def thalamus_config_policy(key: int, vehicle_armed: bool) -> int:
    """C["POLICY_*"]: whether a thalamus setting may change now (its sonar keys lock while the
    vehicle is armed; `vehicle_armed` from ThalamusLogic.vehicle_armed)."""
    return int(load().eeec_thalamus_config_policy(int(key), 1 if vehicle_armed else 0))


# ------------------------------------------------------------------ motor board

@dataclass(slots=True)
class MotorOutput:   # one per board step: slots, not frozen
    applied_permille: int    # signed duty applied now
    pwm_permille: int        # 0..1000 on the PWM pin
    reverse: bool            # direction pin (kept at standstill)
    brake: bool              # brake pin (active high)
    brake_level: int         # 0 released, the commanded level, 255 in failsafe/emergency/hold
    armed: bool
    failsafe_reason: int     # protocol FailsafeReason (C["FS_*"])
    last_reason: int
    mode: int                # protocol MotorMode of the command in force
    target_permille: int
    trips: int
    command_age_ms: int      # 0xFFFFFFFF: no command since the trip
    envelope_rule: int = 0   # protocol EnvelopeRule (C["ENV_*"]) clipping the host now
    envelope_gap_mm: int = 0xFFFF   # the envelope's front gap (65535: unknown or nothing in range)
    front_age_ms: int = 0xFFFF      # age of the newest valid front reading (65535: none since boot)
    last_command_seq: int = 0       # newest command seq obeyed
    envelope_speed_mm_s: int = 0    # the worst plausible speed the envelope works with


assert tuple(f.name for f in fields(MotorOutput)) == tuple(name for name, _ in _MotorOutput._fields_), \
    "MotorOutput: its fields must be the C struct's, in order (MotorLogic.step unpacks into it)"


class _Handle:
    """One eeec_<board> object of the library: created, configured by key name or number, freed."""

    _prefix = ""          # "motor" / "thalamus": the C functions are eeec_<prefix>_*
    _board = -1

    def __init__(self) -> None:
        self._lib = load()
        self._h = getattr(self._lib, f"eeec_{self._prefix}_create")()
        if not self._h:
            raise FwLogicError(f"eeec_{self._prefix}_create() failed")
        self.keys = config_keys(self._board)

    def close(self) -> None:
        if self._h:
            getattr(self._lib, f"eeec_{self._prefix}_destroy")(self._h)
            self._h = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown
            pass

    def _key(self, key: int | str) -> int:
        return self.keys[key].key if isinstance(key, str) else int(key)

    def config_set(self, key: int | str, value: int) -> int:
        """C["CFG_*"]; on CFG_OK the value applies at once."""
        return getattr(self._lib, f"eeec_{self._prefix}_config_set")(self._h, self._key(key), int(value))

    def config_get(self, key: int | str) -> int:
        return getattr(self._lib, f"eeec_{self._prefix}_config_get")(self._h, self._key(key))


class MotorLogic(_Handle):
    """eeec_motor: the motor board's failsafe + comfort ramp (starts in failsafe(boot) at t=0)."""

    _prefix, _board = "motor", BOARD_MOTOR

    def __init__(self) -> None:
        super().__init__()
        self._out = _MotorOutput()
        self._out_ref = ctypes.byref(self._out)     # made once: step() runs at every bench step
        self._fear_out = _FearOutput()
        self._next_seq = 0

    def boot(self, now_ms: int, reason: int = C["FS_BOOT"]) -> None:
        self._lib.eeec_motor_boot(self._h, _u32(now_ms), reason)

    def command(self, now_ms: int, mode: int, throttle_permille: int = 0, brake_level: int = 0,
                seq: int | None = None) -> int:
        """A valid MotorCommand (protocol MotorMode, throttle, brake level 0..255, its command_seq):
        C["CMD_*"]. seq None: the next of this handle's own count (for callers that are not a host)."""
        if seq is None:
            self._next_seq = (self._next_seq + 1) & 0xFFFF
            seq = self._next_seq
        else:
            self._next_seq = int(seq) & 0xFFFF
        return self._lib.eeec_motor_command(self._h, _u32(now_ms), int(mode), int(throttle_permille),
                                            int(brake_level), int(seq) & 0xFFFF)

    def front(self, now_ms: int, status: int, distance_mm: int, age_ms: int, range_mm: int, fresh: bool,
              echo_age_ms: int) -> None:
        """A SonarReadings frame from the thalamus: the front's status, front_mm, front_age_ms,
        range_mm, whether fresh_mask has the front bit, and front_echo_age_ms."""
        self._lib.eeec_motor_front(self._h, _u32(now_ms), int(status), int(distance_mm) & 0xFFFF,
                                   int(age_ms) & 0xFFFF, int(range_mm) & 0xFFFF, 1 if fresh else 0,
                                   int(echo_age_ms) & 0xFFFF)

    def encoder(self, now_ms: int, ticks: int) -> None:
        """The running signed encoder count (before step())."""
        self._lib.eeec_motor_encoder(self._h, _u32(now_ms), int(ticks))

    def command_timeout_ms(self) -> int:
        """The command age at which the failsafe trips (command_timeout_ms less the board's
        EEEC_COMMAND_AGE_GUARD_MS)."""
        return self._lib.eeec_motor_command_timeout_ms(self._h)

    def last_command_seq(self) -> int:
        """MotorStatus.last_command_seq: the newest seq obeyed, as of now."""
        return int(self._lib.eeec_motor_last_command_seq(self._h))

    def set_envelope(self, on: bool) -> None:
        """False: the host alone (no envelope, no stall check), for the bench's comparison."""
        self._lib.eeec_motor_set_envelope(self._h, 1 if on else 0)

    def step(self, now_ms: int) -> MotorOutput:
        self._lib.eeec_motor_step(self._h, int(now_ms) & 0xFFFFFFFF, self._out_ref)
        # MotorOutput's fields are _fields_ in order
        return MotorOutput(*_MOTOR_OUTPUT.unpack_from(self._out))


    def fear_state(self, now_ms: int, level: int, intensity_permille: int) -> bool:
        """A FearState from the host: True when obeyed (False: out of range, nothing changed)."""
        return bool(self._lib.eeec_motor_fear_state(self._h, _u32(now_ms), int(level), int(intensity_permille)))

    def fear_show(self, now_ms: int) -> FearShown:
        """What the fear indicator shows at now_ms (failsafe as of the last step())."""
        o = self._fear_out
        self._lib.eeec_motor_fear_show(self._h, _u32(now_ms), ctypes.byref(o))
        return FearShown(o.duty_permille, o.show, o.level)


@dataclass(frozen=True)
class FearShown:
    duty_permille: int       # 0..1000 on the fear indicator pin
    show: int                # protocol FearDisplay (C["FEAR_SHOW_*"])
    level: int               # last level obeyed: MotorStatus.fear_level


def fear_level_duty(level: int) -> int:
    """The firmware's brightness map, permille per fear level."""
    return int(load().eeec_fear_level_duty(int(level)))


def stopping_distance_mm(speed_mm_s: int) -> int:
    """The motor board's envelope: reaction + braking distance + margin at a speed (build limits)."""
    return int(load().eeec_envelope_stopping_distance_mm(_u32(max(0, int(speed_mm_s)))))


def wheel_speed_mm_s(ticks: int, dt_us: int, um_per_tick: int) -> int:
    return load().eeec_wheel_speed_mm_s(int(ticks), _u32(dt_us), int(um_per_tick))


# ------------------------------------------------------------------ sonar / thalamus

@dataclass(frozen=True)
class FwSonarReading:
    sensor: int
    status: int          # C["SONAR_*"]
    distance_mm: int     # 0 unless OK
    echo_us: int
    trigger_us: int


_ACT_READING = C["SONAR_ACT_READING"]


def _reading(r: _SonarReading) -> FwSonarReading:
    return FwSonarReading(r.sensor, r.status, r.distance_mm, r.echo_us, r.trigger_us)


def echo_us_to_mm(echo_us: int, sound_speed_mps: int = 343) -> int:
    return load().eeec_sonar_echo_us_to_mm(_u32(echo_us), int(sound_speed_mps))


def mm_to_echo_us(mm: int, sound_speed_mps: int = 343) -> int:
    return load().eeec_sonar_mm_to_echo_us(_u32(mm), int(sound_speed_mps))


@dataclass(slots=True)
class EchoCapture:
    """Echo edges of the sensor in flight, as the echo interrupt would capture them."""

    rose: bool = False
    rise_us: int = 0
    fell: bool = False
    fall_us: int = 0


class ThalamusLogic(_Handle):
    """eeec_thalamus: the sonar board's round robin, echo classification and median filters."""

    _prefix, _board = "thalamus", BOARD_THALAMUS

    def __init__(self) -> None:
        super().__init__()
        self._sensor = ctypes.c_uint8()
        self._out = _SonarReading()
        self._refs = (ctypes.byref(self._sensor), ctypes.byref(self._out))   # made once: poll() is hot

    def params(self) -> dict[str, int]:
        """Effective sonar parameters after the config (the echo timeout is cut to the interval)."""
        iv, to = ctypes.c_uint32(), ctypes.c_uint32()
        lo, hi, ss = ctypes.c_uint16(), ctypes.c_uint16(), ctypes.c_uint16()
        self._lib.eeec_thalamus_params(self._h, ctypes.byref(iv), ctypes.byref(to), ctypes.byref(lo),
                                       ctypes.byref(hi), ctypes.byref(ss))
        return {"interval_us": iv.value, "echo_timeout_us": to.value, "min_mm": lo.value, "max_mm": hi.value,
                "sound_speed_mps": ss.value}

    def motor_status(self, armed: bool, now_ms: int) -> None:
        """A MotorStatus from the motor board arrived on the inter-board link (MotorLinkWatch)."""
        self._lib.eeec_thalamus_motor_status(self._h, 1 if armed else 0, _u32(now_ms))

    def vehicle_armed(self, now_ms: int) -> bool:
        """Whether the thalamus takes the vehicle as armed now (its settings locked): the newest
        MotorStatus says armed, or the link has been silent for EEEC_MOTOR_STATUS_SILENCE_MS
        after one was heard; False when none was heard since boot."""
        return bool(self._lib.eeec_thalamus_vehicle_armed(self._h, _u32(now_ms)))

    def poll(self, now_us: int, cap: EchoCapture) -> tuple[int, int, FwSonarReading | None]:
        """(action C["SONAR_ACT_*"], sensor, the filtered reading when action is READING)."""
        kind = self._lib.eeec_thalamus_poll(self._h, _u32(now_us), int(cap.rose), _u32(cap.rise_us),
                                            int(cap.fell), _u32(cap.fall_us), *self._refs)
        reading = _reading(self._out) if kind == _ACT_READING else None
        return kind, self._sensor.value, reading

    def front_echo_age_ms(self, now_us: int) -> int:
        """SonarReadings.front_echo_age_ms at now_us: from the front's newest raw reading that
        heard an echo (ok, too_close, out_of_range); 65535 = none since this logic was made."""
        return int(self._lib.eeec_thalamus_front_echo_age_ms(self._h, _u32(now_us)))
