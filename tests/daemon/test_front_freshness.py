"""Freshness per front measurement: a side frame never refreshes the front (issue 21 part 3).

The scripted rig's thalamus pings front, left, right in turn; every frame repeats the
front's last status. Only a frame whose fresh_mask has the front bit carries a new front
measurement, so the sonar-loss timer runs from the newest fresh valid front reading."""
from __future__ import annotations

from eeec.daemon.core import RUNNING, WAITING

OPEN = ("out_of_range", 0.0)   # an echo heard beyond range: nothing within range_mm


def test_a_front_that_stops_being_measured_brakes_within_sonar_loss_s(scripted):
    rig = scripted(lambda t, odo: OPEN if t < 2.0 else None)   # the side sonars go on pinging
    rig.run(2.0)
    assert rig.core.state == RUNNING and rig.driving()
    last_front = max(t for t in (rig.latest[0][2],) if t is not None)
    rig.run(1.0)
    loss = rig.cfg.timeouts.sonar_loss_s
    t_brake = rig.first_brake_after(2.0)
    # the timer runs from the last front ping (plus at most one frame's transit)
    assert t_brake is not None and t_brake <= last_front + loss + 0.01
    assert rig.core.state == WAITING
    assert not rig.driving(since=t_brake)


def test_dropouts_on_the_front_are_not_valid_front_data(scripted):
    # mutant (a): no_echo / timeout / no_target taken as valid front data keeps it driving
    for status in ("no_echo", "timeout", "no_target"):
        rig = scripted(lambda t, odo, s=status: OPEN if t < 2.0 else (s, 0.0))
        rig.run(2.0)
        assert rig.core.state == RUNNING, status
        rig.run(1.5)
        if status == "no_target":
            # the sensor is alive (it answered its nothing-heard pulse): no sonar loss, but
            # nothing heard for no_echo_creep_s is never a clear road: the speed is held to creep
            assert rig.core.state == RUNNING, status
            rig.run(rig.cfg.safety.no_echo_creep_s - 1.5 + 0.2)
            assert rig.core.creep, status
        else:
            assert rig.core.state == WAITING, status
            t_brake = rig.first_brake_after(2.0)
            assert t_brake is not None and t_brake <= 2.0 + rig.cfg.timeouts.sonar_loss_s + 0.01, status


def test_no_target_after_an_echo_is_a_dropout_not_a_clear_road_for_the_controller(scripted, fakes):
    # the percept holds the tracked object through "nothing heard" (mutant: no_target read as
    # out_of_range, i.e. a clear road, and the object vanishes from the controller's view)
    ctl = fakes.Controller()
    rig = scripted(lambda t, odo: ("ok", 4.5 - odo + 0.001 * (int(t * 100) % 3)) if t < 3.0 else ("no_target", 0.0),
                   controller=ctl)
    rig.run(3.0)
    n = len(ctl.steps)
    rig.run(0.12)          # the next front ping: no_target
    fronts = [p.front_m for _, p in ctl.steps[n:]]
    assert fronts and all(f is not None for f in fronts)


def test_a_frame_that_says_fresh_with_no_front_reading_since_boot_is_no_measurement():
    import math

    from eeec.daemon import wire
    from eeec.daemon.config import SafetyCfg
    from eeec.daemon.front import FrontWatch

    def frame(fresh: bool, age_s):
        return wire.Sonar(1000, 2.0, 0.0, 0.0, "ok", "out_of_range", "out_of_range", fresh,
                          front_age_s=age_s, range_m=5.0)
    watch = FrontWatch(SafetyCfg())
    assert not watch.frame(frame(True, None), 1.0, 0.0)     # 65535: none since boot
    assert not watch.frame(frame(False, 0.033), 1.0, 0.0)   # a side frame
    assert watch.last_alive_t == -math.inf and watch.alive_pings == 0
    assert watch.frame(frame(True, 0.0), 1.1, 0.0)
    assert watch.last_alive_t == 1.1 and watch.alive_pings == 1
