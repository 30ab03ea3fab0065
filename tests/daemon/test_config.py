"""Daemon config: defaults, overrides, and errors that name the key and the value."""
from __future__ import annotations

import pytest

from eeec.daemon.config import ConfigError, DaemonConfig, load_config


def write(tmp_path, text):
    p = tmp_path / "daemon.toml"
    p.write_text(text)
    return p


def test_no_file_gives_the_defaults():
    assert load_config(None) == DaemonConfig()


def test_a_file_overrides_only_what_it_names(tmp_path):
    cfg = load_config(write(tmp_path, "[timeouts]\nsonar_loss_s = 0.25\n[speed_loop]\nkp_permille_per_mps = 100\n"))
    assert cfg.timeouts.sonar_loss_s == 0.25
    assert cfg.speed_loop.kp_permille_per_mps == 100.0
    assert cfg.timeouts.identify_s == DaemonConfig().timeouts.identify_s


@pytest.mark.parametrize("text, words", [
    ("[timeouts]\nsonar_loss_s = -1\n", ["sonar_loss_s", "-1", "must be >= 0.02"]),
    ("[timeouts]\nsonar_los_s = 0.3\n", ["sonar_los_s", "unknown key"]),
    ("[speed_loop]\nkp_permille_per_mps = \"fast\"\n", ["kp_permille_per_mps", "'fast'", "number"]),
    ("[timeouts]\nfront_pings_to_rearm = 2.5\n", ["front_pings_to_rearm", "2.5", "integer"]),
    ("[timeouts]\nloss_brake_mode = \"coast\"\n", ["loss_brake_mode", "'coast'", "emergency_stop"]),
    ("[log]\nfsync = 1\n", ["fsync", "true or false"]),
    ("[motor]\nx = 1\n", ["[motor]", "unknown section"]),
    ("[reconnect]\nbackoff_initial_s = 5\nbackoff_max_s = 1\n", ["backoff_max_s", "1"]),
    ("[timeouts]\ncommand_period_s = 0.3\n", ["command_period_s", "0.3"]),
])
def test_invalid_values_name_the_key_and_value(tmp_path, text, words):
    with pytest.raises(ConfigError) as err:
        load_config(write(tmp_path, text))
    for w in words:
        assert w in str(err.value)


def test_broken_toml_and_missing_file_are_clear(tmp_path):
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(write(tmp_path, "[timeouts\n"))
    with pytest.raises(ConfigError, match="nope.toml': no such file"):
        load_config(tmp_path / "nope.toml")


def test_the_example_file_documents_exactly_the_defaults():
    import pathlib

    import eeec.daemon

    example = pathlib.Path(eeec.daemon.__file__).with_name("daemon.example.toml")
    assert load_config(example) == DaemonConfig()


def test_board_settings_are_checked_against_the_protocol(tmp_path):
    cfg = load_config(write(tmp_path, "[boards.thalamus]\nsonar_max_range_mm = 4500\n"))
    assert cfg.boards.thalamus == (("sonar_max_range_mm", 4500),)
    with pytest.raises(ConfigError, match=r"sonar_max_range_mm = 99999: must be <= \d+ mm"):
        load_config(write(tmp_path, "[boards.thalamus]\nsonar_max_range_mm = 99999\n"))
    with pytest.raises(ConfigError, match="not a thalamus board setting"):
        load_config(write(tmp_path, "[boards.thalamus]\ncommand_timeout_ms = 200\n"))
    with pytest.raises(ConfigError, match="unknown setting"):
        load_config(write(tmp_path, "[boards.motor]\nturbo = 1\n"))


def test_each_board_takes_the_keys_messages_toml_gives_it(tmp_path):
    # the owner of every key comes from protocol/messages.toml (ConfigKeyInfo.board)
    from eeec.protocol import CONFIG_KEYS

    for key, info in CONFIG_KEYS.items():
        name = key.name.lower()
        cfg = load_config(write(tmp_path, f"[boards.{info.board}]\n{name} = {info.default}\n"))
        assert getattr(cfg.boards, info.board) == ((name, info.default),)
        other = "motor" if info.board == "thalamus" else "thalamus"
        with pytest.raises(ConfigError, match=rf"\[boards.{other}\] {name} = {info.default}: not a {other} board "
                                              rf"setting \(the {info.board} board takes it\)"):
            load_config(write(tmp_path, f"[boards.{other}]\n{name} = {info.default}\n"))


# ---------------------------------------------------------------- settings cannot make it unsafe (issue 21)
@pytest.mark.parametrize("data, words", [
    ({"timeouts": {"sonar_loss_s": 0.31}}, ["sonar_loss_s", "0.31", "must be <= 0.3"]),
    ({"timeouts": {"motor_status_loss_s": 0.5}}, ["motor_status_loss_s", "0.5"]),
    ({"timeouts": {"link_silence_s": 0.6}}, ["link_silence_s", "0.6"]),
    ({"timeouts": {"encoder_silence_s": 0.35}}, ["encoder_silence_s", "0.35"]),
    ({"timeouts": {"encoder_start_s": 1.5}}, ["encoder_start_s", "1.5"]),
    ({"timeouts": {"encoder_min_permille": 0}}, ["encoder_min_permille", "0", "must be >= 1"]),
    ({"timeouts": {"encoder_min_permille": 200}}, ["encoder_min_permille", "200", "creep"]),
    ({"timeouts": {"front_pings_to_rearm": 2}}, ["front_pings_to_rearm", "2"]),
    ({"timeouts": {"fresh_frames_to_rearm": 3}}, ["fresh_frames_to_rearm", "renamed", "front_pings_to_rearm"]),
    ({"speed_loop": {"max_speed_mps": 3.5}}, ["max_speed_mps", "3.5"]),
    ({"percept": {"max_range_m": 1.0}}, ["max_range_m", "1.0", "stopping distance"]),
    ({"safety": {"creep_mps": 0.8}}, ["creep_mps", "0.8"]),
    ({"safety": {"no_echo_creep_s": 10.5}}, ["no_echo_creep_s", "10.5"]),
    ({"safety": {"vanish_leave_m": 0.9}}, ["vanish_leave_m", "0.9"]),
    ({"safety": {"brake_decel_mps2": 9.81}}, ["brake_decel_mps2", "9.81"]),
    ({"boards": {"thalamus": {"sonar_max_range_mm": 300}}}, ["sonar_max_range_mm", "300", "must be >= "]),
    ({"safety": {"reaction_s": 1.0}, "boards": {"thalamus": {"sonar_max_range_mm": 3000}}},
     ["sonar_max_range_mm", "3000", "stopping distance"]),
    ({"boards": {"motor": {"ramp_down_permille_per_s": 1}}}, ["ramp_down_permille_per_s", "1", "must be >= 2000"]),
    ({"boards": {"motor": {"command_timeout_ms": 3000}}}, ["command_timeout_ms", "3000", "must be <= 250"]),
])
def test_settings_that_would_make_the_vehicle_unsafe_are_refused(data, words):
    from eeec.daemon.config import config_from_dict

    with pytest.raises(ConfigError) as err:
        config_from_dict(data)
    for w in words:
        assert w in str(err.value), (w, str(err.value))


def test_the_safety_limits_themselves_are_accepted():
    from eeec.daemon.config import config_from_dict

    cfg = config_from_dict({"timeouts": {"sonar_loss_s": 0.3, "encoder_silence_s": 0.3, "front_pings_to_rearm": 3,
                                         "encoder_min_permille": 115},
                            "boards": {"thalamus": {"sonar_max_range_mm": 2000},
                                       "motor": {"ramp_down_permille_per_s": 2000, "command_timeout_ms": 250}}})
    assert cfg.timeouts.sonar_loss_s == 0.3 and cfg.boards.thalamus == (("sonar_max_range_mm", 2000),)
    # the stopping distance the range is checked against: 3 m/s, 5.8 m/s^2, 0.2 s, 0.2 m
    assert cfg.safety.stopping_distance_m(3.0) == pytest.approx(3 * 0.2 + 9 / 11.6 + 0.2)


def test_a_safety_brake_is_a_full_brake_whatever_brake_permille_says():
    from eeec.daemon.config import config_from_dict
    from eeec.daemon.core import DaemonCore

    cfg = config_from_dict({"speed_loop": {"brake_permille": 100}, "timeouts": {"loss_brake_mode": "brake"}})
    core = DaemonCore.__new__(DaemonCore)
    core.cfg = cfg
    act = core._safety_brake()
    assert act.mode == "brake" and act.brake_permille == 1000
