"""Config: defaults, TOML loading, and errors that name the key path and the value."""
from __future__ import annotations

import dataclasses
import tomllib
from importlib import resources

import pytest

from eeec.amygdala import Config, ConfigError, config_from_dict, load_config
from eeec.amygdala.config import DEFAULT_CONFIG_NAME


def _shipped_toml() -> dict:
    return tomllib.loads(resources.files("eeec.amygdala").joinpath(DEFAULT_CONFIG_NAME).read_text())


def test_shipped_toml_equals_dataclass_defaults():
    assert load_config() == Config()


def test_shipped_toml_lists_every_parameter():
    data = _shipped_toml()
    for section in dataclasses.fields(Config):
        keys = {f.name for f in dataclasses.fields(getattr(Config(), section.name))}
        assert set(data[section.name]) == keys, section.name


def test_partial_file_overrides_only_its_keys(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[learning]\nhold_s = 2.5\n[levels]\nboundaries = [0.24, 0.5, 0.73, 0.9]\n")
    cfg = load_config(path)
    assert cfg.learning.hold_s == 2.5
    assert cfg.levels.boundaries == (0.24, 0.5, 0.73, 0.9)
    assert cfg.learning.window_s == Config().learning.window_s
    assert cfg.appraisal == Config().appraisal


def test_integers_are_accepted_for_floats():
    assert config_from_dict({"rules": {"v_max_mps": 2}}).rules.v_max_mps == 2.0


@pytest.mark.parametrize("data, message", [
    ({"levels": {"boundaries": [0.17, 0.95, 0.9, 0.95]}}, "levels.boundaries[2] = 0.9: boundaries must increase"),
    ({"levels": {"boundaries": [0.2, 0.5, 0.7]}}, "levels.boundaries = [0.2, 0.5, 0.7]: need exactly 4"),
    ({"levels": {"boundaries": [0.0, 0.5, 0.7, 0.9]}}, "levels.boundaries[0] = 0.0"),
    ({"levels": {"boundaries": [0.2, 0.5, "x", 0.9]}}, "levels.boundaries[2] = 'x': must be a finite number"),
    ({"levels": {"hysteresis": 0.3}}, "levels.hysteresis = 0.3"),
    ({"appraisal": {"horizon_m": -1}}, "appraisal.horizon_m = -1: must be > 0"),
    ({"appraisal": {"margin_m": 0}}, "appraisal.margin_m = 0: must be > 0"),
    ({"appraisal": {"sor_floor": 1.5}}, "appraisal.sor_floor = 1.5: must be <= 1"),
    ({"appraisal": {"decel_mps2": "fast"}}, "appraisal.decel_mps2 = 'fast': must be a finite number"),
    ({"appraisal": {"decel_mps2": True}}, "appraisal.decel_mps2 = True: must be a finite number"),
    ({"appraisal": {"decel_mps2": float("nan")}}, "appraisal.decel_mps2 = nan: must be a finite number"),
    ({"appraisal": {"reaction": 1.0}}, "appraisal: unknown key 'reaction' (known: "),
    ({"amygdala": {}}, "unknown key 'amygdala'"),
    ({"fear": 3}, "fear = 3: expected a table"),
    ({"fear": {"lift": 0.5}}, "fear.lift = 0.5: must be >= 1"),
    ({"fear": {"threshold": 1.0}}, "fear.threshold = 1.0: must be < 1"),
    ({"fear": {"stretch_outputs": 1}}, "fear.stretch_outputs = 1: must be true or false"),
    ({"learning": {"switch_threshold": 2.5}}, "learning.switch_threshold = 2.5: must be an integer"),
    ({"learning": {"switch_threshold": 0}}, "learning.switch_threshold = 0: must be >= 1"),
    ({"rules": {"accel_low_mps2": 2.0}}, "rules.accel_high_mps2 = 1.5: must be >= rules.accel_low_mps2"),
    ({"rules": {"brake_decel_mps2": 0.01}}, "rules.brake_decel_mps2 = 0.01: the brake must"),
])
def test_invalid_config_names_key_and_value(data, message):
    with pytest.raises(ConfigError) as err:
        config_from_dict(data)
    assert message in str(err.value)


def test_invalid_file_reports_path_and_reason(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[levels\nboundaries = 1")
    with pytest.raises(ConfigError, match="bad.toml: not valid TOML"):
        load_config(bad)
    with pytest.raises(ConfigError, match="config .*missing.toml: no such file"):
        load_config(tmp_path / "missing.toml")
    wrong = tmp_path / "wrong.toml"
    wrong.write_text("[levels]\nboundaries = [0.2, 0.6, 0.5, 0.9]\n")
    with pytest.raises(ConfigError, match=r"levels.boundaries\[2\] = 0.5: boundaries must increase"):
        load_config(wrong)


def test_config_built_in_code_is_validated_too():
    from eeec.amygdala.config import LevelsConfig
    with pytest.raises(ConfigError, match="boundaries must increase"):
        Config(levels=LevelsConfig(boundaries=(0.5, 0.4, 0.7, 0.9)))
