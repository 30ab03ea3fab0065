"""The daemon's [v2v] section: defaults off, every value checked with key and value named."""
from __future__ import annotations

import pytest

from eeec.daemon.config import ConfigError, DaemonConfig, V2VCfg, config_from_dict


def test_v2v_is_off_by_default_and_takes_valid_settings():
    assert DaemonConfig().v2v == V2VCfg() and not V2VCfg().enabled
    cfg = config_from_dict({"v2v": {"enabled": True, "group": "239.1.2.3", "port": 5000, "ttl": 1,
                                    "interface": "wlan0", "vehicle_id": 7, "rate_hz": 5}})
    assert cfg.v2v == V2VCfg(True, "239.1.2.3", 5000, 1, "wlan0", 7, 5.0)
    assert config_from_dict({"v2v": {"interface": "192.168.4.2"}}).v2v.interface == "192.168.4.2"
    assert config_from_dict({"timeouts": {"fear_state_period_s": 0.5}}).timeouts.fear_state_period_s == 0.5


@pytest.mark.parametrize("table, needle", [
    ({"group": "10.0.0.1"}, "[v2v] group = '10.0.0.1': expected an IPv4 multicast address"),
    ({"group": "not-an-address"}, "[v2v] group = 'not-an-address'"),
    ({"group": 239}, "[v2v] group = 239: must be a string"),
    ({"port": 0}, "[v2v] port = 0: must be >= 1"),
    ({"port": 70000}, "[v2v] port = 70000: must be <= 65535"),
    ({"port": "47070"}, "[v2v] port = '47070': must be an integer"),
    ({"ttl": 256}, "[v2v] ttl = 256: must be <= 255"),
    ({"ttl": -1}, "[v2v] ttl = -1"),
    ({"interface": "eth 0; rm"}, "[v2v] interface = 'eth 0; rm': expected"),
    ({"vehicle_id": -1}, "[v2v] vehicle_id = -1: must be >= 0"),
    ({"vehicle_id": 2**32}, "[v2v] vehicle_id = 4294967296: must be <= 4294967295"),
    ({"rate_hz": 0}, "[v2v] rate_hz = 0: must be >= 0.1"),
    ({"rate_hz": 100.0}, "[v2v] rate_hz = 100.0: must be <= 50.0"),
    ({"enabled": "yes"}, "[v2v] enabled = 'yes': must be true or false"),
    ({"enabled": True}, "[v2v] vehicle_id = 0: set this vehicle's id"),
    ({"vehicle": 3}, "[v2v]: unknown key 'vehicle' (known: enabled, group, "),
])
def test_bad_v2v_values_are_refused_naming_key_and_value(table, needle):
    with pytest.raises(ConfigError) as exc:
        config_from_dict({"v2v": table})
    assert needle in str(exc.value)


def test_fear_state_period_stays_below_the_firmwares_stale_timeout():
    with pytest.raises(ConfigError, match=r"\[timeouts\] fear_state_period_s = 1.0: must be <= 0.9"):
        config_from_dict({"timeouts": {"fear_state_period_s": 1.0}})
