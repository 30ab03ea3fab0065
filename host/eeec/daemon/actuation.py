"""Actuation: the controller's Command -> what the motor board is told.

The agent speaks in target acceleration; the motor board takes a throttle.
The host closes the speed loop: the target acceleration is integrated into a
target speed, and the throttle is feedforward (target speed / motor constant)
plus PI on the error against the measured wheel speed. A brake request
bypasses the loop (mode brake, or emergency_stop when the controller says
emergency) and resets it, so that driving resumes bumplessly from the speed
the vehicle actually has.
"""
from __future__ import annotations

from dataclasses import dataclass

from eeec.controller import Command

from .config import SpeedLoop

MODE_DRIVE = "drive"
MODE_BRAKE = "brake"
MODE_EMERGENCY = "emergency_stop"
MODE_REARM = "rearm"
STOPPED_MPS = 0.05   # below this the vehicle counts as standing still


@dataclass(frozen=True)
class Actuation:
    """One motor command in board terms (plus the loop's target speed for the log)."""

    mode: str
    throttle_permille: int
    brake_permille: int
    target_speed_mps: float


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


class SpeedController:
    """Target-acceleration integrator + feedforward/PI throttle on measured speed."""

    def __init__(self, cfg: SpeedLoop | None = None) -> None:
        self.cfg = cfg or SpeedLoop()
        self.reset(0.0)

    def reset(self, measured_mps: float) -> None:
        self.target_mps = _clamp(measured_mps, 0.0, self.cfg.max_speed_mps)
        self.integral = 0.0
        self._last_t: float | None = None
        self._resume = False   # next drive tick restarts from the measured speed

    def brake(self, command: Command, measured_mps: float) -> Actuation:
        """A brake tick: the loop holds nothing, so it restarts from the real speed later."""
        self.reset(measured_mps)
        self._resume = True
        mode = MODE_EMERGENCY if command.emergency else MODE_BRAKE
        level = _clamp(command.brake, 0.0, 1.0) if command.brake > 0 else 1.0
        if command.emergency:
            level = 1.0
        permille = max(1, round(level * self.cfg.brake_permille))
        return Actuation(mode, 0, permille, 0.0)

    def drive(self, accel_mps2: float, measured_mps: float, t: float, cap_mps: float | None = None) -> Actuation:
        """`cap_mps`: a speed limit below max_speed_mps for this tick (the daemon's creep)."""
        cfg = self.cfg
        top = cfg.max_speed_mps if cap_mps is None else min(cfg.max_speed_mps, cap_mps)
        if self._resume:
            self.reset(measured_mps)
        dt = 0.0 if self._last_t is None else _clamp(t - self._last_t, 0.0, 0.5)
        self._last_t = t
        self.target_mps = _clamp(self.target_mps + accel_mps2 * dt, 0.0, top)
        # anti-windup: a target far ahead of a vehicle that cannot follow only stores error
        self.target_mps = _clamp(self.target_mps, 0.0, measured_mps + cfg.max_lead_mps)
        if accel_mps2 <= 0.0:
            # not asked to speed up: never drive towards a target above the real speed
            # (a stale target after a stop must not make the vehicle creep on)
            self.target_mps = min(self.target_mps, measured_mps + cfg.hold_tolerance_mps)
            if measured_mps <= STOPPED_MPS:
                self.target_mps = 0.0   # stopped and not asked to move: stay stopped
        error = self.target_mps - measured_mps
        ff = self.target_mps / cfg.motor_mps_per_permille if self.target_mps > 0 else 0.0
        if self.target_mps > 0:
            ff += cfg.deadband_permille
        p = cfg.kp_permille_per_mps * error
        candidate = self.integral + cfg.ki_permille_per_m * error * dt
        candidate = _clamp(candidate, -cfg.integrator_limit_permille, cfg.integrator_limit_permille)
        raw = ff + p + candidate
        lo, hi = cfg.throttle_min_permille, cfg.throttle_max_permille
        # conditional integration: do not integrate further into a saturated output
        if lo < raw < hi or (raw >= hi and error < 0) or (raw <= lo and error > 0):
            self.integral = candidate
        throttle = round(_clamp(ff + p + self.integral, lo, hi))
        if self.target_mps <= 0.0 and measured_mps <= STOPPED_MPS:
            throttle = min(throttle, 0) if lo < 0 else 0
            self.integral = 0.0
        return Actuation(MODE_DRIVE, int(throttle), 0, self.target_mps)

    def actuate(self, command: Command, measured_mps: float, t: float, cap_mps: float | None = None) -> Actuation:
        if command.brake > 0 or command.emergency:
            return self.brake(command, measured_mps)
        return self.drive(command.accel_mps2, measured_mps, t, cap_mps)
