"""The front sonar's evidence, judged per front measurement: unknown means unknown (issue 21).

Every SonarReadings frame repeats the front's last status with its age; a frame whose fresh_mask
has the front bit (and whose front_age says a reading exists) carries a new front measurement.
Freshness is per measurement, not per frame: a measurement is known by its trigger time on the
thalamus's clock (frame time less front_age), so a side frame that repeats a measurement whose own
frame was lost (a corrupted byte) brings it in for the safety checks, taken at its trigger time
(older); the controller's percept still sees only the fresh frames. Side frames never make an old
measurement new.

What a fresh front status says:
  ok, too_close      an echo: an object at that gap (too_close: a gap of 0)
  out_of_range       an echo heard beyond range_mm: nothing within range_mm, and the sensor hears
  no_target          nothing heard (the sensor answered its ~38 ms pulse): alive, but a clear
                     road and a deaf or covered transducer look the same
  no_echo, timeout   the sensor failed: no measurement at all. A working HC-SR04 that hears
                     nothing (a lost echo too) answers its no-target pulse, so the first one is
                     a fault (`failed`): the daemon brakes at once, no grace

`alive` (ok, too_close, out_of_range, no_target) runs the sonar-loss timer and counts toward
re-arming. Whether the sensor hears is the thalamus's judgement, not ours: every frame carries
`front_echo_age_ms`, the time since its front last heard an echo (ok, too_close, out_of_range)
since it powered on. Without one since then, or for `no_echo_creep_s`, the speed is held to
creep. A daemon (re)started after the thalamus therefore knows what was heard before it.

Object permanence: an object tracked by echoes that vanishes into no_echo / no_target /
timeout is not a clear road unless it could have left the beam: only from within
`vanish_leave_m` (what it moves away in one front-ping interval) of the range's edge. With its
opening speed known (its last two echoes, 20-300 ms apart), the edge is what it can have opened
by the next report (`vanish_opening_m`): an object seen closing in cannot have left by the range
however near the edge it was. From nearer (a deaf or covered transducer) its gap is
dead-reckoned with the motor board's odometer (a stationary object: the worst case for one that
was ahead) until an echo or an out_of_range says otherwise, and the daemon brakes when it
reaches the stopping distance. The motor board's envelope judges the same edge.

A repeated reading is not news: from `frozen_reckon_pings` fresh pings in a row at the same
millimetre on (the motor board's EEEC_FROZEN_PINGS), the gap is dead-reckoned with the odometer
from the first of them, as for a vanished object, until the value changes (the thalamus's median
repeats a value now and then; a frozen sensor or filter forever). A reading that contradicts
odometry is a fault: the same distance to the millimetre over `frozen_pings` fresh pings while the
odometer moved `frozen_travel_m` (real echoes carry millimetres of noise).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .config import SafetyCfg
from .wire import Sonar

# two frames whose front trigger times are this close carry the same measurement (ages are whole
# milliseconds; front pings are >= 60 ms apart)
SAME_TRIGGER_S = 0.020

# the vanish edge from an object's opening speed, as the motor board's envelope computes it
# (vanish_opening_mm; tests/daemon/test_front_watch.py checks they agree with board_config.h):
VANISH_WINDOW_S = 0.250       # to the next front report: EEEC_FRONT_STALE_MS + EEEC_MEDIAN_LAG_MS
VANISH_ACCEL_MPS2 = 5.0       # it may speed up as the platform can: EEEC_DRIVE_ACCEL_MM_S2
VANISH_NOISE_M = 0.050        # one reading's noise: EEEC_VANISH_NOISE_MM
OPENING_DT_S = (0.020, 0.300)  # two echoes this far apart give its opening speed (2 x EEEC_FRONT_STALE_MS)


def vanish_opening_m(cfg: SafetyCfg, opening_mps: float) -> float:
    """The most a tracked object's gap can have grown by the next front report, given its opening
    speed (< 0: closing in): opening x W + what it gains speeding up at the platform's largest
    acceleration over W + one reading's noise, never more than `vanish_leave_m`. Negative when even
    that closes in."""
    w = VANISH_WINDOW_S
    grown = opening_mps * w + VANISH_ACCEL_MPS2 * w * w / 2.0 + VANISH_NOISE_M
    return min(grown, cfg.vanish_leave_m)


ECHO = frozenset({"ok", "too_close"})
HEARD = ECHO | {"out_of_range"}
ALIVE = HEARD | {"no_target"}


@dataclass(frozen=True)
class Track:
    gap_m: float          # at the last echo
    odometer_m: float     # the odometer then
    vanished: bool = False


class FrontWatch:
    def __init__(self, cfg: SafetyCfg) -> None:
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        """The thalamus (re)connected or rebooted: nothing it said before counts."""
        self.last_alive_t = -math.inf     # host time of the newest fresh alive front measurement
        self.echo_age_s: float | None = None     # the newest frame's front_echo_age (None: none heard)
        self.echo_rx_t = -math.inf               # host time that frame arrived
        self.alive_pings = 0              # consecutive fresh alive front measurements
        self.trigger_t: float | None = None   # board-clock trigger time of the newest measurement taken
        self._taken: tuple[str, float] | None = None   # its status and distance
        self.range_m = 0.0
        self.track: Track | None = None
        self._echo: tuple[float, float] | None = None    # trigger time and gap of the newest measurement if ok
        self.opening_mps: float | None = None     # the tracked object's opening speed at its newest echo
        self._same_mm: int | None = None
        self._same_count = 0
        self._same_odo = 0.0
        self._same_gap = 0.0                     # the gap at the first of the run
        self.fault = ""                   # why the front contradicts odometry ("" = it does not)
        self.failed = ""                  # the newest front measurement's status if it failed (no_echo/timeout)

    # ------------------------------------------------------------------ per frame
    def frame(self, s: Sonar, t_rx: float, odometer_m: float | None, board_t: float | None = None,
              ego_mps: float = 0.0) -> bool:
        """Takes one frame (board_t: its time on the thalamus's clock, default t_rx); True if it
        was a fresh front frame (the percept's front measurement)."""
        # every frame, side frames too, carries the thalamus's own memory of the front's echoes
        self.echo_age_s, self.echo_rx_t = s.front_echo_age_s, t_rx
        if s.front_age_s is None:
            return False              # no front measurement since the thalamus booted
        trigger = (t_rx if board_t is None else board_t) - s.front_age_s
        last = self.trigger_t
        if last is not None and trigger - last <= SAME_TRIGGER_S and \
                (not s.front_fresh or (s.front_status, s.front_m) == self._taken):
            return False              # a measurement already taken (a side frame, a duplicated frame)
        self._taken = (s.front_status, s.front_m)
        self.trigger_t = trigger
        # a measurement whose own frame was lost: taken at its trigger time, its gap less what
        # the ego closed since
        t = t_rx if s.front_fresh else t_rx - s.front_age_s
        lag_m = 0.0 if s.front_fresh else max(0.0, ego_mps) * s.front_age_s
        self.range_m = s.range_m
        status = s.front_status
        self.failed = "" if status in ALIVE else status
        if status not in ECHO:
            self._echo = None
        if status not in ALIVE:
            self.alive_pings = 0
            self._same_mm = None      # a failed ping ends a run of the same reading
            self._vanish(odometer_m)
            return s.front_fresh
        self.alive_pings += 1
        self.last_alive_t = max(self.last_alive_t, t)
        if status in ECHO:
            gap = max(0.0, s.front_m - lag_m) if status == "ok" else 0.0
            # the object's opening speed from the previous measurement, if that read ok too (the
            # thalamus's trigger times: no host jitter)
            prev, since = self._echo, None
            if prev is not None:
                since = trigger - prev[0]
            ok_dt = since is not None and OPENING_DT_S[0] <= since <= OPENING_DT_S[1]
            self.opening_mps = (gap - prev[1]) / since if status == "ok" and ok_dt else None
            self._echo = (trigger, gap) if status == "ok" else None
            if odometer_m is not None:
                self.track = Track(gap, odometer_m)
                self._check_frozen(gap, odometer_m)
                if self._same_count >= self.cfg.frozen_reckon_pings and odometer_m != self._same_odo:
                    # a repeated reading while the car moved is not trusted: dead-reckoned from the
                    # first of the run (at rest a still scene repeats itself: nothing contradicts it)
                    self.track = Track(self._same_gap, self._same_odo, vanished=True)
        elif status == "out_of_range":
            self.track = None         # an echo from beyond range: the object is gone
            self._same_mm = None
        else:
            self._same_mm = None
            self._vanish(odometer_m)
        return s.front_fresh

    def _vanish(self, odometer_m: float | None) -> None:
        tr = self.track
        if tr is None or tr.vanished:
            return
        if self.opening_mps is not None:
            # what it can have opened by the next report: closing in, it cannot have left by the range
            leaves = tr.gap_m + vanish_opening_m(self.cfg, self.opening_mps) > self.range_m
        else:
            gap = tr.gap_m if odometer_m is None else max(0.0, tr.gap_m - (odometer_m - tr.odometer_m))
            leaves = gap + self.cfg.vanish_leave_m > self.range_m
        if leaves:
            self.track = None         # near the range's edge: it may have left the beam
        else:
            self.track = Track(tr.gap_m, tr.odometer_m, vanished=True)

    def _check_frozen(self, gap_m: float, odometer_m: float) -> None:
        mm = round(gap_m * 1000.0)
        if mm != self._same_mm:
            self._same_mm, self._same_count, self._same_odo, self._same_gap = mm, 1, odometer_m, gap_m
            if self.fault:
                self.fault = ""       # the reading moves again
            return
        self._same_count += 1
        moved = odometer_m - self._same_odo
        if self._same_count >= self.cfg.frozen_pings and moved >= self.cfg.frozen_travel_m and not self.fault:
            self.fault = (f"front reads {mm} mm over {self._same_count} pings while the odometer moved "
                          f"{moved:.2f} m")

    # ------------------------------------------------------------------ what it means
    def dead_reckoned_gap(self, odometer_m: float | None) -> float | None:
        """The gap to a vanished object from odometry (None: no vanished object, or no odometer)."""
        tr = self.track
        if tr is None or not tr.vanished or odometer_m is None:
            return None
        return max(0.0, tr.gap_m - (odometer_m - tr.odometer_m))

    def deaf_for(self, now: float) -> float:
        """Seconds since the thalamus's front last heard an echo, by its newest frame and our
        clock since (inf: none since the thalamus powered on, or no frame since reset())."""
        if self.echo_age_s is None:
            return math.inf
        return self.echo_age_s + max(0.0, now - self.echo_rx_t)

    def creep_reason(self, now: float, top_speed_mps: float) -> str:
        """Why the speed must be held to creep now ("" = it need not)."""
        deaf = self.deaf_for(now)
        if deaf == math.inf:
            return "no echo heard since the thalamus powered on"
        if deaf > self.cfg.no_echo_creep_s:
            return f"no echo heard for {deaf * 1000:.0f} ms"
        need = self.cfg.stopping_distance_m(top_speed_mps)
        if self.range_m < need:
            return f"range_mm {self.range_m * 1000:.0f} is shorter than the stopping distance {need * 1000:.0f} mm"
        return ""
