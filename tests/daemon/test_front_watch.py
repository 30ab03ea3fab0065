"""FrontWatch, the front sonar's evidence per front measurement, rule by rule (written to kill
its surviving mutants, docs/safety-mutation.md): what counts as a fresh live measurement, the
echo-age memory every frame carries, object permanence at the range's edge, the frozen
reading, and why the speed is held to creep. Distances are binary fractions, so the edges are
exact."""
from __future__ import annotations

import math

import pytest

from eeec.daemon import wire
from eeec.daemon.config import SafetyCfg
from eeec.daemon.front import FrontWatch

CFG = SafetyCfg(vanish_leave_m=0.5, frozen_pings=4, frozen_travel_m=0.25, no_echo_creep_s=2.0)


def sonar(status: str = "ok", front_m: float = 2.0, fresh: bool = True, age_s: float | None = 0.0,
          range_m: float = 4.0, echo_age_s: float | None = 0.0) -> wire.Sonar:
    return wire.Sonar(1000, front_m, 0.0, 0.0, status, "out_of_range", "out_of_range", fresh,
                      front_age_s=age_s, range_m=range_m, front_echo_age_s=echo_age_s)


# ---------------------------------------------------------------- fresh, alive measurements
def test_a_measurement_counts_once_and_a_frame_with_none_since_boot_is_none():
    # freshness per measurement (its trigger time = frame time less front_age): a side frame that
    # repeats the front's newest measurement is not a new one
    w = FrontWatch(CFG)
    assert not w.frame(sonar(age_s=None, range_m=3.0), 1.1, 0.0)      # "fresh", none since boot
    assert not w.frame(sonar(fresh=False, age_s=None, range_m=3.0), 1.15, 0.0)   # a side frame, none
    assert w.range_m == 0.0 and w.track is None and w.alive_pings == 0
    assert w.frame(sonar(range_m=3.0), 1.2, 0.0)
    assert (w.range_m, w.alive_pings, w.last_alive_t) == (3.0, 1, 1.2)
    assert (w.track.gap_m, w.track.odometer_m, w.track.vanished) == (2.0, 0.0, False)
    assert not w.frame(sonar(fresh=False, age_s=0.033, range_m=3.0), 1.233, 0.0)   # the same one again
    assert (w.alive_pings, w.last_alive_t) == (1, 1.2)


@pytest.mark.parametrize("status", ["no_echo", "timeout"])
def test_a_failed_ping_is_a_measurement_that_restarts_the_count_of_live_pings(status):
    w = FrontWatch(CFG)
    for i in range(3):
        w.frame(sonar(), 1.0 + i * 0.1, 0.0)
    assert w.alive_pings == 3 and w.last_alive_t == 1.2
    assert w.frame(sonar(status, 0.0), 1.3, 0.0)
    assert w.alive_pings == 0 and w.last_alive_t == 1.2           # not alive: the loss timer runs on
    for status2 in ("out_of_range", "no_target", "too_close", "ok"):
        w.frame(sonar(status2), 2.0, 0.0)
    assert w.alive_pings == 4


def test_the_newest_live_time_never_goes_back():
    w = FrontWatch(CFG)
    w.frame(sonar(), 5.0, 0.0)
    w.frame(sonar(), 4.0, 0.0)      # a frame handled late
    assert w.last_alive_t == 5.0


def test_every_frame_carries_the_thalamus_memory_of_the_front_echoes():
    w = FrontWatch(CFG)
    assert w.deaf_for(1.0) == math.inf                             # nothing said yet
    w.frame(sonar(fresh=False, echo_age_s=0.5), 10.0, 0.0)         # a side frame says it too
    assert w.deaf_for(10.0) == 0.5
    assert w.deaf_for(10.25) == 0.75                               # our clock runs on since
    assert w.deaf_for(9.0) == 0.5                                  # never less than it said
    w.frame(sonar(fresh=False, echo_age_s=None), 11.0, 0.0)
    assert w.deaf_for(11.0) == math.inf                            # none since it powered on


def test_a_too_close_echo_is_an_object_at_a_gap_of_0_and_no_odometer_no_track():
    w = FrontWatch(CFG)
    w.frame(sonar("too_close", 1.5), 1.0, 2.0)
    assert (w.track.gap_m, w.track.odometer_m) == (0.0, 2.0)
    w2 = FrontWatch(CFG)
    w2.frame(sonar("ok", 1.5), 1.0, None)
    assert w2.track is None


# ---------------------------------------------------------------- object permanence
def test_an_object_that_vanishes_from_near_is_kept_and_dead_reckoned():
    w = FrontWatch(CFG)
    w.frame(sonar("ok", 2.0), 1.0, 10.0)
    assert w.dead_reckoned_gap(10.5) is None                       # not vanished: the echo says
    w.frame(sonar("no_target", 0.0), 1.1, 10.5)
    assert w.track.vanished and (w.track.gap_m, w.track.odometer_m) == (2.0, 10.0)
    assert w.dead_reckoned_gap(11.0) == 1.0
    assert w.dead_reckoned_gap(13.0) == 0.0                        # never below 0
    assert w.dead_reckoned_gap(None) is None                       # no odometer: nothing to reckon
    w.frame(sonar("no_echo", 0.0), 1.2, 11.5)                      # a second dropout changes nothing
    assert (w.track.gap_m, w.track.odometer_m) == (2.0, 10.0)
    w.frame(sonar("out_of_range", 0.0), 1.3, 11.5)                 # the sensor hears: it has gone
    assert w.track is None and w.dead_reckoned_gap(11.5) is None


@pytest.mark.parametrize("status", ["no_target", "no_echo", "timeout"])
def test_a_vanish_from_the_range_edge_may_have_left_the_beam(status):
    # range 4 m, vanish_leave_m 0.5: from 3.5 m (gap + leave == range) it is kept, beyond it is not
    for gap, odo_then, kept in ((3.5, 0.0, True), (3.5 + 1 / 64, 0.0, False), (4.0, 0.5, True),
                                (4.0, 0.25, False)):
        w = FrontWatch(CFG)
        w.frame(sonar("ok", gap), 1.0, 0.0)
        w.frame(sonar(status, 0.0), 1.1, odo_then)                 # the gap now: gap - odo_then
        assert (w.track is not None) == kept, (gap, odo_then)
    w = FrontWatch(CFG)
    w.frame(sonar("ok", 3.75), 1.0, 0.0)
    w.frame(sonar(status, 0.0), 1.1, None)                         # no odometer: the gap it had
    assert w.track is None
    # a short range (1.25 m): a vanish from 0.5 m (0.5 + 0.5 <= 1.25) is kept
    w = FrontWatch(CFG)
    w.frame(sonar("ok", 0.5, range_m=1.25), 1.0, 0.0)
    w.frame(sonar(status, 0.0, range_m=1.25), 1.1, 0.0)
    assert w.track is not None and w.track.vanished


# ---------------------------------------------------------------- the vanish edge from the opening speed
def test_the_opening_edge_is_opening_x_w_plus_the_gain_plus_the_noise_capped_at_the_leave_edge():
    from eeec.daemon.front import VANISH_ACCEL_MPS2, VANISH_NOISE_M, VANISH_WINDOW_S, vanish_opening_m
    w = VANISH_WINDOW_S
    gain = VANISH_ACCEL_MPS2 * w * w / 2
    cfg = SafetyCfg()                                                # vanish_leave_m 0.825
    assert vanish_opening_m(cfg, 0.0) == pytest.approx(gain + VANISH_NOISE_M)
    assert vanish_opening_m(cfg, -3.0) == pytest.approx(-3.0 * w + gain + VANISH_NOISE_M)
    assert vanish_opening_m(cfg, 1.0) == pytest.approx(1.0 * w + gain + VANISH_NOISE_M)
    assert vanish_opening_m(cfg, 3.0) == cfg.vanish_leave_m       # never more than the leave edge
    assert vanish_opening_m(CFG, 0.0) == pytest.approx(min(0.5, gain + VANISH_NOISE_M))


def test_the_opening_edge_constants_are_the_motor_boards():
    from eeec.daemon import front
    from sim_bench import fwlogic
    c = fwlogic.build_constant
    assert front.VANISH_WINDOW_S == pytest.approx((c("EEEC_FRONT_STALE_MS") + c("EEEC_MEDIAN_LAG_MS")) / 1000)
    assert front.VANISH_ACCEL_MPS2 == pytest.approx(c("EEEC_DRIVE_ACCEL_MM_S2") / 1000)
    assert front.VANISH_NOISE_M == pytest.approx(c("EEEC_VANISH_NOISE_MM") / 1000)
    assert front.OPENING_DT_S[1] == pytest.approx(2 * c("EEEC_FRONT_STALE_MS") / 1000)


def test_an_object_seen_closing_in_that_vanishes_at_the_range_edge_is_kept():
    # two echoes 0.1 s apart closing at 3 m/s, the last at 4.95 m of 5 m: the leave edge (0.825 m)
    # would forget it (the car drove 0.3 m since); closing in, it cannot have left by the range
    cfg = SafetyCfg()
    w = FrontWatch(cfg)
    w.frame(sonar("ok", 5.25, range_m=5.0), 1.0, 0.0)
    w.frame(sonar("ok", 4.95, range_m=5.0), 1.1, 0.3)
    assert w.opening_mps == pytest.approx(-3.0)
    w.frame(sonar("no_target", 0.0, range_m=5.0), 1.2, 0.6)
    assert w.track is not None and w.track.vanished
    assert w.dead_reckoned_gap(0.6) == pytest.approx(4.65)
    # the same last echo without an opening speed (the ping before it heard nothing): forgotten
    u = FrontWatch(cfg)
    u.frame(sonar("no_target", 0.0, range_m=5.0), 1.0, 0.0)
    u.frame(sonar("ok", 4.95, range_m=5.0), 1.1, 0.3)
    assert u.opening_mps is None
    u.frame(sonar("no_target", 0.0, range_m=5.0), 1.2, 0.6)
    assert u.track is None


@pytest.mark.parametrize("opening", [-2.0, 0.0, 1.0])
def test_the_opening_edge_keeps_at_the_range_and_forgets_beyond(opening):
    from eeec.daemon.front import vanish_opening_m
    cfg = SafetyCfg()
    edge = 4.0 - vanish_opening_m(cfg, opening)
    for last, kept in ((edge - 1 / 1024, True), (edge + 1 / 1024, False)):
        w = FrontWatch(cfg)
        w.frame(sonar("ok", last - opening * 0.125), 1.0, 0.0)
        w.frame(sonar("ok", last), 1.125, 0.0)
        assert w.opening_mps == pytest.approx(opening)
        w.frame(sonar("no_target", 0.0), 1.25, 0.0)
        assert (w.track is not None) == kept, (opening, last)


@pytest.mark.parametrize("between, dt, known", [("ok", 0.125, True), ("ok", 0.296875, True), ("ok", 0.3046875, False),
                                                ("ok", 0.0234375, True), ("ok", 0.015625, False),
                                                ("too_close", 0.1, False), ("no_target", 0.1, False),
                                                ("out_of_range", 0.1, False), ("no_echo", 0.1, False)])
def test_the_opening_speed_needs_two_ok_echoes_20_to_300_ms_apart(between, dt, known):
    cfg = SafetyCfg()
    w = FrontWatch(cfg)
    w.frame(sonar("ok", 3.5), 1.0, 0.0)
    if between != "ok":
        w.frame(sonar(between, 0.0), 1.0 + dt / 2, 0.0)
    w.frame(sonar("ok", 3.25), 1.0 + dt, 0.0)
    assert (w.opening_mps is not None) == known
    # 3.25 m of a 4 m range: kept by the opening edge (closing in), forgotten by the leave edge
    w.frame(sonar("no_target", 0.0), 1.1 + dt, 0.0)
    assert (w.track is not None) == known


# ---------------------------------------------------------------- frozen readings
def frozen_run(w: FrontWatch, mm_values, odo_step: float, t0: float = 1.0, odo0: float = 0.0) -> list[str]:
    faults = []
    for i, mm in enumerate(mm_values):
        w.frame(sonar("ok", mm / 1000), t0 + i * 0.1, odo0 + i * odo_step)
        faults.append(w.fault)
    return faults


def test_the_same_millimetre_over_frozen_pings_while_moving_is_a_fault_once():
    w = FrontWatch(CFG)
    # 4 pings of 2000 mm, the odometer 1/12 m on per ping: 0.25 m only at the 4th
    faults = frozen_run(w, [2000] * 6, 0.25 / 3)
    assert faults[:3] == ["", "", ""] and faults[3] != ""
    assert "2000 mm over 4 pings" in faults[3]
    assert faults[4] == faults[3] == faults[5]                   # one fault, not a new one per ping


def test_a_frozen_reading_needs_both_the_pings_and_the_travel():
    w = FrontWatch(CFG)
    assert frozen_run(w, [2000] * 4, 0.08)[-1] == ""            # 0.24 m: not far enough
    w2 = FrontWatch(CFG)
    assert frozen_run(w2, [2000] * 3, 0.2)[-1] == ""            # 0.4 m in 3 pings: too few
    w3 = FrontWatch(CFG)
    assert frozen_run(w3, [1999, 2000, 2000, 2000, 2000], 0.125)[-1] != ""   # counted from the first 2000
    w4 = FrontWatch(CFG)
    assert frozen_run(w4, [2000] * 4, 0.08, odo0=50.0)[-1] == ""   # the travel, whatever the odometer read


def test_a_frozen_reading_that_moves_again_clears_the_fault():
    w = FrontWatch(CFG)
    assert frozen_run(w, [2000] * 4, 0.1)[-1] != ""
    w.frame(sonar("ok", 1.9), 2.0, 0.5)
    assert w.fault == ""
    w.frame(sonar("out_of_range", 0.0), 2.1, 0.6)               # and the count starts again
    assert frozen_run(w, [1900] * 3, 0.1, t0=2.2, odo0=0.7)[-1] == ""


def test_an_out_of_range_echo_restarts_the_frozen_count():
    w = FrontWatch(CFG)
    frozen_run(w, [2000] * 3, 0.1)
    w.frame(sonar("out_of_range", 0.0), 1.35, 0.35)
    assert frozen_run(w, [2000] * 3, 0.1, t0=1.4, odo0=0.4)[-1] == ""   # 3 pings since: not yet


def test_the_same_millimetre_over_frozen_reckon_pings_is_dead_reckoned_from_the_first_not_one_fewer():
    cfg = SafetyCfg()                                            # the shipped 4 (the board's EEEC_FROZEN_PINGS)
    n = cfg.frozen_reckon_pings
    w = FrontWatch(cfg)
    frozen_run(w, [3000] * (n - 1), 0.3)                         # one fewer: the newest reading is the gap
    assert w.dead_reckoned_gap((n - 2) * 0.3) is None
    assert w.track is not None and not w.track.vanished and w.track.gap_m == 3.0
    w = FrontWatch(cfg)
    frozen_run(w, [3000] * n, 0.3)                               # n: the first of them less all the travel
    odo = (n - 1) * 0.3
    assert w.dead_reckoned_gap(odo) == pytest.approx(3.0 - odo)
    w.frame(sonar("ok", 3.0), 1.0 + n * 0.1, odo + 0.3)          # it stays so while the value holds
    assert w.dead_reckoned_gap(odo + 0.3) == pytest.approx(3.0 - odo - 0.3)
    w.frame(sonar("ok", 2.999), 1.0 + (n + 1) * 0.1, odo + 0.6)  # one mm off: a new reading, trusted
    assert w.dead_reckoned_gap(odo + 0.6) is None and w.track.gap_m == 2.999


def test_at_rest_a_repeated_reading_is_trusted_a_still_scene_contradicts_nothing():
    cfg = SafetyCfg()
    w = FrontWatch(cfg)
    frozen_run(w, [1500] * (2 * cfg.frozen_reckon_pings), 0.0)
    assert w.dead_reckoned_gap(0.0) is None and not w.track.vanished
    w.frame(sonar("ok", 1.5), 9.0, 0.001)                       # a mm of travel: now it contradicts
    assert w.dead_reckoned_gap(0.001) == pytest.approx(1.5 - 0.001)


def test_a_failed_ping_or_a_far_echo_ends_a_run_of_the_same_reading():
    cfg = SafetyCfg()
    n = cfg.frozen_reckon_pings
    for between in ("no_echo", "out_of_range", "no_target"):
        w = FrontWatch(cfg)
        frozen_run(w, [1000] * (n - 1), 0.0)
        w.frame(sonar(between, 0.0), 1.0 + (n - 1) * 0.1, 0.0)
        frozen_run(w, [1000] * (n - 1), 0.0, t0=1.0 + n * 0.1)
        assert w.track is not None and not w.track.vanished, between


# ---------------------------------------------------------------- creep
def test_why_the_speed_is_held_to_creep():
    w = FrontWatch(CFG)
    assert w.creep_reason(0.0, 3.0) == "no echo heard since the thalamus powered on"
    w.frame(sonar(echo_age_s=1.0, range_m=4.0), 10.0, 0.0)
    assert w.creep_reason(10.0, 3.0) == ""
    assert w.creep_reason(11.0, 3.0) == ""                         # exactly no_echo_creep_s: still fine
    assert w.creep_reason(11.25, 3.0) == "no echo heard for 2250 ms"
    need = CFG.stopping_distance_m(3.0)
    w.frame(sonar(echo_age_s=0.0, range_m=need - 0.01), 12.0, 0.0)
    assert w.creep_reason(12.0, 3.0).startswith(f"range_mm {(need - 0.01) * 1000:.0f} is shorter than")
    w.frame(sonar(echo_age_s=0.0, range_m=need), 12.1, 0.0)
    assert w.creep_reason(12.1, 3.0) == ""                         # exactly the stopping distance


def test_reset_forgets_everything_the_thalamus_said():
    w = FrontWatch(CFG)
    frozen_run(w, [2000] * 4, 0.1)
    w.frame(sonar("no_target", 0.0), 2.0, 0.3)
    assert w.fault and w.alive_pings and w.track is not None
    w.reset()
    assert (w.fault, w.alive_pings, w.track, w.range_m, w.last_alive_t) == ("", 0, None, 0.0, -math.inf)
    assert w.deaf_for(5.0) == math.inf
    assert frozen_run(w, [2000] * 3, 0.1)[-1] == ""               # the frozen count starts again


def test_an_object_pulling_away_whose_last_echo_plus_the_capped_edge_is_the_range_exactly_is_kept():
    # CFG's leave edge (0.5 m) caps the opening edge of a leader pulling away at 2 m/s: 3.5 + 0.5 == 4 m
    w = FrontWatch(CFG)
    w.frame(sonar("ok", 3.25), 1.0, 0.0)
    w.frame(sonar("ok", 3.5), 1.125, 0.0)
    assert w.opening_mps == 2.0
    w.frame(sonar("no_target", 0.0), 1.25, 0.0)
    assert w.track is not None and w.track.vanished
    v = FrontWatch(CFG)
    v.frame(sonar("ok", 3.25 + 1 / 64), 1.0, 0.0)
    v.frame(sonar("ok", 3.5 + 1 / 64), 1.125, 0.0)
    v.frame(sonar("no_target", 0.0), 1.25, 0.0)
    assert v.track is None


@pytest.mark.parametrize("dt", [0.02, 0.3])
def test_echoes_exactly_20_and_300_ms_apart_give_an_opening_speed(dt):
    w = FrontWatch(CFG)
    w.frame(sonar("ok", 3.5), 0.0, 0.0)
    w.frame(sonar("ok", 3.25), dt, 0.0)
    assert w.opening_mps is not None
