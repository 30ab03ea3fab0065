"""The small interface every longitudinal controller implements.

The daemon, the bench and the experiments drive controllers only through this
module, so that EEEC_Agent can be swapped for IDM, ACC or a TTC fuzzy
controller on the same bench and the same logs.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Protocol, runtime_checkable


@dataclass(frozen=True)
class Percept:
    """What the thalamus knows at one tick, in SI units."""

    front_m: float | None          # gap to the obstacle ahead; None = no valid echo
    ego_speed_mps: float           # own speed (from the motor board's wheel encoder)
    closing_speed_mps: float       # rate at which the front gap shrinks (> 0 = closing)
    confidence: float = 1.0        # sensor confidence in [0, 1] (echo validity, agreement)
    left_m: float | None = None
    right_m: float | None = None
    left_fresh: bool = True        # this tick's frame updated the left / right reading
    right_fresh: bool = True
    ahead_fear: float | None = None  # fear intensity the vehicle ahead expresses by V2V (paper step 6a),
                                     # in [0, 1]; None = nothing fresh received (docs/traffic.md)


@dataclass(frozen=True)
class Command:
    """What the motor module is asked to do."""

    accel_mps2: float              # target longitudinal acceleration; < 0 decelerates
    brake: float = 0.0             # brake level in [0, 1]; > 0 means the brake is applied
    emergency: bool = False        # act at once, bypassing the comfort ramps


@dataclass(frozen=True)
class Decision:
    """A controller's answer for one tick: the command plus loggable internals."""

    command: Command
    details: Mapping[str, Any] = field(default_factory=dict)


@runtime_checkable
class Controller(Protocol):
    """`name` identifies it in logs; `log_columns` (optional) lists the Decision.details keys
    the run log records for it (EEEC: its fear internals; see `log_columns()`)."""

    name: str

    def reset(self) -> None:
        """Forget all history (learned traffic pattern, filters)."""

    def step(self, percept: Percept, t: float) -> Decision:
        """One control tick at time `t` seconds (monotonic, any origin)."""


def log_columns(controller: object) -> tuple[str, ...]:
    """The run-log columns a controller declares (none declared: none of its own)."""
    return tuple(getattr(controller, "log_columns", ()) or ())
