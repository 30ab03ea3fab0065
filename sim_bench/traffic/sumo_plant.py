"""SUMO's traffic as a plant (eeec.plant.Plant): the co-simulation's world, a whole fleet per step.

`SumoPlant(sumo, traffic)` wraps a started simulation. Its `state` is the traffic now: SUMO's
time, every vehicle's speed, odometer and lane position, each vehicle's leader and the gap to
it, the vehicles that entered and left in the last step. `step(dt, command)` sets the speeds
of the command (our controlled vehicles), lets the scenario's own drivers act (the platoon's
scripted leader, the aggressive humans' sudden brakes), advances SUMO by one step (`dt` is
SUMO's step length) and counts the new collisions. Human drivers are SUMO's car-following
models; what moves our vehicles is the command.
"""
from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Sequence

from .scenarios import Scenario
from .sumo_backend import Sumo

__all__ = ["Traffic", "VehicleState", "TrafficState", "SpeedCommand", "SumoPlant", "leader_speed"]


@dataclass(frozen=True)
class Traffic:
    """Who is who in the simulation: what the plant needs to know of the route file."""

    scenario: Scenario
    kind_of: dict[str, str]            # vehicle id -> ctl, human, aggressive, lead
    min_gap_of: dict[str, float]       # kind -> its minGap (SUMO's leader gap is less minGap)
    driven: frozenset[str]             # vehicles whose speed we set (speedMode 0: SUMO applies it as it is)
    aggressive: frozenset[str]         # humans that brake suddenly now and then
    lookahead_m: float                 # how far ahead a leader is looked for


class VehicleState(NamedTuple):
    speed_mps: float
    odometer_m: float
    lane_pos_m: float


@dataclass(frozen=True)
class TrafficState:
    """The traffic at SUMO's time `t`. `present`, `vehicles` and `leader_of` are the plant's own
    (read them before the next step)."""

    t: float
    steps: int                          # steps taken
    stepped_from: float                 # the time the last step began (0 before the first)
    departed: tuple[str, ...]           # entered in the last step (before the first: at the start)
    arrived: tuple[str, ...]            # left in the last step
    present: dict[str, None]            # in the network, in the order they departed
    vehicles: dict[str, VehicleState]   # those SUMO reports now
    leader_of: dict[str, tuple[str, float]] = field(default_factory=dict)   # present id -> (leader, bumper gap m)


class SpeedCommand(NamedTuple):
    """What the plant takes: the speeds to set (m/s), in order; `decision`, what decided them,
    rides along for the record (the plant reads only the speeds)."""

    speeds: Sequence[tuple[str, float]]
    decision: Any = None


def leader_speed(sc: Scenario, t: float) -> float:
    """The platoon leader's scripted speed: cruise, brake to drop_to, hold, accelerate back."""
    p = {"drop_to_mps": 12.0, "decel_mps2": 3.0, "at_s": 40.0, "hold_s": 5.0, "accel_mps2": 1.0, **sc.leader}
    v0, v1 = sc.desired_speed_mps, min(p["drop_to_mps"], sc.desired_speed_mps)
    t_brake = (v0 - v1) / p["decel_mps2"]
    t_acc = (v0 - v1) / p["accel_mps2"]
    s = t - p["at_s"]
    if s <= 0.0:
        return v0
    if s < t_brake:
        return v0 - p["decel_mps2"] * s
    s -= t_brake
    if s < p["hold_s"]:
        return v1
    s -= p["hold_s"]
    return min(v0, v1 + p["accel_mps2"] * s) if s < t_acc else v0


class SumoPlant:
    """A started SUMO simulation as a plant: takes its first step (every vehicle departing at 0
    enters) and reads the traffic. `collisions`: each new colliding pair once, in order."""

    def __init__(self, sumo: Sumo, traffic: Traffic, seed: int) -> None:
        self._T = sumo.mod
        self._C = self._T.constants
        self._traffic = traffic
        sc = traffic.scenario
        self._brakes_per_min = sc.aggressive.get("brakes_per_min", 0.0)
        self._brake_rng = random.Random(seed * 7919 + 1)
        self._braking_until: dict[str, float] = {}
        # in the order they departed: a dict, not a set, because a set of strings iterates in an
        # order that changes with the process's hash seed (PYTHONHASHSEED), and the iteration order
        # feeds sums and who draws which random number
        self._present: dict[str, None] = {}
        self._active_pairs: set[tuple[str, str]] = set()
        self.collisions: list[dict[str, Any]] = []
        self._T.simulationStep()
        self._state = self._read(0, 0.0)

    @property
    def t(self) -> float:
        return self._state.t

    @property
    def state(self) -> TrafficState:
        return self._state

    def _read(self, steps: int, stepped_from: float) -> TrafficState:
        T, C, traffic = self._T, self._C, self._traffic
        t = T.simulation.getTime()
        departed = tuple(T.simulation.getDepartedIDList())
        present = self._present
        for vid in departed:
            present[vid] = None
            T.vehicle.subscribe(vid, [C.VAR_SPEED, C.VAR_DISTANCE, C.VAR_LANEPOSITION])
            T.vehicle.subscribeLeader(vid, traffic.lookahead_m)
            if vid in traffic.driven:
                T.vehicle.setSpeedMode(vid, 0)
            if vid == "lead":
                T.vehicle.setSpeedMode(vid, 0)
        arrived = tuple(T.simulation.getArrivedIDList())
        for vid in arrived:
            present.pop(vid, None)
        res = T.vehicle.getAllSubscriptionResults()
        S, D, P, LEAD = C.VAR_SPEED, C.VAR_DISTANCE, C.VAR_LANEPOSITION, C.VAR_LEADER
        vehicles = {vid: VehicleState(r[S], r[D], r[P]) for vid, r in res.items() if r}
        leader_of: dict[str, tuple[str, float]] = {}
        kind_of, min_gap_of = traffic.kind_of, traffic.min_gap_of
        for vid in present:
            r = res.get(vid)
            if not r:
                continue
            lead = r.get(LEAD)
            if lead and lead[0]:
                leader_of[vid] = (lead[0], lead[1] + min_gap_of[kind_of.get(vid, "human")])
        return TrafficState(t, steps, stepped_from, departed, arrived, present, vehicles, leader_of)

    def step(self, dt: float, command: SpeedCommand) -> TrafficState:
        T, now = self._T, self._state
        for vid, v in command.speeds:
            T.vehicle.setSpeed(vid, v)
        sc = self._traffic.scenario
        if sc.kind == "platoon" and "lead" in now.present:
            T.vehicle.setSpeed("lead", leader_speed(sc, now.t + dt))
        if self._brakes_per_min:
            self._aggressive_brakes(now, dt)
        T.simulationStep()
        kind_of = self._traffic.kind_of
        for c in T.simulation.getCollisions():
            pair = (c.collider, c.victim)
            if pair not in self._active_pairs:
                self.collisions.append({"t": round(now.t + dt, 3), "collider": c.collider, "victim": c.victim,
                                        "collider_kind": kind_of.get(c.collider, "?"),
                                        "victim_kind": kind_of.get(c.victim, "?"),
                                        "speed_mps": round(c.colliderSpeed - c.victimSpeed, 3)})
            self._active_pairs.add(pair)
        self._state = self._read(now.steps + 1, now.t)
        return self._state

    def _aggressive_brakes(self, now: TrafficState, dt: float) -> None:
        """Aggressive human drivers brake suddenly now and then (a Poisson process per driver)."""
        sc = self._traffic.scenario
        p = dt * self._brakes_per_min / 60.0
        decel = float(sc.aggressive.get("brake_decel_mps2", 6.0))
        drop = float(sc.aggressive.get("brake_drop", 0.5))
        until, rng = self._braking_until, self._brake_rng
        for vid in sorted(self._traffic.aggressive):     # a fixed order: each driver draws its own number
            if vid not in now.present or until.get(vid, -1.0) > now.t:
                continue
            if rng.random() < p:
                veh = now.vehicles.get(vid)
                if veh is None:
                    continue
                v = veh.speed_mps
                if v < 2.0:
                    continue
                dur = max(dt, v * drop / decel)
                self._T.vehicle.slowDown(vid, v * (1.0 - drop), dur)
                until[vid] = now.t + dur + 5.0
