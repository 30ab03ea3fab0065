"""Unknown means unknown in the daemon (issue 21 part 3): nothing heard is never a clear road,
a vanished object is dead-reckoned, a frozen front and a silent encoder are faults, and
re-arming after a thalamus reset takes several fresh front pings.

All on the scripted rig (tests/daemon/conftest.py): a virtual clock, the front scripted per ping."""
from __future__ import annotations


import pytest

from eeec import protocol as proto
from eeec.daemon.config import DaemonConfig, SafetyCfg
from eeec.daemon.core import RUNNING, WAITING

OPEN = ("out_of_range", 0.0)    # an echo heard beyond range_mm: the sensor hears, nothing within range
DEAF = ("no_target", 0.0)       # nothing heard
CREEP = SafetyCfg().creep_mps


def hazard_at(x_m: float):
    """A stationary object x_m ahead of the start line, with a millimetre of ping-to-ping noise."""
    n = [0]

    def front(t: float, odo: float):
        n[0] += 1
        gap = x_m - odo
        return ("ok", max(gap, 0.03) + 0.001 * (n[0] % 3)) if gap < 5.0 else OPEN
    return front


def top_speed(rig, since: float) -> float:
    return max(v for t, v in rig.speeds if t >= since)


def track_speed(rig):
    rig.speeds = []
    run = rig.run

    def run_and_track(seconds, dt=0.002):
        end = rig.t + seconds
        while rig.t < end - 1e-9:
            run(dt, dt)
            rig.speeds.append((rig.t, rig.speed))
    rig.run = run_and_track
    return rig


# ---------------------------------------------------------------- no echo heard: creep
def test_a_front_that_has_heard_nothing_since_power_on_holds_the_speed_to_creep(scripted):
    rig = track_speed(scripted(lambda t, odo: DEAF))
    rig.run(6.0)
    assert rig.core.state == RUNNING and rig.driving()      # it drives: slowly
    assert "since the thalamus powered on" in rig.core.creep
    assert top_speed(rig, 0.0) <= CREEP + 0.1


def test_an_open_road_that_answers_lets_the_vehicle_go_faster_than_creep(scripted):
    rig = track_speed(scripted(lambda t, odo: OPEN))
    rig.run(6.0)
    assert rig.core.creep == ""
    assert top_speed(rig, 0.0) > 3 * CREEP


def test_a_front_that_goes_deaf_at_speed_is_held_to_creep_after_no_echo_creep_s(scripted):
    rig = track_speed(scripted(lambda t, odo: OPEN if t < 4.0 else DEAF))
    rig.run(4.0)
    assert rig.speed > 1.0 and rig.core.creep == ""
    bound = rig.cfg.safety.no_echo_creep_s
    rig.run(bound - 0.05)
    assert rig.core.creep == ""                  # a short silence at speed rides through
    rig.run(0.2)
    assert "no echo heard" in rig.core.creep
    assert rig.first_brake_after(4.0 + bound - 0.05) is not None   # faster than creep: brake down to it
    rig.run(2.0)
    assert rig.core.state == RUNNING and rig.speed <= CREEP + 0.1


def test_a_daemon_started_after_the_thalamus_heard_an_echo_does_not_creep(scripted):
    # the daemon (re)starts on an open road with nothing in range: it never sees an echo itself,
    # but the thalamus heard one 1 s before (front_echo_age_ms): no creep, until that age passes
    # the bound (mutant: the daemon's own memory of echoes -> it creeps from the start)
    rig = track_speed(scripted(lambda t, odo: DEAF, echo_t0=-1.0))
    rig.run(4.0)
    assert rig.core.state == RUNNING and rig.core.creep == ""
    assert top_speed(rig, 0.0) > 3 * CREEP
    bound = rig.cfg.safety.no_echo_creep_s
    rig.run(bound - 1.0 - 4.0 - 0.1)
    assert rig.core.creep == ""
    rig.run(0.2)
    assert "no echo heard for" in rig.core.creep


def test_an_echo_age_beyond_no_echo_creep_s_creeps_from_the_start(scripted):
    bound = DaemonConfig().safety.no_echo_creep_s
    rig = track_speed(scripted(lambda t, odo: DEAF, echo_t0=-(bound + 0.5)))
    rig.run(4.0)
    assert rig.core.state == RUNNING and "no echo heard for" in rig.core.creep
    assert top_speed(rig, 0.0) <= CREEP + 0.1


def test_a_thalamus_reset_makes_the_daemon_creep_again(scripted):
    rig = scripted(lambda t, odo: OPEN if t < 3.0 else DEAF)
    rig.run(3.0)
    assert rig.core.creep == ""
    rig.reboot_thalamus()                       # powered on again: nothing heard since
    rig.run(1.5)
    assert "since the thalamus powered on" in rig.core.creep


def test_no_echo_creep_s_is_10_s_by_default():
    # the lead's trade (docs/daemon-safety.md): at 1 s the car crawls on every open road
    assert SafetyCfg().no_echo_creep_s == 10.0


def test_an_echo_lifts_the_creep_limit(scripted):
    rig = scripted(lambda t, odo: DEAF if t < 3.0 else OPEN)
    rig.run(3.0)
    assert rig.core.creep
    rig.run(0.2)
    assert rig.core.creep == ""


def test_a_range_shorter_than_the_stopping_distance_holds_the_speed_to_creep(scripted):
    need = DaemonConfig().safety.stopping_distance_m(DaemonConfig().speed_loop.max_speed_mps)
    rig = track_speed(scripted(lambda t, odo: OPEN, range_mm=int(need * 1000) - 10))
    rig.run(5.0)
    assert "range_mm" in rig.core.creep and top_speed(rig, 0.0) <= CREEP + 0.1
    ok = scripted(lambda t, odo: OPEN, range_mm=int(need * 1000) + 10)
    ok.run(1.5)
    assert ok.core.creep == ""


# ---------------------------------------------------------------- object permanence
@pytest.mark.parametrize("vanish", ["no_target", "no_echo"])
def test_an_object_that_vanishes_while_close_is_dead_reckoned_and_braked_for(scripted, vanish):
    x = 6.0
    seen = hazard_at(x)
    # the hazard answers until it is 2 m ahead, then the sonar hears nothing
    rig = scripted(lambda t, odo: seen(t, odo) if x - odo > 2.0 else (vanish, 0.0))
    rig.run(8.0)
    assert rig.odometer < x - 0.05                  # stopped short of the hazard
    assert rig.speed == 0.0
    if vanish == "no_target":                       # no_echo: the sonar-loss timer brakes as well
        assert rig.core.state == RUNNING and rig.core.guard == "permanence"
        gap = rig.core.permanence_gap
        assert gap is not None and abs(gap - (x - rig.odometer)) < 0.05


def test_permanence_brakes_at_the_stopping_distance_not_earlier(scripted):
    x = 6.0
    seen = hazard_at(x)
    rig = scripted(lambda t, odo: seen(t, odo) if x - odo > 2.0 else DEAF)
    first = None
    while rig.t < 8.0 and first is None:
        rig.run(0.002)
        if rig.core.guard == "permanence":
            first = (rig.core.permanence_gap, rig.core.ego_speed)
    assert first is not None
    gap, v = first
    need = rig.cfg.safety.stopping_distance_m(v)
    assert need - 0.1 <= gap <= need


def test_an_out_of_range_echo_says_the_object_left(scripted):
    x = 6.0
    seen = hazard_at(x)
    left = [None]

    def front(t, odo):
        if x - odo > 2.0 and left[0] is None:
            return seen(t, odo)
        left[0] = left[0] or t
        return OPEN if t < left[0] + 0.5 else DEAF     # gone; later the sensor hears nothing at all
    rig = scripted(front)
    guards = []
    bound = rig.cfg.safety.no_echo_creep_s
    while rig.t < 8.0 or (left[0] is not None and rig.t < left[0] + 0.5 + bound + 0.3):
        rig.run(0.01)
        guards.append(rig.core.guard)
    assert left[0] is not None
    assert "permanence" not in guards and rig.core.permanence_gap is None
    assert rig.core.creep                          # nothing heard for the bound: creep, not a phantom brake


# ---------------------------------------------------------------- a reading that contradicts odometry
def test_a_frozen_front_reading_while_the_odometer_moves_is_a_fault(scripted):
    x = 8.0
    seen = hazard_at(x)
    frozen = [None]

    def front(t, odo):
        if t < 3.0:
            return seen(t, odo)
        if frozen[0] is None:
            frozen[0] = round(x - odo, 3)
        return ("ok", frozen[0])
    rig = scripted(front)
    rig.run(3.0)
    assert rig.core.state == RUNNING and rig.speed > 0.5
    rig.run(1.5)
    assert rig.core.state == WAITING and "odometer" in rig.core.front_fault
    assert rig.first_brake_after(3.0) is not None
    assert not rig.driving(since=rig.first_brake_after(3.0))


def test_a_steady_reading_while_standing_still_is_no_fault(scripted, fakes):
    # the odometer does not move: the same gap every ping is what a stopped car sees
    rig = scripted(lambda t, odo: ("ok", 0.8), controller=fakes.Controller())   # it brakes below 1 m
    rig.run(4.0)
    assert rig.core.state == RUNNING and rig.odometer == 0.0
    assert rig.core.front_fault == ""


# ---------------------------------------------------------------- a silent encoder
def test_an_encoder_that_dies_at_speed_brakes_within_300_ms(scripted):
    rig = scripted(lambda t, odo: OPEN)
    rig.run(4.0)
    assert rig.core.state == RUNNING and rig.speed > 1.0
    rig.encoder_dead = True
    t_fault = rig.t
    rig.run(1.0)
    t_brake = rig.first_brake_after(t_fault)
    assert rig.core.encoder_fault and rig.core.state == WAITING
    assert t_brake is not None and t_brake - t_fault <= 0.3


def test_an_encoder_dead_from_the_start_never_reads_as_standing_still(scripted):
    rig = scripted(lambda t, odo: OPEN)
    rig.encoder_dead = True
    rig.run(0.6)
    throttles = []
    while rig.t < 6.0 and not rig.core.encoder_fault:
        rig.run(0.01)
        throttles.append(rig.throttle)
    # unknown speed is the worst plausible one: creep, no throttle wound up against "0 m/s"
    creep_throttle = CREEP / rig.cfg.speed_loop.motor_mps_per_permille + rig.cfg.speed_loop.deadband_permille
    assert max(throttles) <= creep_throttle * 1.75
    assert rig.core.encoder_fault and rig.core.state == WAITING


def test_a_silent_encoder_under_a_low_throttle_is_unknown_speed(scripted):
    # below encoder_min_permille: no fault yet, but never 0 m/s
    rig = scripted(lambda t, odo: OPEN)
    rig.run(3.0)
    rig.encoder_dead = True
    rig.run(0.4)
    assert rig.core.encoder.unknown or rig.core.encoder_fault
    assert rig.core.ego_speed > 0.5 or rig.core.encoder_fault


# ---------------------------------------------------------------- re-arming after a thalamus reset
def front_pings_between(rig, t0: float, t1: float) -> int:
    return sum(1 for m in rig.front_frames if t0 < m <= t1)


@pytest.mark.parametrize("loss_brake_mode", ["emergency_stop", "brake"])
def test_rearming_after_a_thalamus_reset_takes_several_fresh_front_pings(scripted, loss_brake_mode):
    from eeec.daemon.config import config_from_dict

    rig = scripted(lambda t, odo: OPEN, cfg=config_from_dict({"timeouts": {"loss_brake_mode": loss_brake_mode}}))
    rig.front_frames = []
    inner = rig.front

    def front(t, odo):
        rig.front_frames.append(t)
        return inner(t, odo)
    rig.front = front
    rig.run(3.0)
    assert rig.core.state == RUNNING
    t_reset = rig.t
    sent0 = len(rig.ports["motor"].sent)       # what the daemon sent after the reset (the rig's
    rig.reboot_thalamus()                      # board logs a command one step after it was sent)
    rig.run(2.0)
    # the reset: an emergency stop (the motor board in failsafe), then a rearm only after N pings
    later = [m for m in rig.ports["motor"].sent[sent0:] if isinstance(m, proto.MotorCommand)]
    after = [(t, proto.MotorMode(m.mode)) for t, m in rig.commands if any(m is x for x in later)]
    assert after[0][1] == proto.MotorMode.EMERGENCY_STOP
    t_rearm = next(t for t, mode in after if mode == proto.MotorMode.REARM)
    n = rig.cfg.timeouts.front_pings_to_rearm
    assert n >= 3
    assert front_pings_between(rig, t_reset, t_rearm) >= n
    assert rig.core.state == RUNNING


@pytest.mark.parametrize("loss_brake_mode", ["emergency_stop", "brake"])
def test_locked_thalamus_settings_are_sent_again_before_rearming(scripted, loss_brake_mode):
    from eeec.daemon.config import config_from_dict

    cfg = config_from_dict({"boards": {"thalamus": {"sonar_max_range_mm": 4000}},
                            "timeouts": {"loss_brake_mode": loss_brake_mode}})
    rig = scripted(lambda t, odo: OPEN, cfg=cfg)
    answers = []

    def answer(m):
        status = proto.ConfigStatus.OK if rig.failsafe else proto.ConfigStatus.LOCKED
        answers.append((rig.t, status))
        return proto.ConfigValue(key=m.key, value=m.value, status=status)
    rig.ports["thalamus"].answer_config = answer
    rig.run(3.0)
    assert rig.core.state == RUNNING
    t_reset = rig.t
    rig.reboot_thalamus()
    rig.run(0.004)
    # the board reset while the motor board was armed: its answer was "locked"
    rig.run(2.0)
    after = [(t, s) for t, s in answers if t >= t_reset]
    assert after and after[0][1] == proto.ConfigStatus.LOCKED
    t_ok = next(t for t, s in after if s == proto.ConfigStatus.OK)
    t_rearm = next(t for t, m in rig.commands if t > t_reset and proto.MotorMode(m.mode) == proto.MotorMode.REARM)
    assert t_ok < t_rearm and rig.core.locked_settings == {}
    assert rig.core.state == RUNNING


def test_a_locked_setting_blocks_arming_until_it_takes(scripted):
    from eeec.daemon.config import config_from_dict

    cfg = config_from_dict({"boards": {"thalamus": {"sonar_max_range_mm": 4000}}})
    rig = scripted(lambda t, odo: OPEN, cfg=cfg)
    rig.ports["thalamus"].answer_config = lambda m: proto.ConfigValue(key=m.key, value=5000,
                                                                     status=proto.ConfigStatus.LOCKED)
    rig.run(3.0)
    assert rig.core.state == WAITING and rig.core.locked_settings == {"sonar_max_range_mm": 4000}
    assert not rig.driving()


def test_a_thalamus_reconnect_while_the_motor_board_is_armed_unlocks_it_with_a_failsafe(scripted):
    # loss_brake_mode "brake" leaves the motor board armed while the daemon waits: a thalamus
    # that answers "locked" must still get its settings, so the daemon trips the failsafe itself
    from eeec.daemon.config import config_from_dict

    cfg = config_from_dict({"boards": {"thalamus": {"sonar_max_range_mm": 4000}},
                            "timeouts": {"loss_brake_mode": "brake"}})
    rig = scripted(lambda t, odo: OPEN, cfg=cfg)
    rig.ports["thalamus"].answer_config = lambda m: proto.ConfigValue(
        key=m.key, value=m.value, status=proto.ConfigStatus.OK if rig.failsafe else proto.ConfigStatus.LOCKED)
    rig.run(3.0)
    assert rig.core.state == RUNNING
    t_lost = rig.t
    rig.core._notes(rig.core.thalamus.drop(rig.t, "test: cable pulled"))   # the link drops and comes back
    rig.run(3.0)
    modes = [proto.MotorMode(m.mode) for t, m in rig.commands if t > t_lost]
    assert proto.MotorMode.EMERGENCY_STOP in modes
    assert rig.core.locked_settings == {} and rig.core.state == RUNNING


# ---------------------------------------------------------------- the vanish edge
def _watch_seen_then_gone(gap_m: float, gone: str, range_m: float = 5.0):
    from eeec.daemon import wire
    from eeec.daemon.front import FrontWatch

    def frame(status: str, m: float = 0.0):
        return wire.Sonar(1000, m, 0.0, 0.0, status, "out_of_range", "out_of_range", True,
                          front_age_s=0.0, range_m=range_m, front_echo_age_s=0.0)
    watch = FrontWatch(SafetyCfg())
    watch.frame(frame("ok", gap_m), 1.0, 10.0)
    watch.frame(frame(gone), 1.1, 10.0)
    return watch


@pytest.mark.parametrize("gone", ["no_target", "no_echo", "timeout"])
@pytest.mark.parametrize("range_m", [5.0, 3.0])
def test_an_object_vanishing_from_nearer_than_it_could_leave_the_beam_is_kept(gone, range_m):
    # it can leave the beam in one front ping only from within vanish_leave_m (0.825 m) of the edge
    leave = SafetyCfg().vanish_leave_m
    assert leave == pytest.approx(0.825)
    kept = _watch_seen_then_gone(range_m - leave - 0.01, gone, range_m)
    assert kept.track is not None and kept.track.vanished
    assert kept.dead_reckoned_gap(10.5) == pytest.approx(range_m - leave - 0.01 - 0.5)
    left = _watch_seen_then_gone(range_m - leave + 0.01, gone, range_m)
    assert left.track is None and left.dead_reckoned_gap(10.5) is None


def test_a_leader_at_4_m_whose_echo_vanishes_is_braked_for_before_the_stopping_distance(scripted):
    # a stationary object answers until it is 4 m ahead, then the front goes deaf (no_target);
    # the old rule (closer than v x 1 s + the stopping distance) forgot it at 4 m
    x = 12.0
    seen = hazard_at(x)
    rig = scripted(lambda t, odo: seen(t, odo) if x - odo > 4.0 else DEAF)
    first = None
    while rig.t < 20.0 and first is None:
        rig.run(0.002)
        if rig.core.guard == "permanence":
            first = (x - rig.odometer, rig.core.ego_speed)
    assert first is not None, "the daemon never braked for the vanished object"
    true_gap, v = first
    assert true_gap >= rig.cfg.safety.stopping_distance_m(v) - 0.1
    rig.run(3.0)
    assert rig.speed == 0.0 and rig.odometer < x - 0.05


def test_the_echo_age_grows_with_the_host_clock_after_the_frame():
    # frames may pause (a stalled link): the thalamus's age at the frame plus our time since
    from eeec.daemon import wire
    from eeec.daemon.front import FrontWatch
    cfg = SafetyCfg()
    watch = FrontWatch(cfg)
    assert "since the thalamus powered on" in watch.creep_reason(0.0, 3.0)   # no frame yet: unknown
    age = cfg.no_echo_creep_s - 0.1
    watch.frame(wire.Sonar(1000, 0.0, 0.0, 0.0, "no_target", "out_of_range", "out_of_range", True,
                           front_age_s=0.0, range_m=5.0, front_echo_age_s=age), 1.0, 0.0)
    assert watch.creep_reason(1.05, 3.0) == ""
    assert "no echo heard for" in watch.creep_reason(1.15, 3.0)
