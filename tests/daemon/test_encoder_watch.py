"""EncoderWatch, the wheel encoder's silence, rule by rule (written to kill its surviving
mutants, docs/safety-mutation.md): unknown speed is the worst plausible one, never 0; a moving
wheel driven hard that stops ticking is a fault, one under creep throttle is not; a start that
never turns the wheel is a fault; a brake or a standing, undriven car is no silence. MotorStatus
every 50 ms on a virtual clock; times and speeds are binary fractions where an edge is tested."""
from __future__ import annotations

import pytest

from eeec.daemon.config import DaemonConfig
from eeec.daemon.encoder import EncoderWatch
from eeec.daemon.wire import MotorState

CFG = DaemonConfig()
TO, SL, SF = CFG.timeouts, CFG.speed_loop, CFG.safety
HARD = max(TO.encoder_min_permille, SF.creep_permille) + 50     # above both: a wheel driven this hard turns


def status(odometer_m: float, applied: int = HARD, brake: bool = False) -> MotorState:
    return MotorState(0, 0.0, applied, brake, False, "none", 0, 0, odometer_m=odometer_m)


class Drive:
    """Feeds one EncoderWatch: `tick` moves the odometer, `silent` repeats it."""

    def __init__(self, w: EncoderWatch | None = None, t: float = 10.0) -> None:
        self.w = w or EncoderWatch(CFG)
        self.t, self.odo = t, 0.0

    def tick(self, speed: float, applied: int = HARD, dt: float = 0.05) -> str:
        self.t += dt
        self.odo += speed * dt
        return self.w.update(status(self.odo, applied), self.t, speed)

    def silent(self, dt: float, applied: int = HARD, brake: bool = False, estimate: float = 0.0) -> str:
        self.t += dt
        return self.w.update(status(self.odo, applied, brake), self.t, estimate)


def moving(speed: float = 1.0, applied: int = HARD) -> Drive:
    d = Drive()
    for _ in range(10):
        assert d.tick(speed, applied) == ""
    assert not d.w.unknown and d.w.speed_mps == speed
    return d


# ---------------------------------------------------------------- a moving wheel that stops ticking
def test_a_driven_wheel_that_stops_ticking_is_unknown_speed_then_a_fault_after_encoder_silence_s():
    d = moving(1.0)
    assert d.silent(TO.encoder_silence_s - 0.01) == "" and not d.w.unknown
    fault = d.silent(0.01)                               # silent exactly encoder_silence_s
    assert d.w.unknown
    assert fault.startswith("no wheel encoder tick for 150 ms after 1.00 m/s unbraked")
    # the worst plausible speed: the speed at the last tick (the throttle's steady speed is less)
    assert HARD * SL.motor_mps_per_permille < 1.0 and d.w.speed_mps == 1.0


def test_unknown_speed_is_the_throttles_steady_speed_when_that_is_higher_capped_at_the_top_speed():
    d = moving(0.5, applied=400)
    d.silent(0.25, applied=400)
    assert d.w.unknown and d.w.speed_mps == pytest.approx(400 * SL.motor_mps_per_permille)
    d2 = moving(0.5, applied=1000)
    d2.silent(0.25, applied=1000)
    assert d2.w.speed_mps == SL.max_speed_mps < 1000 * SL.motor_mps_per_permille
    d3 = moving(0.5)
    d3.silent(0.25, estimate=-2.0)                       # the odometer's own estimate, by magnitude
    assert d3.w.speed_mps == 2.0


def test_a_tick_makes_the_speed_known_again():
    d = moving(1.0)
    d.silent(0.25)
    assert d.w.unknown
    assert d.tick(0.75) == "" and not d.w.unknown and d.w.speed_mps == 0.75


def test_under_creep_throttle_a_silent_wheel_is_unknown_speed_but_no_fault():
    # it may have rolled to a stop on its drag
    d = moving(1.0, applied=SF.creep_permille)
    assert d.silent(0.25, applied=SF.creep_permille) == ""
    assert d.w.unknown and d.w.speed_mps == 1.0


def test_a_wheel_driven_hard_once_since_its_last_tick_is_a_fault_even_under_creep_now():
    # the creep that unknown speed brings cuts the throttle: the peak since the tick counts
    d = moving(1.0, applied=SF.creep_permille)
    d.silent(0.05, applied=SF.creep_permille + 1)
    assert d.silent(0.2, applied=10) != ""
    d2 = moving(1.0, applied=SF.creep_permille)
    d2.silent(0.05, applied=-(SF.creep_permille + 1))    # reverse drive counts by its magnitude
    assert d2.silent(0.2, applied=10) != ""


def test_a_slow_wheel_is_no_fault_whatever_the_throttle():
    d = moving(SF.creep_mps / 2)
    assert d.silent(0.25) == ""
    assert d.w.unknown


# ---------------------------------------------------------------- a brake, a standing car
def test_a_braked_wheel_that_stops_ticking_is_a_stopped_wheel():
    d = moving(1.0)
    for _ in range(6):
        assert d.silent(0.05, applied=0, brake=True) == ""
        assert not d.w.unknown
    assert d.w.speed_mps == 0.0


def test_the_speed_counted_on_falls_at_the_brake_deceleration_while_braked():
    # half a second of brake from 4 m/s leaves at most 4 - 5.8 x 0.5 = 1.1 m/s, still rolling:
    # a silence right after, driven, is unknown speed at 1.1 m/s and a fault
    d = moving(4.0, applied=HARD)
    for _ in range(10):
        d.silent(0.05, applied=0, brake=True)
    fault = d.silent(0.25)
    assert d.w.unknown and d.w.speed_mps == pytest.approx(4.0 - SF.brake_decel_mps2 * 0.5)
    assert fault != ""
    d2 = moving(1.0)
    for _ in range(10):
        d2.silent(0.05, applied=0, brake=True)           # stopped by now
    assert d2.silent(0.1, applied=0) == "" and not d2.w.unknown
    assert d2.silent(0.5, applied=0) == "" and not d2.w.unknown   # standing, released: no silence


def test_a_standing_undriven_car_is_no_silence():
    d = Drive()
    d.tick(0.0, applied=0)
    for _ in range(40):
        assert d.silent(0.05, applied=0) == ""
    assert not d.w.unknown and d.w.speed_mps == 0.0


# ---------------------------------------------------------------- a start that never turns the wheel
def test_a_start_with_no_tick_is_a_fault_after_encoder_start_s_of_throttle():
    d = Drive()
    d.silent(0.0, applied=0)
    faults = [d.silent(0.0625, applied=TO.encoder_min_permille) for _ in range(16)]   # 1.0 s
    assert all(f == "" for f in faults)
    f = d.silent(0.0625, applied=TO.encoder_min_permille)
    assert f.startswith(f"no wheel encoder tick in 1062 ms of throttle at {TO.encoder_min_permille} permille")
    assert d.w.unknown


def test_a_start_under_encoder_min_permille_never_counts():
    d = Drive()
    d.silent(0.0, applied=0)
    assert all(d.silent(0.1, applied=TO.encoder_min_permille - 1) == "" for _ in range(30))


def test_the_start_time_is_summed_over_brakes_in_between():
    d = Drive()
    d.silent(0.0, applied=0)
    for _ in range(3):
        for _ in range(6):
            d.silent(0.0625, applied=TO.encoder_min_permille)   # 0.375 s of throttle
        d.silent(0.0625, applied=0, brake=True)
    assert d.silent(0.0625, applied=TO.encoder_min_permille) != ""


def test_slow_ticks_below_creep_speed_may_come_twice_their_interval_apart():
    # at 0.05 m/s a 16 mm tick takes 0.32 s: silence up to twice the last interval is still known
    d = Drive()
    d.silent(0.0, applied=0)
    w = d.w
    t = 10.0
    for _ in range(4):
        t += 0.25
        d.t = t
        d.odo += 0.016
        w.update(status(d.odo), t, 0.064)
    d.silent(0.45)
    assert not w.unknown                                  # 0.45 s < 2 x 0.25 s
    d.silent(0.1)
    assert w.unknown                                      # 0.55 s


def test_reset_forgets_the_wheel():
    d = moving(1.0)
    d.silent(0.25)
    assert d.w.unknown
    d.w.reset()
    assert not d.w.unknown and d.w.speed_mps == 0.0
    assert d.w.update(status(d.odo), d.t + 0.05, 0.0) == "" and not d.w.unknown
