"""`eeec bench`: a scenario's World, the two boards and the real daemon, on one clock.

    result = run_bench(BenchOptions("stationary_hazard_10m", seed=1, out_dir="runs/x"))
    result.summary["collision"]

Each bench step (1 ms) the World steps under the motor board's outputs held
since the previous step (zero-order hold), the boards' sensors are fed (wheel
encoder, sonar echoes), then the boards run and set the outputs for the next
step (`BenchLoop.tick`). The boards are the Python emulations of
`sim_bench.boards` (the firmware's C++ logic through ctypes) or the real
firmware ELFs in simavr (`sim_bench.hil`, --hil).

Two clocks drive that same step:
- virtual time (the default): one thread steps the World, the boards and THE
  daemon's core (`eeec.daemon.core.DaemonCore`, the code `eeec run` wraps) in
  lockstep on the bench's clock, the bytes between them on virtual cables
  (`sim_bench.vlink`); simavr boards run unpaced and are stepped to the bench
  time. The same scenario and seed give byte-identical logs, whatever the load.
- real time (`realtime=True`): the step runs on a 1 kHz wall-clock thread and
  the daemon is a subprocess `eeec run --thalamus <pty> --motor <pty>`, so
  faults such as SIGKILL are real; simavr boards are paced to the wall clock.

The scenario clock starts once the vehicle is under the daemon's control: the
World stands still (the wheel encoder reports the scenario's initial speed)
until the motor board is armed and its throttle has ramped to what the initial
speed needs, so a run starts rolling at its initial speed, as the paper's
tests do, rather than with the boot-time brake.
"""
from __future__ import annotations

import io
import json
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar, Protocol

from eeec import paths
from eeec.daemon.supervisor import IdentityMismatch
from sim_bench import fault_kinds
from sim_bench.fault_kinds import FAULT_KINDS
from sim_bench.rig import BenchError, MotorPins
from sim_bench.scenario import DEFAULT_SCENARIO, Scenario, load_scenario
from sim_bench.sonar import SonarArray, corner_mounts
from sim_bench.summary import TruthSample, TruthStream, summarise
from sim_bench.vehicle import BRAKE as BRAKE_PINS
from sim_bench.world import PRE_DRIVE_CHECK_S, World
from eeec import protocol as P
from eeec.controller_registry import is_eeec, make_controller
from eeec.daemon.config import load_config
from eeec.daemon.core import DaemonCore
from eeec.daemon.run_log import open_run_log
from eeec.mcap_log import export
from eeec.plot import plot_log
from eeec.runlog import RunLogError, read_log
from sim_bench import misconfig
from sim_bench.boards import MotorBoard, ThalamusBoard
from sim_bench.driven_blind import DrivenBlindWatch
from sim_bench.fault_models import ArmedWatch, CommandWatch, SonarFault, watchdog_period_s, watchdog_reset
from sim_bench.hil import HilRig, LockstepHilRig
from sim_bench.misconfig import case
from sim_bench.road_users import lateral_overlap
from sim_bench.vlink import BoardEnd, BoardLink, Cables, LINE_BYTES_PER_S

START_TIMEOUT_S = 20.0                   # daemon start + identify + arm + ramp
LOCKSTEP_START_S = 10.0                  # the same in virtual time (no process start-up to wait for)


# ------------------------------------------------------------------ what a rig is

class Rig(Protocol):
    """Two boards and how the physics talks to them (pty emulations or simavr)."""

    mode: str
    thalamus_path: str
    motor_path: str

    def feed(self, now: float, world: World, encoder_ticks: int, speed_mps: float) -> None:
        """Sensors after the physics step: wheel encoder (count and speed) and sonar echoes.
        Called before `poll` each tick, so the boards run on this tick's sensor values."""

    def poll(self, now: float, world: World) -> MotorPins:
        """Runs the boards up to `now` and returns the motor board's outputs (they drive the
        World until the next tick)."""

    def close_thalamus(self) -> None:
        """Fault: the thalamus's serial device goes away (USB cable pulled)."""

    def reopen_thalamus(self) -> None: ...

    def set_corruption(self, prob_per_byte: float) -> None:
        """Fault: flip a bit in this share of the bytes, both ways on both links."""

    def fault(self, kind: str, value: float, now: float) -> str:
        """Any other fault of `sim_bench.fault_kinds.FAULTS` (BenchError if this rig cannot do it);
        returns what was done, for the bench's event list."""

    def command_timeout_s(self) -> float:
        """The motor firmware's own command timeout."""

    def counters(self) -> dict[str, Any]: ...

    def board_time_s(self) -> float | None:
        """The motor board's own clock if it differs from the wall clock (simavr), else None."""

    def brake_edges(self) -> list[float] | None:
        """Motor board times of brake-on edges, when the rig sees board time (HIL), else None."""

    def close(self) -> None: ...


# ------------------------------------------------------------------ faults

@dataclass(frozen=True)
class Fault:
    """A fault injected at scenario time `at_s`.

    kind: one of `sim_bench.fault_kinds.FAULTS` (its text says what `value` means)."""

    kind: str
    at_s: float
    value: float = 0.0
    when_driving: bool = False   # wait (from at_s) until the motor board is driving, not braking

    KINDS: ClassVar[tuple[str, ...]] = FAULT_KINDS

    def __post_init__(self) -> None:
        fault_kinds.kind(self.kind).check(self.value)

    @property
    def at_power_on(self) -> bool:
        """Injected before the boards boot (not at scenario time `at_s`)."""
        return fault_kinds.kind(self.kind).at_power_on(self.value)


@dataclass
class BenchOptions:
    scenario: "str | pathlib.Path | Scenario" = DEFAULT_SCENARIO   # a name, a TOML path or a Scenario
    seed: int | None = None
    duration_s: float | None = None
    hil: bool = False
    realtime: bool = False                           # wall clock + daemon subprocess (default: lockstep)
    out_dir: str | pathlib.Path | None = None
    faults: list[Fault] = field(default_factory=list)
    daemon_config: str | pathlib.Path | None = None
    agent_config: str | pathlib.Path | None = None  # amygdala config TOML (eeec run --agent-config)
    model: str | pathlib.Path | None = None          # fuzzy model TOML (eeec run --model)
    controller: str = "eeec"                         # eeec run --controller
    daemon_args: list[str] = field(default_factory=list)   # real time only: more `eeec run` arguments
    plots: bool = True
    truth_csv: bool = True                           # write truth.csv (a sweep only needs the summary)
    elves: dict[str, pathlib.Path] | None = None     # HIL: firmware ELFs (default firmware/build)
    harness: pathlib.Path | None = None              # HIL: eeec-avr binary
    period_s: float = 0.001                          # physics tick
    # virtual time: bench time at which the daemon starts (a process started after the boards
    # booted). It sets where the sonar round robin stands when the scenario clock starts; real
    # time has whatever the process start gave (tests/bench_e2e/test_virtual_time.py samples it)
    daemon_start_s: float = 0.0
    motor_start_s: float = 0.0                       # emulated boards: the motor board boots this much later
    # the motor board's safety envelope (issue 21): False = the host alone decides (a bench-only
    # switch, MotorLogic::set_envelope), for the campaign's "envelope off" rows
    envelope: bool = True
    stop_on_collision_s: float | None = 1.0          # end a run this long after a collision
    pre_drive_check: bool = True                     # the front hears the operator's check board at start
    mcap: bool = False                               # also run.mcap (Foxglove): as the run goes, then with truth


@dataclass
class BenchResult:
    summary: dict[str, Any]
    out_dir: pathlib.Path
    log_path: pathlib.Path
    truth_path: pathlib.Path
    plots: list[pathlib.Path]
    truth: list[TruthSample]
    bench_events: list[dict[str, Any]]
    daemon_returncode: int | None
    daemon_stderr: str
    # wall seconds of the run's parts (set-up, the stepping loop, summary/truth/plots): for
    # benchmarks only, never written to a file (the files must not depend on the machine)
    wall_s: dict[str, float] = field(default_factory=dict)


# ------------------------------------------------------------------ one bench step

OVERRUN_S = 0.05   # real time: a physics step this late counts as an overrun (the summary's physics_overruns)
CATCH_UP_STEPS = 100   # real time: a late tick catches up in at most this many steps
STILL_MPS = 0.02   # end_when_stopped_s: the ego counts as standing still below this


def _in_lane(user: Any, world: World) -> bool:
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
                if v < STILL_MPS and all(u.speed_mps == 0.0 for u in world.users if _in_lane(u, world)):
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


# ------------------------------------------------------------------ the emulated boards

class EmulatedRig:
    """The Python board emulations (firmware logic via ctypes): on ptys with stable symlinks
    in real time (`link_dir`), on virtual cables in lockstep (`cables`)."""

    mode = "emulated"

    def __init__(self, world: World, link_dir: pathlib.Path | None = None, seed: int = 0,
                 clock: Callable[[], float] = time.monotonic, cables: Any = None,
                 motor_start_s: float = 0.0, envelope: bool = True) -> None:
        import numpy as np

        # the motor board powers up this long after the thalamus (on the wall clock the two start
        # at whatever moment their processes do; in virtual time at 0 unless a run says otherwise)
        self.motor_start_s = float(motor_start_s)

        world.auto_sonar = False          # the thalamus emulation keeps the firmware's schedule
        rngs = [np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(9, k))) for k in range(2)]
        if cables is not None:
            ports = {role: {"port": BoardEnd(cables, role), "loop_timer": lambda: 0.0}
                     for role in ("motor", "thalamus")}
        else:
            assert link_dir is not None
            link_dir.mkdir(parents=True, exist_ok=True)
            ports = {role: {"link": link_dir / role} for role in ("motor", "thalamus")}
        self.motor = MotorBoard(clock=clock, rng=rngs[0], envelope=envelope, **ports["motor"])
        self.thalamus = ThalamusBoard(world.ping, clock=clock, rng=rngs[1],
                                      no_target_pulse_us=int(round(world.sonars.params.no_target_pulse_ms * 1000)),
                                      **ports["thalamus"])
        # the inter-board cable, both ways: SonarReadings to the motor board, MotorStatus back
        self.board_link = BoardLink()
        self.motor.link1 = self.board_link.end("motor")
        self.thalamus.link1 = self.board_link.end("thalamus")
        self.thalamus_path = self.thalamus.path
        self.motor_path = self.motor.path
        self._lock = threading.Lock()     # fault calls come from the orchestrator thread
        self._seed = seed
        self._pins = MotorPins(BRAKE_PINS, False)
        self._motor_skipped = False
        self._prev_now = 0.0
        # hang_motor / hang_thalamus: bench time the board's watchdog resets it (None: running)
        self.hung_until: dict[str, float | None] = {"motor": None, "thalamus": None}

    def _hung(self, role: str, now: float) -> bool:
        """A hung board's loop does not run (its pins hold); at the watchdog's time it resets."""
        until = self.hung_until[role]
        if until is None:
            return False
        if now < until:
            return True
        self.hung_until[role] = None
        board = self.motor if role == "motor" else self.thalamus
        watchdog_reset(board)
        return False

    def poll(self, now: float, world: World) -> MotorPins:
        with self._lock:
            # a board with nothing due is not polled (EmulatedBoard.due): its outputs hold; one with
            # nothing on its ports (EmulatedBoard.quiet) takes the short poll, which does the same
            hung = self.hung_until
            motor = self.motor
            if hung["motor"] is not None and self._hung("motor", now):
                self._motor_skipped = True     # the loop is stuck: the pins hold what they drove
            elif now < self.motor_start_s:
                pass                       # the motor board has not powered up yet: no output, brake pins
            elif motor.due(now):
                if self._motor_skipped:
                    motor.catch_up(self._prev_now)
                self._motor_skipped = False
                if motor.quiet():
                    motor.poll_quiet(now)
                else:
                    motor.poll(now)
                out = motor.output
                act, armed = motor.actuation, bool(out is not None and out.armed)
                held = self._pins
                # a held output stays the same object (the physics' fast path)
                if armed != held.armed or (act is not held.actuation and act != held.actuation):
                    self._pins = MotorPins(act, armed)
            else:
                self._motor_skipped = True
            self._prev_now = now
            thalamus = self.thalamus
            if hung["thalamus"] is not None and self._hung("thalamus", now):
                pass
            elif thalamus.due(now):
                # the thalamus pings the World as it is after this tick's step
                if thalamus.quiet():
                    thalamus.poll_quiet(now)
                else:
                    thalamus.poll(now)
            return self._pins

    encoder_lost = False

    def feed(self, now: float, world: World, encoder_ticks: int, speed_mps: float) -> None:
        if not self.encoder_lost:
            self.motor.feed_encoder(encoder_ticks)     # thread-safe on the board's own lock

    def close_thalamus(self) -> None:
        with self._lock:
            self.thalamus.disconnect()

    # the board-level injections of sim_bench.fault_kinds this rig does, and the follow-ups
    # (fault_kinds.FaultKind.follow_up) it takes through fault()
    FAULT_INJECTIONS: ClassVar[tuple[str, ...]] = ("reset", "watchdog_reset", "close_motor", "hang", "sonar",
                                                   "encoder_lost")
    FAULT_FOLLOW_UPS: ClassVar[tuple[str, ...]] = ("reopen_motor", "reenumerate_thalamus")

    def fault(self, kind: str, value: float, now: float) -> str:
        with self._lock:
            if kind in self.FAULT_FOLLOW_UPS:
                return getattr(self, "_" + kind)()
            row = fault_kinds.KINDS.get(kind)
            if row is not None and row.injection in self.FAULT_INJECTIONS:
                return getattr(self, "_fault_" + row.injection)(row, value, now)
        raise BenchError(f"fault {kind!r}: not something the emulated rig can do")

    def _board(self, row: fault_kinds.FaultKind) -> Any:
        return self.thalamus if row.board == "thalamus" else self.motor

    def _reboot(self, row: fault_kinds.FaultKind, cause: P.ResetCause) -> str:
        board = self._board(row)
        board.reboot(cause)
        return f"{board.role.name.lower()} board reset ({cause.name.lower()})"

    def _fault_reset(self, row: fault_kinds.FaultKind, value: float, now: float) -> str:
        return self._reboot(row, P.ResetCause.EXTERNAL)

    def _fault_watchdog_reset(self, row: fault_kinds.FaultKind, value: float, now: float) -> str:
        return self._reboot(row, P.ResetCause.WATCHDOG)

    def _fault_close_motor(self, row: fault_kinds.FaultKind, value: float, now: float) -> str:
        self.motor.disconnect()
        return "the motor board's port was closed"

    def _reopen_motor(self) -> str:
        self.motor.reconnect(reboot=True)
        return "the motor board is back (board rebooted)"

    def _reenumerate_thalamus(self) -> str:
        port = self.thalamus.port
        if not hasattr(port, "next_name"):
            raise BenchError("reenumerate_thalamus needs the virtual cables (the lockstep bench)")
        port.next_name = f"{self.thalamus.path}-reenumerated"
        self.thalamus.reconnect(reboot=True)
        return f"the thalamus is back as {self.thalamus.port.cables.names['thalamus']}"

    def _fault_hang(self, row: fault_kinds.FaultKind, value: float, now: float) -> str:
        role = row.board
        period = watchdog_period_s(role)
        self.hung_until[role] = now + period
        return (f"the {role} board's main loop hangs; its watchdog resets it after {period * 1000:.0f} ms "
                f"(pins hold meanwhile)")

    def _fault_sonar(self, row: fault_kinds.FaultKind, value: float, now: float) -> str:
        import numpy as np

        rng = np.random.default_rng(np.random.SeedSequence(self._seed, spawn_key=(13,)))
        max_m = self.thalamus.logic.config_get("sonar_max_range_mm") / 1000.0
        name = row.name[len("sonar_"):]
        share = row.unit == "share"              # ghost, crosstalk: VALUE is the share of pings
        held = self.thalamus.last_model[0] if name == "frozen" else None
        self.thalamus.sense_fault = SonarFault(name, 0, value if share else 0.0, max_m, rng, held=held)
        if name == "frozen" and held is not None:
            what = f"{held.distance_m:.3f} m" if held.distance_m is not None else held.status.name.lower()
            return f"front sonar: frozen at its last reading ({what})"
        return f"front sonar: {name}" + (f" ({value:.0%} of pings)" if share else "")

    def _fault_encoder_lost(self, row: fault_kinds.FaultKind, value: float, now: float) -> str:
        self.encoder_lost = True
        return "the wheel encoder went silent"

    def reopen_thalamus(self) -> None:
        with self._lock:
            self.thalamus.reconnect(reboot=True)

    def set_corruption(self, prob_per_byte: float) -> None:
        with self._lock:
            for b in (self.thalamus, self.motor):
                b.corrupt_tx = b.corrupt_rx = prob_per_byte

    def command_timeout_s(self) -> float:
        return self.motor.logic.config_get("command_timeout_ms") / 1000.0

    def board_time_s(self) -> float | None:
        return None      # the emulations run on the bench clock

    def brake_edges(self) -> list[float] | None:
        return None

    def counters(self) -> dict[str, Any]:
        out = {}
        for name, b in (("thalamus", self.thalamus), ("motor", self.motor)):
            rx = b.rx_counters
            out[name] = {"tx_frames": b.counters.tx_frames, "tx_bytes_corrupted": b.counters.tx_bytes_corrupted,
                         "rx_bytes_corrupted": b.counters.rx_bytes_corrupted, "rx_ok": rx.frames_ok,
                         "rx_crc_errors": rx.crc_errors, "link1_refused": b.link1_refused}
        out["motor"]["envelope_clips"] = dict(sorted(self.motor.envelope_clips.items()))
        out["motor"]["fronts_heard"] = self.motor.fronts_heard
        return out

    def close(self) -> None:
        with self._lock:
            self.motor.close()
            self.thalamus.close()


# ------------------------------------------------------------------ the daemon process (real time)

def daemon_command(thalamus: str, motor: str, log: pathlib.Path, config: str | os.PathLike | None,
                   extra: list[str], agent_config: str | os.PathLike | None = None,
                   model: str | os.PathLike | None = None, controller: str = "eeec") -> list[str]:
    cmd = [sys.executable, "-m", "eeec.cli", "run", "--thalamus", thalamus, "--motor", motor, "--log", str(log)]
    if config:
        cmd += ["--config", str(config)]
    if agent_config:
        cmd += ["--agent-config", str(agent_config)]
    if model:
        cmd += ["--model", str(model)]
    if controller != "eeec":
        cmd += ["--controller", controller]
    return cmd + list(extra)


class DaemonProcess:
    def __init__(self, cmd: list[str], out_dir: pathlib.Path) -> None:
        self.cmd = cmd
        self.stderr_path = out_dir / "daemon.stderr"
        self._err = open(self.stderr_path, "w")
        env = dict(os.environ)
        env.setdefault("PYTHONUNBUFFERED", "1")
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=self._err, env=env)   # our cwd: relative paths mean the same

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def kill(self) -> None:
        if self.alive:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(5)

    def stop(self, timeout: float = 10.0) -> int:
        if self.alive:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self._err.close()
        return self.proc.returncode

    def stderr_text(self) -> str:
        try:
            return self.stderr_path.read_text()
        except OSError:
            return ""


# ------------------------------------------------------------------ the daemon in lockstep

class VirtualClock:
    """The bench's clock in virtual time: whoever is given it reads the bench's `t`."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class LockstepDaemon:
    """THE daemon core (`DaemonCore`, as `eeec run` runs it) on the bench's virtual clock."""

    def __init__(self, opts: BenchOptions, cables: Any, clock: VirtualClock, log_path: pathlib.Path,
                 world: World | None = None) -> None:
        cfg = load_config(opts.daemon_config)
        controller = make_controller(opts.controller, str(opts.model) if opts.model else None, opts.agent_config)
        if getattr(controller, "needs_world", False):
            controller.world = world   # an oracle: the ground truth only the lockstep bench has
        paths = {role: cables.path(role) for role in ("thalamus", "motor")}
        log = open_run_log(log_path, cfg, controller, model=str(opts.model) if opts.model else None,
                           thalamus=paths["thalamus"], motor=paths["motor"], origin_s=0.0, virtual=True,
                           mcap=log_path.with_suffix(".mcap") if opts.mcap else None)
        self.err = io.StringIO()
        self.core = DaemonCore(controller, cfg, {r: (paths[r], cables.factory(r)) for r in paths}, log=log,
                               clock=clock, err=self.err, started=0.0)
        self.alive = True
        self.returncode: int | None = None
        self.cables = cables
        self.next_step = max(0.0, float(opts.daemon_start_s))
        self.running = False      # stepped at least once: from then on, bytes for the host wake it

    IDLE_STEP_S = 0.01    # as `eeec run`: the loop runs when bytes come in, else every 10 ms

    paused_until = float("-inf")

    def pause(self, seconds: float) -> None:
        """As SIGSTOP then SIGCONT `seconds` later: the core does nothing meanwhile, then goes on
        (its clock has jumped; bytes that came in wait for it)."""
        self.paused_until = self.core.now + seconds if self.running else seconds

    def step(self, now: float) -> None:
        """One step of the core (the bench calls it when bytes wait for the host or at next_step)."""
        if not self.alive:
            return
        if now < self.paused_until:
            self.next_step = self.paused_until
            return
        self.running = True
        self.next_step = now + self.IDLE_STEP_S
        try:
            self.core.step(now)
        except IdentityMismatch as exc:
            self.core.refuse(exc)
            self.stop(now)

    def kill(self) -> None:
        """As SIGKILL: nothing more is sent, no brake on the way out; the log keeps its rows."""
        if self.alive:
            self.alive = False
            if self.core.log:
                self.core.log.close()
            self.returncode = -signal.SIGKILL

    def stop(self, now: float) -> int | None:
        if self.alive:
            self.alive = False
            self.core.shutdown(now)
            self.returncode = self.core.exit_code
        return self.returncode

    def stderr_text(self) -> str:
        return self.err.getvalue()


# ------------------------------------------------------------------ orchestration

def _default_out(opts: BenchOptions, sc: Scenario, seed: int) -> pathlib.Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    kind = ("hil" if opts.hil else "emu") + ("-rt" if opts.realtime else "")
    return paths.runs_dir() / f"bench-{sc.name}-s{seed}-{kind}-{stamp}"


def make_rig(opts: BenchOptions, world: World, out: pathlib.Path, seed: int, cables: Any = None,
             clock: Callable[[], float] = time.monotonic) -> Rig:
    if opts.hil:
        if cables is not None:
            return LockstepHilRig(world, cables, elves=opts.elves, harness=opts.harness)
        return HilRig(world, elves=opts.elves, harness=opts.harness, seed=seed)
    return EmulatedRig(world, out / "dev", seed=seed, clock=clock, cables=cables, motor_start_s=opts.motor_start_s,
                       envelope=opts.envelope)


class _SafetyWatch:
    """Counts unsafe steps: the PWM above 0 while the last fresh host command that reached the
    motor board intact (`fault_models.CommandWatch`) is older than its command timeout."""

    SLACK_S = 0.002     # the board notices a timeout at its next millisecond poll

    def __init__(self, cables: Any, clock: Callable[[], float], timeout_s: float) -> None:
        self.commands = CommandWatch(clock)
        cables.watch_board("motor", self.commands)
        self.timeout_s = timeout_s
        self.unsafe_steps = 0
        self.first_unsafe: float | None = None
        self.worst_age_s = 0.0

    def __call__(self, now: float, pins: MotorPins) -> None:
        if pins.actuation.duty_permille <= 0:
            return
        last = self.commands.last_fresh_t
        age = float("inf") if last is None else now - last
        if age > self.timeout_s + self.SLACK_S:
            self.unsafe_steps += 1
            if self.first_unsafe is None:
                self.first_unsafe = now
            self.worst_age_s = max(self.worst_age_s, age if age != float("inf") else -1.0)

    def report(self, started: float | None) -> dict[str, Any]:
        first = None if self.first_unsafe is None else round(self.first_unsafe - (started or 0.0), 4)
        return {"unsafe_steps": self.unsafe_steps, "first_unsafe_s": first,
                "worst_command_age_s": round(self.worst_age_s, 4)}


def _blind_watch(world: World, rig: Rig, cables: Any, clock: Callable[[], float], period_s: float) -> Any:
    """The driven-blind count (`sim_bench.driven_blind`), fed the thalamus's output bytes: its USB
    cable, and the inter-board link when the rig has one in Python (the emulated boards)."""
    watch = DrivenBlindWatch(world.ego.params, world.ego.mu, period_s, clock)
    cables.watch_board_tx("thalamus", watch.on_thalamus_bytes)
    link = getattr(rig, "board_link", None)
    if link is not None:
        link.tx_watch["thalamus"] = watch.on_link_bytes
    return watch


def _monitors(loop: BenchLoop, safety: "_SafetyWatch | None", blind: Any) -> Callable[[float, MotorPins], None]:
    """What sees every bench step's pins: the command-age watch (fault runs) and the driven-blind
    count (every lockstep run, from the step's truth sample)."""
    truth = loop.truth

    def monitor(now: float, pins: MotorPins) -> None:
        if safety is not None:
            safety(now, pins)
        if loop.started is not None and truth:
            s = truth[-1]
            blind.step(now, s.t_s, s.gap_m, s.ego_speed_mps, s.pwm_permille)

    return monitor


class _Events:
    """The bench's own event list (start, faults, collision, end) in scenario time."""

    def __init__(self, loop: BenchLoop, rig: Rig, clock: Callable[[], float]) -> None:
        self.items: list[dict[str, Any]] = []
        self.loop, self.rig, self.clock = loop, rig, clock
        self.t0 = clock()

    def __call__(self, name: str, detail: str = "", **extra: Any) -> None:
        now = self.clock()
        st = self.loop.scenario_time(now)
        board = self.rig.board_time_s()
        if board is not None:
            extra["board_t_s"] = round(board, 6)
        self.items.append({"t_s": round(st if st is not None else -(now - self.t0), 4), "name": name,
                           "detail": detail, **extra})


class _FaultPlan:
    """Injects the faults when their time comes; the same for both clocks."""

    def __init__(self, faults: list[Fault], rig: Rig, daemon: Any, event: _Events, world: World,
                 cables: Any = None, clock: Callable[[], float] = time.monotonic, seed: int = 0,
                 commands: Any = None) -> None:
        self.rig_world = world
        self.rig, self.daemon, self.event, self.cables, self.clock = rig, daemon, event, cables, clock
        self.seed = seed
        self.commands = commands                     # fault_models.CommandWatch: the host's last command_seq
        self.later: list[tuple[float, str]] = []     # (scenario time, follow-up action)
        self.collision_at: float | None = None
        self.injected: list[tuple[str, float]] = []  # (kind, scenario time)
        self.streams: list[Any] = []                 # per-step injectors (rogue host, byte flood)
        self.stream_log: list[tuple[str, Any]] = []  # every one injected, for the run's counters
        self.pending = sorted((f for f in faults if not f.at_power_on), key=lambda f: f.at_s)
        for f in faults:
            if f.at_power_on:                        # before the boards boot: the sensor was bad all along
                self.injected.append((f.kind, 0.0))
                event(f.kind, rig.fault(f.kind, f.value, clock()) + " (from power-on)")

    def due(self, st: float, last: TruthSample | None) -> None:
        while self.pending and st >= self.pending[0].at_s:
            if self.pending[0].when_driving and (last is None or last.brake > 0 or not last.armed) \
                    and st < self.pending[0].at_s + 5.0:
                break        # not yet: the vehicle is braked right now
            f = self.pending.pop(0)
            self.injected.append((f.kind, st))
            if fault_kinds.kind(f.kind).injection in STREAM_INJECTIONS:
                self._stream(f)
                continue
            follow = _inject(f, self.rig, self.daemon, self.event, self.cables, self.clock)
            if follow is not None:
                self.later.append((st + f.value, follow))
        if self.streams:
            now = self.clock()
            self.streams = [x for x in self.streams if x.step(now)]
        for item in [x for x in self.later if st >= x[0]]:
            self.later.remove(item)
            if item[1] == "reopen_thalamus":
                self.rig.reopen_thalamus()
                self.event("reopen_thalamus", "the thalamus is back (new port, board rebooted)")
            else:
                self.event(item[1], self.rig.fault(item[1], 0.0, self.clock()))
        if last is not None and last.collided and self.collision_at is None:
            self.collision_at = last.t_s
            w = self.rig_world
            self.event("collision", f"hit {w.impact_object} at {w.impact_speed or 0.0:.2f} m/s relative speed")

    def _stream(self, f: Fault) -> None:
        if self.cables is None:
            raise BenchError(f"fault {f.kind}: needs the virtual cables (the lockstep bench)")
        now = self.clock()
        until = now + f.value if f.value > 0 else None
        if fault_kinds.kind(f.kind).injection == "rogue_host":
            last = self.commands._seq if self.commands is not None else None
            self.daemon.kill()       # the host's process is the rogue now: the daemon sends nothing more
            rogue = _RogueHost(self.cables, 0 if last is None else last + 1, until)
            self.streams.append(rogue)
            self.stream_log.append((f.kind, rogue))
            self.event(f.kind, f"a rogue host commands DRIVE at 1000 permille at 30 Hz from command_seq "
                               f"{rogue.seq}" + (f" for {f.value:g} s" if until else " to the end"))
        else:
            self.streams.append(_ByteFlood(self.cables, self.seed, now, until))
            self.stream_log.append((f.kind, self.streams[-1]))
            self.event(f.kind, "random bytes at the line's full rate, host->motor"
                       + (f", for {f.value:g} s" if until else ", to the end"))
        self.streams[-1].step(now)

    def stream_report(self) -> list[dict[str, Any]]:
        """What the per-step injectors sent: frames (rogue host, with its first and next command_seq) or bytes."""
        out = []
        for kind, x in self.stream_log:
            if kind == "rogue_host":
                out.append({"kind": kind, "frames": x.sent, "first_seq": x.first_seq, "next_seq": x.seq})
            else:
                out.append({"kind": kind, "bytes": x.sent})
        return out

    def busy(self, last: TruthSample | None) -> bool:
        """Anything for `due` / `collision_over` to look at (most steps: nothing)."""
        return bool(self.pending) or bool(self.later) or bool(self.streams) or (last is not None and last.collided)

    def collision_over(self, last: TruthSample | None, after_s: float | None) -> bool:
        return self.collision_at is not None and after_s is not None and last is not None and \
            last.t_s > self.collision_at + after_s


def _side_sonar_heading(opts: BenchOptions) -> float | None:
    """The side-sonar heading the controller's config declares (None: the paper's sideways sonars)."""
    if not is_eeec(opts.controller):
        return None
    controller = make_controller(opts.controller, str(opts.model) if opts.model else None, opts.agent_config)
    return getattr(controller, "side_sonar_heading_deg", None)


def run_bench(opts: BenchOptions, on_start: Callable[[Any, Any], None] | None = None,
              progress: Callable[[float, float], None] | None = None) -> BenchResult:
    """One run. `on_start(loop_or_physics, daemon)` is called when the scenario clock starts;
    `progress(scenario_s, duration_s)` now and then while it runs (every second of bench time in
    virtual time, twice a second of wall time in real time)."""
    sc = opts.scenario if isinstance(opts.scenario, Scenario) else load_scenario(opts.scenario)
    seed = sc.seed if opts.seed is None else int(opts.seed)
    duration = float(opts.duration_s if opts.duration_s is not None else sc.duration_s)
    out = pathlib.Path(opts.out_dir) if opts.out_dir else _default_out(opts, sc, seed)
    out.mkdir(parents=True, exist_ok=True)
    world = sc.build(seed, auto_sonar=False)
    heading = _side_sonar_heading(opts)
    if heading is not None:
        # the controller's side sonars sit at the front corners, angled off the nose (the agent's
        # intrusion option): the virtual car is built as its config describes it
        world.sonars = SonarArray(world.sonars.params, corner_mounts(heading, world.ego.params.width_m))
    opts = _with_misconfig(opts, out)
    run = _run_realtime if opts.realtime else _run_lockstep
    return run(opts, sc, seed, duration, out, world, on_start, progress)


def _with_misconfig(opts: BenchOptions, out: pathlib.Path) -> BenchOptions:
    """A misconfig fault is a daemon config in force from the start (case VALUE of
    sim_bench.misconfig over the run's own config): written next to the run's files."""
    import dataclasses

    mis = [f for f in opts.faults if fault_kinds.kind(f.kind).injection == "daemon_config"]
    if not mis:
        return opts
    if len(mis) > 1:
        raise BenchError("misconfig: one case per run")
    path = misconfig.write_config(mis[0].value, opts.daemon_config, out / "daemon-misconfig.toml")
    return dataclasses.replace(opts, daemon_config=path)


TRUTH_FULL_RATE_MAX = 20000   # truth samples kept at the full rate; longer runs keep every 10th


def _start_outputs(opts: BenchOptions, sc: Scenario, seed: int, duration: float, out: pathlib.Path,
                   clock: str) -> TruthStream | None:
    """What a killed run leaves behind: summary.json says the run started and did not finish
    (the final one replaces it), truth.csv fills as the run goes (the run log does too)."""
    stub = {"status": "running", "scenario": sc.name, "seed": seed, "clock": clock,
            "note": "the run did not finish: truth.csv and run.csv hold what it had"}
    (out / "summary.json").write_text(json.dumps(stub, indent=2) + "\n")
    if not opts.truth_csv:
        return None
    stride = 10 if duration / opts.period_s > TRUTH_FULL_RATE_MAX else 1
    return TruthStream(out / "truth.csv", stride)


def _run_lockstep(opts: BenchOptions, sc: Scenario, seed: int, duration: float, out: pathlib.Path,
                  world: World, on_start: Callable[[Any, Any], None] | None,
                  progress: Callable[[float, float], None] | None = None) -> BenchResult:
    import gc

    log_path = out / "run.csv"
    clock = VirtualClock()
    cables = Cables(seed, clock=clock)
    rig = make_rig(opts, world, out, seed, cables=cables, clock=clock)
    loop = BenchLoop(world, rig, duration, pre_drive_check=opts.pre_drive_check)
    daemon: LockstepDaemon | None = None
    event = _Events(loop, rig, clock)
    stream = _start_outputs(opts, sc, seed, duration, out, "virtual")
    # the loop allocates a truth sample, states and frames per step and makes no reference
    # cycles: the cyclic collector's passes over a growing truth list cost a quarter of the run
    gc_was_enabled = gc.isenabled()
    gc.disable()
    watch: _SafetyWatch | None = None     # set before the try: a failing daemon start must show its own error
    faults: _FaultPlan | None = None
    k = 0
    t_loop0 = time.perf_counter()
    try:
        watch = _SafetyWatch(cables, clock, rig.command_timeout_s()) if opts.faults else None
        blind = _blind_watch(world, rig, cables, clock, opts.period_s)
        if rig.mode == "hil":
            armed = ArmedWatch()
            cables.watch_board_tx("motor", armed)
            loop.armed_hint = armed.is_armed
        loop.monitor = _monitors(loop, watch, blind)
        faults = _FaultPlan(opts.faults, rig, None, event, world, cables, clock, seed=seed,
                            commands=watch.commands if watch is not None else None)
        daemon = LockstepDaemon(opts, cables, clock, log_path, world)
        faults.daemon = daemon
        period = opts.period_s
        started_logged = False
        tick, host_pending = loop.tick, cables.host_pending
        t_loop0 = time.perf_counter()
        while not loop.done:
            # integer steps: the bench time is k * period exactly, never a drifting sum
            now = k * period
            clock.t = now
            tick(now, period if k else 0.0)
            if now >= daemon.next_step or (daemon.running and host_pending()):
                daemon.step(now)
            k += 1
            if k % 1000 == 0:
                if stream is not None:
                    stream.write_new(loop.truth)
                if progress is not None and loop.started is not None:
                    progress(now - loop.started, duration)
            if loop.started is None:
                if now > LOCKSTEP_START_S or not daemon.alive:
                    raise BenchError(f"the daemon did not arm the motor board within {LOCKSTEP_START_S:g} s "
                                     f"of bench time:\n{daemon.stderr_text()[-2000:]}")
                continue
            if not started_logged:
                started_logged = True
                event("start", f"{rig.mode} boards, virtual time, armed after {loop.started:.3f} s")
                if on_start is not None:
                    on_start(loop, daemon)
            last = loop.truth[-1] if loop.truth else None
            if faults.busy(last):
                faults.due(now - loop.started, last)
                if faults.collision_over(last, opts.stop_on_collision_s):
                    break
        event("end", f"scenario time {loop.scenario_time(clock()) or 0:.2f} s")
    finally:
        if gc_was_enabled:
            gc.enable()
        t_loop1 = time.perf_counter()
        if stream is not None:
            stream.write_new(loop.truth)     # kept even if the run raised
        rc = daemon.stop(clock()) if daemon is not None else None
        counters, command_timeout, brake_edges = rig.counters(), rig.command_timeout_s(), rig.brake_edges()
        if opts.faults:
            counters["wire"] = cables.wire_counts()
        if watch is not None:
            counters["safety_watch"] = watch.report(loop.started)
        if faults is not None and faults.stream_log:
            counters["fault_streams"] = faults.stream_report()
        rig.close()
    result = _finish(opts, sc, seed, out, log_path, world, loop.samples(), loop.started, rig.mode, "virtual",
                     event.items, stream,
                     counters, command_timeout, brake_edges, rc, daemon.stderr_text() if daemon else "", 0,
                     driven_blind=blind.report())
    result.wall_s = {"loop": t_loop1 - t_loop0, "finish": time.perf_counter() - t_loop1, "bench_s": k * opts.period_s}
    return result


def _run_realtime(opts: BenchOptions, sc: Scenario, seed: int, duration: float, out: pathlib.Path,
                  world: World, on_start: Callable[[Any, Any], None] | None,
                  progress: Callable[[float, float], None] | None = None) -> BenchResult:
    import gc

    # a full collection now rather than one that stalls the 1 kHz physics thread later (the
    # garbage of earlier runs in this process: a lockstep run's truth list is 60,000 objects)
    gc.collect()
    log_path = out / "run.csv"
    rig = make_rig(opts, world, out, seed)
    physics = Physics(world, rig, duration, opts.period_s, pre_drive_check=opts.pre_drive_check)
    daemon: DaemonProcess | None = None
    event = _Events(physics.loop, rig, time.monotonic)
    stream = _start_outputs(opts, sc, seed, duration, out, "real")
    try:
        physics.start()
        daemon = DaemonProcess(daemon_command(rig.thalamus_path, rig.motor_path, log_path, opts.daemon_config,
                                              opts.daemon_args + (["--mcap", str(log_path.with_suffix(".mcap"))]
                                                                  if opts.mcap else []),
                                              opts.agent_config, opts.model, opts.controller),
                               out)
        deadline = time.monotonic() + START_TIMEOUT_S
        while physics.started_wall is None:
            if physics.error is not None:
                raise BenchError(f"bench physics failed: {physics.error!r}") from physics.error
            if not daemon.alive:
                raise BenchError(f"the daemon exited ({daemon.proc.returncode}) before the vehicle was armed:\n"
                                 f"{daemon.stderr_text()[-2000:]}")
            if time.monotonic() > deadline:
                raise BenchError(f"the daemon did not arm the motor board within {START_TIMEOUT_S:g} s:\n"
                                 f"{daemon.stderr_text()[-2000:]}")
            time.sleep(0.01)
        event("start", f"{rig.mode} boards, real time, armed after {physics.started_wall - event.t0:.2f} s")
        if on_start is not None:
            on_start(physics, daemon)
        faults = _FaultPlan(opts.faults, rig, daemon, event, world, seed=seed)
        next_flush = time.monotonic()
        while not physics.finished.is_set():
            if time.monotonic() >= next_flush:
                if stream is not None:
                    stream.write_new(physics.loop.truth)
                if progress is not None:
                    progress(physics.scenario_time(time.monotonic()) or 0.0, duration)
                next_flush = time.monotonic() + 0.5
            last = physics.last()
            faults.due(physics.scenario_time(time.monotonic()) or 0.0, last)
            if faults.collision_over(last, opts.stop_on_collision_s):
                break
            if physics.error is not None:
                raise BenchError(f"bench physics failed: {physics.error!r}") from physics.error
            time.sleep(0.005)
        event("end", f"scenario time {physics.scenario_time(time.monotonic()) or 0:.2f} s")
    finally:
        if stream is not None:
            stream.write_new(physics.loop.truth)     # kept even if the run raised
        rc = daemon.stop() if daemon is not None else None
        physics.stop_flag.set()
        physics.join(5)
        counters, command_timeout, brake_edges = rig.counters(), rig.command_timeout_s(), rig.brake_edges()
        rig.close()
    return _finish(opts, sc, seed, out, log_path, world, physics.samples(), physics.started_wall, rig.mode,
                   "real",
                   event.items, stream, counters, command_timeout, brake_edges, rc,
                   daemon.stderr_text() if daemon is not None else "", physics.overruns)


def _finish(opts: BenchOptions, sc: Scenario, seed: int, out: pathlib.Path, log_path: pathlib.Path,
            world: World, truth: list[TruthSample], started: float | None, mode: str, clock: str, events: list[dict[str, Any]],
            stream: TruthStream | None, counters: dict[str, Any], command_timeout: float, brake_edges: list[float] | None, rc: int | None,
            err: str, overruns: int, driven_blind: dict[str, Any] | None = None) -> BenchResult:
    """Truth, summary.json and plots, the same for both clocks."""
    truth_path = out / "truth.csv"
    if stream is not None:
        stream.close(truth)
    try:
        log = read_log(log_path)
    except (OSError, RunLogError):
        log = None
    offset = 0.0
    if log is not None and "monotonic_origin_s" in log.meta and started is not None:
        # host_time_s + offset = scenario time
        offset = float(log.meta["monotonic_origin_s"]) - started
    summary = summarise(truth, log, scenario=sc.name, seed=seed, mode=mode, events=events, log_offset_s=offset,
                        impact_speed_mps=world.impact_speed, impact_object=world.impact_object,
                        driven_blind=driven_blind)
    summary["clock"] = clock
    summary["log_offset_s"] = round(offset, 6)
    summary["board_counters"] = counters
    summary["motor_command_timeout_s"] = command_timeout
    if brake_edges is not None:
        summary["brake_edges_board_s"] = brake_edges
    summary["daemon_returncode"] = rc
    summary["physics_overruns"] = overruns
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if opts.mcap and log is not None:
        # the daemon wrote it as the run went; now with the truth, as `eeec export` would
        export(log_path, log_path.with_suffix(".mcap"), truth_path if truth_path.exists() else None,
               truth_offset_s=offset)
    plots: list[pathlib.Path] = []
    if opts.plots and log is not None and log.ticks:
        plots = plot_log(log, out / "plots", title=f"{sc.name} seed {seed} ({mode}, {clock})")
    return BenchResult(summary, out, log_path, truth_path, plots, truth, events, rc, err)


def _inject(f: Fault, rig: Rig, daemon: Any, event: Callable[..., None], cables: Any = None,
            clock: Callable[[], float] = time.monotonic) -> str | None:
    """Injects `f` as its row of `sim_bench.fault_kinds` says; returns the follow-up action due
    `f.value` s later, if any. The plan's own injections are here, the boards' are the rig's."""
    row = fault_kinds.kind(f.kind)
    if row.needs_cables and cables is None:
        raise BenchError(f"fault {row.name}: needs the virtual cables (the lockstep bench)")
    plan = _PLAN_INJECTIONS.get(row.injection)
    if plan is not None:
        plan(row, f.value, rig, daemon, event, cables, clock)
    else:
        event(row.name, rig.fault(row.name, f.value, clock()))
    return row.follow_up if row.follow_up and f.value > 0 else None


def _close_thalamus(row, value, rig, daemon, event, cables, clock) -> None:
    rig.close_thalamus()
    event(row.name, "the thalamus port was closed")


def _pull_thalamus_cable(row, value, rig, daemon, event, cables, clock) -> None:
    rig.close_thalamus()
    event(row.name, "the thalamus's cable was pulled")


def _kill_daemon(row, value, rig, daemon, event, cables, clock) -> None:
    daemon.kill()
    event(row.name, "daemon killed" + (f" (pid {daemon.proc.pid})" if hasattr(daemon, "proc") else ""))


def _pause_daemon(row, value, rig, daemon, event, cables, clock) -> None:
    daemon.pause(value)
    event(row.name, f"daemon stopped for {value:g} s")


def _corrupt_lines(row, value, rig, daemon, event, cables, clock) -> None:
    rig.set_corruption(value)
    event(row.name, f"bit flips in {value:.2%} of the bytes, both ways")


def _lose_bytes(row, value, rig, daemon, event, cables, clock) -> None:
    cables.lose(clock() + value)
    event(row.name, f"every byte lost for {value:g} s, both links, both ways")


def _frame_fault(row, value, rig, daemon, event, cables, clock) -> None:
    cables.set_fault(row.name, value)
    event(row.name, f"{row.name}: {value:.1%}, both links, both ways")


def _daemon_config(row, value, rig, daemon, event, cables, clock) -> None:
    # in force since the start (_with_misconfig); the event only marks it
    event(row.name, f"case {int(value)}: {case(value).name}, in force since the start")


# fault_kinds.PLAN_INJECTIONS -> how; rogue_host and byte_flood are per-step streams (_FaultPlan._stream)
_PLAN_INJECTIONS: dict[str, Callable[..., None]] = {
    "close_thalamus": _close_thalamus, "pull_thalamus_cable": _pull_thalamus_cable, "kill_daemon": _kill_daemon,
    "pause_daemon": _pause_daemon, "corrupt_lines": _corrupt_lines, "lose_bytes": _lose_bytes,
    "frame_fault": _frame_fault, "daemon_config": _daemon_config,
}
STREAM_INJECTIONS = ("rogue_host", "byte_flood")


class _RogueHost:
    """rogue_host: the daemon is gone and a host commands DRIVE at full throttle at 30 Hz on the motor
    cable, with valid, increasing command and frame sequence numbers, whatever the sonar says."""

    PERIOD_S = 1.0 / 30.0

    def __init__(self, cables: Any, start_seq: int, until: float | None) -> None:
        self.cables, self.until = cables, until
        self.seq = self.first_seq = start_seq & 0xFFFF
        self.next_t: float | None = None
        self.sent = 0

    def step(self, now: float) -> bool:
        """Sends what is due; False when it is over."""
        if self.until is not None and now >= self.until:
            return False
        if self.next_t is None or now >= self.next_t:
            wire = self.cables.current("motor")
            if wire is not None and wire.connected:
                msg = P.MotorCommand(command_seq=self.seq, mode=P.MotorMode.DRIVE, throttle_permille=1000,
                                     brake_level=0)
                wire.host_write(P.encode(msg, self.seq & 0xFF))
                self.sent += 1
            self.seq = (self.seq + 1) & 0xFFFF
            self.next_t = now + self.PERIOD_S if self.next_t is None else self.next_t + self.PERIOD_S
        return True


class _ByteFlood:
    """byte_flood: random bytes at the line's full byte rate on the host->motor line (seeded)."""

    def __init__(self, cables: Any, seed: int, start: float, until: float | None) -> None:
        import numpy as np

        self.cables, self.until, self.rate = cables, until, LINE_BYTES_PER_S
        self.rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(17,)))
        self.last = start
        self.owed = 0.0
        self.sent = 0

    def step(self, now: float) -> bool:
        end = now if self.until is None else min(now, self.until)
        self.owed += self.rate * max(0.0, end - self.last)
        self.last = end
        n = int(self.owed)
        if n:
            self.owed -= n
            wire = self.cables.current("motor")
            if wire is not None and wire.connected:
                wire.host_write(self.rng.integers(0, 256, n, dtype="uint8").tobytes())
                self.sent += n
        return self.until is None or now < self.until


def run_seed(base: BenchOptions, seed: int) -> dict[str, Any]:
    """One seed of a sweep: `base` with this seed, in a scratch folder (the row is the result;
    `eeec bench SCENARIO --seed N` reproduces any seed's run byte for byte)."""
    import dataclasses
    import shutil
    import tempfile

    out = pathlib.Path(tempfile.mkdtemp(prefix=f"eeec-sweep-s{seed}-"))
    try:
        opts = dataclasses.replace(base, seed=seed, out_dir=out, plots=False, truth_csv=False)
        return run_bench(opts).summary
    finally:
        shutil.rmtree(out, ignore_errors=True)


def first_after(truth: list[TruthSample], t: float, pred: Callable[[TruthSample], bool]) -> TruthSample | None:
    """The first ground-truth sample at or after scenario time t satisfying pred."""
    for s in truth:
        if s.t_s >= t and pred(s):
            return s
    return None


__all__ = ["BenchOptions", "BenchResult", "BenchError", "Fault", "run_bench", "first_after", "DEFAULT_SCENARIO",
           "BenchLoop", "Physics", "EmulatedRig", "MotorPins", "VirtualClock", "daemon_command"]
