"""The boards' ConfigKey ranges leave no unsafe value (issue 21 part 4), from the platform data.

The stopping distance at the speed cap, with every sonar setting at its worst end:
  reaction = front revisit (3 pings of the longest interval + the echo timeout of the longest
             range: the front's newest reading is this old when the next comes)
           + median delay (ceil((window - 1) / 2) further front readings)
           + link (a SonarReadings frame on the inter-board UART) + one motor loop pass
           + actuator (dead time + brake lag of sim_bench/vehicle.py)
  braking  = v^2 / (2 a), a = min(brake at level 1, the dry tyre limit mu g)
The shortest sonar_max_range_mm must be that plus a margin of 0.5 m (noise, beam geometry).
"""
from __future__ import annotations

import math
import re

from eeec import paths, protocol as P
from eeec.daemon.config import PLATFORM_TOP_SPEED_MPS, PerceptCfg, SafetyCfg, Timeouts
from eeec.protocol import CONFIG_KEYS, ConfigKey
from sim_bench import fwlogic
from sim_bench.vehicle import SURFACES, VehicleParams

MARGIN_M = 0.5
FRONT_STALE_S = 0.150      # the motor board's front-stale bound (issue 21: 150 ms or less)
MOTOR_LOOP_S = 0.001


def echo_timeout_s(range_mm: int) -> float:
    """The thalamus's echo timeout for a range (board_config: round trip + margin)."""
    us = fwlogic.mm_to_echo_us(range_mm, fwlogic.build_constant("EEEC_SOUND_SPEED_MPS")) + \
        fwlogic.build_constant("EEEC_SONAR_ECHO_MARGIN_US")
    return us / 1e6


def link_s() -> float:
    text = (paths.source_root() / "firmware" / "thalamus" / "pins.h").read_text()
    baud = int(re.search(r"#define\s+THALAMUS_SERIAL_BAUD\s+(\d+)", text).group(1))
    frame = P.encode(P.SonarReadings(timestamp_us=0, front_mm=0, left_mm=0, right_mm=0,
                                     front_status=P.SonarStatus.OK, left_status=P.SonarStatus.OK,
                                     right_status=P.SonarStatus.OK, fresh_mask=P.SonarMask(1), front_age_ms=0,
                                     left_age_ms=0, right_age_ms=0, range_mm=5000), 0, P.BoardRole.THALAMUS)
    return len(frame) * 10 / baud


def front_revisit_s(interval_ms: int, range_mm: int) -> float:
    return 3 * interval_ms / 1000.0 + echo_timeout_s(range_mm)


def stopping_distance_m(interval_ms: int, range_mm: int, window: int) -> float:
    v = PLATFORM_TOP_SPEED_MPS
    vp = VehicleParams()
    a = min(vp.brake_decel_max_mps2, SURFACES["dry"] * 9.81)
    median_s = math.ceil((window - 1) / 2) * 3 * interval_ms / 1000.0
    reaction = front_revisit_s(interval_ms, range_mm) + median_s + link_s() + MOTOR_LOOP_S + \
        vp.dead_time_s + vp.brake_lag_s
    return v * reaction + v * v / (2 * a)


def test_the_shortest_range_covers_the_stopping_distance_at_the_worst_sonar_settings():
    ivl, rng, win = (CONFIG_KEYS[k] for k in (ConfigKey.SONAR_INTERVAL_MS, ConfigKey.SONAR_MAX_RANGE_MM,
                                              ConfigKey.MEDIAN_WINDOW))
    need = stopping_distance_m(ivl.max, rng.max, win.max)
    assert 1.3 < need < 1.6                                  # 1.47 m: 0.90 m reaction + 0.57 m braking
    assert rng.min / 1000.0 >= need + MARGIN_M, (rng.min, need)
    # and the daemon's own stopping distance at the cap (its [safety] defaults) fits it too
    assert rng.min / 1000.0 >= SafetyCfg().stopping_distance_m(PLATFORM_TOP_SPEED_MPS)


def test_every_interval_and_range_measures_the_front_within_the_stale_bound():
    ivl, rng = CONFIG_KEYS[ConfigKey.SONAR_INTERVAL_MS], CONFIG_KEYS[ConfigKey.SONAR_MAX_RANGE_MM]
    assert front_revisit_s(ivl.max, rng.max) + link_s() <= FRONT_STALE_S
    # one millisecond more per ping would break it: the bound is tight, not a guess
    assert front_revisit_s(ivl.max + 3, rng.max) > FRONT_STALE_S


def test_the_longest_range_tells_nothing_heard_from_an_echo_on_an_hc_sr04():
    rng = CONFIG_KEYS[ConfigKey.SONAR_MAX_RANGE_MM]
    pulse_s = fwlogic.build_constant("EEEC_SONAR_NO_TARGET_PULSE_US") / 1e6
    assert echo_timeout_s(rng.max) < pulse_s
    # the bench's HC-SR04 emulation puts out the pulse the firmware is built for
    from sim_bench.boards import ThalamusBoard
    from sim_bench.sonar import SonarParams
    assert ThalamusBoard.NO_TARGET_PULSE_US == fwlogic.build_constant("EEEC_SONAR_NO_TARGET_PULSE_US")
    assert SonarParams().no_target_pulse_ms * 1000 == ThalamusBoard.NO_TARGET_PULSE_US


def test_the_motor_board_keys_cannot_stretch_a_stop():
    down, timeout = CONFIG_KEYS[ConfigKey.RAMP_DOWN_PERMILLE_PER_S], CONFIG_KEYS[ConfigKey.COMMAND_TIMEOUT_MS]
    assert 1000 / down.min <= 0.5                         # full throttle to 0 within 0.5 s
    assert timeout.max * PLATFORM_TOP_SPEED_MPS / 1000.0 <= 0.75   # a silent host: 0.75 m at the cap
    status = CONFIG_KEYS[ConfigKey.STATUS_INTERVAL_MS]
    silence_ms = fwlogic.build_constant("EEEC_MOTOR_STATUS_SILENCE_MS", "link_policy.h")
    assert status.max * 2 < silence_ms                    # the thalamus's lock hears the motor board
    # the host's odometer window holds two reports (one gives no speed), its loss bound three
    assert 2 * status.max <= PerceptCfg().ego_window_s * 1000.0
    assert 3 * status.max <= Timeouts().motor_status_loss_s * 1000.0


def test_the_daemons_creep_numbers_are_the_motor_boards():
    """Two copies, cross-checked: the daemon's creep throttle and speed are the envelope's."""
    from eeec.daemon.config import DaemonConfig

    sf = DaemonConfig().safety
    assert sf.creep_permille == fwlogic.build_constant("EEEC_CREEP_PERMILLE")
    assert round(sf.creep_mps * 1000) == fwlogic.build_constant("EEEC_CREEP_MM_S")
    assert round(sf.no_echo_creep_s * 1000) == fwlogic.build_constant("EEEC_NO_ECHO_CREEP_MS")
    assert sf.frozen_reckon_pings == fwlogic.build_constant("EEEC_FROZEN_PINGS")
    # the vanish margin: the speed cap over the front-stale bound and the median's lag
    leave_mm = fwlogic.build_constant("EEEC_SPEED_CAP_MM_S") * (
        fwlogic.build_constant("EEEC_FRONT_STALE_MS") + fwlogic.build_constant("EEEC_MEDIAN_LAG_MS")) // 1000
    assert round(sf.vanish_leave_m * 1000) == leave_mm


def test_the_daemon_never_sends_a_drive_the_motor_boards_rate_bound_would_refuse():
    # a DRIVE within EEEC_MIN_COMMAND_INTERVAL_MS of the last command is refused by the board
    # (Event envelope_clip command_rate): the daemon holds a new decision back at least that long
    from eeec.daemon.core import MIN_DRIVE_GAP_S
    assert MIN_DRIVE_GAP_S * 1000 > fwlogic.build_constant("EEEC_MIN_COMMAND_INTERVAL_MS")
