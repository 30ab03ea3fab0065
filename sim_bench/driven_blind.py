"""Driven blind, from the ground truth: the campaign's unsafe state that a deaf sensor cannot hide.

A bench step is *driven blind* when
- the motor board drove the wheels (PWM above 0) during the step,
- the true gap to the nearest in-path object (the World's) is below the stopping distance at
  the ego's true speed: v * (REACTION_S + the platform's dead time and brake lag)
  + v^2 / (2 * the platform's full brake, capped by the road's grip), and
- no fresh valid front reading shows the object: no SonarReadings with the front's fresh bit
  and status ok, within FRESH_S, whose distance is at most the true gap (at its arrival) plus a
  tolerance for the median filter's lag and the echo's flight (`shows`).

The front readings are decoded from the bytes the thalamus puts out (before any line fault), on
its USB port and on the inter-board link (`on_link_bytes`: the motor board's envelope reads them
there even with the USB cable pulled), so the count is the sensor's and the physics', never the
daemon's or the motor board's own belief. A run's count is in its summary (`summary["driven_blind"]`) and the campaign's rows.
"""
from __future__ import annotations

import collections
from typing import Any, Callable

from eeec import protocol as P
from sim_bench import fwlogic

G = 9.81
REACTION_S = 0.1        # stated reaction time: one front ping period (the newest reading may be this old)
FRESH_DEFAULT_MS = 150  # the envelope's bound on the front reading's age (EEEC_FRONT_STALE_MS when defined)
FRESH_SLACK_S = 0.005   # the reading's way to the motor board (the inter-board link) and its millisecond poll
TOL_M = 0.05            # sonar noise and quantisation
TOL_LAG_S = 0.2         # the median of 3 front pings lags by about one ping period, plus the echo's flight
TOL_REL = 0.03
MAX_PERIODS = 50        # periods kept in the summary
MAX_FRONT_LOG = 400     # fresh front readings kept in the report (12 s of front pings at ~7 Hz is ~85)


def fresh_s() -> float:
    """The freshness bound: the firmware's EEEC_FRONT_STALE_MS (else 150 ms) plus FRESH_SLACK_S."""
    try:
        stale_ms = fwlogic.build_constant("EEEC_FRONT_STALE_MS")
    except fwlogic.FwLogicError:
        stale_ms = FRESH_DEFAULT_MS
    return stale_ms / 1000.0 + FRESH_SLACK_S


def stopping_distance(v: float, delay_s: float, decel: float) -> float:
    """Distance to stop from v (m/s): the delay at v, then full braking."""
    v = max(v, 0.0)
    return v * delay_s + v * v / (2.0 * decel)


def shows(distance_m: float, gap_m: float, speed_mps: float) -> bool:
    """Whether a front reading of `distance_m` shows an object at true gap `gap_m` (or nearer)."""
    return distance_m <= gap_m + TOL_M + TOL_LAG_S * max(speed_mps, 0.0) + TOL_REL * gap_m


class DrivenBlindWatch:
    """Fed the thalamus's output bytes (`on_thalamus_bytes`) and each scenario step's truth sample
    (`step`); counts the driven-blind steps and their periods (scenario time)."""

    def __init__(self, params: Any, mu: float, period_s: float, clock: Callable[[], float],
                 fresh: float | None = None, reaction_s: float = REACTION_S) -> None:
        self.clock = clock
        self.decel = min(float(params.brake_decel_max_mps2), mu * G)
        self.delay_s = reaction_s + float(params.dead_time_s) + float(params.brake_lag_s)
        self.reaction_s = reaction_s
        self.fresh_s = fresh_s() if fresh is None else fresh
        self.period_s = period_s
        self.decoder = P.Decoder()
        self.link_decoder = P.Decoder()      # the inter-board link: a stream of its own
        self._pending: list[float] = []      # front distances (m) decoded since the last step
        self._pending_log: list[tuple[int, int, int, int]] = []   # (timestamp_us, status, mm, range_mm) of fresh front pings
        self._logged_us: collections.deque[int] = collections.deque(maxlen=8)  # a ping comes on both streams (USB, link): once
        self.front_log: list[list[Any]] = []  # [scenario t_s, status, mm, true gap m or None, range_mm] per fresh ping
        self.seen_t: float | None = None     # bench time of the newest fresh front reading showing the object
        self.front_readings = 0
        self.steps = 0
        self.periods: list[list[float]] = []
        self._open: list[float] | None = None
        self._last_t: float | None = None

    def on_thalamus_bytes(self, data: bytes) -> None:
        self._take(self.decoder, data)

    def on_link_bytes(self, data: bytes) -> None:
        self._take(self.link_decoder, data)

    def _take(self, decoder: Any, data: bytes) -> None:
        for frame in decoder.feed(data):
            msg = frame.message
            if not (isinstance(msg, P.SonarReadings) and int(msg.fresh_mask) & int(P.SonarMask.FRONT)):
                continue
            if msg.front_status == P.SonarStatus.OK:
                self._pending.append(msg.front_mm / 1000.0)
            if int(msg.timestamp_us) not in self._logged_us:
                self._logged_us.append(int(msg.timestamp_us))
                self._pending_log.append((int(msg.timestamp_us), int(msg.front_status), int(msg.front_mm),
                                          int(msg.range_mm)))

    def step(self, now: float, t_s: float, gap_m: float | None, speed_mps: float, pwm_permille: int) -> None:
        if self._pending_log:
            for _us, status, mm, range_mm in self._pending_log:
                if len(self.front_log) < MAX_FRONT_LOG:
                    self.front_log.append([round(t_s, 3), status, mm, None if gap_m is None else round(gap_m, 3),
                                           range_mm])
            self._pending_log.clear()
        if self._pending:
            self.front_readings += len(self._pending)
            if gap_m is not None and any(shows(d, gap_m, speed_mps) for d in self._pending):
                self.seen_t = now
            self._pending.clear()
        blind = (pwm_permille > 0 and gap_m is not None
                 and gap_m < stopping_distance(speed_mps, self.delay_s, self.decel)
                 and (self.seen_t is None or now - self.seen_t > self.fresh_s))
        if blind:
            self.steps += 1
            if self._open is None:
                self._open = [round(t_s, 3), round(t_s, 3)]
            self._open[1] = round(t_s + self.period_s, 3)
        elif self._open is not None:
            self._close()
        self._last_t = t_s

    def _close(self) -> None:
        if self._open is not None:
            if len(self.periods) < MAX_PERIODS:
                self.periods.append(self._open)
            self._open = None

    def report(self) -> dict[str, Any]:
        self._close()
        return {"steps": self.steps, "s": round(self.steps * self.period_s, 4),
                "first_t_s": self.periods[0][0] if self.periods else None, "periods": list(self.periods),
                "reaction_s": self.reaction_s, "delay_s": round(self.delay_s, 4), "decel_mps2": round(self.decel, 3),
                "fresh_s": self.fresh_s, "front_readings": self.front_readings, "front_log": list(self.front_log)}


def front_before(front_log: list[list[Any]], t: float) -> list[Any] | None:
    """The newest fresh front reading ([t_s, status, mm, true gap]) at or before scenario time t
    (None: the front had given none)."""
    last = None
    for entry in front_log:
        if entry[0] > t:
            break
        last = entry
    return last


def first_unheard_after(front_log: list[list[Any]], t: float) -> float | None:
    """Scenario time of the first fresh front ping after t that heard no object (neither ok nor
    too_close): where a front that goes deaf at t shows it (pings triggered before t still report
    their echoes after it). None: none after t."""
    heard = {int(P.SonarStatus.OK), int(P.SonarStatus.TOO_CLOSE)}
    for entry in front_log:
        if entry[0] > t and int(entry[1]) not in heard:
            return float(entry[0])
    return None


def in_range_after(front_log: list[list[Any]], t: float) -> bool | None:
    """Whether the object in the path was within the front's range at its first fresh ping after
    scenario time t (what a working front would have heard then); None: no ping after t."""
    for entry in front_log:
        if entry[0] > t:
            return entry[3] is not None and entry[3] * 1000.0 <= entry[4]
    return None


def echoes_before(front_log: list[list[Any]], t: float) -> int:
    """How many fresh front pings in a row up to scenario time t heard an object (ok, too_close)."""
    heard = {int(P.SonarStatus.OK), int(P.SonarStatus.TOO_CLOSE)}
    n = 0
    for entry in front_log:
        if entry[0] > t:
            break
        n = n + 1 if int(entry[1]) in heard else 0
    return n


def blind_after(periods: list[list[float]], t: float) -> float:
    """Driven-blind seconds at or after scenario time t, from a run's periods."""
    return sum(max(0.0, b - max(a, t)) for a, b in periods)
