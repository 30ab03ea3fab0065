"""The approach to a stationary hazard that `eeec approach` runs: a point-mass plant and the loop.

The vehicle starts `start` metres before a stationary hazard at `speed` m/s. The brake
decelerates at `brake_decel` at once; a commanded acceleration is reached with a first-order
lag of `lag` seconds (the motor board's throttle ramps and the daemon's speed loop: about
0.5 s on the bench). A plant of eeec.plant, driven by eeec.plant.closed_loop.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

from .controller import Command, Percept
from .plant import closed_loop

STILL_S = 1.0     # the run ends once the vehicle has stood still this long


@dataclass(frozen=True)
class ApproachState:
    t: float
    gap_m: float
    speed_mps: float
    still_s: float       # how long it has stood still


class ApproachPlant:
    """Point-mass kinematics before a stationary hazard (trapezoidal gap update, the gap stops at 0)."""

    def __init__(self, speed: float, start: float, brake_decel: float = 3.0, lag: float = 0.5) -> None:
        self.t = 0.0
        self.gap_m = start
        self.speed_mps = speed
        self.still_s = 0.0
        self.brake_decel = brake_decel
        self.lag = lag
        self.accel = 0.0     # what the drive delivers now

    @property
    def state(self) -> ApproachState:
        return ApproachState(self.t, self.gap_m, self.speed_mps, self.still_s)

    def step(self, dt: float, command: Command) -> ApproachState:
        if command.brake > 0:
            self.accel = -self.brake_decel
        else:
            self.accel += (command.accel_mps2 - self.accel) * (min(1.0, dt / self.lag) if self.lag > 0 else 1.0)
        v = self.speed_mps
        v_next = max(0.0, v + self.accel * dt)
        self.gap_m = max(0.0, self.gap_m - 0.5 * (v + v_next) * dt)
        self.speed_mps = v_next
        self.t += dt
        self.still_s = self.still_s + dt if v_next == 0.0 else 0.0
        return self.state


@dataclass(frozen=True)
class Row:
    t: float
    gap_m: float
    speed_mps: float
    fear_intensity: float | None    # None: not an EEEC controller
    level_name: str | None
    rule: int | None
    brake: bool


def simulate(agent, speed: float, start: float, hz: float = 30.0, brake_decel: float = 3.0,
             max_time: float = 60.0, lag: float = 0.5) -> Iterator[Row]:
    """Yields one Row per tick until the vehicle has stood still for 1 s, hits the
    hazard (gap 0), or `max_time` passes."""
    plant = ApproachPlant(speed, start, brake_decel, lag)
    agent.reset()
    details: dict = {}

    def decide(s: ApproachState) -> Command:
        d = agent.step(Percept(front_m=s.gap_m, ego_speed_mps=s.speed_mps, closing_speed_mps=s.speed_mps), s.t)
        details["now"] = d.details
        return d.command

    for s, c in closed_loop(plant, decide, 1.0 / hz, running=lambda s: s.t <= max_time and s.still_s < STILL_S,
                            final=lambda s: s.gap_m <= 0.0):
        d = details["now"]
        yield Row(s.t, s.gap_m, s.speed_mps, d.get("fear_intensity"), d.get("level_name"),
                  d.get("rule", d.get("ctrl_state")), c.brake > 0)
