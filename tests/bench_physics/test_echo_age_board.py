"""The front's echo age on the emulated boards (issue 21 part 3): the thalamus says how long
ago its front last heard an echo (SonarReadings.front_echo_age_ms), and the motor board's
envelope creeps on that, not on what it saw itself; an object that vanishes from nearer than it
could have left the beam (a front gone deaf) is dead-reckoned and braked for.

The host here is a rogue one (DRIVE at full throttle at 30 Hz whatever the sonar says, re-arming
whenever the board is in failsafe): only the envelope limits the car."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from eeec import protocol as P
from sim_bench import fwlogic
from sim_bench.emulated_rig import EmulatedRig
from sim_bench.physics_loop import BenchLoop
from sim_bench.fwlogic import C, build_constant
from sim_bench.road_users import StationaryHazard
from sim_bench.sonar import SonarArray, SonarParams, SonarStatus
from sim_bench.vehicle import Vehicle, VehicleParams
from sim_bench.vlink import Cables, HostPort
from sim_bench.world import World

pytestmark = pytest.mark.timeout(300)

CREEP_MPS = build_constant("EEEC_CREEP_MM_S") / 1000.0
NO_ECHO_CREEP_S = build_constant("EEEC_NO_ECHO_CREEP_MS") / 1000.0
NEVER = 0xFFFF


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def deaf(model):
    """A transducer that hears nothing: the HC-SR04's no-target pulse."""
    return dataclasses.replace(model, status=SonarStatus.NO_TARGET, distance_m=None, echo_us=0)


def far_echo(model):
    """An echo from just beyond the 5 m range (5.06 m, inside the echo timeout: the sensor hears; nothing within range)."""
    return dataclasses.replace(model, status=SonarStatus.OUT_OF_RANGE, distance_m=None, echo_us=29500)


@dataclasses.dataclass
class Run:
    rig: EmulatedRig
    loop: BenchLoop
    world: World
    statuses: list  # (t, MotorStatus)
    echo_ages: list  # (t, front_echo_age_ms) of every SonarReadings the motor board heard

    def speeds(self, t0: float, t1: float) -> list[float]:
        return [s.ego_speed_mps for s in self.loop.truth if t0 <= s.t_s < t1]

    def rules(self, t0: float, t1: float = 1e9) -> set[int]:
        return {int(m.envelope_rule) for t, m in self.statuses if t0 <= t < t1}


def run_rogue(hazard_m: float, seconds: float, front_fault=None, on_tick=None) -> Run:
    """front_fault(t, model) -> the front reading the transducer gives at bench time t."""
    clock = Clock()
    cables = Cables(1, clock=clock)
    world = World(Vehicle(VehicleParams()), [StationaryHazard(hazard_m)], SonarArray(SonarParams()),
                  sonar_rng=np.random.default_rng(3), auto_sonar=False)
    rig = EmulatedRig(world, seed=1, clock=clock, cables=cables)
    if front_fault is not None:
        rig.thalamus.sense_fault = lambda sensor, model: front_fault(clock.t, model) if sensor == 0 else model
    echo_ages: list = []
    heard = rig.motor._handle_link1

    def spy(frame, now):
        if isinstance(frame.message, P.SonarReadings):
            echo_ages.append((now, int(frame.message.front_echo_age_ms)))
        heard(frame, now)
    rig.motor._handle_link1 = spy
    loop = BenchLoop(world, rig, seconds, pre_drive_check=False)   # what the front hears is the test's
    port = HostPort(cables, "motor")
    port.open()
    statuses: list = []
    seq, k, period, next_cmd, arming = 0, 0, 0.001, 0.0, 0
    while not loop.done and k < int((seconds + 5) / period):
        now = k * period
        clock.t = now
        loop.tick(now, period if k else 0.0)
        if on_tick is not None:
            on_tick(now, rig)
        while (m := port.recv()) is not None:
            if isinstance(m, P.MotorStatus):
                statuses.append((now, m))
        if now >= next_cmd:
            armed = bool(statuses) and statuses[-1][1].failsafe_state == P.FailsafeState.ARMED
            seq = (seq + 1) & 0xFFFF
            if armed:
                mode, throttle, brake, arming = P.MotorMode.DRIVE, 1000, 0, 0
            else:
                arming += 1   # three brakes prove the stream, then a rearm
                mode, throttle, brake = (P.MotorMode.BRAKE, 0, 255) if arming % 4 else (P.MotorMode.REARM, 0, 0)
            port.send(P.MotorCommand(command_seq=seq, mode=mode, throttle_permille=throttle, brake_level=brake))
            next_cmd = now + 1 / 30
        k += 1
    rig.close()
    return Run(rig, loop, world, statuses, echo_ages)


def test_the_bound_is_10_s():
    assert NO_ECHO_CREEP_S == 10.0


def test_a_thalamus_that_has_heard_nothing_since_power_on_holds_the_motor_board_to_creep():
    # nothing within range (the hazard is 200 m away): no_target from power-on
    r = run_rogue(200.0, 6.0)
    assert r.echo_ages and all(age == NEVER for _, age in r.echo_ages)
    assert C["ENV_CREEP"] in r.rules(1.0)
    assert max(r.speeds(0.0, 6.0)) <= CREEP_MPS + 0.15
    assert max(r.speeds(2.0, 6.0)) > 0.05          # it drives: at a crawl


def test_an_echo_heard_before_the_motor_board_reset_still_counts():
    # the front hears an echo from beyond the range for the first 0.5 s, then nothing; the
    # motor board resets at 1.5 s: it never sees an echo itself, the thalamus remembers one
    def fault(t, model):
        return far_echo(model) if t < 0.5 else deaf(model)

    def reset(now, rig):
        if abs(now - 1.5) < 0.0005:
            rig.motor.reboot()
    r = run_rogue(200.0, 8.0, fault, reset)
    assert any(t > 1.5 and age != NEVER for t, age in r.echo_ages)
    assert max(r.speeds(4.0, 8.0)) > 3 * CREEP_MPS   # not held to creep (mutant: its own memory)
    assert C["ENV_CREEP"] not in r.rules(3.0)


def test_an_echo_age_beyond_10_s_makes_the_motor_board_creep():
    def fault(t, model):
        return far_echo(model) if t < 0.5 else deaf(model)
    r = run_rogue(200.0, 0.5 + NO_ECHO_CREEP_S + 3.0, fault)
    bound_t = 0.5 + NO_ECHO_CREEP_S
    assert max(r.speeds(3.0, bound_t - 0.2)) > 3 * CREEP_MPS
    assert C["ENV_CREEP"] not in r.rules(1.0, bound_t - 0.2)
    assert C["ENV_CREEP"] in r.rules(bound_t + 0.2)
    assert max(r.speeds(bound_t + 2.0, bound_t + 3.0)) <= CREEP_MPS + 0.1


def test_a_leader_at_4_m_whose_front_goes_deaf_is_braked_for_before_the_stopping_distance():
    # a stationary object 4.9 m ahead (in range: the front hears it from the start); the front
    # goes deaf when it is 4 m ahead (the old rule forgot any object that vanished beyond the
    # 1.5 m stopping distance at the cap: the rogue host then drove into it)
    hazard = 4.9
    gone = [None]

    def fault(t, model):
        if gone[0] is None and model.true_range_m is not None and model.true_range_m <= 4.0:
            gone[0] = t
        return deaf(model) if gone[0] is not None else model
    r = run_rogue(hazard, 8.0, fault)
    assert gone[0] is not None
    moving = [s.ego_speed_mps for s in r.loop.truth if abs(s.t_s - gone[0]) < 0.05]
    print(f"deaf at {gone[0]:.2f} s at {max(moving):.2f} m/s; rules {sorted(r.rules(gone[0]))}")
    assert max(moving) > 1.0                     # it was going: not a crawl
    assert r.world.collision_t is None
    assert min(s.gap_m for s in r.loop.truth if s.gap_m is not None) > 0.0
    assert C["ENV_OBJECT_VANISHED"] in r.rules(gone[0])
    # the first brake after it went deaf: the true gap then still held the stopping distance at
    # the speed then (less the front reading's median lag the dead reckoning starts from)
    at = next(s for s in r.loop.truth if s.t_s > gone[0] and s.brake)
    need = fwlogic.stopping_distance_mm(int(at.ego_speed_mps * 1000)) / 1000.0
    print(f"braked at {at.t_s:.2f} s: true gap {at.gap_m:.2f} m at {at.ego_speed_mps:.2f} m/s, "
          f"stopping distance {need:.2f} m")
    assert at.gap_m >= need - 0.2
    assert max(s.ego_speed_mps for s in r.loop.truth if s.t_s > r.loop.truth[-1].t_s - 2.0) < 0.5
