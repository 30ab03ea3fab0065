"""DaemonCore as a step function on a virtual clock: exact timing, no threads, no waiting.

The boards are the bench's emulations (the firmware's C++ logic) on `sim_bench.vlink`
cables; the test owns the clock and steps everything itself, so each timeout is checked to
the millisecond instead of with wall-clock slack."""
from __future__ import annotations

import threading

import numpy as np
import pytest

from eeec import protocol as proto
from eeec.controller import Command, Decision
from eeec.daemon.config import DaemonConfig
from eeec.daemon.core import RUNNING, WAITING, DaemonCore
from sim_bench.boards import MotorBoard, ThalamusBoard
from sim_bench.road_users import StationaryHazard
from sim_bench.sonar import SonarArray, SonarParams
from sim_bench.vehicle import Vehicle, VehicleParams
from sim_bench.vlink import Cables
from sim_bench.world import World

STEP_S = 0.001


class Cruise:
    name = "cruise"

    def reset(self) -> None:
        pass

    def step(self, percept, t):
        return Decision(Command(accel_mps2=0.5))


class Rig:
    def __init__(self, cfg: DaemonConfig | None = None) -> None:
        self.t = 0.0
        self.k = 0
        clock = lambda: self.t  # noqa: E731
        self.cables = Cables(seed=1)
        self.motor = MotorBoard(clock=clock, port=_end(self.cables, "motor"), loop_timer=lambda: 0.0)
        # a hazard 2.5 m ahead of a car that stands still (the World is never stepped)
        world = World(Vehicle(VehicleParams()), [StationaryHazard(2.5)], SonarArray(SonarParams()),
                      sonar_rng=np.random.default_rng(3), auto_sonar=False)
        self.thalamus = ThalamusBoard(world.ping, clock=clock, port=_end(self.cables, "thalamus"), loop_timer=lambda: 0.0)
        # the World is never stepped: the wheel's encoder ticks every 20 ms while it is driven
        # (a silent encoder under throttle is unknown speed, then a fault)
        cfg = cfg or DaemonConfig()
        self.ticks = 0
        self.core = DaemonCore(Cruise(), cfg,
                               {r: (self.cables.path(r), self.cables.factory(r)) for r in ("thalamus", "motor")},
                               clock=clock, started=0.0)
        self.sent: list[tuple[float, proto.MotorCommand]] = []

    def step(self, seconds: float) -> None:
        for _ in range(round(seconds / STEP_S)):
            self.k += 1
            self.t = self.k * STEP_S
            n = len(self.motor.received)
            out = self.motor.output
            if out is not None and out.applied_permille > 0 and self.k % 20 == 0:
                self.ticks += 1
            self.motor.feed_encoder(self.ticks)
            self.motor.poll(self.t)
            self.thalamus.poll(self.t)
            self.core.step(self.t)
            self.sent += [(self.t, f.message) for f in self.motor.received[n:]
                          if isinstance(f.message, proto.MotorCommand)]

    def first_brake_after(self, t0: float) -> float | None:
        brakes = (proto.MotorMode.BRAKE, proto.MotorMode.EMERGENCY_STOP)
        return next((t for t, m in self.sent if t > t0 and proto.MotorMode(m.mode) in brakes), None)


def _end(cables: Cables, role: str):
    from sim_bench.vlink import BoardEnd

    return BoardEnd(cables, role)


def test_the_core_arms_and_drives_without_a_thread_of_its_own():
    before = threading.active_count()
    rig = Rig()
    rig.step(1.0)
    assert rig.core.state == RUNNING
    assert threading.active_count() == before          # no reader threads: the caller steps it
    drives = [m for _, m in rig.sent if proto.MotorMode(m.mode) == proto.MotorMode.DRIVE]
    assert drives and drives[-1].throttle_permille > 0


def test_sonar_loss_brakes_exactly_after_sonar_loss_s_of_the_cores_clock():
    rig = Rig()
    rig.step(1.0)
    assert rig.core.state == RUNNING
    rig.thalamus.silent = True                           # the board keeps running, sends nothing
    t_quiet = rig.t
    last_valid = rig.core.last_valid_sonar
    rig.step(0.6)
    t_brake = rig.first_brake_after(t_quiet)
    loss = rig.core.cfg.timeouts.sonar_loss_s
    # the brake goes out on the first core step after the timeout (steps: 1 ms when bytes come,
    # 10 ms when idle as in `eeec run`; here every bench step calls it)
    assert t_brake is not None and last_valid + loss < t_brake <= last_valid + loss + 2 * STEP_S
    assert rig.core.state == WAITING


def test_the_same_steps_give_the_same_commands():
    runs = []
    for _ in range(2):
        rig = Rig()
        rig.step(1.5)
        runs.append([(round(t, 6), m.command_seq, int(m.mode), m.throttle_permille) for t, m in rig.sent])
    assert runs[0] == runs[1] and len(runs[0]) > 20


@pytest.mark.parametrize("role", ["thalamus", "motor"])
def test_an_unplugged_cable_is_a_disconnect_and_the_core_reconnects(role):
    rig = Rig()
    rig.step(1.0)
    board = rig.thalamus if role == "thalamus" else rig.motor
    board.disconnect()
    rig.step(0.05)
    assert rig.core.state == WAITING
    assert not rig.core.sups[role].up
    board.reconnect(reboot=True)
    rig.step(2.0)
    assert rig.core.sups[role].up and rig.core.state == RUNNING
