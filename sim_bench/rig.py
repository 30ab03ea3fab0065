"""What every rig shares (the bench's emulated boards, the HIL rigs): what a rig is (`Rig`:
two boards and how the physics talks to them), the error a rig raises and the motor board's
pins as the physics' input. Apart from sim_bench.bench so the HIL rigs need not import the
bench that builds them."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

from sim_bench.vehicle import Actuation
from sim_bench.world import World


class BenchError(RuntimeError):
    """The bench could not run (daemon never armed, a board died, ...)."""


@dataclass(frozen=True)
class MotorPins:
    actuation: Actuation      # what the physics gets
    armed: bool               # the board is out of failsafe


# ------------------------------------------------------------------ what a rig is

class Rig(Protocol):
    """Two boards and how the physics talks to them (pty emulations or simavr)."""

    mode: str
    thalamus_path: str
    motor_path: str

    def feed(self, now: float, world: World, encoder_ticks: int, speed_mps: float) -> None:
        """Sensors after the physics step: wheel encoder (count and speed) and sonar echoes.
        Called before `poll` each tick, so the boards run on this tick's sensor values."""

    def poll(self, now: float, world: World) -> MotorPins:
        """Runs the boards up to `now` and returns the motor board's outputs (they drive the
        World until the next tick)."""

    def close_thalamus(self) -> None:
        """Fault: the thalamus's serial device goes away (USB cable pulled)."""

    def reopen_thalamus(self) -> None: ...

    def set_corruption(self, prob_per_byte: float) -> None:
        """Fault: flip a bit in this share of the bytes, both ways on both links."""

    def fault(self, kind: str, value: float, now: float) -> str:
        """Any other fault of `sim_bench.fault_kinds.FAULTS` (BenchError if this rig cannot do it);
        returns what was done, for the bench's event list."""

    def command_timeout_s(self) -> float:
        """The motor firmware's own command timeout."""

    def counters(self) -> dict[str, Any]: ...

    def board_time_s(self) -> float | None:
        """The motor board's own clock if it differs from the wall clock (simavr), else None."""

    def brake_edges(self) -> list[float] | None:
        """Motor board times of brake-on edges, when the rig sees board time (HIL), else None."""

    def close(self) -> None: ...
