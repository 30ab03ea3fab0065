"""DaemonCore's latches and resends that the session-11 mutation run found untested
(docs/safety-mutation.md, its "missing test" rows): the motor board's own encoder_stall, the front
pings a sonar-loss stop must forget, and what WAITING resends. A virtual clock: no threads."""
from __future__ import annotations

from eeec import protocol as proto
from eeec.daemon.core import RUNNING, WAITING

OPEN = ("out_of_range", 0.0)
DRIVE, REARM = proto.MotorMode.DRIVE, proto.MotorMode.REARM


def test_the_motor_boards_own_encoder_stall_is_latched_until_the_board_resets(scripted):
    # the board found its wheel encoder silent under drive (its failsafe, reason encoder_stall):
    # re-arming would drive a wheel nobody can measure again; only a board reset clears it
    rig = scripted(lambda t, odo: OPEN)
    rig.run(2.0)
    assert rig.core.state == RUNNING
    rig.failsafe, rig.reason = True, proto.FailsafeReason.ENCODER_STALL
    rig.throttle, rig.braking = 0, True
    rig.run(1.5)
    assert rig.core.state == WAITING and rig.core.encoder_fault
    assert not [m for t, m in rig.commands if t > 2.0 and proto.MotorMode(m.mode) == REARM]
    rig.reboot_motor()
    rig.run(1.0)
    assert rig.core.state == RUNNING and not rig.core.encoder_fault


def test_after_a_sonar_loss_rearming_waits_for_new_front_pings(scripted):
    # the front is not measured from 2.0 to 2.6 s (no fresh front frame): the stop must forget the
    # consecutive pings counted before it, so the rearm waits for front_pings_to_rearm new ones
    rig = scripted(lambda t, odo: OPEN if not 2.0 <= t < 2.6 else None)
    rig.run(2.0)
    assert rig.core.state == RUNNING
    rig.run(0.6)
    assert rig.core.state == WAITING and rig.core.front.alive_pings == 0
    rig.run(1.0)
    assert rig.core.state == RUNNING
    rearm = next(t for t, m in rig.commands if t > 2.6 and proto.MotorMode(m.mode) == REARM)
    front_period = 3 * rig.ping_s
    need = rig.cfg.timeouts.front_pings_to_rearm
    assert rearm >= 2.6 + (need - 1) * front_period - 0.01, (rearm, need)


def test_waiting_resends_the_safety_brake_not_the_last_drive(scripted):
    # the stop for a lost motor link cannot be sent (no port); once the link is back, what the
    # daemon resends while WAITING is the safety brake, never the DRIVE it sent before the loss
    rig = scripted(lambda t, odo: OPEN)
    rig.run(2.0)
    assert rig.core.state == RUNNING and rig.driving()
    t_lost = rig.t
    rig.ports["motor"].is_open = False           # the cable is pulled: the stop cannot go out ...
    rig.run(0.09)                                # (within the reconnect backoff, 0.1 s)
    assert rig.core.state == WAITING and not [m for t, m in rig.commands if t > t_lost]
    rig.run(0.5)                                 # ... and the backoff reopens it
    after = [proto.MotorMode(m.mode) for t, m in rig.commands if t > t_lost]
    assert after, "no command after the link came back"
    first_rearm = after.index(REARM) if REARM in after else len(after)
    assert DRIVE not in after[:first_rearm], after[:first_rearm + 1]
