"""DaemonCore's safety rules on the scripted rig, one at a time (written to kill the surviving
mutants of core.py, docs/safety-mutation.md): what a front status means as a distance, what a
brake carries, why the daemon stopped (the operator's log), link loss, the configured brake
mode, object permanence's one event. A virtual clock: no threads, no waiting."""
from __future__ import annotations

import pytest

from eeec import protocol as proto
from eeec.controller import Command, Decision
from eeec.daemon.core import ARMING, RUNNING, WAITING

OPEN = ("out_of_range", 0.0)
DRIVE, BRAKE, EMERGENCY, REARM = (proto.MotorMode.DRIVE, proto.MotorMode.BRAKE,
                                  proto.MotorMode.EMERGENCY_STOP, proto.MotorMode.REARM)


class Recorder:
    """The live view's telemetry hub as the core sees it: every event and every logged row."""

    def __init__(self) -> None:
        self.events: list[tuple[float, str, str]] = []
        self.rows: list[dict] = []

    def event(self, t, name, detail) -> None:
        self.events.append((t, name, detail))

    def tick(self, row) -> None:
        self.rows.append(dict(row))

    def periodic(self, now, core) -> None:
        pass

    def named(self, name: str) -> list[str]:
        return [d for _, n, d in self.events if n == name]


class Seeing:
    """Drives gently and keeps every percept it is given."""

    name = "seeing"

    def __init__(self) -> None:
        self.percepts = []

    def reset(self) -> None:
        pass

    def step(self, percept, t):
        self.percepts.append((t, percept))
        return Decision(Command(accel_mps2=0.5))


def rig_with(scripted, front, **kw):
    rig = scripted(front, **kw)
    rig.rec = Recorder()
    rig.core.telemetry = rig.rec
    return rig


# ---------------------------------------------------------------- a distance means what its status says
@pytest.mark.parametrize("status", ["out_of_range", "no_target", "no_echo", "timeout"])
def test_a_distance_field_is_no_gap_unless_the_status_is_an_echo(scripted, status):
    ctl = Seeing()
    rig = rig_with(scripted, lambda t, odo: (status, 3.0), controller=ctl)
    rig.distance_for_every_status = True     # the field says 3 m, the status says nothing heard
    rig.run(1.0)
    assert rig.rec.rows and all(r["front_m"] is None for r in rig.rec.rows)
    assert all(r["left_m"] is None and r["right_m"] is None for r in rig.rec.rows)
    assert ctl.percepts and all(p.front_m is None for _, p in ctl.percepts)


def test_too_close_is_an_object_at_a_gap_of_0(scripted):
    ctl = Seeing()
    rig = rig_with(scripted, lambda t, odo: ("too_close", 0.1), controller=ctl)
    rig.distance_for_every_status = True
    rig.run(1.0)
    fronts = [r["front_m"] for r in rig.rec.rows if r["front_fresh"]]
    assert fronts and all(f == 0.0 for f in fronts)
    assert ctl.percepts and all(p.front_m == 0.0 for _, p in ctl.percepts)


def test_an_echo_is_the_gap_it_measured(scripted):
    # a millimetre of ping-to-ping noise, as real echoes have: the same mm over and over while the
    # car drives is a frozen reading, dead-reckoned (the test below)
    ctl = Seeing()
    n = [0]

    def front(t, odo):
        n[0] += 1
        return ("ok", 3.25 + 0.001 * (n[0] % 2))
    rig = rig_with(scripted, front, controller=ctl)
    rig.run(1.0)
    assert {r["front_m"] for r in rig.rec.rows} == {3.25, 3.251}
    assert ctl.percepts[-1][1].front_m in (3.25, 3.251)


# ---------------------------------------------------------------- what a brake carries
def busy_run(scripted, cfg=None):
    """Arming, driving, a sonar loss, re-arming, a thalamus reset, a motor link loss."""
    # the sonar loss: the front is not measured (a failed no_echo ping would stop it at once, with
    # its own reason)
    rig = rig_with(scripted, lambda t, odo: OPEN if not 2.0 <= t < 2.6 else None, cfg=cfg)
    rig.ports["motor"].late_identify = True   # commands go out between a reconnect and its Identify
    rig.run(3.5)
    rig.reboot_thalamus()
    rig.run(1.5)
    rig.ports["motor"].is_open = False       # the motor board's cable is pulled ...
    rig.run(0.5)
    rig.ports["motor"].is_open = True        # ... and plugged in again (the backoff reopens it)
    rig.run(2.5)
    return rig


@pytest.mark.parametrize("loss_brake_mode", ["emergency_stop", "brake"])
def test_no_command_but_drive_carries_throttle_and_every_brake_is_full(scripted, loss_brake_mode):
    from eeec.daemon.config import config_from_dict

    rig = busy_run(scripted, config_from_dict({"timeouts": {"loss_brake_mode": loss_brake_mode}}))
    modes = {proto.MotorMode(m.mode) for _, m in rig.commands}
    assert {DRIVE, EMERGENCY, REARM} <= modes
    for t, m in rig.commands:
        mode = proto.MotorMode(m.mode)
        if mode != DRIVE:
            assert m.throttle_permille == 0, (t, mode, m)
        if mode in (BRAKE, EMERGENCY, REARM):
            assert m.brake_level == 255, (t, mode, m)
    for r in rig.rec.rows:
        if r["mode"] != "drive":
            assert (r["throttle_permille"], r["target_speed_mps"]) == (0, 0.0), r
    assert any(r["daemon_state"] == ARMING for r in rig.rec.rows)   # the hold brake was logged too


def test_every_stop_is_logged_with_its_reason(scripted):
    rig = busy_run(scripted)
    stops = rig.rec.named("stop")
    assert any(s.startswith("no fresh front measurement for") for s in stops), stops
    assert "thalamus board reset" in stops and "motor link lost" in stops
    assert all(isinstance(s, str) and s for s in stops)
    assert rig.core.state == RUNNING                 # and it came back each time


def test_a_sonar_loss_brakes_in_the_configured_mode(scripted):
    from eeec.daemon.config import config_from_dict

    cfg = config_from_dict({"timeouts": {"loss_brake_mode": "brake"}})
    rig = rig_with(scripted, lambda t, odo: OPEN if t < 2.0 else ("no_echo", 0.0), cfg=cfg)
    rig.run(3.0)
    assert rig.core.state == WAITING
    after = [proto.MotorMode(m.mode) for t, m in rig.commands if t > 2.0]
    assert BRAKE in after and EMERGENCY not in after


# ---------------------------------------------------------------- link loss
def test_a_lost_motor_link_forgets_the_motor_boards_state(scripted):
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.run(2.0)
    assert rig.core.state == RUNNING and rig.rec.rows[-1]["motor_failsafe"] == "armed"
    rig.ports["motor"].is_open = False
    rig.run(0.09)                  # within the reconnect backoff (0.1 s)
    assert rig.core.state == WAITING and rig.core.motor_status is None
    # the sonar frames still come: their rows say the motor board's state is unknown, not "armed"
    late = [r for r in rig.rec.rows if r["host_time_s"] > 2.003]
    assert late and all(r["motor_failsafe"] is None for r in late)


def test_a_lost_thalamus_link_needs_new_front_pings_before_driving(scripted):
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.run(2.0)
    assert rig.core.state == RUNNING
    rig.ports["thalamus"].is_open = False
    rig.run(0.05)
    assert rig.core.state == WAITING and rig.core.front.alive_pings == 0
    assert "thalamus link lost" in rig.rec.named("stop")


# ---------------------------------------------------------------- object permanence
def hazard_at(x_m: float):
    """A stationary object x_m ahead of the start line, with a millimetre of ping-to-ping noise."""
    n = [0]

    def front(t: float, odo: float):
        n[0] += 1
        gap = x_m - odo
        return ("ok", max(gap, 0.03) + 0.001 * (n[0] % 3)) if gap < 5.0 else OPEN
    return front


def test_a_front_frozen_at_a_plausible_gap_is_dead_reckoned_and_braked_for_before_the_object(scripted):
    """A stationary object 2 m ahead whose echo freezes at that distance (the same mm every ping)
    while the car drives at it: dead-reckoned from the first of the repeats, the permanence rule
    brakes; the odometry fault (frozen_pings, set out of reach here) is not what stops it."""
    import dataclasses

    from eeec.daemon.config import DaemonConfig

    base = DaemonConfig()
    cfg = dataclasses.replace(base, safety=dataclasses.replace(base.safety, frozen_pings=20, frozen_travel_m=1.0))
    rig = rig_with(scripted, lambda t, odo: ("ok", 2.0), cfg=cfg)
    rig.run(6.0)
    first = {}
    for t, name, _ in rig.rec.events:
        first.setdefault(name, t)
    assert "permanence" in first and first["permanence"] < first.get("front_fault", float("inf"))
    assert rig.speed == 0.0 and rig.odometer < 2.0 - cfg.safety.margin_m / 2


def test_permanence_is_logged_when_it_starts_to_brake_not_on_every_tick(scripted):
    x = 6.0
    seen = hazard_at(x)
    rig = rig_with(scripted, lambda t, odo: seen(t, odo) if x - odo > 2.0 else ("no_target", 0.0))
    rig.run(8.0)
    assert rig.core.guard == "permanence" and rig.speed == 0.0
    guards = [r["guard"] for r in rig.rec.rows]
    starts = sum(1 for a, b in zip([""] + guards, guards) if b == "permanence" != a)
    events = rig.rec.named("permanence")
    # it lets go as the stopping distance shrinks with the speed, and brakes again: one event each time
    assert 1 <= len(events) <= starts + 1 and len(events) < guards.count("permanence") / 4
    assert all(e.startswith("a vanished object dead-reckoned ") and e.endswith(" m/s: braking") for e in events)


# ---------------------------------------------------------------- a motor-side stop keeps the front's evidence
@pytest.mark.parametrize("what", ["reset", "link"])
def test_a_motor_side_stop_rearms_without_waiting_for_new_front_pings(scripted, what):
    # the front pinged all along: after a motor board reset (or its link back after the 0.1 s
    # backoff) the daemon re-arms as soon as the firmware allows, not after
    # front_pings_to_rearm new front pings (3 x 99 ms); a thalamus reset does need them
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.run(2.0)
    assert rig.core.state == RUNNING
    if what == "reset":
        rig.reboot_motor()
    else:
        rig.ports["motor"].is_open = False
    t0 = rig.t
    rig.run(0.004)
    assert rig.core.state == WAITING
    assert ("motor board reset" if what == "reset" else "motor link lost") in rig.rec.named("stop")
    while rig.core.state != RUNNING and rig.t < t0 + 1.0:
        rig.run(0.002)
    pings = 3 * rig.ping_s * rig.cfg.timeouts.front_pings_to_rearm
    assert rig.core.state == RUNNING and rig.t - t0 < (0.2 if what == "reset" else pings)


# ---------------------------------------------------------------- the motor board's clock wraps
def test_the_motor_boards_millis_wrapping_after_a_reset_is_no_reboot(scripted):
    # u32 millis() wraps after 49.7 days; the clock the daemon starts after a board reset must
    # carry on through it (a wrap read as a reboot restarts the ego speed from the board's own,
    # coarse, wheel speed: here 0)
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.motor_ms0 = (1 << 32) - 4000               # the wrap comes at t = 4 s
    rig.report_wheel_speed = False
    rig.run(2.0)
    rig.reboot_motor()
    # re-armed within ~0.1 s (commands every 20 ms), from the coarse board speed (0): the speed
    # loop starts again from there, and the car is back above 1 m/s well before the wrap
    rig.run(1.8)
    assert rig.core.state == RUNNING and rig.speed > 1.0
    egos = []
    while rig.t < 4.5:
        rig.run(0.01)
        egos.append(rig.core.ego_speed / rig.speed)
    assert min(egos) > 0.8


def test_permanence_brakes_at_the_stopping_distance_itself(scripted):
    rig = rig_with(scripted, lambda t, odo: OPEN)
    core, need = rig.core, rig.cfg.safety.stopping_distance_m(2.0)
    core.permanence_gap = need + 1e-9
    assert not core._permanence_brakes(2.0)
    core.permanence_gap = need
    assert core._permanence_brakes(2.0) and core.guard == "permanence"
    core.permanence_gap = None
    assert not core._permanence_brakes(2.0)


# ---------------------------------------------------------------- the motor board's failsafe (virtual-clock
# versions of test_daemon.py's wall-clock tests, which the mutation run leaves out)
def test_a_failsafe_the_host_did_not_ask_for_is_noticed_and_rearmed(scripted):
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.run(2.0)
    assert rig.core.state == RUNNING and rig.driving()
    rig.failsafe, rig.reason = True, proto.FailsafeReason.COMMAND_TIMEOUT   # e.g. a stalled USB hub
    rig.throttle, rig.braking = 0, True
    t0 = rig.t
    rig.run(0.06)                                  # the next MotorStatus says so
    assert rig.core.state != RUNNING
    assert rig.rec.named("failsafe") == ["motor board in failsafe: command_timeout"]
    rig.run(1.0)
    assert rig.core.state == RUNNING and not rig.failsafe and rig.driving(since=t0 + 0.1)
    assert len(rig.rec.named("armed")) == 2


class StopsFor:
    """Drives gently; an emergency stop while an object is nearer than 1 m."""

    name = "stops_for"

    def reset(self) -> None:
        pass

    def step(self, percept, t):
        if percept.front_m is not None and percept.front_m < 1.0:
            return Decision(Command(-5.0, brake=1.0, emergency=True))
        return Decision(Command(accel_mps2=0.5))


def test_an_emergency_stop_from_the_controller_is_no_fault_and_rearms_when_it_lets_go(scripted):
    ped = {"on": False}
    rig = rig_with(scripted, lambda t, odo: ("ok", 0.5) if ped["on"] else ("ok", 4.0 + 0.001 * (round(t * 100) % 3)),
                   controller=StopsFor())
    rig.run(2.0)
    assert rig.core.state == RUNNING
    ped["on"] = True                               # a pedestrian steps in
    t_ped = rig.t
    rig.run(0.5)
    first = next(t for t, m in rig.commands if t > t_ped and proto.MotorMode(m.mode) == EMERGENCY)
    assert first - t_ped <= 0.11                   # the next front ping
    assert rig.failsafe and rig.reason == proto.FailsafeReason.HOST_REQUEST
    assert rig.core.state == RUNNING and rig.rec.named("failsafe") == []   # asked for: no fault
    assert not rig.driving(since=first)
    # while the controller holds its emergency stop the board stays in it: no rearm in between
    held = [proto.MotorMode(m.mode) for t, m in rig.commands if t > first]
    assert REARM not in held and set(held) <= {EMERGENCY, proto.MotorMode.BRAKE}, set(held)
    ped["on"] = False                              # the pedestrian is gone
    rig.run(1.0)
    assert not rig.failsafe and rig.driving(since=t_ped + 0.5)
    drives = [t for t, m in rig.commands if t > t_ped + 0.5 and proto.MotorMode(m.mode) == DRIVE]
    rearms = [t for t, m in rig.commands if t > t_ped + 0.5 and proto.MotorMode(m.mode) == REARM]
    assert rearms and drives and rearms[0] < drives[0]


def test_a_lost_link_brakes_before_its_port_is_closed(scripted):
    # a close can hang for seconds on a pulled cable: the brake must be out before it starts
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.run(2.0)
    assert rig.core.state == RUNNING
    thalamus, motor = rig.ports["thalamus"], rig.ports["motor"]
    at_close = []
    real_close = thalamus.close

    def close():
        at_close.append(list(motor.sent))
        real_close()
    thalamus.close = close
    thalamus.is_open = False                       # reads fail from now on
    rig.run(0.01)
    assert at_close, "the lost port was never closed"
    last = [m for m in at_close[0] if isinstance(m, proto.MotorCommand)][-1]
    assert proto.MotorMode(last.mode) in (BRAKE, EMERGENCY)


def test_the_thalamus_micros_wrapping_after_a_reset_is_no_reboot(scripted):
    # u32 micros() wraps every 71.6 min; read as a reboot it restarts the closing-speed fit, and a
    # leader that keeps its distance would close at our own speed (the stationary prior) for a while
    ctl = Seeing()
    pings = [0]

    def leader(t, odo):                            # 3 m ahead at our speed, a millimetre of noise
        pings[0] += 1
        return ("ok", 3.0 + 0.001 * (pings[0] % 3))
    rig = rig_with(scripted, leader, controller=ctl)
    rig.thalamus_us0 = (1 << 32) - 3_000_000      # 3 s after its boot
    rig.run(2.0)
    rig.reboot_thalamus()
    rig.run(2.8)
    assert rig.core.state == RUNNING and rig.core.ego_speed > 0.5
    n = len(ctl.percepts)
    rig.run(0.6)                                   # through the wrap at t = 5 s
    closing = [p.closing_speed_mps for _, p in ctl.percepts[n:]]
    assert closing and max(abs(c) for c in closing) < 0.3


# ---------------------------------------------------------------- arming
def test_a_rearm_the_board_ignores_is_sent_again_after_300_ms(scripted):
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.refuse_rearms = 1
    rig.run(2.0)
    rearms = [t for t, m in rig.commands if proto.MotorMode(m.mode) == REARM]
    assert len(rearms) == 2 and 0.3 < rearms[1] - rearms[0] <= 0.3 + 0.06   # the next MotorStatus after
    assert rig.core.state == RUNNING and len(rig.rec.named("armed")) == 1
    assert rig.rec.named("rearm") == [f"command {s}" for s in
                                      [m.command_seq for _, m in rig.commands if proto.MotorMode(m.mode) == REARM]]


def test_armed_is_logged_with_the_command_the_board_saw_and_the_speed_loop_starts_from_the_ego_speed(scripted):
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.run(2.0)
    (armed,) = rig.rec.named("armed")
    rearm_seq = next(m.command_seq for _, m in rig.commands if proto.MotorMode(m.mode) == REARM)
    seq = int(armed.rsplit(" ", 1)[1].rstrip(")"))
    assert armed.startswith("motor armed (command ") and seq >= rearm_seq


# ---------------------------------------------------------------- creep and the guards
def test_creep_is_logged_when_it_starts_and_when_it_is_lifted(scripted):
    rig = rig_with(scripted, lambda t, odo: ("no_target", 0.0) if t < 3.0 else OPEN)
    rig.run(4.0)
    creep = rig.core.cfg.safety.creep_mps
    assert rig.rec.named("creep") == [f"speed held to {creep:g} m/s: no echo heard since the thalamus powered on",
                                      "creep limit lifted"]
    guards = {r["guard"] for r in rig.rec.rows if r["host_time_s"] < 3.0 and r["mode"] == "drive"}
    assert guards == {"creep"}
    assert {r["guard"] for r in rig.rec.rows if r["host_time_s"] > 3.2} == {""}
    assert any(r["creep"] for r in rig.rec.rows) and rig.rec.rows[-1]["creep"] == ""


def test_unknown_speed_holds_the_speed_to_creep_and_says_why(scripted):
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.encoder_dead = True                        # dead from the start: never a tick
    reasons = set()
    while rig.t < 3.0 and not rig.core.encoder_fault:
        rig.run(0.01)
        reasons.add(rig.core.creep)
    assert "the speed is unknown (wheel encoder silent)" in reasons
    assert any(d.endswith(": the speed is unknown (wheel encoder silent)") for d in rig.rec.named("creep"))


def test_over_the_creep_speed_the_guard_brakes_down_to_it(scripted):
    # the front goes deaf at speed: after no_echo_creep_s the speed is held to creep; faster than
    # creep + the speed loop's hold tolerance it brakes, at or under it it drives
    bound = scripted(lambda t, odo: OPEN).cfg.safety.no_echo_creep_s
    rig = rig_with(scripted, lambda t, odo: OPEN if t < 3.0 else ("no_target", 0.0))
    rig.run(3.0 + bound + 0.05)
    assert rig.core.creep and rig.speed > 1.0
    rig.run(0.1)
    brakes = [m for t, m in rig.commands if t > 3.0 + bound and proto.MotorMode(m.mode) == BRAKE]
    assert brakes and all(m.throttle_permille == 0 and m.brake_level > 0 for m in brakes)
    rig.run(3.0)
    cap = rig.cfg.safety.creep_mps + rig.cfg.speed_loop.hold_tolerance_mps
    assert rig.speed <= cap + 0.05 and rig.driving(since=rig.t - 0.5)


# ---------------------------------------------------------------- dead reckoning between reports
def test_the_odometer_is_carried_on_at_the_ego_speed_for_up_to_100_ms(scripted):
    from eeec.daemon.wire import MotorState

    rig = rig_with(scripted, lambda t, odo: OPEN)
    core = rig.core
    assert core._odometer_at(1.0) is None                       # no MotorStatus yet: no odometer
    core.motor_status = MotorState(0, 2.0, 500, False, False, "none", 0, 0, odometer_m=5.0)
    core.motor_status_t, core.ego_speed = 1.0, 2.0
    assert core._odometer_at(1.0) == 5.0
    assert core._odometer_at(1.05) == pytest.approx(5.1)
    assert core._odometer_at(1.5) == pytest.approx(5.2)         # a report that old says little
    assert core._odometer_at(0.9) == 5.0                        # never backwards
    core.ego_speed = -1.0
    assert core._odometer_at(1.05) == 5.0                       # reversing: the worst case is no travel


# ---------------------------------------------------------------- a vanished object in the percept
def test_a_vanished_object_reaches_the_controller_where_odometry_puts_it(scripted):
    ctl = Seeing()
    x = 6.0
    seen = hazard_at(x)
    rig = rig_with(scripted, lambda t, odo: seen(t, odo) if x - odo > 2.5 else ("no_target", 0.0), controller=ctl)
    while rig.core.front.track is None or not rig.core.front.track.vanished:
        rig.run(0.01)
        assert rig.t < 8.0
    n = len(ctl.percepts)
    rig.run(0.2)
    held = [(t, p) for t, p in ctl.percepts[n:]]
    assert held
    for t, p in held:
        assert p.front_m is not None and p.front_m <= x - 0.0 and p.confidence <= 0.5
        assert p.closing_speed_mps == pytest.approx(max(p.ego_speed_mps, 0.0))
    assert rig.rec.rows[-1]["permanence_gap_m"] == pytest.approx(held[-1][1].front_m)


# ---------------------------------------------------------------- faults that stop the daemon
def test_a_frozen_front_is_logged_and_stops_the_daemon(scripted):
    x = 8.0
    seen = hazard_at(x)
    frozen = [None]

    def front(t, odo):
        if t < 3.0:
            return seen(t, odo)
        frozen[0] = frozen[0] or round(x - odo, 3)
        return ("ok", frozen[0])
    rig = rig_with(scripted, front)
    rig.run(4.5)
    (fault,) = rig.rec.named("front_fault")
    assert fault.startswith("the front sonar contradicts odometry: front reads ")
    assert "front sonar fault" in rig.rec.named("stop") and rig.core.state == WAITING


def test_a_dead_encoder_is_logged_and_stops_the_daemon_until_the_board_resets(scripted):
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.run(3.0)
    rig.encoder_dead = True
    rig.run(1.0)
    (fault,) = rig.rec.named("encoder_fault")
    assert fault.startswith("no wheel encoder tick") and fault.endswith(": stopped until the motor board resets")
    assert "wheel encoder silent" in rig.rec.named("stop")
    rig.run(1.0)
    assert rig.core.state == WAITING and not rig.driving(since=rig.t - 0.9)
    rig.encoder_dead = False
    rig.reboot_motor()
    rig.run(1.0)
    assert rig.core.state == RUNNING and not rig.core.encoder_fault


def test_motor_status_loss_stops_the_daemon(scripted):
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.run(2.0)
    assert rig.core.state == RUNNING
    rig.next_status = float("inf")                 # the link stays up (commands go out), no reports
    rig.run(0.4)
    stops = rig.rec.named("stop")
    assert stops and stops[0].startswith("no MotorStatus for 3")
    assert rig.core.state == WAITING


def test_a_short_sonar_gap_resends_the_drive_command_then_brakes(scripted):
    # between sonar frames the last command is sent again every command_period_s, so the
    # motor board's command timeout does not trip; after sonar_loss_s it is a brake
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.run(2.0)
    last = rig.commands[-1][1]
    assert proto.MotorMode(last.mode) == DRIVE
    rig.next_ping = float("inf")                   # the thalamus goes quiet
    t0 = rig.t
    rig.run(0.25)
    resent = [(t, m) for t, m in rig.commands if t > t0]
    assert len(resent) >= 2 and all(proto.MotorMode(m.mode) == DRIVE for _, m in resent)
    assert all(m.throttle_permille == last.throttle_permille for _, m in resent)
    gaps = [b - a for a, b in zip([t0] + [t for t, _ in resent], [t for t, _ in resent])]
    assert max(gaps) <= rig.cfg.timeouts.command_period_s + 0.035
    rig.run(0.2)
    assert rig.core.state == WAITING
    assert proto.MotorMode(rig.commands[-1][1].mode) in (BRAKE, EMERGENCY)


def test_a_motor_status_older_than_the_rearm_does_not_arm(scripted):
    # a report that left the board before it saw the rearm (in flight on the USB link) says
    # nothing about the rearm, even if it says "armed" (loss mode "brake" leaves the board armed)
    from eeec.daemon.wire import MotorState

    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.run(2.0)
    core = rig.core
    core.state, core.rearm_seq, core.rearm_t = ARMING, 10, rig.t
    core._on_motor_status(MotorState(int(rig.t * 1000), 0.0, 0, True, False, "none", 0, 9, odometer_m=rig.odometer), rig.t)
    assert core.state == ARMING
    core._on_motor_status(MotorState(int(rig.t * 1000) + 50, 0.0, 0, True, False, "none", 0, 10,
                                     odometer_m=rig.odometer), rig.t + 0.05)
    assert core.state == RUNNING


def test_the_rearm_goes_out_as_soon_as_its_conditions_hold(scripted):
    # after a motor board reset: the emergency stop that starts the stream, then
    # rearm_min_commands commands, then the rearm (the firmware's rule), not one later
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.run(2.0)
    t0 = rig.t
    rig.reboot_motor()
    rig.run(0.5)
    modes = [proto.MotorMode(m.mode) for t, m in rig.commands if t > t0]
    first_rearm = modes.index(REARM)
    assert modes[0] == EMERGENCY and first_rearm == 1 + rig.cfg.timeouts.rearm_min_commands
    # after a thalamus reset: front_pings_to_rearm fresh front pings, the rearm with the last of them
    pings = []
    rig2 = rig_with(scripted, lambda t, odo: pings.append(t) or OPEN)
    rig2.run(2.0)
    t0 = rig2.t
    rig2.reboot_thalamus()
    rig2.run(1.0)
    t_rearm = next(t for t, m in rig2.commands if t > t0 and proto.MotorMode(m.mode) == REARM)
    assert sum(1 for p in pings if t0 < p <= t_rearm) == rig2.cfg.timeouts.front_pings_to_rearm


def test_a_board_reset_is_logged_as_a_state_reset(scripted):
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.run(2.0)
    said = "thalamus: percept and controller state reset"
    assert rig.rec.named("state_reset") == [said]          # its first connection
    rig.reboot_thalamus()
    rig.run(0.01)
    assert rig.rec.named("state_reset") == [said, said]


def test_a_host_request_failsafe_the_daemon_did_not_ask_for_is_a_fault(scripted):
    # another program on the motor board's port, or a stray emergency stop: not ours, so it stops us
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.run(2.0)
    assert rig.core.state == RUNNING
    rig.failsafe, rig.reason = True, proto.FailsafeReason.HOST_REQUEST
    rig.throttle, rig.braking = 0, True
    rig.run(0.06)
    assert rig.core.state != RUNNING
    assert rig.rec.named("failsafe") == ["motor board in failsafe: host_request"]


def test_every_sonar_frame_is_one_tick_of_the_log(scripted):
    rig = rig_with(scripted, lambda t, odo: OPEN)
    rig.run(1.0)
    ticks = [r["tick"] for r in rig.rec.rows]
    assert len(ticks) > 20 and ticks == list(range(1, len(ticks) + 1))


# ---------------------------------------------------------------- the side sonars and a clear road ahead
def test_the_side_readings_reach_the_controller_with_their_own_fresh_flags(scripted):
    ctl = Seeing()
    rig = rig_with(scripted, lambda t, odo: OPEN, controller=ctl)
    rig.side = lambda sensor, t: ("ok", 1.5) if sensor == 1 else ("ok", 2.25)
    rig.run(1.0)
    late = [p for t, p in ctl.percepts if t > 0.2]
    assert late and all((p.left_m, p.right_m) == (1.5, 2.25) for p in late)
    flags = {(p.left_fresh, p.right_fresh) for p in late}
    assert flags == {(False, False), (True, False), (False, True)}     # front, left, right frames
    assert all((r["left_m"], r["right_m"]) == (1.5, 2.25) for r in rig.rec.rows if r["host_time_s"] > 0.2)


def test_an_object_that_leaves_the_range_is_a_clear_road_not_a_dropout(scripted):
    ctl = Seeing()
    rig = rig_with(scripted, lambda t, odo: ("ok", 3.0 + 0.5 * t) if t < 2.0 else OPEN, controller=ctl)
    rig.run(2.0)
    assert ctl.percepts[-1][1].front_m is not None
    n = len(ctl.percepts)
    rig.run(0.5)
    fresh_open = [p for t, p in ctl.percepts[n:] if t > 2.12]
    assert fresh_open and all(p.front_m is None for p in fresh_open)   # no prediction standing in



def test_while_waiting_every_frame_sends_the_configured_loss_brake_and_logs_no_guard(scripted):
    rig = rig_with(scripted, lambda t, odo: OPEN if t < 2.0 else ("no_echo", 0.0))
    rig.run(3.0)
    assert rig.core.state == WAITING
    late = [proto.MotorMode(m.mode) for t, m in rig.commands if t > 2.5]
    assert late and set(late) == {EMERGENCY}                 # loss_brake_mode's default
    rows = [r for r in rig.rec.rows if r["host_time_s"] > 2.5]
    assert rows and all(r["guard"] == "" and r["daemon_state"] == WAITING for r in rows)
    board = [r["board_time_s"] for r in rig.rec.rows]
    assert all(b is not None for b in board) and board == sorted(board) and board[-1] > 2.5


def test_after_a_front_sonar_fault_clears_driving_waits_for_new_front_pings(scripted):
    # the fault's stop counts the front pings from 0 again: a front that moves again at the very
    # next ping is one ping, not the pings it gave while it lied
    x = 8.0
    seen = hazard_at(x)
    holder = {}
    frozen = [None]
    after: list[float] = []    # front pings since the daemon raised the fault

    def front(t, odo):
        if t < 3.0:
            return seen(t, odo)
        if after or holder["rig"].core.front_fault:
            after.append(t)
            return seen(t, odo)
        frozen[0] = frozen[0] or round(x - odo, 3)
        return ("ok", frozen[0])
    rig = holder["rig"] = rig_with(scripted, front)
    rig.run(6.0)
    assert rig.rec.named("front_fault") and after
    rearms = [t for t, m in rig.commands if proto.MotorMode(m.mode) == REARM and t >= after[0]]
    assert rearms, "the daemon re-arms once the front moves again"
    need = rig.cfg.timeouts.front_pings_to_rearm
    assert sum(1 for p in after if p <= rearms[0]) >= need


class BrakesOncePermanenceDoes(Seeing):
    """Drives gently; gives `braking` once `now()` says permanence brakes."""

    def __init__(self, now, braking: Command) -> None:
        super().__init__()
        self.now = now
        self.braking = braking

    def step(self, percept, t):
        self.percepts.append((t, percept))
        return Decision(self.braking if self.now() else Command(accel_mps2=0.5))


def _commands_while_permanence_brakes(scripted, braking: Command, seconds: float = 0.2):
    """A hazard at 6 m that vanishes into no_target within 2.5 m: the motor commands sent from the
    moment permanence brakes on, with a controller that answers with `braking` from then on."""
    x = 6.0
    seen = hazard_at(x)
    holder = {}
    ctl = BrakesOncePermanenceDoes(lambda: bool(holder["rig"].rec.named("permanence")), braking)
    rig = holder["rig"] = rig_with(scripted, lambda t, odo: seen(t, odo) if x - odo > 2.5 else ("no_target", 0.0),
                                   controller=ctl)
    while not rig.rec.named("permanence"):
        rig.run(0.01)
        assert rig.t < 8.0
    t0 = rig.t
    rig.run(seconds)
    return [m for t, m in rig.commands if t >= t0]


def test_an_emergency_stop_from_the_controller_stays_one_while_permanence_brakes(scripted):
    # permanence brakes when a vanished object is at the stopping distance, unless the
    # controller already brakes: its emergency stop is not turned into a plain brake
    after = [proto.MotorMode(m.mode) for m in
             _commands_while_permanence_brakes(scripted, Command(accel_mps2=-9.0, emergency=True))]
    assert EMERGENCY in after and DRIVE not in after


def test_a_soft_controller_brake_becomes_the_full_brake_while_permanence_brakes(scripted):
    # a vanished object dead-reckoned to the stopping distance: a controller that only brakes
    # softly does not lower the permanence brake (a brake of 0.1 is not the full brake needed)
    after = _commands_while_permanence_brakes(scripted, Command(accel_mps2=-0.5, brake=0.1))
    assert after and all(proto.MotorMode(m.mode) != DRIVE for m in after)
    assert all(m.brake_level == 255 for m in after if proto.MotorMode(m.mode) == BRAKE), after
