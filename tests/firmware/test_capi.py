"""The logic's C API loads through ctypes and behaves like the firmware."""
from __future__ import annotations

import ctypes

import pytest

from .fw_util import readme_table
from eeec.protocol import CONFIG_KEYS, FailsafeReason, MotorMode, SonarStatus
from sim_bench.fwlogic import build_constant


class MotorOutput(ctypes.Structure):
    _fields_ = [("applied_permille", ctypes.c_int16), ("pwm_permille", ctypes.c_uint16),
                ("reverse", ctypes.c_uint8), ("brake", ctypes.c_uint8), ("brake_level", ctypes.c_uint8),
                ("armed", ctypes.c_uint8), ("failsafe_reason", ctypes.c_uint8), ("last_reason", ctypes.c_uint8),
                ("mode", ctypes.c_uint8), ("target_permille", ctypes.c_int16), ("trips", ctypes.c_uint16),
                ("command_age_ms", ctypes.c_uint32), ("envelope_rule", ctypes.c_uint8),
                ("envelope_gap_mm", ctypes.c_uint16), ("front_age_ms", ctypes.c_uint16),
                ("last_command_seq", ctypes.c_uint16), ("envelope_speed_mm_s", ctypes.c_uint32)]


@pytest.fixture()
def lib(native_lib, capi):
    L = native_lib
    assert L.eeec_capi_version() == capi["CAPI_VERSION"]
    L.eeec_motor_create.restype = ctypes.c_void_p
    L.eeec_motor_destroy.argtypes = [ctypes.c_void_p]
    L.eeec_motor_command.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_int, ctypes.c_int16, ctypes.c_int,
                                     ctypes.c_uint16]
    L.eeec_motor_front.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_int, ctypes.c_uint16, ctypes.c_uint16,
                                   ctypes.c_uint16, ctypes.c_int]
    L.eeec_motor_encoder.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_int32]
    L.eeec_motor_set_envelope.argtypes = [ctypes.c_void_p, ctypes.c_int]
    L.eeec_motor_step.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.POINTER(MotorOutput)]
    L.eeec_motor_config_set.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int32]
    L.eeec_motor_config_get.argtypes = [ctypes.c_void_p, ctypes.c_int]
    L.eeec_motor_config_get.restype = ctypes.c_int32
    L.eeec_config_key_name.restype = ctypes.c_char_p
    L.eeec_config_key_lookup.argtypes = [ctypes.c_int, ctypes.c_char_p]
    L.eeec_sonar_echo_us_to_mm.argtypes = [ctypes.c_uint32, ctypes.c_uint16]
    L.eeec_sonar_echo_us_to_mm.restype = ctypes.c_uint32
    return L


@pytest.fixture()
def motor(lib):
    """The failsafe and the ramp alone: the envelope off (its own test below)."""
    m = lib.eeec_motor_create()
    assert m
    lib.eeec_motor_set_envelope(m, 0)
    yield m
    lib.eeec_motor_destroy(m)


_seq = [0]


def _command(lib, m, t: int, mode: int, throttle: int, brake: int) -> int:
    """A MotorCommand with the next seq, as a host sends them."""
    _seq[0] = (_seq[0] + 1) & 0xFFFF
    return lib.eeec_motor_command(m, t, mode, throttle, brake, _seq[0])


def _step(lib, m, t: int) -> MotorOutput:
    out = MotorOutput()
    lib.eeec_motor_step(m, t, ctypes.byref(out))
    return out


def _arm(lib, m, capi, t0: int = 0) -> int:
    for i in range(2):
        assert _command(lib, m, t0 + 20 * i, capi["MODE_BRAKE"], 0, 0) == capi["CMD_APPLIED"]
    assert _command(lib, m, t0 + 40, capi["MODE_REARM"], 0, 0) == capi["CMD_ARMED"]
    return t0 + 40


def test_failsafe_trips_after_the_command_timeout_and_stays_braked(lib, motor, capi):
    key = lib.eeec_config_key_lookup(capi["BOARD_MOTOR"], b"command_timeout_ms")
    timeout = lib.eeec_motor_config_get(motor, key)
    assert timeout == CONFIG_KEYS[next(k for k in CONFIG_KEYS if k.name == "COMMAND_TIMEOUT_MS")].default
    assert _step(lib, motor, 0).brake == 1  # boots braked
    t = _arm(lib, motor, capi)
    for t in range(t + 20, t + 3000, 20):
        _command(lib, motor, t, capi["MODE_DRIVE"], 400, 0)
        out = _step(lib, motor, t)
    assert out.armed == 1 and out.pwm_permille == 400 and out.brake == 0
    last = t
    # the board trips its guard early, so the PWM is off by the setting as the wire measures it
    trip = timeout - build_constant("EEEC_COMMAND_AGE_GUARD_MS")
    assert 0 < trip < timeout
    assert _step(lib, motor, last + trip - 1).armed == 1
    out = _step(lib, motor, last + trip)
    assert out.armed == 0 and out.brake == 1 and out.pwm_permille == 0
    assert out.failsafe_reason == capi["FS_COMMAND_TIMEOUT"] == FailsafeReason.COMMAND_TIMEOUT
    # commands resume: still braked until an explicit rearm
    for t in range(last + 400, last + 1000, 20):
        _command(lib, motor, t, capi["MODE_DRIVE"], 400, 0)
        out = _step(lib, motor, t)
    assert out.brake == 1 and out.pwm_permille == 0
    assert _command(lib, motor, t + 20, capi["MODE_REARM"], 0, 0) == capi["CMD_ARMED"]


def test_rearm_without_a_command_stream_is_refused(lib, motor, capi):
    assert _command(lib, motor, 1000, capi["MODE_REARM"], 0, 0) == capi["CMD_ARM_REFUSED"]
    out = _step(lib, motor, 1001)
    assert out.armed == 0 and out.failsafe_reason == capi["FS_BOOT"]


def test_emergency_stop_brakes_at_once_and_latches(lib, motor, capi):
    t = _arm(lib, motor, capi)
    for t in range(t + 20, t + 4000, 20):
        _command(lib, motor, t, capi["MODE_DRIVE"], 900, 0)
        _step(lib, motor, t)
    assert _command(lib, motor, t + 1, capi["MODE_EMERGENCY_STOP"], 0, 0) == capi["CMD_FAILSAFE_ENTERED"]
    out = _step(lib, motor, t + 1)  # same millisecond: no ramp time at all
    assert out.pwm_permille == 0 and out.brake == 1 and out.brake_level == 255
    assert out.failsafe_reason == capi["FS_HOST_REQUEST"]


def test_throttle_is_ramped_at_the_configured_rate(lib, motor, capi):
    up = lib.eeec_config_key_lookup(capi["BOARD_MOTOR"], b"ramp_up_permille_per_s")
    assert lib.eeec_motor_config_set(motor, up, 250) == capi["CFG_OK"]
    assert lib.eeec_motor_config_set(motor, up, 10**6) == capi["CFG_OUT_OF_RANGE"]
    t = _arm(lib, motor, capi)
    start = t + 20
    for t in range(start, start + 2001, 10):
        _command(lib, motor, t, capi["MODE_DRIVE"], 1000, 0)
        out = _step(lib, motor, t)
    assert 490 <= out.pwm_permille <= 510  # 250 permille/s for 2 s


def test_the_envelope_brakes_without_a_front_and_lets_a_fresh_one_drive(lib, capi):
    m = lib.eeec_motor_create()
    try:
        t = _arm(lib, m, capi)
        for t in range(t + 20, t + 400, 20):
            _command(lib, m, t, capi["MODE_DRIVE"], 400, 0)
            out = _step(lib, m, t)
        # no SonarReadings from the thalamus since boot: stale, braked, and it says so
        assert out.armed == 1 and out.brake == 1 and out.pwm_permille == 0
        assert out.envelope_rule == capi["ENV_FRONT_STALE"] and out.front_age_ms == 0xFFFF
        ticks = 0
        for t in range(t + 1, t + 1500):
            if t % 33 == 0:   # an echo 3 m ahead, fresh, range 5 m
                lib.eeec_motor_front(m, t, capi["SONAR_OK"], 3000, 0, 5000, 1)
            if t % 20 == 0:
                _command(lib, m, t, capi["MODE_DRIVE"], 400, 0)
            if t % 10 == 0:
                ticks += 1
            lib.eeec_motor_encoder(m, t, ticks)
            out = _step(lib, m, t)
        assert out.brake == 0 and out.pwm_permille == 400
        assert out.envelope_rule == capi["ENV_NONE"] and out.front_age_ms < 40
        assert 2900 <= out.envelope_gap_mm <= 3000
        assert out.last_command_seq == _seq[0]
        # a command whose seq is not newer is refused, and says so
        assert lib.eeec_motor_command(m, t + 5, capi["MODE_DRIVE"], 900, 0, _seq[0]) == capi["CMD_REFUSED_STALE"]
    finally:
        lib.eeec_motor_destroy(m)


def test_wire_values_match_the_protocol(capi):
    for name in ("NONE", "COMMAND_TIMEOUT", "HOST_REQUEST", "BOOT", "WATCHDOG_RESET", "ENCODER_STALL"):
        assert capi[f"FS_{name}"] == FailsafeReason[name]
    for name in ("DRIVE", "BRAKE", "EMERGENCY_STOP", "REARM"):
        assert capi[f"MODE_{name}"] == MotorMode[name]
    for name in ("OK", "NO_ECHO", "OUT_OF_RANGE", "TIMEOUT"):
        assert capi[f"SONAR_{name}"] == SonarStatus[name]
    from eeec.protocol import EnvelopeRule
    for rule in EnvelopeRule:
        assert capi[f"ENV_{rule.name}"] == rule


def test_config_keys_are_the_protocol_keys_and_the_readme_lists_them(lib, capi):
    documented = {row["board"]: {k.strip(" `") for k in row["keys"].split(",")}
                  for row in readme_table("config keys (checked against the firmware by tests/firmware)")}
    for board in ("thalamus", "motor"):
        b = capi[f"BOARD_{board.upper()}"]
        keys = {lib.eeec_config_key_at(b, i) for i in range(lib.eeec_config_key_count(b))}
        names = {lib.eeec_config_key_name(b, k).decode() for k in keys}
        assert names == documented[board]
        for k in keys:
            proto = next(p for p in CONFIG_KEYS if p.value == k)
            assert proto.name.lower() == lib.eeec_config_key_name(b, k).decode()
            lo, hi, de = ctypes.c_int32(), ctypes.c_int32(), ctypes.c_int32()
            assert lib.eeec_config_key_spec(b, k, ctypes.byref(lo), ctypes.byref(hi), ctypes.byref(de)) == 0
            info = CONFIG_KEYS[proto]
            assert (lo.value, hi.value, de.value) == (info.min, info.max, info.default)
    # every protocol key belongs to exactly one board
    all_names = documented["thalamus"] | documented["motor"]
    assert not documented["thalamus"] & documented["motor"]
    assert all_names == {k.name.lower() for k in CONFIG_KEYS}


def test_sonar_conversion_and_missing_echo(lib, capi):
    assert lib.eeec_sonar_echo_us_to_mm(5831, 343) == 1000

    class Reading(ctypes.Structure):
        _fields_ = [("sensor", ctypes.c_uint8), ("status", ctypes.c_uint8), ("distance_mm", ctypes.c_uint16),
                    ("echo_us", ctypes.c_uint32), ("trigger_us", ctypes.c_uint32)]

    r = Reading()
    u32, u16 = ctypes.c_uint32, ctypes.c_uint16
    lib.eeec_sonar_classify.argtypes = [u32, ctypes.c_int, u32, ctypes.c_int, u32, u32, u32, u16, u16, u16,
                                        ctypes.POINTER(Reading)]
    # no echo: done at the timeout, status no_echo, distance 0 means nothing
    assert lib.eeec_sonar_classify(0, 0, 0, 0, 0, 29_999, 30_000, 20, 4000, 343, ctypes.byref(r)) == 0
    assert lib.eeec_sonar_classify(0, 0, 0, 0, 0, 30_000, 30_000, 20, 4000, 343, ctypes.byref(r)) == 1
    assert r.status == capi["SONAR_NO_ECHO"] and r.status != capi["SONAR_OK"]


class FearOutput(ctypes.Structure):
    _fields_ = [("duty_permille", ctypes.c_uint16), ("show", ctypes.c_uint8), ("level", ctypes.c_uint8)]


def test_the_fear_indicator_through_the_c_api(lib, motor, capi):
    from eeec.protocol import FearDisplay

    assert (capi["FEAR_SHOW_LEVEL"], capi["FEAR_SHOW_STALE"], capi["FEAR_SHOW_FAILSAFE"]) == \
        (FearDisplay.LEVEL, FearDisplay.STALE, FearDisplay.FAILSAFE)
    lib.eeec_motor_fear_state.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_int, ctypes.c_int]
    lib.eeec_motor_fear_show.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.POINTER(FearOutput)]
    lib.eeec_motor_boot.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_uint8]

    def show(t: int) -> FearOutput:
        out = FearOutput()
        lib.eeec_motor_fear_show(motor, t, ctypes.byref(out))
        return out

    assert [lib.eeec_fear_level_duty(i) for i in range(5)] == [0, 100, 300, 600, 1000]
    assert (show(0).show, show(0).duty_permille) == (capi["FEAR_SHOW_FAILSAFE"], 1000)   # boots in failsafe
    t = _arm(lib, motor, capi)
    _step(lib, motor, t)
    assert show(t).show == capi["FEAR_SHOW_STALE"]                                       # nothing received yet
    assert lib.eeec_motor_fear_state(motor, t, 3, 640) == 1
    assert (show(t + 1).show, show(t + 1).duty_permille, show(t + 1).level) == (capi["FEAR_SHOW_LEVEL"], 600, 3)
    assert lib.eeec_motor_fear_state(motor, t, 5, 0) == 0 and lib.eeec_motor_fear_state(motor, t, 1, 1001) == 0
    assert show(t + 1).level == 3
    assert show(t + 1002).show == capi["FEAR_SHOW_STALE"] and show(t + 1002).level == 3
    lib.eeec_motor_boot(motor, t + 2000, capi["FS_BOOT"])
    assert show(t + 2000).level == 0
