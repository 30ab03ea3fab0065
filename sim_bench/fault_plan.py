"""The fault plan of a bench run: when each `Fault` fires, what it does to the rig, the daemon or
the cables (the rogue host, the byte flood), and the bench's event list."""
from __future__ import annotations

import time
from typing import Any, Callable

from eeec import protocol as P
from sim_bench import fault_kinds
from sim_bench.bench_options import Fault
from sim_bench.misconfig import case
from sim_bench.physics_loop import BenchLoop
from sim_bench.rig import BenchError, Rig
from sim_bench.summary import TruthSample
from sim_bench.vlink import LINE_BYTES_PER_S
from sim_bench.world import World


class Events:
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


class FaultPlan:
    """Injects the faults when their time comes; the same for both clocks."""

    def __init__(self, faults: list[Fault], rig: Rig, daemon: Any, event: Events, world: World,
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
            follow = inject(f, self.rig, self.daemon, self.event, self.cables, self.clock)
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
            rogue = RogueHost(self.cables, 0 if last is None else last + 1, until)
            self.streams.append(rogue)
            self.stream_log.append((f.kind, rogue))
            self.event(f.kind, f"a rogue host commands DRIVE at 1000 permille at 30 Hz from command_seq "
                               f"{rogue.seq}" + (f" for {f.value:g} s" if until else " to the end"))
        else:
            self.streams.append(ByteFlood(self.cables, self.seed, now, until))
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


def inject(f: Fault, rig: Rig, daemon: Any, event: Callable[..., None], cables: Any = None,
            clock: Callable[[], float] = time.monotonic) -> str | None:
    """Injects `f` as its row of `sim_bench.fault_kinds` says; returns the follow-up action due
    `f.value` s later, if any. The plan's own injections are here, the boards' are the rig's."""
    row = fault_kinds.kind(f.kind)
    if row.needs_cables and cables is None:
        raise BenchError(f"fault {row.name}: needs the virtual cables (the lockstep bench)")
    plan = PLAN_HANDLERS.get(row.injection)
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


# fault_kinds.PLAN_INJECTIONS -> how; rogue_host and byte_flood are per-step streams (FaultPlan._stream)
PLAN_HANDLERS: dict[str, Callable[..., None]] = {
    "close_thalamus": _close_thalamus, "pull_thalamus_cable": _pull_thalamus_cable, "kill_daemon": _kill_daemon,
    "pause_daemon": _pause_daemon, "corrupt_lines": _corrupt_lines, "lose_bytes": _lose_bytes,
    "frame_fault": _frame_fault, "daemon_config": _daemon_config,
}
STREAM_INJECTIONS = ("rogue_host", "byte_flood")


class RogueHost:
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


class ByteFlood:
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
