"""The fault kinds of the bench (`--fault KIND@S[=V]`, the fault campaign): one row per kind.

A row says what the kind does, what VALUE (the number after `=`) means, how it is injected and
which rigs take it. The CLI, the fault plan (`sim_bench.bench`), the rigs' `fault` methods
(`EmulatedRig`, the HIL rigs), the campaign's labels and its HIL variant all read this table:
a new kind that an existing injection can do is one row here. A new injection is a row here
plus its handler (in the fault plan for the bench-level ones, in the rigs' `FAULT_INJECTIONS`
for the board-level ones); `tests/bench_physics/test_fault_kinds.py` checks that every rig
takes exactly the kinds the table gives it.
"""
from __future__ import annotations

from dataclasses import dataclass

from sim_bench.misconfig import case

# the rigs: "emulated" the emulated boards on the wall clock (`BenchOptions.realtime`, a daemon
# subprocess, real ptys); "lockstep" the emulated boards on the virtual clock, over the virtual
# cables (the default bench); "hil" the firmware ELFs in simavr over the same cables (`--hil`)
RIGS = ("emulated", "lockstep", "hil")

# what VALUE is: a share (0..1) of bytes, frames or pings; seconds; a flag (0 or 1); a case
# number of sim_bench.misconfig; or nothing (ignored)
UNITS = ("share", "s", "flag", "case", "")

# injections done by the bench's fault plan (the daemon, the virtual cables, the rig's lines);
# every other injection is the rig's own: `Rig.fault` dispatches it through FAULT_INJECTIONS
PLAN_INJECTIONS = ("close_thalamus", "pull_thalamus_cable", "kill_daemon", "pause_daemon", "corrupt_lines",
                   "lose_bytes", "frame_fault", "rogue_host", "byte_flood", "daemon_config")
# the plan's injections that act on the virtual cables (the lockstep rigs only)
CABLE_INJECTIONS = ("lose_bytes", "frame_fault", "rogue_host", "byte_flood")

_ALL = RIGS
_CABLES = ("lockstep", "hil")          # needs the virtual cables
_EMULATED = ("emulated", "lockstep")   # acts on the emulated boards' models


@dataclass(frozen=True)
class FaultKind:
    name: str
    doc: str
    unit: str                        # UNITS: what VALUE means
    injection: str                   # PLAN_INJECTIONS, or a rig's FAULT_INJECTIONS key
    rigs: tuple[str, ...]            # RIGS that take it
    follow_up: str = ""              # done VALUE s later when VALUE > 0 (the fault plan; "reopen_thalamus" or a
                                     # rig's FAULT_FOLLOW_UPS)
    in_hil_campaign: bool = False    # run in the fault campaign's "hil" variant (sim_bench/studies/faults.py)

    @property
    def board(self) -> str:
        """The board a board-level kind acts on ("thalamus", "motor"), "" for the others."""
        last = self.name.rsplit("_", 1)[-1]
        return last if last in ("thalamus", "motor") else ""

    @property
    def needs_cables(self) -> bool:
        return self.injection in CABLE_INJECTIONS

    def check(self, value: float) -> None:
        """ValueError naming the kind and the value if VALUE cannot mean anything for this kind."""
        if self.unit == "case":
            case(value)          # a clear error for an index that is not a case
        if self.unit == "flag" and value not in (0.0, 1.0):
            raise ValueError(f"{self.name}={value:g}: VALUE must be 1 ({self.label(1.0)}) or 0 (from S on)")

    def at_power_on(self, value: float) -> bool:
        """Injected before the boards boot (a flag kind at 1), not at its scenario time."""
        return self.unit == "flag" and value == 1.0

    def label(self, value: float) -> str:
        """The kind and its value as the campaign's tables and journal keys name them."""
        if self.unit == "share":
            return f"{self.name} {value * 100:g} %"
        if self.unit == "s" and (value > 0 or self.name != "rogue_host"):   # rogue_host 0: to the end
            return f"{self.name} {value:g} s"
        if self.unit == "flag":
            return f"{self.name} from power-on" if value == 1.0 else f"{self.name} mid-run"
        if self.unit == "case":
            return f"{self.name} {case(value).name}"
        return self.name


TABLE: tuple[FaultKind, ...] = (
    FaultKind("close_thalamus", "the thalamus's USB cable is pulled; replugged after VALUE s if > 0 (the board "
              "reboots)", "s", "close_thalamus", _ALL, follow_up="reopen_thalamus"),
    FaultKind("close_motor", "the motor board's USB cable is pulled; replugged after VALUE s if > 0 (the board "
              "reboots)", "s", "close_motor", _EMULATED, follow_up="reopen_motor"),
    FaultKind("reenumerate_thalamus", "the thalamus's cable is pulled and the board comes back VALUE s later under a "
              "new device name (USB re-enumeration)", "s", "pull_thalamus_cable", ("lockstep",),
              follow_up="reenumerate_thalamus"),
    FaultKind("sigkill_daemon", "the daemon is killed (SIGKILL): nothing more is sent, no brake on the way out",
              "", "kill_daemon", _ALL, in_hil_campaign=True),
    FaultKind("sigstop_daemon", "the daemon is stopped (SIGSTOP) for VALUE s, then continues", "s", "pause_daemon",
              _ALL),
    FaultKind("corrupt", "a bit flips in VALUE of the bytes (a share), both ways on both links, from then on",
              "share", "corrupt_lines", _ALL, in_hil_campaign=True),
    FaultKind("burst_loss", "every byte on both links, both ways, is lost for VALUE s", "s", "lose_bytes", _CABLES,
              in_hil_campaign=True),
    FaultKind("duplicate", "VALUE of the frames (a share) arrive twice, both ways on both links, from then on",
              "share", "frame_fault", _CABLES),
    FaultKind("reorder", "VALUE of the frames (a share) swap places with the next, both ways on both links, from "
              "then on", "share", "frame_fault", _CABLES),
    FaultKind("garbage", "random bytes between the frames at VALUE of the line's byte rate, both ways on both links",
              "share", "frame_fault", _CABLES, in_hil_campaign=True),
    FaultKind("reset_thalamus", "the thalamus board resets (reset pin)", "", "reset", _ALL, in_hil_campaign=True),
    FaultKind("reset_motor", "the motor board resets (reset pin)", "", "reset", _ALL, in_hil_campaign=True),
    FaultKind("watchdog_thalamus", "the thalamus board's watchdog resets it", "", "watchdog_reset", _EMULATED),
    FaultKind("watchdog_motor", "the motor board's watchdog resets it", "", "watchdog_reset", _EMULATED),
    FaultKind("sonar_stuck", "the front sonar's echo line sticks high: it rises at one ping and never falls again",
              "", "sonar", _EMULATED),
    FaultKind("sonar_dead", "the front sonar stops answering (no echo)", "", "sonar", _EMULATED),
    FaultKind("sonar_ghost", "VALUE of the front pings (a share) hear a ghost echo at a random range", "share",
              "sonar", _EMULATED),
    FaultKind("sonar_crosstalk", "VALUE of the front pings (a share) hear the neighbouring transducer's burst "
              "(an echo at 0.05-0.3 m)", "share", "sonar", _EMULATED),
    FaultKind("encoder_lost", "the wheel encoder stops sending ticks (a broken wire)", "", "encoder_lost", _EMULATED),
    FaultKind("sonar_deaf", "the front transducer hears nothing: every ping answers with the HC-SR04's no-target "
              "pulse (~38 ms, status no_target); VALUE 1: deaf from power-on (before the boards boot), 0: from S on",
              "flag", "sonar", _EMULATED),
    FaultKind("sonar_frozen", "the front value stops changing: every ping from S on gives the echo of the last ping "
              "before S", "", "sonar", _EMULATED),
    FaultKind("rogue_host", "the host goes rogue: the daemon stops and a host commands DRIVE at full throttle at "
              "30 Hz with valid, increasing sequence numbers, whatever the sonar says; for VALUE s if > 0, else to "
              "the end (only the motor board's envelope can stop the car)", "s", "rogue_host", _CABLES,
              in_hil_campaign=True),
    FaultKind("misconfig", "the daemon runs with case VALUE of sim_bench.misconfig (one setting at its minimum or "
              "maximum) from the start; S only marks the event", "case", "daemon_config", _ALL),
    FaultKind("hang_motor", "the motor board's main loop stops (its pins hold what they drove); its watchdog resets "
              "it after the watchdog period (WDTO_250MS in the sketch)", "", "hang", _ALL),
    FaultKind("hang_thalamus", "the thalamus's main loop stops (no pings, no frames); its watchdog resets it after "
              "the watchdog period (WDTO_250MS in the sketch)", "", "hang", _ALL),
    FaultKind("byte_flood", "random bytes at the line's full byte rate on the host->motor line, besides the host's "
              "frames, for VALUE s (0: to the end)", "s", "byte_flood", _CABLES, in_hil_campaign=True),
)

KINDS: dict[str, FaultKind] = {k.name: k for k in TABLE}
# fault kind -> what it does; VALUE is the number after `=` in --fault KIND@S=VALUE
FAULTS: dict[str, str] = {k.name: k.doc for k in TABLE}
FAULT_KINDS = tuple(KINDS)
# the kinds the fault campaign's "hil" variant runs (the ELFs in lockstep simavr)
HIL_KINDS = tuple(k.name for k in TABLE if k.in_hil_campaign)


def kind(name: str) -> FaultKind:
    """The row of a fault kind; ValueError naming the known ones otherwise."""
    try:
        return KINDS[name]
    except KeyError:
        raise ValueError(f"fault kind {name!r}: must be one of {', '.join(FAULT_KINDS)}") from None
