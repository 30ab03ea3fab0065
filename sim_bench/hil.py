"""HIL rigs: the real firmware ELFs in simavr, the physics on their pins.

`HilRig` (real time): each harness paced to the wall clock, its UART on a pty the
daemon opens. `LockstepHilRig` (virtual time): each harness unpaced and stepped to
the bench time (`eeec-avr --lockstep`: board cycles = bench time), its UART bytes
carried to and from the daemon's core over `sim_bench.vlink` cables; both ELFs run
in parallel, one process each, their UART1s joined (the wire between the boards:
what one board's UART1 sent during a step enters the other's at the next step, at
the baud rate).

The motor ELF's PWM duty, direction and brake pins (read back by the harness)
drive the World; the World's sonar model sets the echo distance each thalamus
sonar sees, and the ego's wheel speed sets the encoder pulse rate. The
daemon opens the boards' UART ptys through stable symlinks (like
/dev/serial/by-id/...), so a board restarted by a fault test reappears on the
same path.

Only the boards' pins are visible here, so "armed" means the brake pin is low
(the motor firmware holds the brake in failsafe and releases it only when
armed and driving).
"""
from __future__ import annotations

import os
import pathlib
import select
import tempfile
import threading
import tty
from typing import Any, ClassVar

from eeec import paths, protocol as P
from sim_bench import fault_kinds, fwlogic
from sim_bench.avr import SENSORS, AvrBoard
from sim_bench.rig import BenchError, MotorPins
from sim_bench.sonar import SonarStatus
from sim_bench.vehicle import Actuation
from sim_bench.world import World

DEFAULT_ELVES = {b: paths.firmware_build_dir() / f"{b}.elf" for b in ("thalamus", "motor")}
# nothing ahead: the HC-SR04's own no-target pulse (EEEC_SONAR_NO_TARGET_PULSE_US, 38 ms), still high
# at the echo timeout (no_target) and over before the sensor's next ping (99 ms later). A longer
# "echo" (20 m: 117 ms) was still high at the next trigger, which then read no_echo every other ping
NOTHING_AHEAD_M = fwlogic.build_constant("EEEC_SONAR_NO_TARGET_PULSE_US") * 1e-6 * 343.0 / 2.0
FEED_PERIOD_S = 0.005      # how often distances and the encoder rate are updated


def _link(path: pathlib.Path, target: str) -> None:
    tmp = path.with_name(path.name + ".new")
    tmp.unlink(missing_ok=True)
    tmp.symlink_to(target)
    tmp.replace(path)      # atomic: an opener sees the old or the new pty, never none


class _HilBoards:
    """What both HIL rigs do alike: the ELFs, the sensor feed, the motor pins."""

    mode = "hil"
    motor: AvrBoard
    thalamus: AvrBoard | None

    def _setup(self, world: World, elves: dict[str, pathlib.Path] | None, harness: pathlib.Path | None) -> None:
        world.auto_sonar = False          # the thalamus firmware pings on its own schedule
        self.elves = {k: pathlib.Path(v) for k, v in (elves or DEFAULT_ELVES).items()}
        for board, elf in self.elves.items():
            if not elf.exists():
                raise FileNotFoundError(f"{board} firmware {elf} not built: run make -C firmware")
        self.harness = harness
        self._tick_len = world.ego.params.tick_length_m
        self._next_feed = 0.0
        self._sent_dist: dict[str, int | None] = {}
        self._sent_rate: float | None = None
        self._seen_brake = False
        self.feed_errors = 0

    def _feed_boards(self, now: float, world: World, speed_mps: float, wait: bool) -> None:
        """Every FEED_PERIOD_S: the encoder rate and each sonar's echo distance, when they changed."""
        if now < self._next_feed:
            return
        self._next_feed = now + FEED_PERIOD_S
        rate = abs(speed_mps) / self._tick_len
        if self._sent_rate is None or abs(rate - self._sent_rate) > max(0.5, 0.002 * rate):
            self.motor.set_encoder_rate(rate, wait=wait)
            self._sent_rate = rate
        thal = self.thalamus
        if thal is None or not thal.alive:
            return
        for i, name in enumerate(SENSORS):
            mm = _echo_mm(world, i)
            if self._sent_dist.get(name, -1) != mm:
                thal.set_distance(name, None if mm is None else mm / 1000.0, wait=wait)
                self._sent_dist[name] = mm

    def _motor_pins(self) -> Any:
        """The motor ELF's PWM, direction and brake pins as the physics' input."""
        pwm = self.motor.pwm
        brake = self.motor.brake
        duty = pwm.permille if pwm is not None else 0
        reverse = bool(pwm.direction) if pwm is not None else False
        braking = brake is None or brake == 1     # no report yet: the board is still booting
        if braking:
            self._seen_brake = True
        act = Actuation.from_pins(min(1000, max(0, duty)), not reverse, 1.0 if braking else 0.0)
        # before setup() runs the brake pin is an input (reads low): that is not "armed"
        return MotorPins(act, self._seen_brake and not braking)

    def _close_boards(self) -> None:
        for b in (self.thalamus, self.motor):
            if b is not None:
                try:
                    b.close()
                except OSError:
                    pass

    # the board-level injections of sim_bench.fault_kinds a rig of real ELFs does besides the
    # plan's (the lines, the daemon, the cables: rogue_host and byte_flood act on the cables, so
    # the lockstep HIL rig takes them as the emulated rig does); no follow-ups
    FAULT_INJECTIONS: ClassVar[tuple[str, ...]] = ("reset", "hang")
    FAULT_FOLLOW_UPS: ClassVar[tuple[str, ...]] = ()

    def fault(self, kind: str, value: float, now: float) -> str:
        row = fault_kinds.KINDS.get(kind)
        if row is not None and row.injection in self.FAULT_INJECTIONS:
            board = self.motor if row.board == "motor" else self.thalamus
            if board is None:
                raise BenchError(f"fault {kind}: the thalamus ELF is not running")
            if row.injection == "reset":
                board.reset()
                return f"{row.board} ELF reset (reset pin)"
            ev = board.hang()
            return f"{row.board} ELF main loop hung at t_us={ev.t_us} (only its watchdog ends it)"
        takes = ", ".join(k.name for k in fault_kinds.TABLE if "hil" in k.rigs)
        raise BenchError(f"fault {kind!r}: the HIL rigs take {takes} only (sensor, encoder and watchdog faults "
                         f"act on the emulated boards)")

    def command_timeout_s(self) -> float:
        # the ELF's setting is not visible from the pins; the protocol's documented default
        return P.CONFIG_KEYS[P.ConfigKey.COMMAND_TIMEOUT_MS].default / 1000.0


class Uart1Bridge:
    """Real time: the wire between two paced boards, their UART1 ptys (AvrBoard.pty1_path)
    joined by a thread that copies what each one sends to the other, until close()."""

    def __init__(self, a: AvrBoard, b: AvrBoard) -> None:
        if not a.pty1_path or not b.pty1_path:
            raise ValueError("both boards need a UART1 pty (paced harness)")
        self._fds = [os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK) for path in (a.pty1_path, b.pty1_path)]
        for fd in self._fds:
            tty.setraw(fd)
        self._stop = os.pipe()
        self.bytes = [0, 0]
        self._thread = threading.Thread(target=self._run, name="uart1-bridge", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        fds = self._fds
        while True:
            ready, _, _ = select.select([*fds, self._stop[0]], [], [])
            if self._stop[0] in ready:
                return
            for i, fd in enumerate(fds):
                if fd in ready:
                    try:
                        data = os.read(fd, 4096)
                        os.write(fds[1 - i], data)
                        self.bytes[i] += len(data)
                    except (BlockingIOError, OSError):
                        pass

    def close(self) -> None:
        os.write(self._stop[1], b"x")
        self._thread.join(2.0)
        for fd in (*self._fds, *self._stop):
            os.close(fd)


class HilRig(_HilBoards):
    """Real time: each ELF paced to the wall clock, its UART on a pty the daemon opens."""

    def __init__(self, world: World, *, elves: dict[str, pathlib.Path] | None = None,
                 harness: pathlib.Path | None = None, seed: int = 0,
                 link_dir: pathlib.Path | None = None) -> None:
        self._setup(world, elves, harness)
        self.link_dir = pathlib.Path(link_dir or tempfile.mkdtemp(prefix="eeec-hil-"))
        self.link_dir.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self.motor = AvrBoard(self.elves["motor"], "motor", harness)
        self.thalamus: AvrBoard | None = None
        self._bridge: Uart1Bridge | None = None
        self._start_thalamus()
        self.motor_path = str(self.link_dir / "motor")
        _link(pathlib.Path(self.motor_path), self.motor.pty_path)
        self.thalamus_path = str(self.link_dir / "thalamus")

    def _start_thalamus(self) -> None:
        self.thalamus = AvrBoard(self.elves["thalamus"], "thalamus", self.harness)
        self._sent_dist = {}
        _link(self.link_dir / "thalamus", self.thalamus.pty_path)
        self._bridge = Uart1Bridge(self.thalamus, self.motor)    # the wire between the boards

    # -- physics side ---------------------------------------------------------------
    def poll(self, now: float, world: World) -> Any:
        return self._motor_pins()      # the paced ELFs run by themselves

    def feed(self, now: float, world: World, encoder_ticks: int, speed_mps: float) -> None:
        with self._lock:
            self._feed_boards(now, world, speed_mps, wait=True)

    # -- faults -------------------------------------------------------------------------
    def close_thalamus(self) -> None:
        with self._lock:
            if self._bridge is not None:
                self._bridge.close()
                self._bridge = None
            if self.thalamus is not None:
                self.thalamus.close()        # simavr exits: the pty goes away
                self.thalamus = None
            (self.link_dir / "thalamus").unlink(missing_ok=True)

    def reopen_thalamus(self) -> None:
        with self._lock:
            self._start_thalamus()

    def set_corruption(self, prob_per_byte: float) -> None:
        raise NotImplementedError("byte corruption with real-time HIL: the simavr UART on a pty has no hook for it "
                                  "(virtual-time HIL corrupts on the cables; the emulated boards in both clocks)")

    def board_time_s(self) -> float | None:
        """The motor board's emulated clock (simavr may run slower than the wall under load)."""
        return self.motor.board_time_us() / 1e6

    def brake_edges(self) -> list[float]:
        """Board times (s) at which the motor's brake pin went high."""
        return [e.t_us / 1e6 for e in self.motor.events("pin") if e.is_pin("brake", 1) and e.t_us is not None]

    def counters(self) -> dict[str, Any]:
        stats = {}
        for name, b in (("thalamus", self.thalamus), ("motor", self.motor)):
            try:
                if b is not None and b.alive:
                    st = b.stats()
                    stats[name] = {"board_s": st.get("t_us", 0) / 1e6, "wall_s": st.get("wall_us", 0) / 1e6}
            except Exception:  # noqa: BLE001 - diagnostics only
                pass
        return {"feed_errors": self.feed_errors, "harness": stats}

    def close(self) -> None:
        with self._lock:
            if self._bridge is not None:
                self._bridge.close()
                self._bridge = None
            self._close_boards()
            for name in ("thalamus", "motor"):
                (self.link_dir / name).unlink(missing_ok=True)


class LockstepHilRig(_HilBoards):
    """Both ELFs in lockstep with the bench: each bench step runs them to the bench time."""

    def __init__(self, world: World, cables: Any, *, elves: dict[str, pathlib.Path] | None = None,
                 harness: pathlib.Path | None = None) -> None:
        self._setup(world, elves, harness)
        self.cables = cables
        # one harness per CPU when there are two: a lockstep step is a ping-pong of short runs, and
        # both boards then run at once without being moved between cores (perf/lockstep.py)
        cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
        self._cpus = {"motor": {cpus[0]}, "thalamus": {cpus[1]}} if len(cpus) >= 2 else {}
        self.motor = AvrBoard(self.elves["motor"], "motor", harness, lockstep=True, cpus=self._cpus.get("motor"))
        self.motor_wire = cables.plug("motor")
        self.thalamus: AvrBoard | None = None
        self.thalamus_wire = None
        self._thalamus_t0 = 0.0           # bench time the thalamus came out of reset
        self._now = 0.0
        self._start_thalamus(0.0)
        self.motor_path = cables.path("motor")
        self.thalamus_path = cables.path("thalamus")
        self._brake_edges: list[float] = []
        self.join_boards = True           # False: the wire between the boards is cut

    def _start_thalamus(self, now: float) -> None:
        self.thalamus = AvrBoard(self.elves["thalamus"], "thalamus", self.harness, lockstep=True,
                                 cpus=self._cpus.get("thalamus"))
        self.thalamus_wire = self.cables.plug("thalamus")
        self._thalamus_t0 = now
        self._sent_dist = {}

    # -- physics side ---------------------------------------------------------------
    def feed(self, now: float, world: World, encoder_ticks: int, speed_mps: float) -> None:
        # the same schedule as the real-time rig; the commands queue up before the next run
        self._feed_boards(now, world, speed_mps, wait=False)

    def poll(self, now: float, world: World) -> Any:
        self._now = now
        boards = [(self.motor, self.motor_wire, 0.0)]
        if self.thalamus is not None:
            boards.append((self.thalamus, self.thalamus_wire, self._thalamus_t0))
        for board, wire, _ in boards:
            board.write_uart(wire.board_read())          # what the host sent since the last step
        for board, _, t0 in boards:
            board.run_start(int(round((now - t0) * 1e6)))
        for board, wire, _ in boards:
            for ev in board.run_wait():
                if board is self.motor and ev.is_pin("brake", 1) and ev.t_us is not None:
                    self._brake_edges.append(ev.t_us / 1e6)
            wire.board_write(board.read_uart())
        self._join_uart1()
        return self._motor_pins()

    def _join_uart1(self) -> None:
        if self.thalamus is None:
            self.motor.read_uart1()               # into a cut wire
            return
        join_uart1(self.motor, self.thalamus, connected=self.join_boards)

    # -- faults -------------------------------------------------------------------------
    def close_thalamus(self) -> None:
        if self.thalamus is not None:
            self.thalamus.close()
            self.thalamus = None
        self.cables.unplug("thalamus")

    def reopen_thalamus(self) -> None:
        self._start_thalamus(self._now)

    def set_corruption(self, prob_per_byte: float) -> None:
        self.cables.set_corruption(prob_per_byte)     # on the cables, both ways

    def board_time_s(self) -> float | None:
        return self.motor.now_us / 1e6

    def brake_edges(self) -> list[float]:
        return list(self._brake_edges)

    def counters(self) -> dict[str, Any]:
        stats = {}
        for name, b in (("thalamus", self.thalamus), ("motor", self.motor)):
            if b is not None and b.alive:
                try:
                    st = b.stats()
                    stats[name] = {"board_s": st.get("t_us", 0) / 1e6, "runs": int(st.get("runs", 0))}
                except Exception:  # noqa: BLE001 - diagnostics only
                    pass
        corrupted = {w: n for w, n in getattr(self.motor_wire, "corrupted", {}).items()}
        return {"feed_errors": self.feed_errors, "harness": stats, "motor_cable_bytes_corrupted": corrupted}

    def close(self) -> None:
        self._close_boards()


def join_uart1(a: AvrBoard, b: AvrBoard, connected: bool = True) -> None:
    """The wire between two lockstep boards, after a run of both: what each one's UART1 sent
    enters the other's UART1 at its next run (at the baud rate). connected=False: a cut wire,
    the bytes are lost."""
    from_a, from_b = a.read_uart1(), b.read_uart1()
    if connected:
        b.write_uart(from_a, uart=1)
        a.write_uart(from_b, uart=1)


def _echo_mm(world: World, sensor: int) -> int | None:
    """What the sonar model says sensor `sensor` hears now, as the harness's echo distance."""
    r = world.ping(sensor)
    if r.status == SonarStatus.OK:
        return r.distance_mm
    if r.status == SonarStatus.NO_ECHO:
        return None                                   # a lost echo: the line never rises
    if r.status in (SonarStatus.TOO_CLOSE, SonarStatus.OUT_OF_RANGE) and r.true_range_m is not None:
        # an echo the firmware classifies itself: inside the blind zone, or just past the range
        return max(1, int(round(min(r.true_range_m, NOTHING_AHEAD_M) * 1000)))
    return int(round(NOTHING_AHEAD_M * 1000))         # nothing heard: the sensor's no-target pulse
