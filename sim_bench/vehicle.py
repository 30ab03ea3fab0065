"""Ego longitudinal dynamics of the prototype AV, driven by the motor board's outputs.

Pure physics: no I/O, no controller, no wall clock. `Vehicle.step(dt, actuation)`
advances the state by `dt` seconds in fixed sub-steps (semi-implicit Euler), so the
same input sequence always gives the same trajectory whoever drives it (the pty
bench, simavr HIL, SUMO, an IDM/ACC comparison).

Forces (forward positive, speed v):
  motor    F_m = F_stall * (d - v / v0)          d = lagged duty in [-1, 1]
           (a DC motor: torque falls linearly with back-EMF, so a duty settles to a
           speed; with `engine_braking` the H-bridge's slow decay makes F_m < 0 when
           v > d*v0, otherwise the motor only pushes)
  brake    b * brake_decel_max * m, opposing motion (b = lagged brake level in [0, 1])
  tyres    |F_m + F_brake| <= mu * m * g        (road friction limits drive and brake)
  rolling  c_rr * m * g, opposing motion
  drag     c_d * v * |v|                        (c_d = 0.5 * rho * Cd * A)
Friction-type forces (brake, rolling) never push the car backwards: a sub-step that
would cross zero speed stops at zero, and from standstill the car moves only when the
motor beats static resistance.

Duty -> steady speed (level road): F_stall*(d - v/v0) = c_rr*m*g + c_d*v^2, i.e.
  v_ss(d) = positive root of  c_d*v^2 + (F_stall/v0)*v - (F_stall*d - c_rr*m*g) = 0.
With the defaults (5 kg, v0 = 4 m/s, F_stall = 20 N, c_rr = 0.015, c_d = 0.0192):
  duty   4% -> 0 m/s (dead band: c_rr*m*g/F_stall = 3.7%)
  duty  29% -> 1.0 m/s      duty  54% -> 2.0 m/s      duty  80% -> 3.0 m/s
  duty 100% -> 3.80 m/s (top speed)
so the prototype's 1-3 m/s sit in the middle of the duty range, leaving headroom to
accelerate. See `steady_speed()` / `duty_for_speed()`.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace
from typing import Any

from eeec import tomlfile

G = 9.81  # m/s^2

# Tyre-road friction coefficients (peak, typical passenger-car values scaled unchanged:
# friction is a property of the surface pair, not of the vehicle's size).
SURFACES: dict[str, float] = {"dry": 0.8, "wet": 0.5, "icy": 0.15}


class ParamError(ValueError):
    """An invalid parameter; the message names the parameter and its value.

    `param`, `value` and `reason` let a caller (the scenario loader) restate the
    error in its own terms, e.g. with the TOML key path.
    """

    def __init__(self, message: str, *, param: str | None = None, value: Any = None,
                 reason: str | None = None) -> None:
        super().__init__(message)
        self.param, self.value, self.reason = param, value, reason


def bounded(default: Any, lo: float | None = None, hi: float | None = None, *,
            lo_open: bool = False, doc: str = "") -> Any:
    """A dataclass field with bounds checked by `check_params` (lo_open: value must be > lo): the
    project's one range mechanism, eeec.tomlfile.bounded."""
    return tomlfile.bounded(default, lo, hi, lo_open=lo_open, doc=doc)


def check_params(obj: Any) -> None:
    """Checks every `bounded` field of a dataclass instance; raises ParamError naming it."""
    cls = type(obj).__name__
    for name, value, reason in tomlfile.field_reasons(obj):
        raise ParamError(f"{cls}.{name} = {value!r}: {reason}", param=name, value=value, reason=reason)


def surface_mu(surface: str | float) -> float:
    """Friction coefficient from a preset name ('dry', 'wet', 'icy') or a number in (0, 1.5]."""
    if isinstance(surface, str):
        try:
            return SURFACES[surface]
        except KeyError:
            raise ParamError(f"surface = {surface!r}: must be one of {sorted(SURFACES)} or a number") from None
    if isinstance(surface, bool) or not isinstance(surface, (int, float)) or not 0.0 < surface <= 1.5:
        raise ParamError(f"surface = {surface!r}: friction coefficient must be in (0, 1.5]")
    return float(surface)


@dataclass(frozen=True)
class VehicleParams:
    """Physical constants of a small electric car (defaults: the 1-3 m/s prototype AV)."""

    mass_kg: float = bounded(5.0, 0.0, lo_open=True, doc="total mass")
    length_m: float = bounded(0.50, 0.0, lo_open=True)
    width_m: float = bounded(0.30, 0.0, lo_open=True)
    no_load_speed_mps: float = bounded(4.0, 0.0, lo_open=True, doc="v0: speed at 100% duty with no load")
    stall_force_n: float = bounded(20.0, 0.0, lo_open=True, doc="motor force at 100% duty at standstill")
    engine_braking: bool = True  # slow-decay H-bridge: back-EMF brakes the car above d*v0
    rolling_resistance: float = bounded(0.015, 0.0, 0.5, doc="c_rr (small rubber wheels on a hard floor)")
    drag_coeff: float = bounded(0.0192, 0.0, doc="0.5*rho*Cd*A in N/(m/s)^2 (Cd 0.8, A 0.04 m^2)")
    brake_decel_max_mps2: float = bounded(9.81, 0.0, doc="brake at level 1 before the tyre limit (can lock wheels)")
    dead_time_s: float = bounded(0.005, 0.0, 1.0, doc="pure delay from board output to actuator")
    motor_lag_s: float = bounded(0.05, 0.0, 5.0, doc="first-order lag of the motor drive (0 = none)")
    brake_lag_s: float = bounded(0.03, 0.0, 5.0, doc="first-order lag of the brake actuator (0 = none)")
    # 65 mm wheel with a 20-slot encoder disc, one tick per slot: 10.21 mm a tick, the
    # motor firmware's build-time EEEC_WHEEL_UM_PER_TICK (a test keeps the two in step)
    wheel_radius_m: float = bounded(0.0325, 0.0, lo_open=True)
    encoder_ticks_per_rev: int = bounded(20, 1)
    integration_dt_s: float = bounded(0.001, 0.0, 0.1, lo_open=True, doc="physics sub-step")

    def __post_init__(self) -> None:
        check_params(self)
        for name, ok, reason in (
                ("engine_braking", isinstance(self.engine_braking, bool), "must be true or false"),
                ("encoder_ticks_per_rev", float(self.encoder_ticks_per_rev).is_integer(), "must be an integer")):
            if not ok:
                value = getattr(self, name)
                raise ParamError(f"VehicleParams.{name} = {value!r}: {reason}", param=name, value=value,
                                 reason=reason)

    @property
    def tick_length_m(self) -> float:
        return 2.0 * math.pi * self.wheel_radius_m / int(self.encoder_ticks_per_rev)

    def steady_speed(self, duty: float, mu: float = SURFACES["dry"]) -> float:
        """Speed (m/s, >= 0) that a constant forward duty in [0, 1] settles to on a level road."""
        m, g = self.mass_kg, G
        k = self.stall_force_n / self.no_load_speed_mps
        net = self.stall_force_n * duty - self.rolling_resistance * m * g
        if net <= 0.0:
            return 0.0
        c = self.drag_coeff
        v = net / k if c == 0.0 else (-k + math.sqrt(k * k + 4.0 * c * net)) / (2.0 * c)
        # the tyres must carry the resistances at that speed; only an absurd road/car pair limits it
        spare = (mu - self.rolling_resistance) * m * g
        if spare <= 0.0:
            return 0.0
        return v if c == 0.0 else min(v, math.sqrt(spare / c))

    def duty_for_speed(self, speed_mps: float) -> float:
        """The constant duty in [0, 1] whose steady speed is `speed_mps` (inverse of steady_speed)."""
        v = max(0.0, speed_mps)
        duty = (self.rolling_resistance * self.mass_kg * G + self.drag_coeff * v * v) / self.stall_force_n \
            + v / self.no_load_speed_mps
        if duty > 1.0:
            raise ParamError(f"speed_mps = {speed_mps!r}: above top speed {self.steady_speed(1.0):.2f} m/s")
        return duty


@dataclass(frozen=True)
class Actuation:
    """What the motor board drives at one instant: the physics' only input.

    duty_permille: signed PWM duty, + forward / - reverse, |duty| <= 1000
    brake: brake level in [0, 1] (a digital brake pin high = 1.0)
    """

    duty_permille: int = 0
    brake: float = 0.0

    def __post_init__(self) -> None:
        if not -1000 <= self.duty_permille <= 1000:
            raise ParamError(f"Actuation.duty_permille = {self.duty_permille!r}: must be in [-1000, 1000]")
        if not 0.0 <= self.brake <= 1.0:
            raise ParamError(f"Actuation.brake = {self.brake!r}: must be in [0, 1]")

    @classmethod
    def from_pins(cls, pwm_permille: int, forward: bool, brake: bool | float) -> "Actuation":
        """From the motor board's pins: unsigned PWM duty, direction pin, brake pin or level."""
        duty = int(pwm_permille) if forward else -int(pwm_permille)
        key = (duty, float(brake))
        act = _FROM_PINS.get(key) if cls is Actuation else None
        if act is None:
            act = cls(*key)
            if cls is Actuation:
                # immutable, so shared: a ramping motor board makes one per bench step otherwise
                if len(_FROM_PINS) > 4096:
                    _FROM_PINS.clear()
                _FROM_PINS[key] = act
        return act


_FROM_PINS: dict[tuple[int, float], Actuation] = {}
BRAKE = Actuation(0, 1.0)
COAST = Actuation(0, 0.0)


@dataclass(slots=True)
class VehicleState:   # built every step: slots, not frozen (3x cheaper to make)
    t: float                # s since the vehicle was created
    position_m: float       # front bumper, along the road
    speed_mps: float        # signed (reverse < 0)
    accel_mps2: float       # over the last sub-step
    odometer_m: float       # distance travelled, either direction
    encoder_ticks: int      # single-channel wheel encoder count (monotonic)
    duty: float             # effective (delayed, lagged) duty in [-1, 1]
    brake: float            # effective brake level in [0, 1]


class Vehicle:
    """One vehicle's longitudinal state; `step(dt, actuation)` is the whole API.

    Created with a forward speed and `cruising`, the drive starts at the steady duty for
    that speed (the car was cruising when the test began); until the first input takes
    effect (after the dead time) it keeps that duty.
    """

    def __init__(self, params: VehicleParams | None = None, *, mu: float = SURFACES["dry"],
                 position_m: float = 0.0, speed_mps: float = 0.0, cruising: bool = True) -> None:
        self.params = params or VehicleParams()
        self._tick_len = self.params.tick_length_m
        self.mu = surface_mu(mu)   # settable: the road under the car may change
        self.t = 0.0
        self.x = float(position_m)
        self.v = float(speed_mps)
        self.a = 0.0
        self.odometer = 0.0
        self.duty = 0.0
        self.brake = 0.0
        self._cmd = COAST
        self._lag_h: float | None = None      # the step length and params the cached lag factors are for
        self._lag_p: VehicleParams | None = None
        self._lag_k: tuple[float | None, float | None] = (None, None)
        if self.v > 0.0 and cruising:
            # created at speed: the drive is already holding that speed
            self.duty = min(1.0, self.params.duty_for_speed(min(self.v, self.params.steady_speed(1.0, self.mu))))
            self._cmd = Actuation(int(round(self.duty * 1000)), 0.0)
        self._pending: deque[tuple[float, Actuation]] = deque()  # (time it takes effect, input)

    # -- public API ---------------------------------------------------------------
    def step(self, dt: float, actuation: Actuation = COAST) -> VehicleState:
        """Applies `actuation` from now on and advances by dt seconds (sub-stepped)."""
        self.advance(dt, actuation)
        return self.state

    def advance(self, dt: float, actuation: Actuation = COAST) -> None:
        """`step` without building the state (the World's sub-steps)."""
        if not 0.0 <= dt < math.inf:          # NaN, negative and infinite steps fail here
            raise ParamError(f"dt = {dt!r}: must be a finite number >= 0")
        pending = self._pending
        p = self.params
        if not pending or pending[-1][1] is not actuation:   # the same input held: no new entry
            pending.append((self.t + p.dead_time_s, actuation))
        if dt == 0.0:
            return
        h_max = p.integration_dt_s
        if dt <= h_max * (1.0 + 1e-9):
            self._substep(dt)                  # one sub-step: no loop
            return
        n = max(1, math.ceil(dt / h_max - 1e-9))
        h = dt / n
        for _ in range(n):
            self._substep(h)

    @property
    def state(self) -> VehicleState:
        return VehicleState(self.t, self.x, self.v, self.a, self.odometer, self.encoder_ticks,
                            self.duty, self.brake)

    @property
    def encoder_ticks(self) -> int:
        """The single-channel wheel encoder's count (monotonic)."""
        return int(self.odometer / self._tick_len + 1e-9)

    def steady_speed(self, duty: float) -> float:
        return self.params.steady_speed(duty, self.mu)

    def hold_behind(self, x_max: float, v_max: float) -> None:
        """Contact with an object: the car cannot be ahead of x_max nor faster than v_max."""
        if self.x > x_max:
            self.x = x_max
            self.v = min(self.v, max(0.0, v_max))

    # -- internals ----------------------------------------------------------------
    def _substep(self, h: float) -> None:
        # the bench's every millisecond: locals, and the lag factors cached per step length
        # (the lag is y + (target - y) * (1 - exp(-h / tau)), as always)
        p = self.params
        pending = self._pending
        if pending:
            due = self.t + 1e-12
            while pending and pending[0][0] <= due:
                self._cmd = pending.popleft()[1]
        cmd = self._cmd
        if h != self._lag_h or p is not self._lag_p:
            self._lag_h, self._lag_p = h, p
            self._lag_k = (_lag_factor(h, p.motor_lag_s), _lag_factor(h, p.brake_lag_s))
        k_motor, k_brake = self._lag_k
        duty = self.duty
        target = cmd.duty_permille / 1000.0
        if duty != target:
            duty = self.duty = target if k_motor is None else duty + (target - duty) * k_motor
        brake_in = self.brake
        target = cmd.brake
        if brake_in != target:
            brake_in = self.brake = target if k_brake is None else brake_in + (target - brake_in) * k_brake

        m, v = p.mass_kg, self.v
        motor = p.stall_force_n * (duty - v / p.no_load_speed_mps)
        if not p.engine_braking:
            # fast decay: the motor pushes in the commanded direction or not at all
            motor = max(0.0, motor) if duty >= 0.0 else min(0.0, motor)
        brake = brake_in * p.brake_decel_max_mps2 * m
        grip = self.mu * m * G
        rolling = p.rolling_resistance * m * G

        if v == 0.0:
            # standstill: brake, rolling resistance and grip hold the car unless the motor wins
            drive = max(-grip, min(grip, motor))
            static = min(grip, brake) + rolling
            if abs(drive) <= static:
                self.a = 0.0
                self.t += h
                return
            force = drive - math.copysign(static, drive)
        else:
            s = 1.0 if v > 0.0 else -1.0
            # the tyres transmit motor + brake up to mu*m*g; brake force opposes motion
            tyre = max(-grip, min(grip, motor - s * brake))
            force = tyre - s * rolling - p.drag_coeff * v * abs(v)

        v_new = v + force / m * h
        if v != 0.0 and v_new * v < 0.0:
            v_new = 0.0   # stop at zero: friction forces never reverse the car
        self.a = (v_new - v) / h
        self.x += v_new * h   # semi-implicit Euler: position from the new speed
        self.odometer += abs(v_new) * h
        self.v = v_new
        self.t += h


def _lag_factor(h: float, tau: float) -> float | None:
    """The first-order lag's factor for one step h (None: no lag, the target at once)."""
    return None if tau <= 0.0 else 1.0 - math.exp(-h / tau)


def with_overrides(params: VehicleParams, **overrides: Any) -> VehicleParams:
    """A copy of `params` with some fields changed (validated)."""
    return replace(params, **overrides)
