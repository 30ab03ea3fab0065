"""What every rig shares (the bench's emulated boards, the HIL rigs): the error a rig raises
and the motor board's pins as the physics' input. Apart from sim_bench.bench so the HIL rigs
need not import the bench that builds them."""
from __future__ import annotations

from dataclasses import dataclass

from sim_bench.vehicle import Actuation


class BenchError(RuntimeError):
    """The bench could not run (daemon never armed, a board died, ...)."""


@dataclass(frozen=True)
class MotorPins:
    actuation: Actuation      # what the physics gets
    armed: bool               # the board is out of failsafe
