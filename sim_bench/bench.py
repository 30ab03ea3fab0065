"""`eeec bench`: a scenario's World, two boards on ptys, and the real daemon, in real time.

    result = run_bench(BenchOptions("stationary_hazard_10m", seed=1, out_dir="runs/x"))
    result.summary["collision"]

One physics thread ticks at 1 kHz: the World steps under the motor board's
outputs held since the previous tick, feeds the boards' sensors (wheel encoder,
sonar echoes), then the boards run and set the outputs for the next step (the
order of `sim_bench.boards.PtyBench.tick`). The boards
are either the Python emulations of `sim_bench.boards` (pty mode: the firmware's
C++ logic through ctypes) or the real firmware ELFs in simavr
(`sim_bench.hil`, --hil). Either way the daemon is THE daemon: a subprocess
`eeec run --thalamus <pty> --motor <pty> --log ...`, so faults such as SIGKILL
are real.

The scenario clock starts once the vehicle is under the daemon's control: the
World stands still (the wheel encoder reports the scenario's initial speed)
until the motor board is armed and its throttle has ramped to what the initial
speed needs, so a run starts rolling at its initial speed, as the paper's
tests do, rather than with the boot-time brake.
"""
from __future__ import annotations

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

from sim_bench.cli import DEFAULT_SCENARIO, FAULT_KINDS  # the embedded default, fault names
from sim_bench.scenario import Scenario, load_scenario
from sim_bench.summary import TruthSample, summarise, write_truth
from sim_bench.vehicle import BRAKE as BRAKE_PINS, Actuation
from sim_bench.world import World

REPO = pathlib.Path(__file__).resolve().parents[1]
START_TIMEOUT_S = 20.0                   # daemon start + identify + arm + ramp


class BenchError(RuntimeError):
    """The bench could not run (daemon never armed, a board died, ...)."""


# ------------------------------------------------------------------ what a rig is

@dataclass(frozen=True)
class MotorPins:
    actuation: Actuation      # what the physics gets
    armed: bool               # the board is out of failsafe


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

    kind: close_thalamus (reopen after `value` s if > 0), sigkill_daemon,
          corrupt (bit flips with probability `value` per byte from then on)."""

    kind: str
    at_s: float
    value: float = 0.0
    when_driving: bool = False   # wait (from at_s) until the motor board is driving, not braking

    KINDS: ClassVar[tuple[str, ...]] = FAULT_KINDS

    def __post_init__(self) -> None:
        if self.kind not in self.KINDS:
            raise ValueError(f"fault kind {self.kind!r}: must be one of {', '.join(self.KINDS)}")


@dataclass
class BenchOptions:
    scenario: str | pathlib.Path = DEFAULT_SCENARIO
    seed: int | None = None
    duration_s: float | None = None
    hil: bool = False
    out_dir: str | pathlib.Path | None = None
    faults: list[Fault] = field(default_factory=list)
    daemon_config: str | pathlib.Path | None = None
    agent_config: str | pathlib.Path | None = None  # amygdala config TOML (eeec run --agent-config)
    daemon_args: list[str] = field(default_factory=list)
    plots: bool = True
    elves: dict[str, pathlib.Path] | None = None     # HIL: firmware ELFs (default firmware/build)
    harness: pathlib.Path | None = None              # HIL: eeec-avr binary
    period_s: float = 0.001                          # physics tick
    stop_on_collision_s: float | None = 1.0          # end a run this long after a collision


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


# ------------------------------------------------------------------ the physics loop

class Physics(threading.Thread):
    """Real-time loop: boards -> World -> sensors, ground truth recorded each tick."""

    def __init__(self, world: World, rig: Rig, duration_s: float, period_s: float = 0.001,
                 clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__(name="eeec-bench-physics", daemon=True)
        self.world, self.rig, self.duration_s, self.period_s, self.clock = world, rig, duration_s, period_s, clock
        self.v0 = world.ego.v
        self.truth: list[TruthSample] = []
        self.started_wall: float | None = None    # wall time the scenario clock started
        self.armed_wall: float | None = None
        self.finished = threading.Event()
        self.stop_flag = threading.Event()
        self.error: BaseException | None = None
        self.overruns = 0
        self.lock = threading.Lock()
        self._hold_ticks = 0.0                     # virtual encoder count while the World is held
        self._tick_len = world.ego.params.tick_length_m
        self._need_duty = world.ego.params.duty_for_speed(self.v0) * 1000.0 if self.v0 > 0 else 0.0

    # scenario time of a wall instant (None before the start)
    def scenario_time(self, wall: float) -> float | None:
        return None if self.started_wall is None else wall - self.started_wall

    def _ready(self, now: float, pins: MotorPins) -> bool:
        if not pins.armed:
            self.armed_wall = None
            return False
        if self.armed_wall is None:
            self.armed_wall = now
        if self.v0 <= 0.01:
            return True
        duty = pins.actuation.duty_permille
        # rolling at v0 needs this much throttle; the firmware's comfort ramp takes a moment
        return duty >= 0.9 * self._need_duty or now - self.armed_wall > 3.0

    def run(self) -> None:
        nxt = self.clock()
        last = nxt
        # what the motor board drives until it is next polled: the World steps under the pins
        # held since the previous tick (zero-order hold, as PtyBench.tick does)
        pins = MotorPins(BRAKE_PINS, False)
        try:
            while not self.stop_flag.is_set():
                now = self.clock()
                # a late tick steps the whole gap (the boards held their outputs meanwhile), so
                # world time stays on the wall clock; only absurd stalls are cut short
                dt = min(now - last, 0.5)
                if now - last > 0.05:
                    self.overruns += 1
                last = now
                if self.started_wall is not None:
                    prev_v = self.world.ego.v
                    st = self.world.step(dt, pins.actuation) if dt > 0 else self.world.state
                    ticks = int(self._hold_ticks) + st.ego.encoder_ticks
                    # the sensors first, then the boards: the motor board must not measure a
                    # stalled interval against an encoder count from before the stall
                    self.rig.feed(now, self.world, ticks, st.ego.speed_mps)
                    accel = (st.ego.speed_mps - prev_v) / dt if dt > 0 else 0.0
                    with self.lock:
                        self.truth.append(TruthSample(
                            st.t, st.ego.position_m, st.ego.speed_mps, accel, st.gap_m, st.lead_speed_mps,
                            st.ttc_s, st.collided, pins.actuation.duty_permille, pins.actuation.brake, pins.armed))
                    if st.t >= self.duration_s:
                        break
                else:
                    # held: the vehicle "rolls" at v0 as far as the encoder can tell
                    self._hold_ticks += self.v0 * dt / self._tick_len
                    self.rig.feed(now, self.world, int(self._hold_ticks), self.v0)
                pins = self.rig.poll(now, self.world)
                if self.started_wall is None and self._ready(now, pins):
                    self.started_wall = now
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
        with self.lock:
            return list(self.truth)

    def last(self) -> TruthSample | None:
        with self.lock:
            return self.truth[-1] if self.truth else None


# ------------------------------------------------------------------ the pty rig

class PtyRig:
    """The Python board emulations (firmware logic via ctypes) on ptys with stable symlinks."""

    mode = "pty"

    def __init__(self, world: World, link_dir: pathlib.Path, seed: int = 0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        import numpy as np

        from sim_bench.boards import MotorBoard, ThalamusBoard

        world.auto_sonar = False          # the thalamus emulation keeps the firmware's schedule
        rngs = [np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(9, k))) for k in range(2)]
        link_dir.mkdir(parents=True, exist_ok=True)
        self.motor = MotorBoard(link=link_dir / "motor", clock=clock, rng=rngs[0])
        self.thalamus = ThalamusBoard(world.ping, link=link_dir / "thalamus", clock=clock, rng=rngs[1])
        self.thalamus_path = self.thalamus.path
        self.motor_path = self.motor.path
        self._lock = threading.Lock()     # fault calls come from the orchestrator thread

    def poll(self, now: float, world: World) -> MotorPins:
        with self._lock:
            self.motor.poll(now)
            # the thalamus pings the World as it is after this tick's step
            self.thalamus.poll(now)
            out = self.motor.output
            return MotorPins(self.motor.actuation, bool(out is not None and out.armed))

    def feed(self, now: float, world: World, encoder_ticks: int, speed_mps: float) -> None:
        with self._lock:
            self.motor.feed_encoder(encoder_ticks)

    def close_thalamus(self) -> None:
        with self._lock:
            self.thalamus.disconnect()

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
        return None      # the emulations run on the wall clock

    def brake_edges(self) -> list[float] | None:
        return None

    def counters(self) -> dict[str, Any]:
        out = {}
        for name, b in (("thalamus", self.thalamus), ("motor", self.motor)):
            rx = b.rx_counters
            out[name] = {"tx_frames": b.counters.tx_frames, "tx_bytes_corrupted": b.counters.tx_bytes_corrupted,
                         "rx_bytes_corrupted": b.counters.rx_bytes_corrupted, "rx_ok": rx.frames_ok,
                         "rx_crc_errors": rx.crc_errors}
        return out

    def close(self) -> None:
        with self._lock:
            self.motor.close()
            self.thalamus.close()


# ------------------------------------------------------------------ the daemon process

def daemon_command(thalamus: str, motor: str, log: pathlib.Path, config: str | os.PathLike | None,
                   extra: list[str], agent_config: str | os.PathLike | None = None) -> list[str]:
    cmd = [sys.executable, "-m", "eeec.cli", "run", "--thalamus", thalamus, "--motor", motor, "--log", str(log)]
    if config:
        cmd += ["--config", str(config)]
    if agent_config:
        cmd += ["--agent-config", str(agent_config)]
    return cmd + list(extra)


class DaemonProcess:
    def __init__(self, cmd: list[str], out_dir: pathlib.Path) -> None:
        self.cmd = cmd
        self.stderr_path = out_dir / "daemon.stderr"
        self._err = open(self.stderr_path, "w")
        env = dict(os.environ)
        env.setdefault("PYTHONUNBUFFERED", "1")
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=self._err, env=env, cwd=str(REPO))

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


# ------------------------------------------------------------------ orchestration

def _default_out(opts: BenchOptions, sc: Scenario, seed: int) -> pathlib.Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return REPO / "runs" / f"bench-{sc.name}-s{seed}-{'hil' if opts.hil else 'pty'}-{stamp}"


def make_rig(opts: BenchOptions, world: World, out: pathlib.Path, seed: int) -> Rig:
    if opts.hil:
        from sim_bench.hil import HilRig

        return HilRig(world, elves=opts.elves, harness=opts.harness, seed=seed)
    return PtyRig(world, out / "dev", seed=seed)


def run_bench(opts: BenchOptions, on_start: Callable[[Physics, DaemonProcess], None] | None = None) -> BenchResult:
    sc = load_scenario(opts.scenario)
    seed = sc.seed if opts.seed is None else int(opts.seed)
    duration = float(opts.duration_s if opts.duration_s is not None else sc.duration_s)
    out = pathlib.Path(opts.out_dir) if opts.out_dir else _default_out(opts, sc, seed)
    out.mkdir(parents=True, exist_ok=True)
    log_path = out / "run.csv"
    world = sc.build(seed, auto_sonar=False)
    events: list[dict[str, Any]] = []
    rig = make_rig(opts, world, out, seed)
    physics = Physics(world, rig, duration, opts.period_s)
    daemon: DaemonProcess | None = None
    t_wall0 = time.monotonic()

    def event(name: str, detail: str = "", **extra: Any) -> None:
        now = time.monotonic()
        st = physics.scenario_time(now)
        board = rig.board_time_s()
        if board is not None:
            extra["board_t_s"] = round(board, 6)
        events.append({"t_s": round(st if st is not None else -(now - t_wall0), 4), "name": name,
                       "detail": detail, **extra})

    try:
        physics.start()
        daemon = DaemonProcess(daemon_command(rig.thalamus_path, rig.motor_path, log_path, opts.daemon_config,
                                              opts.daemon_args, opts.agent_config), out)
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
        event("start", f"{rig.mode} mode, armed after {physics.started_wall - t_wall0:.2f} s")
        if on_start is not None:
            on_start(physics, daemon)
        pending = sorted(opts.faults, key=lambda f: f.at_s)
        reopen_at: float | None = None
        collision_at: float | None = None
        while not physics.finished.is_set():
            now = time.monotonic()
            st = physics.scenario_time(now) or 0.0
            while pending and st >= pending[0].at_s:
                last = physics.last()
                if pending[0].when_driving and (last is None or last.brake > 0 or not last.armed) \
                        and st < pending[0].at_s + 5.0:
                    break        # not yet: a loaded machine may have the vehicle braked right now
                f = pending.pop(0)
                _inject(f, rig, daemon, event)
                if f.kind == "close_thalamus" and f.value > 0:
                    reopen_at = f.at_s + f.value
            if reopen_at is not None and st >= reopen_at:
                rig.reopen_thalamus()
                event("reopen_thalamus", "the thalamus is back (new pty, board rebooted)")
                reopen_at = None
            last = physics.last()
            if last is not None and last.collided and collision_at is None:
                collision_at = last.t_s
                event("collision", f"gap closed at {last.ego_speed_mps:.2f} m/s")
            if collision_at is not None and opts.stop_on_collision_s is not None and \
                    last is not None and last.t_s > collision_at + opts.stop_on_collision_s:
                break
            if physics.error is not None:
                raise BenchError(f"bench physics failed: {physics.error!r}") from physics.error
            time.sleep(0.005)
        event("end", f"scenario time {physics.scenario_time(time.monotonic()) or 0:.2f} s")
    finally:
        rc = daemon.stop() if daemon is not None else None
        physics.stop_flag.set()
        physics.join(5)
        counters = rig.counters()
        command_timeout = rig.command_timeout_s()
        brake_edges = rig.brake_edges()
        rig.close()
    err = daemon.stderr_text() if daemon is not None else ""
    truth = physics.samples()
    truth_path = out / "truth.csv"
    write_truth(truth[::10] if len(truth) > 20000 else truth, truth_path)
    from eeec.runlog import RunLogError, read_log

    try:
        log = read_log(log_path)
    except (OSError, RunLogError):
        log = None
    offset = 0.0
    if log is not None and "monotonic_origin_s" in log.meta and physics.started_wall is not None:
        offset = float(log.meta["monotonic_origin_s"]) - physics.started_wall
    summary = summarise(truth, log, scenario=sc.name, seed=seed, mode=rig.mode, events=events, log_offset_s=offset)
    summary["log_offset_s"] = round(offset, 6)
    summary["board_counters"] = counters
    summary["motor_command_timeout_s"] = command_timeout
    if brake_edges is not None:
        summary["brake_edges_board_s"] = brake_edges
    summary["daemon_returncode"] = rc
    summary["physics_overruns"] = physics.overruns
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    plots: list[pathlib.Path] = []
    if opts.plots and log is not None and log.ticks:
        from eeec.plot import plot_log

        plots = plot_log(log, out / "plots", title=f"{sc.name} seed {seed} ({rig.mode})")
    return BenchResult(summary, out, log_path, truth_path, plots, truth, events, rc, err)


def _inject(f: Fault, rig: Rig, daemon: DaemonProcess, event: Callable[..., None]) -> None:
    if f.kind == "close_thalamus":
        rig.close_thalamus()
        event("close_thalamus", "the thalamus pty was closed")
    elif f.kind == "sigkill_daemon":
        daemon.kill()
        event("sigkill_daemon", f"daemon pid {daemon.proc.pid} killed")
    elif f.kind == "corrupt":
        rig.set_corruption(f.value)
        event("corrupt", f"bit flips in {f.value:.2%} of the bytes, both ways")


def first_after(truth: list[TruthSample], t: float, pred: Callable[[TruthSample], bool]) -> TruthSample | None:
    """The first ground-truth sample at or after scenario time t satisfying pred."""
    for s in truth:
        if s.t_s >= t and pred(s):
            return s
    return None


__all__ = ["BenchOptions", "BenchResult", "BenchError", "Fault", "run_bench", "first_after", "DEFAULT_SCENARIO",
           "Physics", "PtyRig", "MotorPins", "daemon_command"]
