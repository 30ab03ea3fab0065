"""The boards' cross-key rules, checked on the host before anything is sent.

The firmware refuses a setting that cannot work with another one in force (ConfigStatus
conflict; firmware/lib/eeec_logic/src/board_config.cpp). The host checks the same rule
when it loads its config, so a bad combination is an error at start-up that names both
keys, and it orders what it sends so that the board never has to pass through a
combination it would refuse. tests/daemon/test_board_rules.py checks this module against
the firmware's own code (through its C API) over a grid of values.
"""
from __future__ import annotations

import itertools
import math

from eeec.protocol import CONFIG_KEYS, ConfigKey

SOUND_SPEED_MPS = 343          # the firmware's EEEC_SOUND_SPEED_MPS
ECHO_MARGIN_US = 1000          # the firmware's EEEC_SONAR_ECHO_MARGIN_US


def _default(key: ConfigKey) -> int:
    return CONFIG_KEYS[key].default


def interval_needed_ms(max_range_mm: int) -> int:
    """The shortest sonar_interval_ms in which the echo of a target at `max_range_mm` ends
    before the next ping (its round trip plus the burst before the echo line rises)."""
    # the firmware's mm_to_echo_us: rounded to the nearest microsecond
    round_trip_us = (int(max_range_mm) * 2000 + SOUND_SPEED_MPS // 2) // SOUND_SPEED_MPS
    return math.ceil((round_trip_us + ECHO_MARGIN_US) / 1000.0)


def thalamus_conflict(settings: dict[str, int]) -> str:
    """"" if the thalamus settings (missing keys: the board's defaults) can work, else why not."""
    interval = settings.get("sonar_interval_ms", _default(ConfigKey.SONAR_INTERVAL_MS))
    rng = settings.get("sonar_max_range_mm", _default(ConfigKey.SONAR_MAX_RANGE_MM))
    need = interval_needed_ms(rng)
    if interval < need:
        return (f"sonar_interval_ms = {interval} with sonar_max_range_mm = {rng}: an echo from "
                f"{rng} mm takes {need} ms (round trip + 1 ms), longer than the ping interval; "
                f"set sonar_interval_ms >= {need} or lower sonar_max_range_mm")
    return ""


def send_order(role: str, pairs: tuple[tuple[str, int], ...]) -> tuple[tuple[str, int], ...]:
    """`pairs` in an order a board starting from its defaults accepts one by one (every
    intermediate combination consistent); the given order when no rule applies."""
    if role != "thalamus" or len(pairs) < 2:
        return tuple(pairs)
    for order in itertools.permutations(pairs):
        state: dict[str, int] = {}
        ok = True
        for key, value in order:
            state[key] = value
            if thalamus_conflict(state):
                ok = False
                break
        if ok:
            return tuple(order)
    return tuple(pairs)     # the board will refuse it and say so (load_config refuses it first)
