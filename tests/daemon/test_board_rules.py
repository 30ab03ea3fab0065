"""The host's copy of the boards' cross-key rule agrees with the firmware's own code."""
from __future__ import annotations

import pytest

from eeec.daemon import board_rules
from eeec.daemon.config import ConfigError, config_from_dict
from eeec.protocol import CONFIG_KEYS, ConfigKey


def test_the_host_rule_is_the_firmware_rule_over_a_grid():
    fwlogic = pytest.importorskip("sim_bench.fwlogic")
    C = fwlogic.C
    interval, rng = CONFIG_KEYS[ConfigKey.SONAR_INTERVAL_MS], CONFIG_KEYS[ConfigKey.SONAR_MAX_RANGE_MM]
    checked = 0
    for mm in list(range(rng.min, rng.max + 1, 250)) + [rng.max, rng.min + 1, rng.max - 1]:
        for ms in range(interval.min, interval.max + 1):
            t = fwlogic.ThalamusLogic()
            try:
                # from a state that accepts either key: the largest interval, then the range
                assert t.config_set("sonar_interval_ms", interval.max) == C["CFG_OK"]
                assert t.config_set("sonar_max_range_mm", mm) == C["CFG_OK"]
                fw_ok = t.config_set("sonar_interval_ms", ms) == C["CFG_OK"]
            finally:
                t.close()
            host_ok = not board_rules.thalamus_conflict({"sonar_interval_ms": ms, "sonar_max_range_mm": mm})
            assert fw_ok == host_ok, (ms, mm)
            checked += 1
    assert checked > 250


def test_a_combination_that_cannot_work_is_refused_at_load_naming_both_keys():
    # 5 m (the default range) takes 29.2 ms there and back + 1 ms: 20 ms pings cannot hear it
    with pytest.raises(ConfigError, match=r"sonar_interval_ms = 20 with sonar_max_range_mm = 5000.*>= 31"):
        config_from_dict({"boards": {"thalamus": {"sonar_interval_ms": 20}}})
    cfg = config_from_dict({"boards": {"thalamus": {"sonar_interval_ms": 20, "sonar_max_range_mm": 2000}}})
    # sent in an order a board at its defaults accepts one key at a time: the range first
    assert board_rules.send_order("thalamus", cfg.boards.thalamus) == (("sonar_max_range_mm", 2000),
                                                                       ("sonar_interval_ms", 20))
    assert board_rules.send_order("thalamus", (("sonar_max_range_mm", 3000), ("sonar_interval_ms", 20))) == \
        (("sonar_max_range_mm", 3000), ("sonar_interval_ms", 20))
