"""The limits a controller is measured against: oracles, all Controllers in the registry.

  oracle-physical  ground-truth perception on the lockstep bench: every object's true box and its
                   path (a pedestrian's scripted walk, to its stop in the lane or across it, a
                   Euro NCAP dummy's start and walk; a vehicle at its present velocity); brakes at the tyre limit the moment any
                   object's path meets the ego's within the prediction horizon (the time to stop
                   plus 1 s). Where it collides, the collision was unavoidable.
  oracle-sensor-bound
                   the sensor bound (issue 22): the agent's own percept (the same sonar frames),
                   full brake from the first front echo on, for as long as anything echoes ahead.
                   A front echo is the earliest moment this sonar makes a collision possible:
                   it gives neither the object's bearing inside the cone nor its path, so the
                   object may be in the ego's path and stay there, and the ego reaches it unless
                   it stops. No controller braking on this sonar can act earlier or brake harder,
                   so where the bound collides and the physical oracle does not, the sensors
                   lost ("sensor-limited"); where the bound avoids what the agent hits, the agent
                   lost by its decisions. Braking is the one evasive action it takes (as the
                   physical oracle), and its sonar is the front one that every controller here
                   brakes on: the side sonars of `eeec-side` see more, and a collision only it
                   avoids is still counted against the front sonar's bound.
  oracle-sensor    the old, last-moment sensor oracle, kept only as the reference the bound's tests
                   compare against (no suite runs it, no page uses it): full brake at the first
                   echo inside the stopping distance of a standing object. Not a bound: a
                   pedestrian seen early and met late escapes it (issue 22).

All cruise toward the platform's 3 m/s otherwise (the AEB baseline's cruise law). The physical
oracle needs the World, which only the lockstep bench can hand it (`needs_world`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from eeec.baselines.actuator import load_actuator, to_command
from eeec.controller import Command, Decision, Percept
from eeec.controller_registry import ControllerError, ControllerSpec
from eeec.protocol import CONFIG_KEYS, ConfigKey
from sim_bench.road_users import lateral_overlap
from sim_bench.vehicle import G, VehicleParams


def sensing_latency_s() -> float:
    """From a front echo to full brake, as the platform is built (protocol defaults, VehicleParams):
    the front sonar's revisit (the round robin of 3: the oracle decides only when an echo comes,
    so it must brake one echo early), the median filter's lag ((window - 1) / 2 revisits: a closing
    object's median is that many pings old), one control tick (a sonar frame), the actuator's dead
    time, the brake's lag and the motor's (the drive keeps pulling while its duty decays)."""
    tick = CONFIG_KEYS[ConfigKey.SONAR_INTERVAL_MS].default / 1000.0
    revisit = 3 * tick
    median_lag = (CONFIG_KEYS[ConfigKey.MEDIAN_WINDOW].default - 1) / 2.0 * revisit
    vp = VehicleParams()
    return revisit + median_lag + tick + vp.dead_time_s + vp.brake_lag_s + vp.motor_lag_s


@dataclass(frozen=True)
class OracleParams:
    set_speed_mps: float = 3.0     # the platform's cruise, as every controller's
    cruise_gain: float = 0.4
    cruise_max_accel_mps2: float = 1.0
    latency_s: float = field(default_factory=sensing_latency_s)   # echo -> full brake (0.32 s as shipped)
    margin_m: float = 0.1
    horizon_extra_s: float = 1.0   # prediction beyond the time to stop
    fine_step_s: float = 0.002     # sideways-path sampling inside the lengthwise overlap window


def stopping_distance(v: float, decel: float, p: OracleParams) -> float:
    return v * p.latency_s + v * v / (2.0 * decel) + p.margin_m


class _Oracle:
    log_columns = ("oracle_brake", "conflict_m")

    def __init__(self, params: OracleParams | None = None) -> None:
        self.p = params or OracleParams()
        self.actuator = load_actuator()

    def reset(self) -> None:
        pass

    def _cruise(self, v: float) -> float:
        p = self.p
        return min(p.cruise_max_accel_mps2, p.cruise_gain * (p.set_speed_mps - v))

    def _decide(self, v: float, conflict_m: float | None, decel: float, at_once: bool = False) -> Decision:
        # at_once: brake for any conflict (the physical oracle); else only inside the stopping distance
        brake = conflict_m is not None and (at_once or conflict_m <= stopping_distance(v, decel, self.p))
        if brake:
            cmd = Command(accel_mps2=-decel, brake=1.0, emergency=True)
        else:
            cmd = to_command(self._cruise(v), v, self.actuator)
        return Decision(cmd, {"oracle_brake": int(brake), "conflict_m": conflict_m})


def _lateral_path(user: Any, box: Any, t: float):
    """The object's sideways displacement after tau seconds: a pedestrian's true script (walk to
    its stop in the lane, or on across and away; a Euro NCAP dummy's start, acceleration and
    walk), anything else none."""
    predict = getattr(user, "predict_dy", None)
    if predict is not None:
        return lambda tau: predict(t, tau)
    params = getattr(user, "params", None)
    if params is None or not hasattr(params, "walk_speed_mps"):
        return lambda tau: 0.0
    y = (box.y_right + box.y_left) / 2.0
    if params.mode == "stand":
        goal = params.stop_y_m
    else:
        goal = math.copysign(params.gone_after_m + 1.0, -params.start_y_m or 1.0)
    dist = goal - y
    speed = params.walk_speed_mps

    def dy(tau: float) -> float:
        return math.copysign(min(abs(dist), speed * tau), dist)
    return dy


class PhysicalOracle(_Oracle):
    name = "oracle-physical"
    needs_world = True

    def __init__(self, params: OracleParams | None = None) -> None:
        super().__init__(params)
        self.world: Any = None
        self._braking = False

    def reset(self) -> None:
        self._braking = False

    def conflict(self, v_eval: float | None = None) -> float | None:
        """How far the ego's front travels, at its present speed (or `v_eval`), before it first
        overlaps an object's predicted box (None: no conflict within the horizon).

        Along the road both move at constant speed, so the time window in which the ego's body
        overlaps the box lengthwise is exact; only inside it is the sideways path sampled, every
        `fine_step_s` (a pedestrian crossing at 1.5 m/s moves 3 mm per sample): a grazing
        contact at the far edge of the lane is not stepped over."""
        w = self.world
        ego = w.ego
        v = max(ego.v if v_eval is None else v_eval, 0.0)
        mu_g = ego.mu * G
        horizon = v / mu_g + self.p.horizon_extra_s
        half, length = ego.params.width_m / 2.0, ego.params.length_m
        best: float | None = None
        for u in w.users:
            box = u.box()
            if box is None:
                continue
            rel = v - u.speed_mps                   # closing speed along the road
            # lengthwise overlap: box.x_rear + vx tau <= front(tau) and box.x_front + vx tau >= front(tau) - length
            lo_gap, hi_gap = box.x_rear - ego.x, box.x_front + length - ego.x
            if rel > 1e-9:
                t0, t1 = lo_gap / rel, hi_gap / rel
            elif lo_gap <= 0.0 <= hi_gap:
                t0, t1 = 0.0, horizon                # alongside and not closing: overlapping throughout
            else:
                continue
            t0, t1 = max(t0, 0.0), min(t1, horizon)
            if t0 > t1:
                continue
            path_y = _lateral_path(u, box, w.t)
            n = max(1, int(math.ceil((t1 - t0) / self.p.fine_step_s)))
            for i in range(n + 1):
                tau = t0 + (t1 - t0) * i / n
                dy = path_y(tau)
                if box.y_right + dy < half and box.y_left + dy > -half:
                    d = max(0.0, box.x_rear - ego.x)
                    best = d if best is None else min(best, d)
                    break
        return best

    def step(self, percept: Percept, t: float) -> Decision:
        if self.world is None:
            raise RuntimeError("oracle-physical needs the World: run it on the lockstep bench (eeec bench, "
                               "eeec compare), not on a vehicle or the real-time bench")
        ego = self.world.ego
        v = max(ego.v, 0.0)
        conflict = self.conflict()
        if conflict is None and self._braking and v < self.p.set_speed_mps:
            # releasing the brake means driving on toward the cruise speed: keep braking while that
            # would still meet the object (else a stop short of a standing pedestrian turns into a
            # creep toward it, the prediction at a crawl never reaching it within the horizon)
            conflict = self.conflict(self.p.set_speed_mps)
        decision = self._decide(v, conflict, ego.mu * G, at_once=True)
        self._braking = bool(decision.details["oracle_brake"])
        return decision


class SensorOracle(_Oracle):
    name = "oracle-sensor"

    def step(self, percept: Percept, t: float) -> Decision:
        v = max(percept.ego_speed_mps, 0.0)
        return self._decide(v, percept.front_m, self.actuator.brake_full_mps2)


class SensorBound(_Oracle):
    """Full brake while anything echoes ahead; cruise while the front beam is clear."""
    name = "oracle-sensor-bound"

    def step(self, percept: Percept, t: float) -> Decision:
        v = max(percept.ego_speed_mps, 0.0)
        return self._decide(v, percept.front_m, self.actuator.brake_full_mps2, at_once=True)


__all__ = ["OracleParams", "PhysicalOracle", "SensorBound", "SensorOracle", "stopping_distance",
           "lateral_overlap"]


def _factory(cls: type[_Oracle]):
    def make(params: str | None, model: str | None, agent_config: str | None) -> _Oracle:
        if params is not None or model is not None or agent_config is not None:
            raise ControllerError(f"controller {cls.__name__}: the oracles take no parameter file, model or agent config")
        return cls()
    return make


# the registry's entries (pyproject.toml's eeec.controllers entry points)
PHYSICAL_SPEC = ControllerSpec("oracle-physical", "physical-limit oracle: true positions and paths, brakes at the "
                               "tyre limit (lockstep bench only)", _factory(PhysicalOracle))
SENSOR_SPEC = ControllerSpec("oracle-sensor", "old last-moment sensor oracle (not a bound; the bound's tests only): "
                             "the agent's sonar, full brake at the first echo inside the stopping distance",
                             _factory(SensorOracle))
BOUND_SPEC = ControllerSpec("oracle-sensor-bound", "sensor bound: the agent's sonar, full brake from the first front "
                            "echo on (the earliest moment this sonar makes a collision possible)",
                            _factory(SensorBound))
