"""The emulated rig: the two boards of sim_bench.boards (the firmware's C++ logic through its C API)
on ptys (real time) or on virtual cables (lockstep), fed by the World."""
from __future__ import annotations

import pathlib
import threading
import time
from typing import Any, Callable, ClassVar

from eeec import protocol as P
from sim_bench import fault_kinds
from sim_bench.boards import MotorBoard, ThalamusBoard
from sim_bench.fault_models import SonarFault, watchdog_period_s, watchdog_reset
from sim_bench.rig import BenchError, MotorPins
from sim_bench.vehicle import BRAKE as BRAKE_PINS
from sim_bench.vlink import BoardEnd, BoardLink
from sim_bench.world import World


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
