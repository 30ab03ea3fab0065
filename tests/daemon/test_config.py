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
    ("[timeouts]\nsonar_loss_s = -1\n", ["sonar_loss_s", "-1", "range"]),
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
    with pytest.raises(ConfigError, match="invalid TOML"):
        load_config(write(tmp_path, "[timeouts\n"))
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.toml")


def test_the_example_file_documents_exactly_the_defaults():
    import pathlib

    import eeec.daemon

    example = pathlib.Path(eeec.daemon.__file__).with_name("daemon.example.toml")
    assert load_config(example) == DaemonConfig()


def test_board_settings_are_checked_against_the_protocol(tmp_path):
    cfg = load_config(write(tmp_path, "[boards.thalamus]\nsonar_max_range_mm = 4500\n"))
    assert cfg.boards.thalamus == (("sonar_max_range_mm", 4500),)
    with pytest.raises(ConfigError, match=r"sonar_max_range_mm = 99999.*out of range"):
        load_config(write(tmp_path, "[boards.thalamus]\nsonar_max_range_mm = 99999\n"))
    with pytest.raises(ConfigError, match="not a thalamus board setting"):
        load_config(write(tmp_path, "[boards.thalamus]\ncommand_timeout_ms = 200\n"))
    with pytest.raises(ConfigError, match="unknown setting"):
        load_config(write(tmp_path, "[boards.motor]\nturbo = 1\n"))
