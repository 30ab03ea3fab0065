"""One bench step and the clock that runs it in real time.

Each bench step (1 ms) the World steps under the motor board's outputs held since the previous
step (zero-order hold), the boards' sensors are fed (wheel encoder, sonar echoes), then the
boards run and set the outputs for the next step (`BenchLoop.tick`). The scenario clock starts
once the vehicle is under the daemon's control: the World stands still (the wheel encoder
reports the scenario's initial speed) until the motor board is armed and its throttle has
ramped to what the initial speed needs, so a run starts rolling at its initial speed, as the
paper's tests do, rather than with the boot-time brake. `Physics` is the 1 kHz wall-clock
thread of a real-time run; in virtual time the lockstep loop (sim_bench.bench) calls the step."""
from __future__ import annotations

import threading
import time
from typing import Any, Callable

from sim_bench.rig import MotorPins, Rig
from sim_bench.road_users import lateral_overlap
from sim_bench.summary import TruthSample
from sim_bench.vehicle import BRAKE as BRAKE_PINS
from sim_bench.world import PRE_DRIVE_CHECK_S, World


# ------------------------------------------------------------------ one bench step

OVERRUN_S = 0.05   # real time: a physics step this late counts as an overrun (the summary's physics_overruns)
CATCH_UP_STEPS = 100   # real time: a late tick catches up in at most this many steps
STILL_MPS = 0.02   # end_when_stopped_s: the ego counts as standing still below this


def in_lane(user: Any, world: World) -> bool:
    """Whether a road user is (or may come) in the ego's lane: one that has left it (a cut-out
    leader) cannot end the run's standstill. Absent users (a pedestrian not yet out) count."""
    box = user.box()
    return box is None or lateral_overlap(box, 0.0, world.ego.params.width_m)


class BenchLoop:
    """One bench step, whatever the clock: World -> sensors -> boards, truth recorded.

    `started` is the bench time the scenario clock started (None while held)."""

    def __init__(self, world: World, rig: Rig, duration_s: float, pre_drive_check: bool = True) -> None:
        self.world, self.rig, self.duration_s = world, rig, duration_s
        # the operator's check before driving (world.PRE_DRIVE_CHECK_M): the front hears a board
        # held ahead while the boards start; it is gone when the scenario clock starts
        self._check = pre_drive_check
        self._t0: float | None = None              # the first tick's time (the boards' power-on)
        world.pre_drive_check = pre_drive_check
        self.v0 = world.ego.v
        self.truth: list[TruthSample] = []
        self.started: float | None = None
        self.armed_at: float | None = None
        self.first_armed_at: float | None = None
        self.done = False
        # what the motor board drives until it is next polled: the World steps under the pins
        # held since the previous tick (zero-order hold)
        self.pins = MotorPins(BRAKE_PINS, False)
        self._hold_ticks = 0.0                     # virtual encoder count while the World is held
        self._held_ticks = 0                       # int(_hold_ticks) once the scenario runs
        self._tick_len = world.ego.params.tick_length_m
        self._need_duty = world.ego.params.duty_for_speed(self.v0) * 1000.0 if self.v0 > 0 else 0.0
        # sonar noise before the scenario starts comes from a stream of its own: how long the
        # daemon took to arm (a process start in real time) must not shift the scenario's draws
        import numpy as np

        sc = getattr(world, "scenario", None)
        self._end_still = getattr(sc, "end_when_stopped_s", None)
        self._still_since: float | None = None
        self._scenario_sonar_rng = world.sonar_rng
        world.sonar_rng = np.random.default_rng(int(world.sonar_rng.integers(2**63)))
        self.monitor: Callable[[float, MotorPins], None] | None = None   # sees every step's pins
        # the motor board's own word that it is armed (its MotorStatus), where the pins cannot say:
        # a real ELF holds its brake pin while armed and braking (a creeping start); None: the pins
        self.armed_hint: Callable[[], bool] | None = None

    def scenario_time(self, now: float) -> float | None:
        return None if self.started is None else now - self.started

    def _ready(self, now: float, pins: MotorPins) -> bool:
        if self.first_armed_at is not None and now - self.first_armed_at > 3.0:
            # armed once, 3 s ago, and still not driving at v0: the controller keeps braking at
            # what it sees ahead (an emergency stop disarms the board); start with its brake on
            return True
        if not (pins.armed or (self.armed_hint is not None and self.armed_hint())):
            self.armed_at = None
            return False
        if self.armed_at is None:
            self.armed_at = now
        if self.first_armed_at is None:
            self.first_armed_at = now
        if self.v0 <= 0.01:
            return True
        # rolling at v0 needs this much throttle; the firmware's comfort ramp takes a moment
        return pins.actuation.duty_permille >= 0.9 * self._need_duty or now - self.armed_at > 3.0

    def tick(self, now: float, dt: float) -> None:
        pins = self.pins
        if self.started is not None:
            world = self.world
            ego = world.ego
            prev_v = ego.v
            if dt > 0:
                if world.one_step(dt):
                    world.advance_one(dt, pins.actuation)
                else:
                    world.advance(dt, pins.actuation)
            v = ego.v
            # the sensors first, then the boards: the motor board must not measure a
            # stalled interval against an encoder count from before the stall
            self.rig.feed(now, world, self._held_ticks + ego.encoder_ticks, v)
            gap, lead_v = world.lead()
            closing = v - lead_v if lead_v is not None else 0.0
            ttc = gap / closing if gap is not None and closing > 0.0 and gap > 0.0 else None
            t = world.t
            act = pins.actuation
            self.truth.append(TruthSample(t, ego.x, v, (v - prev_v) / dt if dt > 0 else 0.0, gap, lead_v, ttc,
                                          world.collision_t is not None, act.duty_permille, act.brake,
                                          pins.armed))  # one append: atomic for a reader thread
            if t >= self.duration_s:
                self.done = True
            elif self._end_still is not None:
                if v < STILL_MPS and all(u.speed_mps == 0.0 for u in world.users if in_lane(u, world)):
                    if self._still_since is None:
                        self._still_since = t
                    elif t - self._still_since >= self._end_still:
                        self.done = True   # nothing will move again unless the controller does
                else:
                    self._still_since = None
            self.pins = pins = self.rig.poll(now, world)
            if self.monitor is not None:
                self.monitor(now, pins)
            return
        # held: the vehicle "rolls" at v0 as far as the encoder can tell
        if self._t0 is None:
            self._t0 = now
        self.world.pre_drive_check = self._check and now - self._t0 < PRE_DRIVE_CHECK_S
        self._hold_ticks += self.v0 * dt / self._tick_len
        self.rig.feed(now, self.world, int(self._hold_ticks), self.v0)
        self.pins = pins = self.rig.poll(now, self.world)
        if self.monitor is not None:
            self.monitor(now, pins)
        if self._ready(now, pins):
            self.started = now
            self.world.pre_drive_check = False
            self._held_ticks = int(self._hold_ticks)    # the count the scenario starts from
            self.world.sonar_rng = self._scenario_sonar_rng

    def samples(self) -> list[TruthSample]:
        return list(self.truth)

    def last(self) -> TruthSample | None:
        truth = self.truth
        return truth[-1] if truth else None


class Physics(threading.Thread):
    """The real-time clock: `BenchLoop.tick` at 1 kHz on the wall clock."""

    def __init__(self, world: World, rig: Rig, duration_s: float, period_s: float = 0.001,
                 clock: Callable[[], float] = time.monotonic, pre_drive_check: bool = True) -> None:
        super().__init__(name="eeec-bench-physics", daemon=True)
        self.loop = BenchLoop(world, rig, duration_s, pre_drive_check=pre_drive_check)
        self.world, self.rig, self.period_s, self.clock = world, rig, period_s, clock
        self.finished = threading.Event()
        self.stop_flag = threading.Event()
        self.error: BaseException | None = None
        self.overruns = 0

    @property
    def started_wall(self) -> float | None:
        """Wall time the scenario clock started (None before)."""
        return self.loop.started

    def scenario_time(self, wall: float) -> float | None:
        return self.loop.scenario_time(wall)

    def run(self) -> None:
        nxt = self.clock()
        last = nxt
        try:
            while not self.stop_flag.is_set() and not self.loop.done:
                now = self.clock()
                # a late tick (this thread was descheduled) catches up in steps of about a period:
                # the World and the boards go on together as the plant and the boards' loops would
                # have, so world time stays on the wall clock and no board sees a stall's encoder
                # edges at once (its envelope bounds the speed from edges seen within its 1 ms
                # loop pass). Only absurd stalls are cut short.
                dt = min(now - last, 0.5)
                if now - last > OVERRUN_S:
                    self.overruns += 1
                steps = min(max(1, round(dt / self.period_s)), CATCH_UP_STEPS)
                for k in range(1, steps):
                    self.loop.tick(now - dt * (steps - k) / steps, dt / steps)
                    if self.loop.done:
                        break
                last = now
                if not self.loop.done:
                    self.loop.tick(now, dt / steps)
                nxt += self.period_s
                delay = nxt - self.clock()
                if delay > 0:
                    time.sleep(delay)
                else:
                    nxt = self.clock()
        except BaseException as exc:  # surfaced by the orchestrator
            self.error = exc
        finally:
            self.finished.set()

    def samples(self) -> list[TruthSample]:
        return self.loop.samples()

    def last(self) -> TruthSample | None:
        return self.loop.last()
