"""The paper's NetLogo car-following world (section 4.2), re-implemented.

Reconstruction (docs/results.md gives the evidence):

* The world is NetLogo's default torus from pxcor -25 to 25: 51 patches along
  the road, one patch = 100 ft. Both AVs drive along one row (y = 0).
* Speeds are NetLogo speeds in patches per tick, as in NetLogo's "Traffic
  Basic" model which this study extends: the sliders of Table 6 run 0..1
  (velocities) and 0..0.1 (rates), and Table 7 prints velocities x 100
  ("10", "100"), which the paper reads as mph. So 1 patch/tick = 100 mph,
  and a tick lasts 100 ft / 100 mph = 0.682 s.
* SSD (eq. 2) is evaluated with V = 100 x speed (mph), converted from feet to
  patches (/100). With t = 0.423 s and a = 11.2 ft/s^2 this reproduces
  Table 11's SSD column: 0.16 at 10 mph, 10.22 at 100 mph, and the middle rows
  2.61, 3.95, 4.73 come out at whole speeds 49, 61 and 67 mph = 10 + 3k mph.
  The paper does not print t; 0.423 s is the value its own numbers imply.
* Two bullet rules:
  - "netlogo" (the default, what the paper's numbers show): every tick the
    bullet applies both sliders, speed += Acceleration_Bullet -
    Deceleration_Bullet ("a constant [SSD] due to an equal change in speed
    caused by both acceleration and deceleration", Table 12). Net +0.03 per
    tick in setups 1 and 3 gives exactly the speeds 10 + 3k mph of Table 11;
    net 0 keeps Tables 12-13 at 10 mph. The fear is computed, not acted on.
    Turtles pass through each other and the distance is NetLogo's `distance`
    primitive (the shorter way round the torus, at most 25.5 patches), which
    explains Table 13 turning round at 25.35.
  - "ssd" (the closed-loop rule of the project brief): accelerate by
    Acceleration_Bullet while the forward gap exceeds the SSD, otherwise
    decelerate by Deceleration_Bullet. Distance is the forward gap; a bullet
    that reaches the target is counted as a collision and stopped at its rear
    with the target's speed.
* The target starts at Min_velocity like the bullet and accelerates or
  decelerates by its rates on a fair coin each tick. Both speeds stay within
  [Min_velocity, Max_velocity] (Table 6 gives limits for the bullet only).
  Starting at the minimum is what makes the gaps of Tables 12-13 grow by only
  10-15 patches in 100 ticks.
* Per tick: both AVs move `fd speed`, the bullet perceives the distance (the
  closing speed is the change of that distance over the tick), its fear is
  appraised, and both choose their speeds for the next tick.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from eeec.plant import closed_loop

WORLD_PATCHES = 51          # pxcor -25 .. 25
MIN_PXCOR = -25
PATCH_FT = 100.0            # section 4.2.1: each patch represents 100 feet
MPH_PER_SPEED = 100.0       # 1 patch/tick shown as 100 mph
MPH_TO_MPS = 0.44704
TICK_S = PATCH_FT / (MPH_PER_SPEED * 5280 / 3600)   # 0.6818 s: 1 patch at 100 mph
REACTION_TIME_S = 0.423     # fitted to Table 11's SSD column (see module docstring)
SSD_DECEL_FTPS2 = 11.2      # eq. 2


def ssd_feet(v_mph: float, t_s: float = REACTION_TIME_S, a_ftps2: float = SSD_DECEL_FTPS2) -> float:
    """Equation 2: stopping sight distance in feet for a design speed in mph."""
    return 1.47 * v_mph * t_s + 1.075 * v_mph * v_mph / a_ftps2


def ssd_patches(speed: float, t_s: float = REACTION_TIME_S) -> float:
    """SSD in patches for a NetLogo speed in patches/tick."""
    return ssd_feet(MPH_PER_SPEED * speed, t_s) / PATCH_FT


def implied_speed_mph(ssd_patch: float, t_s: float = REACTION_TIME_S) -> float:
    """Inverse of eq. 2 in NetLogo units: the speed (mph) a printed SSD implies."""
    a = 1.075 / SSD_DECEL_FTPS2
    b = 1.47 * t_s
    c = -ssd_patch * PATCH_FT
    return (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)


def wrap_x(x: float) -> float:
    """NetLogo's horizontal wrap: xcor in [-25.5, 25.5)."""
    lo = MIN_PXCOR - 0.5
    return (x - lo) % WORLD_PATCHES + lo


def netlogo_distance(x_bullet: float, x_target: float) -> float:
    """NetLogo `distance` between turtles on one row of a wrapping world."""
    dx = abs(wrap_x(x_target) - wrap_x(x_bullet))
    return min(dx, WORLD_PATCHES - dx)


@dataclass(frozen=True)
class Setup:
    """One row of Table 7, in NetLogo slider units (velocities in patches/tick)."""

    setup: int
    separation: float
    min_velocity: float
    max_velocity: float
    accel_bullet: float
    decel_bullet: float
    accel_target: float
    decel_target: float

    @classmethod
    def from_table7(cls, row: dict) -> "Setup":
        return cls(setup=row["setup"], separation=row["separation"],
                   min_velocity=row["min_velocity"] / MPH_PER_SPEED,
                   max_velocity=row["max_velocity"] / MPH_PER_SPEED,
                   accel_bullet=row["accel_bullet"], decel_bullet=row["decel_bullet"],
                   accel_target=row["accel_target"], decel_target=row["decel_target"])


# fear(distance patches, bullet speed, closing speed, tick) -> (fear in [0, 1], level name)
FearFn = Callable[[float, float, float, int], tuple[float, str]]
RULES = ("netlogo", "ssd")


@dataclass(frozen=True)
class TorusState:
    """The NetLogo world after a tick's move (tick 0: the start)."""

    tick: int
    bullet_speed: float       # the speeds both moved at this tick (patches/tick)
    target_speed: float
    bullet_after: float       # the bullet's speed after a contact ("ssd": it takes the target's)
    distance: float           # what the bullet perceives: the torus distance, or the forward gap
    gap: float                # x_target - x_bullet, unwrapped
    collided: bool
    collisions: int


class NetLogoTorus:
    """A plant (eeec.plant): the two turtles on NetLogo's torus. A step is one tick: the bullet
    moves `fd speed` at the speed commanded, the target at the speed its fair coin chose last
    tick; then the target flips the coin for the next tick."""

    def __init__(self, setup: Setup, seed: int, rule: str = "netlogo") -> None:
        if rule not in RULES:
            raise ValueError(f"unknown bullet rule {rule!r} (choose from: {', '.join(RULES)})")
        self.setup = setup
        self.rule = rule
        self.rng = np.random.default_rng(seed)
        self.x_b = -0.5 * setup.separation          # centred in the world; positions kept unwrapped
        self.x_t = self.x_b + setup.separation
        self.v_t = setup.min_velocity
        self.collisions = 0
        self.t = 0.0                                 # in ticks
        self._state = TorusState(0, setup.min_velocity, setup.min_velocity, setup.min_velocity,
                                 float(setup.separation), self.x_t - self.x_b, False, 0)

    @property
    def state(self) -> TorusState:
        return self._state

    def step(self, dt: float, bullet_speed: float) -> TorusState:
        """One tick (dt = 1) with the bullet at `bullet_speed`."""
        s = self.setup
        v_b = v_b_used = bullet_speed
        v_t_used = self.v_t
        self.x_b += v_b
        self.x_t += v_t_used
        collided = False
        if self.rule == "ssd":
            if self.x_t - self.x_b <= 0.0:
                collided = True
                self.collisions += 1
                self.x_b = self.x_t
                v_b = min(v_b, v_t_used)
            dist = self.x_t - self.x_b
        else:
            if (self.x_t - self.x_b) * (self.x_t - self.x_b - v_t_used + v_b_used) < 0.0:
                collided = True      # passed through the target this tick (NetLogo allows it)
                self.collisions += 1
            dist = netlogo_distance(self.x_b, self.x_t)
        v_t = v_t_used + s.accel_target if self.rng.random() < 0.5 else v_t_used - s.decel_target
        self.v_t = min(s.max_velocity, max(s.min_velocity, v_t))
        self.t += dt
        self._state = TorusState(self._state.tick + 1, v_b_used, v_t_used, v_b, dist, self.x_t - self.x_b,
                                 collided, self.collisions)
        return self._state


def simulate(setup: Setup, seed: int, fear: FearFn, ticks: int = 100, rule: str = "netlogo",
             reaction_time_s: float = REACTION_TIME_S) -> list[dict]:
    """One BehaviorSpace run: a row per tick (tick 1 .. ticks). Per tick: both AVs move, the
    bullet perceives the distance and appraises it (its fear), and chooses its next speed."""
    plant = NetLogoTorus(setup, seed, rule)
    lo, hi = setup.min_velocity, setup.max_velocity
    prev = float(setup.separation)
    seen: dict = {}

    def bullet(st: TorusState) -> float:
        nonlocal prev
        if st.tick == 0:
            return lo                  # it starts at Min_velocity, like the target
        ssd = ssd_patches(st.bullet_speed, reaction_time_s)
        closing = prev - st.distance
        prev = st.distance
        f, level = fear(st.distance, st.bullet_speed, closing, st.tick)
        if rule == "ssd":
            accelerate = st.distance > ssd
            v_b = st.bullet_after + setup.accel_bullet if accelerate else st.bullet_after - setup.decel_bullet
            action = "accelerate" if accelerate else "decelerate"
        else:
            v_b = st.bullet_after + setup.accel_bullet - setup.decel_bullet
            net = setup.accel_bullet - setup.decel_bullet
            action = "accelerate" if net > 0 else "decelerate" if net < 0 else "hold"
        seen.update(ssd=ssd, fear=f, level=level, action=action)
        return min(hi, max(lo, v_b))

    rows: list[dict] = []
    for st, _ in closed_loop(plant, bullet, 1.0, running=lambda st: st.tick <= ticks,
                             final=lambda st: st.tick == ticks):
        if st.tick == 0:
            continue
        f = seen["fear"]
        rows.append(dict(
            tick=st.tick, rule=rule,
            bullet_speed=st.bullet_speed, bullet_mph=MPH_PER_SPEED * st.bullet_speed,
            target_speed=st.target_speed, target_mph=MPH_PER_SPEED * st.target_speed,
            ssd=seen["ssd"], distance=st.distance, gap=st.gap, fear=f, fear_x100=100.0 * f, level=seen["level"],
            action=seen["action"], collision=st.collided, collisions=st.collisions,
        ))
    return rows
