"""Other road users of the paper's prototype tests (section 6), seeded and I/O-free.

  StationaryHazard      6 A: a box in the lane
  HumanDrivenVehicle    6 B: a leader (or a neighbour in another lane) whose driver picks
                        random accelerations within comfort bounds, with sudden brakes
                        as a Poisson process; calm and aggressive profiles differ mainly
                        in how often and how hard those brakes are (the paper tells the
                        two apart "on the basis of the high and low number of sudden brakes")
  Pedestrian            6 C: steps out at a given moment a given distance ahead of the
                        ego, then stands in the lane or walks across it
  CrossingPedestrian    Euro NCAP CPNA / CPFA: walks across the ego's path, timed so that
                        without braking the ego's front meets it at a given point of its
                        width (sim_bench/ncap.py)

Every user has `step(t, dt, ego_x)`, `box()` (its footprint, None while absent) and
`speed_mps`. Random choices come only from the numpy Generator each user is given, at
event times that do not depend on dt, so one seed gives the same traffic.
Positions: x of the front face along the road, y of the centre to the left (metres).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from sim_bench.sonar import Box
from sim_bench.vehicle import G, ParamError, bounded, check_params


class RoadUser(Protocol):
    name: str

    def step(self, t: float, dt: float, ego_x: float) -> None: ...

    def box(self) -> Box | None: ...

    @property
    def speed_mps(self) -> float: ...


class StationaryHazard:
    def __init__(self, x_rear: float, *, length_m: float = 0.3, width_m: float = 0.5,
                 y_m: float = 0.0, name: str = "hazard") -> None:
        self.name = name
        self._box = Box(x_rear, x_rear + length_m, y_m - width_m / 2.0, y_m + width_m / 2.0)

    def step(self, t: float, dt: float, ego_x: float) -> None:
        pass

    def box(self) -> Box | None:
        return self._box

    @property
    def speed_mps(self) -> float:
        return 0.0


@dataclass(frozen=True)
class DriverProfile:
    """How a human drives: random comfortable accelerations plus sudden brakes."""

    name: str = "calm"
    accel_max_mps2: float = bounded(0.5, 0.0, 10.0, doc="largest random acceleration (comfort)")
    decel_max_mps2: float = bounded(0.5, 0.0, 10.0, doc="largest random deceleration (comfort)")
    change_rate_hz: float = bounded(0.5, 0.0, 100.0, lo_open=True, doc="Poisson rate of new accelerations")
    speed_gain_per_s: float = bounded(0.5, 0.0, 100.0, doc="pull toward the cruise speed")
    accel_sd_mps2: float = bounded(0.3, 0.0, 10.0, doc="spread of the random acceleration")
    brake_rate_hz: float = bounded(1.0 / 30.0, 0.0, 10.0, doc="Poisson rate of sudden brakes")
    brake_decel_min_mps2: float = bounded(1.0, 0.0, 20.0)
    brake_decel_max_mps2: float = bounded(2.0, 0.0, 20.0)
    brake_duration_min_s: float = bounded(0.5, 0.0, 60.0)
    brake_duration_max_s: float = bounded(1.5, 0.0, 60.0)

    def __post_init__(self) -> None:
        check_params(self)
        for lo, hi in (("brake_decel_min_mps2", "brake_decel_max_mps2"),
                       ("brake_duration_min_s", "brake_duration_max_s")):
            if getattr(self, lo) > getattr(self, hi):
                reason = f"must be <= {hi} ({getattr(self, hi)!r})"
                raise ParamError(f"DriverProfile.{lo} = {getattr(self, lo)!r}: {reason}", param=lo,
                                 value=getattr(self, lo), reason=reason)


# Scaled to the 1-3 m/s platform. Calm: gentle, a sudden brake every ~30 s.
# Aggressive: harder random accelerations, a sudden brake every ~2 s at 4-7.5 m/s^2, often to a stop
# (tyre-limited on wet/icy roads) -- the "high number of sudden brakes" of section 6 B.
PROFILES: dict[str, DriverProfile] = {
    "calm": DriverProfile(),
    "aggressive": DriverProfile(
        name="aggressive", accel_max_mps2=1.5, decel_max_mps2=1.5, change_rate_hz=1.0,
        speed_gain_per_s=0.8, accel_sd_mps2=0.8, brake_rate_hz=0.5,
        brake_decel_min_mps2=4.0, brake_decel_max_mps2=7.5,
        brake_duration_min_s=0.5, brake_duration_max_s=1.2),
}


@dataclass(frozen=True)
class BrakeEvent:
    t: float
    decel_mps2: float
    duration_s: float


class HumanDrivenVehicle:
    """A kinematic car with a random human driver; speed stays within [0, v_max]."""

    def __init__(self, x_front: float, speed_mps: float, profile: DriverProfile, rng: np.random.Generator,
                 *, v_max_mps: float = 3.0, cruise_mps: float | None = None, mu: float = 0.8,
                 length_m: float = 0.5, width_m: float = 0.3, y_m: float = 0.0, name: str = "leader",
                 start_t: float = 0.0) -> None:
        if not 0.0 <= speed_mps <= v_max_mps:
            raise ParamError(f"{name}.speed_mps = {speed_mps!r}: must be in [0, v_max_mps = {v_max_mps!r}]")
        self.name = name
        self.profile = profile
        self.rng = rng
        self.x = float(x_front)
        self.v = float(speed_mps)
        self.a = 0.0
        self.v_max = float(v_max_mps)
        self.cruise = float(speed_mps if cruise_mps is None else cruise_mps)
        self.mu = mu
        self.length, self.width, self.y = length_m, width_m, y_m
        self.brake_events: list[BrakeEvent] = []
        self._target_a = 0.0
        self._next_change = start_t + self._exp(profile.change_rate_hz)
        self._next_brake = start_t + self._exp(profile.brake_rate_hz)
        self._brake_until = -math.inf
        self._brake_decel = 0.0
        self._pick_accel()

    def _exp(self, rate: float) -> float:
        # always one draw, so the stream does not depend on which rates are zero
        u = self.rng.exponential(1.0)
        return u / rate if rate > 0.0 else math.inf

    def _pick_accel(self) -> None:
        p = self.profile
        a = p.speed_gain_per_s * (self.cruise - self.v) + p.accel_sd_mps2 * self.rng.standard_normal()
        self._target_a = min(p.accel_max_mps2, max(-p.decel_max_mps2, a))

    @property
    def braking(self) -> bool:
        return self._brake_decel > 0.0

    def step(self, t: float, dt: float, ego_x: float) -> None:
        end = t + dt
        # events due within this step take effect now, in time order, so the random stream
        # (and every event time) does not depend on dt
        while self._next_change <= end or self._next_brake <= end:
            p = self.profile
            if self._next_change <= self._next_brake:
                self._pick_accel()
                self._next_change += self._exp(p.change_rate_hz)
                continue
            decel = self.rng.uniform(p.brake_decel_min_mps2, p.brake_decel_max_mps2)
            duration = self.rng.uniform(p.brake_duration_min_s, p.brake_duration_max_s)
            decel = min(decel, self.mu * G)   # the tyres limit any brake
            self.brake_events.append(BrakeEvent(self._next_brake, decel, duration))
            self._brake_until = self._next_brake + duration
            self._brake_decel = decel
            self._next_brake += self._exp(p.brake_rate_hz)
        if t >= self._brake_until:
            self._brake_decel = 0.0
        decel = self._brake_decel
        a = -decel if decel > 0.0 else self._target_a      # self.braking, inline (every 1 ms)
        a = max(a, -self.mu * G)
        v0 = self.v
        v = min(self.v_max, max(0.0, v0 + a * dt))
        self.a = (v - v0) / dt if dt > 0.0 else 0.0
        self.x += v * dt
        self.v = v

    def box(self) -> Box | None:
        x, y, half = self.x, self.y, self.width / 2.0     # Box.around, inline (every 1 ms)
        return Box(x - self.length, x, y - half, y + half)

    @property
    def speed_mps(self) -> float:
        return self.v


@dataclass(frozen=True)
class PedestrianParams:
    appear_t_s: float = bounded(3.0, 0.0, doc="when the pedestrian steps out")
    ahead_m: float = bounded(4.0, 0.0, lo_open=True, doc="distance ahead of the ego's front at that moment")
    mode: str = "stand"           # "stand": stops in the lane; "cross": walks on across it
    start_y_m: float = bounded(-0.8, -20.0, 20.0, doc="where it steps out from (right kerb < 0)")
    stop_y_m: float = bounded(0.0, -20.0, 20.0, doc="where a standing pedestrian stops")
    walk_speed_mps: float = bounded(1.2, 0.0, 5.0, lo_open=True)
    width_m: float = bounded(0.4, 0.0, lo_open=True)
    depth_m: float = bounded(0.3, 0.0, lo_open=True)
    gone_after_m: float = bounded(1.5, 0.0, doc="a crossing pedestrian leaves beyond |y| = this")

    def __post_init__(self) -> None:
        check_params(self)
        if self.mode not in ("stand", "cross"):
            reason = "must be 'stand' or 'cross'"
            raise ParamError(f"PedestrianParams.mode = {self.mode!r}: {reason}", param="mode", value=self.mode,
                             reason=reason)


class Pedestrian:
    """Absent until appear_t, then placed ahead_m in front of the ego and walking."""

    def __init__(self, params: PedestrianParams, name: str = "pedestrian") -> None:
        self.name = name
        self.params = params
        self.x_rear: float | None = None
        self.y = params.start_y_m
        self.vy = 0.0
        self.appeared_t: float | None = None
        self.gone = False

    def step(self, t: float, dt: float, ego_x: float) -> None:
        p = self.params
        if self.gone:
            return
        if self.x_rear is None:
            if t + dt < p.appear_t_s:
                return
            self.x_rear = ego_x + p.ahead_m
            self.appeared_t = t + dt
            return
        goal = p.stop_y_m if p.mode == "stand" else math.copysign(p.gone_after_m + 1.0, -p.start_y_m or 1.0)
        dy = goal - self.y
        step = min(abs(dy), p.walk_speed_mps * dt)
        self.vy = math.copysign(step / dt, dy) if dt > 0.0 and step > 0.0 else 0.0
        self.y += math.copysign(step, dy)
        if p.mode == "cross" and abs(self.y) > p.gone_after_m and self.y * p.start_y_m < 0.0:
            self.gone = True

    def box(self) -> Box | None:
        if self.x_rear is None or self.gone:
            return None
        p = self.params
        return Box(self.x_rear, self.x_rear + p.depth_m, self.y - p.width_m / 2.0, self.y + p.width_m / 2.0)

    @property
    def speed_mps(self) -> float:
        return 0.0


class CrossingPedestrian:
    """A pedestrian target on a fixed line across the road, as in Euro NCAP's CPNA/CPFA tests.

    It stands at `y_start` until `t_start`, reaches `walk_speed` over `accel_distance` at a
    constant acceleration, then walks on at that speed across the road and leaves beyond
    `y_end`. The scenario loader computes `t_start` so that an ego at constant speed would
    reach the line when the pedestrian's centre is at the impact point (the protocol's
    definition of the 25/50/75 % tests). `x_rear` is the face the ego meets."""

    def __init__(self, x_rear: float, y_start: float, y_end: float, t_start: float, walk_speed_mps: float,
                 accel_distance_m: float, *, width_m: float = 0.1, depth_m: float = 0.06,
                 name: str = "pedestrian") -> None:
        self.name = name
        self.x_rear = float(x_rear)
        self.y0, self.y_end = float(y_start), float(y_end)
        self.direction = 1.0 if y_end > y_start else -1.0
        self.t0, self.v_walk, self.d_acc = float(t_start), float(walk_speed_mps), float(accel_distance_m)
        self.width, self.depth = width_m, depth_m
        self.y, self.vy = self.y0, 0.0
        self.gone = False

    @staticmethod
    def travel_time(distance_m: float, walk_speed_mps: float, accel_distance_m: float) -> float:
        """Time to cover `distance_m` from rest: constant acceleration over accel_distance, then walking."""
        d_acc = min(accel_distance_m, distance_m)
        a = walk_speed_mps ** 2 / (2.0 * accel_distance_m) if accel_distance_m > 0.0 else math.inf
        t_acc = math.sqrt(2.0 * d_acc / a) if math.isfinite(a) else 0.0
        return t_acc + max(0.0, distance_m - accel_distance_m) / walk_speed_mps

    def _walked(self, t: float) -> float:
        """Distance walked t seconds after the start."""
        if t <= 0.0:
            return 0.0
        if self.d_acc <= 0.0:
            return self.v_walk * t
        a = self.v_walk ** 2 / (2.0 * self.d_acc)
        t_acc = self.v_walk / a
        if t <= t_acc:
            return 0.5 * a * t * t
        return self.d_acc + self.v_walk * (t - t_acc)

    def predict_dy(self, t: float, tau: float) -> float:
        """Its scripted sideways displacement from time t to t + tau (the physical oracle's path)."""
        return self.direction * (self._walked(t + tau - self.t0) - self._walked(t - self.t0))

    def step(self, t: float, dt: float, ego_x: float) -> None:
        if self.gone:
            return
        y = self.y0 + self.direction * self._walked(t + dt - self.t0)
        self.vy = (y - self.y) / dt if dt > 0.0 else 0.0
        self.y = y
        if (self.y - self.y_end) * self.direction > 0.0:
            self.gone = True

    def box(self) -> Box | None:
        if self.gone:
            return None
        return Box(self.x_rear, self.x_rear + self.depth, self.y - self.width / 2.0, self.y + self.width / 2.0)

    @property
    def speed_mps(self) -> float:
        return 0.0      # along the road


class ScriptedVehicle:
    """A test target that drives a script, as a Euro NCAP target vehicle does (no driver model).

    Speed: constant from the start; `segments` [[duration_s, accel_mps2], ...] applied in turn
    (cycled when `repeat`), each duration x `time_scale`; or `brake_at_s` + `decel_mps2`: a brake
    to standstill at that time (CCRb). Speed stays within [0, v_max]. Cut-out: from `cut_out_at_s`
    the car moves sideways at `cut_out_lateral_mps` to `cut_out_to_m` (out of the ego's lane),
    revealing whatever it hid. Positions as HumanDrivenVehicle's (x of the front face)."""

    def __init__(self, x_front: float, speed_mps: float, *, v_max_mps: float = 3.0, length_m: float = 0.5,
                 width_m: float = 0.3, y_m: float = 0.0, name: str = "target",
                 segments: list[tuple[float, float]] | None = None, repeat: bool = False,
                 time_scale: float = 1.0, brake_at_s: float | None = None, decel_mps2: float = 0.0,
                 cut_out_at_s: float | None = None, cut_out_lateral_mps: float = 1.0,
                 cut_out_to_m: float = 0.7, mu: float = 0.8) -> None:
        self.name = name
        self.x, self.v, self.a = float(x_front), float(speed_mps), 0.0
        self.v_max = float(v_max_mps)
        self.length, self.width, self.y = length_m, width_m, y_m
        self.segments = [(d * time_scale, a) for d, a in (segments or [])]
        self.repeat = repeat
        self.brake_at = brake_at_s
        self.decel = min(decel_mps2, mu * G)
        self.cut_out_at, self.lateral, self.cut_to = cut_out_at_s, cut_out_lateral_mps, cut_out_to_m
        self.mu = mu

    def _script_accel(self, t: float) -> float:
        if self.brake_at is not None:
            return -self.decel if t >= self.brake_at else 0.0
        if not self.segments:
            return 0.0
        total = sum(d for d, _ in self.segments)
        if self.repeat and total > 0.0:
            t = t % total
        for d, a in self.segments:
            if t < d:
                return a
            t -= d
        return 0.0

    def step(self, t: float, dt: float, ego_x: float) -> None:
        a = max(self._script_accel(t), -self.mu * G)
        v = min(self.v_max, max(0.0, self.v + a * dt))
        self.a = (v - self.v) / dt if dt > 0.0 else 0.0
        self.x += v * dt
        self.v = v
        if self.cut_out_at is not None and t + dt >= self.cut_out_at and self.y != self.cut_to:
            step = self.lateral * dt
            dy = self.cut_to - self.y
            self.y = self.cut_to if abs(dy) <= step else self.y + math.copysign(step, dy)

    def box(self) -> Box | None:
        return Box.around(self.x, self.length, self.y, self.width)

    @property
    def speed_mps(self) -> float:
        return self.v


def lateral_overlap(box: Box, y_centre: float, width: float) -> bool:
    """Does `box` overlap a lane of `width` centred on y_centre (i.e. is it in the ego's path)?"""
    return box.y_right < y_centre + width / 2.0 and box.y_left > y_centre - width / 2.0


__all__ = ["RoadUser", "StationaryHazard", "DriverProfile", "PROFILES", "BrakeEvent", "HumanDrivenVehicle",
           "PedestrianParams", "Pedestrian", "ScriptedVehicle", "lateral_overlap"]
