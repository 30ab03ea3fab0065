"""The wheel encoder's silence: unknown speed is the worst plausible speed, never 0 m/s.

The ego speed comes from the motor board's odometer. An odometer that stops while the motor
is driven (any level) or while the vehicle rolled unbraked says nothing about the speed: a
standing car and a dead encoder look the same. Then the speed is unknown, and the daemon
takes the worst plausible one: the speed at the last tick or the steady speed of the
throttle applied, whichever is higher (capped at the top speed), so the speed loop does not
wind the throttle up against a reading of 0.

Faults (the daemon stops until the motor board reconnects or reboots):
  - silence for encoder_silence_s after the vehicle last ticked at creep speed or more,
    unbraked and driven above creep throttle (and encoder_min_permille) at some time since the last
    tick (the creep the unknown speed brings cuts the throttle): a moving vehicle driven that hard
    cannot stop ticking without a brake (under less it may roll to a stop on its drag: then
    the speed is unknown, the worst plausible one, but that is no fault);
  - encoder_start_s of throttle at encoder_min_permille or more (summed over brakes in
    between) without a tick: a start from standstill that never turns the wheel.
"""
from __future__ import annotations

import math

from .config import DaemonConfig
from .wire import MotorState


class EncoderWatch:
    def __init__(self, cfg: DaemonConfig) -> None:
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self._odo: float | None = None
        self._tick_t = -math.inf          # host time of the last tick (or since the wheel may turn)
        self._tick_speed = 0.0            # the worst plausible speed since the last tick
        self._last_t: float | None = None
        self._driven_s = 0.0              # time at encoder_min_permille or more since the last tick
        self._peak_permille = 0           # the most throttle applied since the last tick
        self._interval = math.inf         # between the last two ticks (inf: not moving before)
        self.unknown = False
        self.speed_mps = 0.0              # the speed to use (= the estimate unless unknown)

    def update(self, st: MotorState, t_rx: float, estimate_mps: float) -> str:
        """Takes one MotorStatus and the odometer's speed estimate; returns a fault ("" = none)."""
        to, sl, sf = self.cfg.timeouts, self.cfg.speed_loop, self.cfg.safety
        dt = 0.0 if self._last_t is None else max(0.0, t_rx - self._last_t)
        self._last_t = t_rx
        driven = st.applied_permille != 0 and not st.brake_applied
        if self._odo is None or st.odometer_m != self._odo:
            self._interval = t_rx - self._tick_t if self._odo is not None else math.inf
            self._odo, self._tick_t = st.odometer_m, t_rx
            self._tick_speed = abs(estimate_mps)
            self._driven_s = 0.0
            self._peak_permille = 0
            self.unknown = False
            self.speed_mps = estimate_mps
            return ""
        if driven:
            self._peak_permille = max(self._peak_permille, abs(st.applied_permille))
        if driven and abs(st.applied_permille) >= to.encoder_min_permille:
            # summed, not reset by a brake: a start that keeps being braked still has to tick
            self._driven_s += dt
        if st.brake_applied:
            # braking: the speed falls at least at the deceleration counted on
            self._tick_speed = max(0.0, self._tick_speed - sf.brake_decel_mps2 * dt)
        if st.brake_applied or (not driven and self._tick_speed < sf.creep_mps):
            # braked, or standing undriven: no tick is what a stopped wheel gives; the silence
            # of a start is counted from the moment the wheel is driven
            self._tick_t = t_rx
            self.unknown = False
            self.speed_mps = estimate_mps
            return ""
        silent = t_rx - self._tick_t
        # below creep speed ticks come slowly (a ~16 mm tick: 0.3 s at 0.05 m/s): twice the last
        # interval is still "known"; at creep speed or more, encoder_silence_s is all it gets
        allowed = to.encoder_silence_s
        if self._tick_speed < sf.creep_mps and math.isfinite(self._interval):
            allowed = min(max(allowed, 2.0 * self._interval), to.encoder_start_s)
        if silent < allowed and self._driven_s <= to.encoder_start_s:
            self.unknown = False
            self.speed_mps = estimate_mps
            return ""
        self.unknown = True
        plausible = max(self._tick_speed, abs(st.applied_permille) * sl.motor_mps_per_permille, abs(estimate_mps))
        self.speed_mps = min(plausible, sl.max_speed_mps)
        if self._driven_s > to.encoder_start_s:
            return (f"no wheel encoder tick in {self._driven_s * 1000:.0f} ms of throttle at "
                    f"{to.encoder_min_permille} permille or more (now {st.applied_permille})")
        if self._tick_speed >= sf.creep_mps and self._peak_permille > max(to.encoder_min_permille,
                                                                          sf.creep_permille):
            # driven hard enough to keep it rolling: a moving wheel that stops ticking is a fault.
            # Under less throttle the car may have rolled to a stop (drag): unknown, not a fault
            return (f"no wheel encoder tick for {silent * 1000:.0f} ms after {self._tick_speed:.2f} m/s "
                    f"unbraked (applied {st.applied_permille} permille)")
        return ""
