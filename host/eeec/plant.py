"""The plant interface: what a closed loop drives, whatever simulates it.

A plant has a clock `t` (s), a `state` (its ground truth now: what the loop's sensing reads) and
`step(dt, command)`, which advances it by `dt` with `command` held and returns the new state.
What a command is belongs to the plant (the bench's `Actuation`, a target speed, an
acceleration). `closed_loop` is the one loop over it: observe, decide, step.

The plants:

    sim_bench.world.World                  the bench's world: ego, road users and sonars at 1 ms
                                           (the board emulations and the daemon drive it: the
                                           bench's lockstep loop steps it between their ticks)
    eeec.approach.ApproachPlant            `eeec approach`: a point mass and its brake and drive
                                           lag before a stationary hazard
    sim_bench.studies.netlogo.NetLogoTorus the paper's NetLogo Type 2 world, a tick per step
    sim_bench.studies.sumo_xcheck.Replay   our follower model through SUMO's recorded leader
    sim_bench.traffic.type2.RingPlant      the closed Type 2 in SUMO: the bullet (driven as a traffic
                                           Fleet of one: its braking, limits and actuation delay)
                                           behind Table 7's random target on the NetLogo ring
    sim_bench.traffic.sumo_plant.SumoPlant the SUMO co-simulation: SUMO's traffic, a whole fleet per
                                           step (the command: our vehicles' speeds; SUMO's drivers,
                                           the scripted leader and the aggressive brakes are the plant's)

Not a plant of this kind: the SUMO replay of the paper's open-loop Type 2
(sim_bench.traffic.type2.sumo_run) re-implements NetLogo's tick in SUMO, to compare with
sim_bench.studies.netlogo tick for tick; its bullet decides nothing.
"""
from __future__ import annotations

from typing import Callable, Iterator, Protocol, TypeVar, runtime_checkable

C = TypeVar("C")          # what the plant takes
S = TypeVar("S")          # what it shows
C_contra = TypeVar("C_contra", contravariant=True)
S_co = TypeVar("S_co", covariant=True)

__all__ = ["Plant", "closed_loop"]


@runtime_checkable
class Plant(Protocol[C_contra, S_co]):
    """A simulated plant: its clock, its state, and a step with a command held."""

    t: float

    @property
    def state(self) -> S_co: ...

    def step(self, dt: float, command: C_contra) -> S_co: ...


def closed_loop(plant: Plant[C, S], decide: Callable[[S], C], dt: float, *,
                running: Callable[[S], bool], final: Callable[[S], bool] = lambda s: False
                ) -> Iterator[tuple[S, C]]:
    """Each tick: the plant's state; `decide(state)`, the command; yields (state, command); then
    stops if `final(state)`, or steps the plant by `dt` with the command. Stops before deciding on
    a state that is not `running` (a time limit, a standstill)."""
    state = plant.state
    while running(state):
        command = decide(state)
        yield state, command
        if final(state):
            return
        state = plant.step(dt, command)
