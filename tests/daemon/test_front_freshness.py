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


def test_a_failed_front_ping_brakes_at_the_first_one_no_grace(scripted):
    # no_echo (the line never rose) / timeout (stuck high): a working HC-SR04 that hears nothing
    # answers its no-target pulse, so the first failed ping is a fault, not sonar_loss_s later
    for status in ("no_echo", "timeout"):
        failed: list[float] = []

        def front(t, odo, s=status):
            if t < 2.0:
                return OPEN
            failed.append(t)
            return (s, 0.0)
        rig = scripted(front)
        rig.core.telemetry = events = _Events()
        rig.run(2.0)
        assert rig.core.state == RUNNING and rig.driving(), status
        rig.run(0.3)
        t_brake = rig.first_brake_after(2.0)
        # within one bench step (frame transit) of the first failed ping
        assert failed and t_brake is not None and t_brake <= failed[0] + 0.005, status
        assert rig.core.state == WAITING, status
        assert any(f"front sonar failed: {status}" in d for d in events.stops), status


class _Events:
    """The telemetry hub as the core sees it: the stop reasons."""

    def __init__(self) -> None:
        self.stops: list[str] = []

    def event(self, t, name, detail) -> None:
        if name == "stop":
            self.stops.append(detail)

    def tick(self, row) -> None:
        pass

    def periodic(self, now, core) -> None:
        pass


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
    assert not watch.frame(frame(False, None), 1.03, 0.0)   # a side frame: none either
    assert watch.last_alive_t == -math.inf and watch.alive_pings == 0
    assert watch.frame(frame(True, 0.0), 1.1, 0.0)
    assert watch.last_alive_t == 1.1 and watch.alive_pings == 1


def _sonar(fresh: bool, age_s, status="out_of_range", front_m=0.0):
    from eeec.daemon import wire
    return wire.Sonar(1000, front_m, 0.0, 0.0, status, "out_of_range", "out_of_range", fresh,
                      front_age_s=age_s, range_m=5.0)


def test_a_side_frame_brings_in_a_front_measurement_whose_own_frame_was_lost():
    # 1 % of the bytes corrupted loses about a quarter of the frames: a lost front frame must not
    # read as a front that stopped answering, and the same measurement twice is one measurement
    from eeec.daemon.config import SafetyCfg
    from eeec.daemon.front import FrontWatch
    watch = FrontWatch(SafetyCfg())
    assert watch.frame(_sonar(True, 0.025), 1.000, 0.0, board_t=10.000)       # trigger 9.975
    assert not watch.frame(_sonar(False, 0.058), 1.033, 0.0, board_t=10.033)  # the same one again
    assert watch.alive_pings == 1 and watch.last_alive_t == 1.000
    # the next front frame (trigger 10.075) is lost; the side frame after it carries it, 40 ms old
    assert not watch.frame(_sonar(False, 0.040), 1.115, 0.0, board_t=10.115)  # not the percept's
    assert watch.alive_pings == 2
    assert abs(watch.last_alive_t - 1.075) < 1e-9          # taken at its trigger time: older
    assert not watch.frame(_sonar(False, 0.073), 1.148, 0.0, board_t=10.148)  # and only once
    assert watch.alive_pings == 2


def test_a_lost_front_frames_echo_is_nearer_by_what_the_ego_closed_since():
    from eeec.daemon.config import SafetyCfg
    from eeec.daemon.front import FrontWatch
    watch = FrontWatch(SafetyCfg())
    watch.frame(_sonar(True, 0.02, "ok", 3.0), 1.0, 5.0, board_t=10.0)
    assert watch.track.gap_m == 3.0
    watch.frame(_sonar(False, 0.05, "ok", 2.9), 1.13, 5.2, board_t=10.13, ego_mps=2.0)
    assert abs(watch.track.gap_m - (2.9 - 2.0 * 0.05)) < 1e-9 and watch.track.odometer_m == 5.2


def test_an_older_trigger_than_the_newest_measurement_is_not_news():
    from eeec.daemon.config import SafetyCfg
    from eeec.daemon.front import FrontWatch
    watch = FrontWatch(SafetyCfg())
    watch.frame(_sonar(True, 0.02), 1.0, 0.0, board_t=10.0)
    watch.frame(_sonar(False, 0.02), 1.1, 0.0, board_t=10.1)      # trigger 10.08: news
    assert watch.alive_pings == 2
    watch.frame(_sonar(False, 0.2), 1.11, 0.0, board_t=10.11)     # trigger 9.91: a late frame
    assert watch.alive_pings == 2 and abs(watch.last_alive_t - 1.08) < 1e-9


def test_a_duplicated_fresh_front_frame_is_one_measurement():
    # a frame that arrives twice (the campaign's duplicate fault) must not count as two pings
    # toward re-arming
    from eeec.daemon.config import SafetyCfg
    from eeec.daemon.front import FrontWatch
    watch = FrontWatch(SafetyCfg())
    assert watch.frame(_sonar(True, 0.02), 1.0, 0.0, board_t=10.0)
    assert not watch.frame(_sonar(True, 0.02), 1.001, 0.0, board_t=10.0)
    assert watch.alive_pings == 1


def test_a_lost_front_frames_echo_is_dead_reckoned_from_where_the_car_was_at_its_ping(scripted, fakes):
    # driving at ~1.2 m/s toward a stationary object 4.5 m ahead of the start, the frame of one front
    # ping and the side frame after it are lost; the next side frame brings the measurement in, 66 ms
    # old, and the front hears nothing from then on. The object is dead-reckoned from that echo: the
    # daemon must take off what the car closed since the ping (ego x 66 ms, ~8 cm), or the controller
    # is told the object is farther than it is
    from eeec import protocol as proto

    ctl = fakes.Controller()
    st = {"deaf_after": None, "n": 0}

    def front(t, odo):
        st["n"] += 1
        if st["deaf_after"] is not None and t > st["deaf_after"] + 1e-9:
            return ("no_target", 0.0)
        return ("ok", 4.5 - odo + 0.001 * (st["n"] % 3))

    rig = scripted(front, controller=ctl)
    lose, odometer_at = [0], {}
    board = rig._thalamus

    def thalamus():
        port = rig.ports["thalamus"]
        before = len(port.inbox)
        board()
        odometer_at[rig.t] = rig.odometer
        new, port.inbox[before:] = port.inbox[before:], []
        for m in new:
            if isinstance(m, proto.SonarReadings) and lose[0] > 0:
                lose[0] -= 1           # lost on the line
                continue
            port.inbox.append(m)
    rig._thalamus = thalamus
    rig.run(2.5)
    while rig.sensor != 0:             # up to the next front ping
        rig.run(0.002)
    st["deaf_after"] = rig.next_ping
    lose[0] = 2                        # that front frame and the side frame after it
    n = len(ctl.steps)
    rig.run(0.2)
    assert rig.speed > 1.0
    assert rig.core.front.track is not None and rig.core.front.track.vanished
    after = [(t, p) for t, p in ctl.steps[n:] if t > st["deaf_after"] + 0.1]   # the front went deaf
    assert after
    for t, p in after:
        truth = 4.5 - odometer_at[t]
        assert p.front_m is not None
        assert truth - 0.1 < p.front_m <= truth + 0.02, (t, p.front_m, truth)


def test_a_front_frame_duplicated_and_delivered_late_is_one_measurement_by_the_thalamus_clock(scripted, fakes):
    # every fresh front frame arrives twice, the copy 30 ms late (host jitter, a duplicating link).
    # The thalamus's clock says the copy is the same measurement; timed by its arrival it would be
    # a second echo 30 ms after the first at the same gap: an opening speed of 0. A leader pulling
    # away that leaves the range would then look like an object that went quiet where it stood
    # (kept, dead-reckoned: a brake for nothing) instead of one that drove out of the beam
    from eeec import protocol as proto

    ctl = fakes.Controller()

    def front(t, odo):
        gap = 3.5 + 2.5 * t - odo          # the leader drives off at 2.5 m/s
        return ("ok", gap) if gap < 4.75 else ("no_target", 0.0)   # its echo lost near the edge

    rig = scripted(front, controller=ctl)
    late: list[tuple[float, object]] = []
    board = rig._thalamus

    def thalamus():
        port = rig.ports["thalamus"]
        before = len(port.inbox)
        board()
        for m in port.inbox[before:]:
            if isinstance(m, proto.SonarReadings) and m.fresh_mask == proto.SonarMask.FRONT:
                late.append((rig.t + 0.030, m))
        while late and late[0][0] <= rig.t + 1e-9:
            port.inbox.append(late.pop(0)[1])
    rig._thalamus = thalamus
    heard = []
    while rig.t < 3.0:
        rig.run(0.002)
        if rig.latest[0][0] == "ok":
            heard.append(rig.t)
    assert heard and heard[-1] < 2.0          # the leader left the range
    assert rig.core.front.track is None       # not an object kept where it went quiet
    assert rig.core.permanence_gap is None
    assert all(p.front_m is None or p.front_m > 4.0 for t, p in ctl.steps if t > heard[-1] + 0.5)


def test_at_rest_a_lost_front_frames_echo_is_the_gap_it_read():
    # nothing closed since the ping (ego 0, or a reversing ego): the side frame's echo is taken as
    # read, not shortened (a shortened gap at rest brakes for nothing when something stands near)
    from eeec.daemon.config import SafetyCfg
    from eeec.daemon.front import FrontWatch
    for ego in (0.0, -0.5, 0.4):
        watch = FrontWatch(SafetyCfg())
        watch.frame(_sonar(True, 0.02, "ok", 1.0), 1.0, 5.0, board_t=10.0)
        watch.frame(_sonar(False, 0.1, "ok", 0.9), 1.2, 5.0, board_t=10.2, ego_mps=ego)
        assert abs(watch.track.gap_m - (0.9 - max(0.0, ego) * 0.1)) < 1e-9, ego
