"""Ultrasonic range sensor model (HC-SR04 / MaxBotix class), seeded and I/O-free.

A sonar sees the nearest point of any object box inside its beam cone; the reading
is that range plus Gaussian noise, quantised to the resolution, or a status:
  ok            echo within [min_range, max_range]
  no_echo       the echo line never rose: a dead sensor or a cut wire (fault models only;
                a working HC-SR04 always raises its echo line after the burst)
  no_target     nothing heard within max_range: nothing in the beam, or a random dropout (the
                echo was lost: soft target, bad angle, crosstalk). Either way the HC-SR04
                answers its ~38 ms nothing-heard pulse; a deaf transducer looks the same
  out_of_range  an echo heard from beyond max_range (the measured range, noise included, is
                past it; the echo pulse is still put out)
  too_close     the target is in the blind zone (its short echo still comes back)
Status numbers are the firmware's and the protocol's (`SonarStatus` in
firmware/lib/eeec_logic/src/sonar.h, `SonarStatus` in protocol/messages.toml).

Defaults: max range 10 m, the paper's "high range" sonars (MaxBotix XL-MaxSonar class,
~10 m; an HC-SR04 is 4 m: set max_range_m = 4). The paper's tests start 5-17 m from a
hazard, so 4 m would hide the approach. Beam half-angle 15 deg (HC-SR04's effective
cone), 1 mm resolution, 5 mm + 0.2 % noise, 1 % dropouts (heard as no_target).

Geometry: objects are axis-aligned boxes in road coordinates (x along the road, y to
the left, metres); sonar mounts are relative to the ego's front-bumper centre and face
front (0 deg), left (+90), right (-90) or back (180).
Timing: one sensor pings every `interval_s` (default: the firmware's sonar_interval_ms
from the protocol definition) in the firmware's order front, left, right (a round robin,
`SonarSchedule`), as the thalamus firmware does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Iterable, Sequence

import numpy as np

from eeec.protocol import CONFIG_KEYS, ConfigKey
from sim_bench.vehicle import ParamError, bounded, check_params

# the thalamus firmware's ping interval (protocol ConfigKey default): the one source
FIRMWARE_PING_INTERVAL_S = CONFIG_KEYS[ConfigKey.SONAR_INTERVAL_MS].default / 1000.0


class SonarStatus(IntEnum):
    OK = 0
    NO_ECHO = 1
    OUT_OF_RANGE = 2
    TIMEOUT = 3   # sensor stuck high; the model never produces it, the firmware can
    TOO_CLOSE = 4
    NO_TARGET = 5  # nothing heard within range (never a clear road: a deaf sensor says the same)


@dataclass(slots=True)
class Box:   # built per object per step: slots, not frozen
    """An object's footprint: x_rear <= x_front along the road, y_right <= y_left across."""

    x_rear: float
    x_front: float
    y_right: float
    y_left: float

    @classmethod
    def around(cls, x_front: float, length: float, y_centre: float, width: float) -> "Box":
        return cls(x_front - length, x_front, y_centre - width / 2.0, y_centre + width / 2.0)


@dataclass(frozen=True)
class SonarParams:
    min_range_m: float = bounded(0.02, 0.0, doc="blind zone")
    max_range_m: float = bounded(10.0, 0.0, 50.0, lo_open=True, doc="high-range sonar (MaxBotix class)")
    half_angle_deg: float = bounded(15.0, 0.0, 89.0, lo_open=True, doc="beam half-angle")
    resolution_m: float = bounded(0.001, 0.0, 0.1, doc="quantisation step (0 = none)")
    noise_sd_m: float = bounded(0.005, 0.0, 1.0, doc="constant part of the Gaussian noise")
    noise_rel: float = bounded(0.002, 0.0, 0.5, doc="noise part proportional to range")
    dropout_prob: float = bounded(0.01, 0.0, 1.0, doc="chance a ping with a target hears nothing "
                                                     "(no_target: the no-target pulse)")
    ghost_prob: float = bounded(0.0, 0.0, 1.0, doc="chance a ping hears a false echo nearer than any object "
                                                   "(crosstalk, multipath)")
    interval_s: float = bounded(FIRMWARE_PING_INTERVAL_S, 0.0, 10.0, lo_open=True,
                                doc="between consecutive pings of any sensor (the firmware's sonar_interval_ms)")
    sound_speed_mps: float = bounded(343.0, 300.0, 400.0, doc="for the echo pulse width")
    no_target_pulse_ms: float = bounded(38.0, 1.0, 1000.0, doc="the echo pulse of a ping that heard nothing "
                                        "(HC-SR04: ~38 ms; a high-range sensor's outlasts its range's round trip)")

    def __post_init__(self) -> None:
        check_params(self)
        if self.min_range_m >= self.max_range_m:
            reason = f"must be < max_range_m ({self.max_range_m!r})"
            raise ParamError(f"SonarParams.min_range_m = {self.min_range_m!r}: {reason}", param="min_range_m",
                             value=self.min_range_m, reason=reason)


@dataclass(frozen=True)
class SonarMount:
    name: str
    x_m: float = 0.0          # along the road from the ego's front bumper (negative = behind it)
    y_m: float = 0.0          # to the left of the ego's centre line
    heading_deg: float = 0    # 0 front, 90 left, -90 right, 180 back; any angle in (-180, 180]

    def __post_init__(self) -> None:
        h = self.heading_deg
        if isinstance(h, bool) or not isinstance(h, (int, float)) or not -180.0 < h <= 180.0:
            raise ParamError(f"SonarMount({self.name}).heading_deg = {h!r}: must be a number in (-180, 180]")


def default_mounts(ego_length_m: float = 0.5, ego_width_m: float = 0.3) -> tuple[SonarMount, ...]:
    """Front, left, right: the firmware's round-robin order (sensor indices 0, 1, 2)."""
    mid = -ego_length_m / 2.0
    return (SonarMount("front", 0.0, 0.0, 0),
            SonarMount("left", mid, ego_width_m / 2.0, 90),
            SonarMount("right", mid, -ego_width_m / 2.0, -90))


def corner_mounts(side_heading_deg: float, ego_width_m: float = 0.3) -> tuple[SonarMount, ...]:
    """Front, and the side sonars at the front corners angled `side_heading_deg` off the nose
    (left +, right -): the layout the agent's side-intrusion option assumes (docs/appraisal.md)."""
    return (SonarMount("front", 0.0, 0.0, 0),
            SonarMount("left", 0.0, ego_width_m / 2.0, side_heading_deg),
            SonarMount("right", 0.0, -ego_width_m / 2.0, -side_heading_deg))


@dataclass(frozen=True)
class SonarReading:
    sensor: int                      # round-robin index (0 front, 1 left, 2 right)
    name: str
    t: float                         # time of the ping (s)
    status: SonarStatus
    distance_m: float | None         # measured; None unless status is OK
    true_range_m: float | None       # ground truth: nearest object point in the beam (None: nothing)
    echo_us: int                     # round-trip pulse width the sensor put out (0: no pulse)

    @property
    def distance_mm(self) -> int:
        """As the protocol carries it: 0 unless OK."""
        return int(round(self.distance_m * 1000.0)) if self.distance_m is not None else 0


def beam_range(mount: SonarMount, ego_x: float, ego_y: float, box: Box, half_angle_deg: float) -> float | None:
    """Range from the sonar to the nearest point of `box` inside its beam cone, or None."""
    sx, sy = ego_x + mount.x_m, ego_y + mount.y_m
    if mount.heading_deg not in (0, 90, -90, 180):
        return _oblique_range(mount.heading_deg, sx, sy, box, half_angle_deg)
    # the box in the sensor's frame: a = along the beam axis, c = across it
    if mount.heading_deg == 0:
        a0, a1, c0, c1 = box.x_rear - sx, box.x_front - sx, box.y_right - sy, box.y_left - sy
    elif mount.heading_deg == 180:
        a0, a1, c0, c1 = sx - box.x_front, sx - box.x_rear, sy - box.y_left, sy - box.y_right
    elif mount.heading_deg == 90:
        a0, a1, c0, c1 = box.y_right - sy, box.y_left - sy, sx - box.x_front, sx - box.x_rear
    else:
        a0, a1, c0, c1 = sy - box.y_left, sy - box.y_right, box.x_rear - sx, box.x_front - sx
    if a1 <= 0.0:
        return None            # behind the sensor
    c_near = 0.0 if c0 <= 0.0 <= c1 else min(abs(c0), abs(c1))
    tan_half = math.tan(math.radians(half_angle_deg))
    # nearest along-axis point of the box that lies within the cone |c| <= a * tan
    a = max(a0, c_near / tan_half, 0.0)
    if a > a1:
        return None
    return math.hypot(a, c_near)


def _oblique_range(heading_deg: float, sx: float, sy: float, box: Box, half_angle_deg: float) -> float | None:
    """beam_range for a sensor at any angle: the box (a rectangle in the sensor's frame) clipped to
    the beam's wedge, then the nearest point of what is left (polygon clipping, exact)."""
    h = math.radians(heading_deg)
    ch, sh = math.cos(h), math.sin(h)
    poly = []
    for x, y in ((box.x_rear, box.y_right), (box.x_front, box.y_right), (box.x_front, box.y_left),
                 (box.x_rear, box.y_left)):
        dx, dy = x - sx, y - sy
        poly.append((dx * ch + dy * sh, -dx * sh + dy * ch))   # (along the axis, across it)
    tan_half = math.tan(math.radians(half_angle_deg))
    for sign in (1.0, -1.0):                                   # keep a * tan - sign * c >= 0
        poly = _clip(poly, lambda p, s=sign: p[0] * tan_half - s * p[1])
        if not poly:
            return None
    if _contains(poly, (0.0, 0.0)):
        return 0.0
    return min(_segment_distance(poly[i], poly[(i + 1) % len(poly)]) for i in range(len(poly)))


def _clip(poly: list[tuple[float, float]], f) -> list[tuple[float, float]]:
    """Sutherland-Hodgman: the part of a convex polygon where f >= 0 (f linear)."""
    out: list[tuple[float, float]] = []
    for i, p in enumerate(poly):
        q = poly[(i + 1) % len(poly)]
        fp, fq = f(p), f(q)
        if fp >= 0.0:
            out.append(p)
        if (fp >= 0.0) != (fq >= 0.0):
            u = fp / (fp - fq)
            out.append((p[0] + u * (q[0] - p[0]), p[1] + u * (q[1] - p[1])))
    return out


def _contains(poly: list[tuple[float, float]], pt: tuple[float, float]) -> bool:
    if len(poly) < 3:
        return False
    signs = set()
    for i, p in enumerate(poly):
        q = poly[(i + 1) % len(poly)]
        cross = (q[0] - p[0]) * (pt[1] - p[1]) - (q[1] - p[1]) * (pt[0] - p[0])
        if cross != 0.0:
            signs.add(cross > 0.0)
    return len(signs) <= 1


def _segment_distance(p: tuple[float, float], q: tuple[float, float]) -> float:
    """Distance from the origin to the segment pq."""
    dx, dy = q[0] - p[0], q[1] - p[1]
    den = dx * dx + dy * dy
    u = 0.0 if den <= 0.0 else max(0.0, min(1.0, -(p[0] * dx + p[1] * dy) / den))
    return math.hypot(p[0] + u * dx, p[1] + u * dy)


class Sonar:
    """One sensor: geometry + noise; `ping` draws from the Generator it is given."""

    def __init__(self, mount: SonarMount, params: SonarParams | None = None, index: int = 0) -> None:
        self.mount = mount
        self.params = params or SonarParams()
        self.index = index

    def ping(self, t: float, ego_x: float, boxes: Iterable[Box], rng: np.random.Generator,
             ego_y: float = 0.0) -> SonarReading:
        p = self.params
        ranges = [r for b in boxes if (r := beam_range(self.mount, ego_x, ego_y, b, p.half_angle_deg)) is not None]
        true = min(ranges) if ranges else None
        # always draw the same numbers per ping, so one outcome does not shift the stream
        u_drop, z = rng.random(), rng.standard_normal()
        name, i = self.mount.name, self.index
        if p.ghost_prob > 0.0:
            # drawn only when ghosts are on, so a scenario without them keeps its stream
            u_ghost, u_where = rng.random(), rng.random()
            if u_ghost < p.ghost_prob:
                far = min(true, p.max_range_m) if true is not None else p.max_range_m
                ghost = p.min_range_m + u_where * max(far - p.min_range_m, 0.0)
                echo_us = max(1, int(round(2.0 * ghost / p.sound_speed_mps * 1e6)))
                return SonarReading(i, name, t, SonarStatus.OK, ghost, true, echo_us)
        if true is None or true > p.max_range_m:
            return SonarReading(i, name, t, SonarStatus.NO_TARGET, None, true, 0)
        if u_drop < p.dropout_prob:
            # a lost echo: the sensor heard nothing and answers its nothing-heard pulse
            return SonarReading(i, name, t, SonarStatus.NO_TARGET, None, true, 0)
        measured = true + z * (p.noise_sd_m + p.noise_rel * true)
        if p.resolution_m > 0.0:
            measured = round(measured / p.resolution_m) * p.resolution_m
        echo_us = max(1, int(round(2.0 * max(measured, 0.0) / p.sound_speed_mps * 1e6)))
        if measured < p.min_range_m:
            return SonarReading(i, name, t, SonarStatus.TOO_CLOSE, None, true, echo_us)
        if measured > p.max_range_m:
            return SonarReading(i, name, t, SonarStatus.OUT_OF_RANGE, None, true, echo_us)
        return SonarReading(i, name, t, SonarStatus.OK, measured, true, echo_us)


class SonarSchedule:
    """The firmware's round robin: one ping every interval, sensors in index order.

    As in the firmware's SonarScheduler, a ping starts at the first poll at least one
    interval after the previous one: a late caller gets one ping now, never a burst.
    `due(t)` returns [(t, sensor)] when a ping starts at t, else [].
    """

    def __init__(self, count: int, interval_s: float, enabled: Sequence[bool] | None = None) -> None:
        if count < 1:
            raise ParamError(f"SonarSchedule.count = {count!r}: must be >= 1")
        self.count = count
        self.interval_s = interval_s
        self.enabled = list(enabled) if enabled is not None else [True] * count
        self._last_t: float | None = None
        self._last = count - 1   # so that the first ping goes to sensor 0

    def due(self, t: float) -> list[tuple[float, int]]:
        if self._last_t is not None and t - self._last_t < self.interval_s - 1e-9:
            return []
        if not any(self.enabled):
            return []
        nxt = self._last
        for _ in range(self.count):
            nxt = (nxt + 1) % self.count
            if self.enabled[nxt]:
                break
        self._last, self._last_t = nxt, t
        return [(t, nxt)]


class SonarArray:
    """The ego's sonars (default front/left/right) sharing one parameter set and schedule."""

    def __init__(self, params: SonarParams | None = None, mounts: Sequence[SonarMount] | None = None) -> None:
        self.params = params or SonarParams()
        mounts = tuple(mounts) if mounts is not None else default_mounts()
        self.sonars = [Sonar(m, self.params, i) for i, m in enumerate(mounts)]
        self.schedule = SonarSchedule(len(self.sonars), self.params.interval_s)

    def index(self, name: str) -> int:
        for s in self.sonars:
            if s.mount.name == name:
                return s.index
        raise ParamError(f"sonar {name!r}: no such sonar (have {[s.mount.name for s in self.sonars]})")

    def ping(self, sensor: int, t: float, ego_x: float, boxes: Iterable[Box], rng: np.random.Generator) -> SonarReading:
        return self.sonars[sensor].ping(t, ego_x, boxes, rng)
