"""What a bench run is asked for and what it gives back: `BenchOptions` (the scenario, seed, rig,
clock, controller, outputs), the `Fault`s to inject and the `BenchResult`."""
from __future__ import annotations

import pathlib
from dataclasses import dataclass, field
from typing import Any, ClassVar

from sim_bench import fault_kinds
from sim_bench.fault_kinds import FAULT_KINDS
from sim_bench.scenario import DEFAULT_SCENARIO, Scenario
from sim_bench.summary import TruthSample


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
