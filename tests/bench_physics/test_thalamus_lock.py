"""The thalamus's settings lock while the vehicle is armed, over the emulated inter-board link
(EmulatedRig: the motor board's MotorStatus reaches ThalamusBoard.motor_status_heard as on the
real UART1s; link_policy.h MotorLinkWatch and thalamus_config_policy decide)."""
from __future__ import annotations

import numpy as np
import pytest

from eeec import protocol as P
from sim_bench.emulated_rig import EmulatedRig
from sim_bench.physics_loop import BenchLoop
from sim_bench.road_users import StationaryHazard
from sim_bench.sonar import SonarArray, SonarParams
from sim_bench.vehicle import Vehicle, VehicleParams
from sim_bench.vlink import Cables, HostPort
from sim_bench.world import World

pytestmark = pytest.mark.timeout(300)


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class Bench:
    """The rig with a host on both cables that sends what it is told (no daemon)."""

    def __init__(self) -> None:
        self.clock = Clock()
        self.cables = Cables(1, clock=self.clock)
        world = World(Vehicle(VehicleParams()), [StationaryHazard(3.0)], SonarArray(SonarParams()),
                      sonar_rng=np.random.default_rng(3), auto_sonar=False)
        self.rig = EmulatedRig(world, seed=1, clock=self.clock, cables=self.cables)
        self.loop = BenchLoop(world, self.rig, 60.0)
        self.motor, self.thalamus = HostPort(self.cables, "motor"), HostPort(self.cables, "thalamus")
        self.motor.open()
        self.thalamus.open()
        self.k, self.seq = 0, 0
        self.answers: list[P.ConfigValue] = []

    def run(self, seconds: float, mode: P.MotorMode | None = None) -> None:
        """Steps the rig at 1 kHz; sends `mode` to the motor board every 40 ms meanwhile."""
        end = self.k + round(seconds / 0.001)
        while self.k < end:
            now = self.k * 0.001
            self.clock.t = now
            self.loop.tick(now, 0.001 if self.k else 0.0)
            if mode is not None and self.k % 40 == 0:
                self.command(mode)
            while (m := self.thalamus.recv()) is not None:
                if isinstance(m, P.ConfigValue):
                    self.answers.append(m)
            while self.motor.recv() is not None:
                pass
            self.k += 1

    def command(self, mode: P.MotorMode) -> None:
        self.seq = (self.seq + 1) & 0xFFFF
        self.motor.send(P.MotorCommand(command_seq=self.seq, mode=mode, throttle_permille=0,
                                       brake_level=255 if mode is P.MotorMode.BRAKE else 0))

    def arm(self) -> None:
        self.run(0.13, P.MotorMode.BRAKE)        # a fresh command stream, then the rearm
        self.command(P.MotorMode.REARM)
        self.run(0.02)
        self.run(0.2, P.MotorMode.BRAKE)
        assert self.rig.motor.output.armed

    def set(self, key: P.ConfigKey, value: int) -> P.ConfigValue:
        self.thalamus.send(P.ConfigSet(key=key, value=value))
        n = len(self.answers)
        self.run(0.02, P.MotorMode.BRAKE if self.rig.motor.output.armed else None)
        assert len(self.answers) == n + 1
        return self.answers[-1]


def test_the_thalamus_is_configurable_before_arming_and_locked_once_the_motor_board_arms():
    b = Bench()
    b.run(0.3)
    # the motor board is in failsafe (boot) and says so on the link: the host configures the thalamus
    assert not b.rig.thalamus.vehicle_armed(b.clock())
    v = b.set(P.ConfigKey.SONAR_MAX_RANGE_MM, 4000)
    assert (v.value, v.status) == (4000, P.ConfigStatus.OK)
    b.arm()
    for key, value in ((P.ConfigKey.SONAR_MAX_RANGE_MM, 3000), (P.ConfigKey.SONAR_INTERVAL_MS, 36),
                       (P.ConfigKey.MEDIAN_WINDOW, 1)):
        v = b.set(key, value)
        assert v.status == P.ConfigStatus.LOCKED, key
    assert b.rig.thalamus.logic.config_get("sonar_max_range_mm") == 4000
    # the host stops commanding: the motor board trips, says so, and the thalamus unlocks
    b.run(0.5)
    assert not b.rig.motor.output.armed
    v = b.set(P.ConfigKey.SONAR_MAX_RANGE_MM, 3000)
    assert (v.value, v.status) == (3000, P.ConfigStatus.OK)
