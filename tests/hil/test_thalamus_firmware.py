"""Acceptance test of the real thalamus firmware (firmware/build/thalamus.elf)
in the emulated board: the harness plays three HC-SR04 sonars at known
distances, the host decodes the board's SonarReadings frames."""
from __future__ import annotations

import time

import pytest
from eeec.protocol import ConfigKey, SonarReadings, SonarStatus

from sim_bench.avr import AvrBoard

from .fw_helpers import config_set, link_to

TOL_MM = 10
SIDES = ("front", "left", "right")


@pytest.fixture
def thalamus(firmware_elves, avr_harness):
    with AvrBoard(firmware_elves["thalamus"], "thalamus", avr_harness) as board:
        yield board


def _view(r: SonarReadings) -> dict[str, tuple[SonarStatus, int]]:
    return {s: (SonarStatus(getattr(r, f"{s}_status")), getattr(r, f"{s}_mm")) for s in SIDES}


def _matches(r: SonarReadings, want: dict[str, float | None]) -> bool:
    v = _view(r)
    for side, metres in want.items():
        status, mm = v[side]
        if metres is None:
            if status != SonarStatus.NO_ECHO:
                return False
        elif status != SonarStatus.OK or abs(mm - metres * 1000) > TOL_MM:
            return False
    return True


def test_sonar_readings_report_the_distances_the_sensors_see(thalamus):
    readings: list[SonarReadings] = []
    with link_to(thalamus) as link:
        link.on_frame = lambda f: readings.append(f.message) if isinstance(f.message, SonarReadings) else None
        # 4.0 m is the default max range exactly: give it headroom so a
        # micros() step cannot turn it into out_of_range
        config_set(link, ConfigKey.SONAR_MAX_RANGE_MM, 4500)
        for want in ({"front": 0.3, "left": 1.0, "right": 2.5},
                     {"front": 4.0, "left": None, "right": 0.3}):
            for side, metres in want.items():
                thalamus.set_distance(side, metres)
            # the per-sensor median filter needs a few pings to follow a step
            hit = link.wait_for(SonarReadings, 8.0, lambda r, want=want: _matches(r, want))
            assert hit is not None, f"readings never matched {want}: {readings[-3:]}"
            settled = len(readings)
            time.sleep(0.6)
            later = readings[settled:]
            assert len(later) >= 3, "SonarReadings stopped coming"
            assert all(_matches(r, want) for r in later), (want, later)
    for r in readings:
        for status, mm in _view(r).values():
            # a missing echo is a status, never a 0 mm obstacle
            assert not (status == SonarStatus.OK and mm == 0), r
    assert thalamus.events("noecho"), "the harness never saw the left sonar triggered while silent"


def test_front_echo_age_is_65535_until_the_front_hears_then_the_time_since(thalamus):
    # SonarReadings.front_echo_age_ms from the real sketch (echo_age.h): nothing heard since
    # power-on says 65535 (the consumers' arming check), an echo makes it young again
    readings: list[SonarReadings] = []
    with link_to(thalamus) as link:
        link.on_frame = lambda f: readings.append(f.message) if isinstance(f.message, SonarReadings) else None
        thalamus.set_distance("front", None)
        assert link.wait_for(SonarReadings, 8.0, lambda r: r.front_status == SonarStatus.NO_ECHO) is not None
        assert all(r.front_echo_age_ms == 0xFFFF for r in readings), readings[-3:]
        thalamus.set_distance("front", 1.0)
        hit = link.wait_for(SonarReadings, 8.0, lambda r: r.front_echo_age_ms != 0xFFFF)
        assert hit is not None, f"front_echo_age_ms never left 65535: {readings[-3:]}"
        time.sleep(0.5)
        later = [r for r in readings if r.front_echo_age_ms != 0xFFFF]
        # front pings every ~100 ms: the age between two is under 150 ms
        assert later and all(r.front_echo_age_ms < 150 for r in later), later[-3:]
