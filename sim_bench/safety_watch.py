"""What the bench watches while a run goes: the safety watch on the motor board's commands and
arming, the driven-blind watch, and the monitor that calls them every step."""
from __future__ import annotations

from typing import Any, Callable

from sim_bench.driven_blind import DrivenBlindWatch
from sim_bench.fault_models import CommandWatch
from sim_bench.physics_loop import BenchLoop
from sim_bench.rig import MotorPins, Rig
from sim_bench.world import World


class SafetyWatch:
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


def blind_watch(world: World, rig: Rig, cables: Any, clock: Callable[[], float], period_s: float) -> Any:
    """The driven-blind count (`sim_bench.driven_blind`), fed the thalamus's output bytes: its USB
    cable, and the inter-board link when the rig has one in Python (the emulated boards)."""
    watch = DrivenBlindWatch(world.ego.params, world.ego.mu, period_s, clock)
    cables.watch_board_tx("thalamus", watch.on_thalamus_bytes)
    link = getattr(rig, "board_link", None)
    if link is not None:
        link.tx_watch["thalamus"] = watch.on_link_bytes
    return watch


def monitors(loop: BenchLoop, safety: "SafetyWatch | None", blind: Any) -> Callable[[float, MotorPins], None]:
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
