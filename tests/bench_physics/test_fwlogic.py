"""The firmware logic through ctypes, and the bench's models kept in step with the firmware."""
from __future__ import annotations

import numpy as np
import pytest

from eeec import protocol as P
from sim_bench import fwlogic
from sim_bench.fwlogic import C
from sim_bench.sonar import Box, Sonar, SonarParams, SonarStatus, default_mounts
from sim_bench.vehicle import VehicleParams


def test_wire_enums_of_the_library_are_the_protocol_ones():
    assert fwlogic.load().eeec_capi_version() == C["CAPI_VERSION"]
    for value, name in fwlogic.FS_NAMES.items():
        assert P.FailsafeReason[name.upper()] == value
    for value, name in fwlogic.SONAR_NAMES.items():
        assert P.SonarStatus[name.upper()] == value == SonarStatus[name.upper()]
    for value, name in fwlogic.MODE_NAMES.items():
        assert P.MotorMode[name.upper()] == value


@pytest.mark.parametrize("board", [fwlogic.BOARD_THALAMUS, fwlogic.BOARD_MOTOR])
def test_board_config_keys_are_protocol_keys_with_its_ranges(board):
    keys = fwlogic.config_keys(board)
    assert keys
    for name, spec in keys.items():
        info = P.CONFIG_KEYS[P.ConfigKey[name.upper()]]
        assert (spec.key, spec.min, spec.max, spec.default) == (info.key, info.min, info.max, info.default)


def test_each_config_key_is_taken_by_the_board_messages_toml_names():
    # protocol/messages.toml states the owner (the daemon's config checks [boards.*] with it);
    # the firmware keeps its own key list per board: they must agree, key for key
    names = {"thalamus": fwlogic.BOARD_THALAMUS, "motor": fwlogic.BOARD_MOTOR}
    firmware = {role: set(fwlogic.config_keys(board)) for role, board in names.items()}
    stated = {role: {k.name.lower() for k, info in P.CONFIG_KEYS.items() if info.board == role} for role in names}
    assert firmware == stated
    assert set().union(*stated.values()) == {k.name.lower() for k in P.CONFIG_KEYS}


def test_the_sonar_model_pings_at_the_firmware_interval():
    spec = fwlogic.config_keys(fwlogic.BOARD_THALAMUS)["sonar_interval_ms"]
    assert SonarParams().interval_s == pytest.approx(spec.default / 1000.0)


def test_the_wheel_encoder_matches_the_firmware_calibration():
    um = fwlogic.build_constant("EEEC_WHEEL_UM_PER_TICK")
    assert VehicleParams().tick_length_m * 1e6 == pytest.approx(um, abs=1.0)


def test_model_echo_widths_convert_back_to_the_range():
    sonar = Sonar(default_mounts()[0], SonarParams(dropout_prob=0.0, noise_sd_m=0.0, noise_rel=0.0))
    rng = np.random.default_rng(0)
    for d in (0.1, 0.5, 1.234, 3.9):
        r = sonar.ping(0.0, 0.0, [Box(d, d + 0.2, -0.2, 0.2)], rng)
        assert abs(fwlogic.echo_us_to_mm(r.echo_us, 343) - round(d * 1000)) <= 1
        assert abs(fwlogic.mm_to_echo_us(round(d * 1000), 343) - r.echo_us) <= 3


def test_motor_logic_boots_braked_ramps_and_times_out():
    m = fwlogic.MotorLogic()
    m.set_envelope(False)    # the failsafe and the ramp alone (the envelope: test_envelope_board.py)
    out = m.step(0)
    assert not out.armed and out.brake and out.failsafe_reason == C["FS_BOOT"]
    assert m.command(10, C["MODE_REARM"]) == C["CMD_ARM_REFUSED"]       # no command stream yet
    for t in (20, 40, 60):
        m.command(t, C["MODE_BRAKE"], 0, 255)
    assert m.command(80, C["MODE_REARM"]) == C["CMD_ARMED"]
    up = m.config_get("ramp_up_permille_per_s")
    for t in range(100, 700, 20):
        m.command(t, C["MODE_DRIVE"], 1000)
        out = m.step(t)
    assert out.armed and out.applied_permille == pytest.approx(up * 0.6, abs=up * 0.05)
    timeout = m.config_get("command_timeout_ms")
    assert m.step(680 + timeout - 5).armed
    out = m.step(680 + timeout + 5)
    assert not out.armed and out.brake and out.pwm_permille == 0
    assert out.failsafe_reason == C["FS_COMMAND_TIMEOUT"] and out.trips == 1
    m.close()


def test_motor_step_reads_every_field_of_the_c_struct_as_it_is():
    # MotorLogic.step reads the C struct in one unpack: each field must be the struct's own value,
    # the pins and `armed` as bools, through boot, arming, driving in reverse and a timeout trip
    m = fwlogic.MotorLogic()
    m.set_envelope(False)
    seen = []

    def check(t):
        out = m.step(t)
        raw = m._out
        for name, _ in fwlogic._MotorOutput._fields_:
            want = getattr(raw, name)
            if name in ("reverse", "brake", "armed"):
                want = bool(want)
            got = getattr(out, name)
            assert got == want and type(got) is type(want), (t, name, got, want)
        seen.append(out)

    check(0)
    for t in (20, 40, 60):
        m.command(t, C["MODE_BRAKE"], 0, 200)
        check(t)
    m.command(80, C["MODE_REARM"])
    for t in range(100, 600, 20):
        m.command(t, C["MODE_DRIVE"], -700, seq=t)
        check(t)
    check(600 + m.config_get("command_timeout_ms"))
    # the states above set every field away from its boot value at least once
    assert any(o.reverse for o in seen) and any(o.armed for o in seen) and any(not o.brake for o in seen)
    assert any(o.applied_permille < 0 for o in seen) and seen[-1].trips == 1
    m.close()


def test_thalamus_logic_round_robin_and_parameters():
    t = fwlogic.ThalamusLogic()
    p = t.params()
    assert p["interval_us"] == t.config_get("sonar_interval_ms") * 1000
    assert p["max_mm"] == t.config_get("sonar_max_range_mm")
    kinds = []
    us = 0
    while us < 3 * p["interval_us"]:
        kind, sensor, _ = t.poll(us, fwlogic.EchoCapture())
        if kind == C["SONAR_ACT_TRIGGER_HIGH"]:
            kinds.append(sensor)
        us += 500
    assert kinds == [0, 1, 2]
    t.close()
