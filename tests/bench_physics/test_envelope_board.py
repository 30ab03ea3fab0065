"""The emulated motor board's safety envelope (issue 21), fed by the thalamus over the
inter-board link, as the bench runs it: the firmware's own C++ through sim_bench.fwlogic.

The board-level rules and their boundaries are the native tests' (firmware/test/test_logic/
test_envelope.cpp); here: the emulation wires them right (Serial1 both ways, the encoder, the
status fields, the events, the wake logic), and the envelope alone stops a rogue host.
"""
from __future__ import annotations

import numpy as np
import pytest

from eeec import protocol as P
from sim_bench import fwlogic
from sim_bench.emulated_rig import EmulatedRig
from sim_bench.physics_loop import BenchLoop
from sim_bench.boards import MotorBoard, ThalamusBoard
from sim_bench.fwlogic import C
from sim_bench.road_users import StationaryHazard
from sim_bench.sonar import SonarArray, SonarParams
from sim_bench.vehicle import Vehicle, VehicleParams
from sim_bench.vlink import BoardLink, Cables, HostPort
from sim_bench.world import World

pytestmark = pytest.mark.timeout(300)


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def hazard_world(distance: float, speed: float = 0.0) -> World:
    ego = Vehicle(VehicleParams(), speed_mps=speed)
    return World(ego, [StationaryHazard(distance)], SonarArray(SonarParams()),
                 sonar_rng=np.random.default_rng(3), auto_sonar=False)


class Host:
    """A host on the motor board's cable that sends what it is told (no daemon)."""

    def __init__(self, cables: Cables) -> None:
        self.port = HostPort(cables, "motor")
        self.port.open()
        self.seq = 0
        self.statuses: list[P.MotorStatus] = []
        self.events: list[P.Event] = []

    def send(self, mode: P.MotorMode, throttle: int = 0, brake: int = 0, seq: int | None = None) -> None:
        if seq is None:
            self.seq = (self.seq + 1) & 0xFFFF
            seq = self.seq
        self.port.send(P.MotorCommand(command_seq=seq, mode=mode, throttle_permille=throttle, brake_level=brake))

    def read(self) -> None:
        while (m := self.port.recv()) is not None:
            if isinstance(m, P.MotorStatus):
                self.statuses.append(m)
            elif isinstance(m, P.Event):
                self.events.append(m)


def run_rogue_host(distance: float, *, envelope: bool, seconds: float = 12.0):
    """A host that arms the board and then sends DRIVE at full throttle at 30 Hz, whatever
    the sonar says, toward a stationary hazard `distance` ahead (the vehicle starts at rest)."""
    clock = Clock()
    cables = Cables(1, clock=clock)
    world = hazard_world(distance)
    rig = EmulatedRig(world, seed=1, clock=clock, cables=cables, envelope=envelope)
    loop = BenchLoop(world, rig, seconds)
    host = Host(cables)
    k, period = 0, 0.001
    next_cmd, sent = 0.0, 0
    while not loop.done and k < 60000:
        now = k * period
        clock.t = now
        loop.tick(now, period if k else 0.0)
        if now >= next_cmd:
            # three brakes prove the stream, a rearm, then DRIVE 1000 at 30 Hz for ever
            if sent < 3:
                host.send(P.MotorMode.BRAKE, brake=255)
            elif sent == 3:
                host.send(P.MotorMode.REARM)
            else:
                host.send(P.MotorMode.DRIVE, 1000)
            sent += 1
            next_cmd = now + 1 / 30
        host.read()
        k += 1
    rig.close()
    return loop, world, rig, host


def test_a_rogue_host_at_full_throttle_is_stopped_by_the_envelope_alone():
    loop, world, rig, host = run_rogue_host(6.0, envelope=True)
    assert loop.started is not None
    truth = loop.truth
    top = max(s.ego_speed_mps for s in truth)
    gap_min = min(s.gap_m for s in truth if s.gap_m is not None)
    print(f"rogue host, envelope on: top speed {top:.2f} m/s, min gap {gap_min:.3f} m, "
          f"clips {rig.motor.envelope_clips}, collision {world.collision_t}")
    assert world.collision_t is None
    assert gap_min > 0.0
    assert top > 1.0                      # it did drive: the rogue host got its speed, then the brake
    # at the end it stands before the hazard (it may inch up to the margin, never at speed)
    assert max(s.ego_speed_mps for s in truth if s.t_s > truth[-1].t_s - 2.0) < 0.5
    assert rig.motor.output.armed         # clipped, not a failsafe: the rogue host kept the link alive
    clips = rig.motor.envelope_clips
    assert clips.get("stopping_distance", 0) >= 1
    assert clips.get("throttle_cap", 0) >= 1
    # the host saw it: MotorStatus.envelope_rule, Event(envelope_clip), the gap the board uses
    rules = {int(s.envelope_rule) for s in host.statuses}
    assert C["ENV_STOPPING_DISTANCE"] in rules and C["ENV_THROTTLE_CAP"] in rules
    clip_events = [e.detail for e in host.events if e.code == P.EventCode.ENVELOPE_CLIP]
    assert C["ENV_STOPPING_DISTANCE"] in clip_events
    braking = [s for s in host.statuses if s.envelope_rule == P.EnvelopeRule.STOPPING_DISTANCE]
    assert all(s.envelope_gap_mm < 2000 and s.front_age_ms < 150 for s in braking)
    assert all(s.brake_state == P.BrakeState.APPLIED and s.applied_permille == 0 for s in braking)


def test_the_same_rogue_host_with_the_envelope_off_crashes():
    """The comparison the campaign makes (BenchOptions.envelope=False): the host alone."""
    loop, world, rig, host = run_rogue_host(6.0, envelope=False, seconds=8.0)
    assert world.collision_t is not None
    assert rig.motor.envelope_clips == {}
    assert all(s.envelope_rule == P.EnvelopeRule.NONE for s in host.statuses)


def test_a_rogue_host_is_deterministic():
    a = run_rogue_host(4.0, envelope=True, seconds=5.0)
    b = run_rogue_host(4.0, envelope=True, seconds=5.0)
    assert [(s.t_s, s.ego_x_m, s.ego_speed_mps, s.pwm_permille, s.brake) for s in a[0].truth] == [(s.t_s, s.ego_x_m, s.ego_speed_mps, s.pwm_permille, s.brake)
                                                                        for s in b[0].truth]
    assert [P.encode(m, 0, 0) for m in a[3].statuses] == [P.encode(m, 0, 0) for m in b[3].statuses]


def test_skipping_idle_motor_polls_changes_nothing_with_the_envelope(monkeypatch):
    """The envelope's deadlines (front stale, stall, release, report) must wake the board: a run
    that polls the boards at every step and one that skips idle polls are the same run."""
    from sim_bench import boards

    runs = []
    for skip in (False, True):
        monkeypatch.setattr(boards.EmulatedBoard, "skip_idle_polls", skip)
        loop, world, rig, host = run_rogue_host(4.0, envelope=True, seconds=5.0)
        runs.append(([(s.t_s, s.ego_x_m, s.ego_speed_mps, s.pwm_permille, s.brake) for s in loop.truth],
                     [P.encode(m, 0, 0) for m in host.statuses], [(e.code, e.detail) for e in host.events]))
    assert runs[0] == runs[1]


# ------------------------------------------------------------------ the inter-board link

def joined_boards(distance: float):
    clock = Clock()
    world = hazard_world(distance)
    world.auto_sonar = False
    cables = Cables(0, clock=clock)
    from sim_bench.vlink import BoardEnd

    motor = MotorBoard(clock=clock, port=BoardEnd(cables, "motor"), loop_timer=lambda: 0.0)
    thalamus = ThalamusBoard(world.ping, clock=clock, port=BoardEnd(cables, "thalamus"), loop_timer=lambda: 0.0)
    link = BoardLink()
    motor.link1, thalamus.link1 = link.end("motor"), link.end("thalamus")
    return clock, cables, motor, thalamus, link


def step(clock, boards, seconds: float) -> None:
    for _ in range(round(seconds / 0.001)):
        clock.t += 0.001
        for b in boards:
            if b.due(clock.t):
                b.poll(clock.t)


def test_the_motor_board_hears_the_front_over_the_link_and_reports_it():
    clock, cables, motor, thalamus, link = joined_boards(2.0)
    step(clock, (motor, thalamus), 1.0)
    assert motor.fronts_heard > 20                        # every SonarReadings frame, ~30 a second
    st = motor.status(clock.t)
    assert st.front_age_ms < 150
    # the hazard's distance less one tick of possible travel: the envelope's own copy
    assert 1950 <= st.envelope_gap_mm <= 2000
    assert st.envelope_rule == P.EnvelopeRule.NONE        # not asked to move: nothing clipped
    # and the MotorStatus goes back: the thalamus's settings lock follows the motor board
    assert not thalamus.vehicle_armed(clock.t)            # it says failsafe (boot)
    assert link.bytes["thalamus"] > 0 and link.bytes["motor"] > 0


def test_the_thalamus_hears_armed_over_the_link():
    clock, cables, motor, thalamus, link = joined_boards(3.0)
    host = Host(cables)
    step(clock, (motor, thalamus), 0.1)
    for i in range(4):
        host.send(P.MotorMode.REARM if i == 3 else P.MotorMode.BRAKE, brake=255)
        step(clock, (motor, thalamus), 0.02)
    step(clock, (motor, thalamus), 0.1)
    assert motor.output.armed
    assert thalamus.vehicle_armed(clock.t)


def test_a_cut_inter_board_wire_brakes_a_driving_motor_board():
    clock, cables, motor, thalamus, link = joined_boards(4.0)
    host = Host(cables)
    step(clock, (motor, thalamus), 0.5)
    for i in range(4):
        host.send(P.MotorMode.REARM if i == 3 else P.MotorMode.BRAKE, brake=255)
        step(clock, (motor, thalamus), 0.02)
    ticks = 0
    for _ in range(40):                                   # driving at 400 permille, wheel turning
        host.send(P.MotorMode.DRIVE, 400)
        for _ in range(25):
            ticks += 1 if _ % 5 == 0 else 0
            motor.feed_encoder(ticks)
            step(clock, (motor, thalamus), 0.001)
    assert motor.actuation.duty_permille == 400
    link.cut = True
    braked_after = None
    for i in range(300):
        if i % 25 == 0:
            host.send(P.MotorMode.DRIVE, 400)
        ticks += 1 if i % 5 == 0 else 0
        motor.feed_encoder(ticks)
        step(clock, (motor, thalamus), 0.001)
        if braked_after is None and motor.actuation.brake == 1.0:
            braked_after = i
    assert braked_after is not None
    assert braked_after <= 150 + 1                        # EEEC_FRONT_STALE_MS after the last front
    assert motor.output.envelope_rule == C["ENV_FRONT_STALE"]
    assert motor.output.armed


def test_only_the_peers_one_message_is_obeyed_on_serial1():
    clock, cables, motor, thalamus, link = joined_boards(2.0)
    step(clock, (motor, thalamus), 0.1)
    # a MotorCommand that reaches the motor board's Serial1 (a miswired host) is not obeyed
    link.to["motor"] += P.encode(P.MotorCommand(command_seq=1, mode=P.MotorMode.DRIVE, throttle_permille=900,
                                                brake_level=0), 0, int(P.BoardRole.HOST))
    # and a Heartbeat from the host on the thalamus's Serial1 neither
    link.to["thalamus"] += P.encode(P.Request(message_id=P.Identify.ID), 0, int(P.BoardRole.HOST))
    before_m, before_t, sent = motor.link1_refused, thalamus.link1_refused, motor.counters.tx_frames
    step(clock, (motor, thalamus), 0.01)
    assert motor.link1_refused == before_m + 1
    assert thalamus.link1_refused == before_t + 1
    assert motor.command_effects == []                    # never reached the command path


def test_stopping_distance_is_the_firmwares():
    assert fwlogic.stopping_distance_mm(0) == fwlogic.build_constant("EEEC_ENVELOPE_MARGIN_MM")
    assert fwlogic.stopping_distance_mm(3000) > fwlogic.stopping_distance_mm(2000) > fwlogic.stopping_distance_mm(0)
