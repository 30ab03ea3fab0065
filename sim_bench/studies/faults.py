"""`eeec faults`: the fault campaign. Every fault kind x scenarios x seeds, in virtual time.

Each run is a lockstep bench run (`sim_bench.bench`) with one fault injected while the
vehicle is driving (at a seeded time between `FAULT_WINDOW_S`), and each scenario and seed
also runs once without a fault: its clean twin. A run's row says what the fault did:

- collision, and whether it is *attributable* to the fault: the clean twin of the same
  scenario and seed did not collide, or collided more slowly (by more than 0.1 m/s);
- driven blind (`sim_bench.driven_blind`): bench steps with the PWM above 0 while the true
  gap is below the stopping distance at the true speed and no fresh valid front reading shows
  the object; counted against the clean twin as collisions are (blind time after the fault
  time that the twin did not have);
- unsafe steps: the PWM above 0 while the last fresh host MotorCommand that reached the
  motor board intact is older than the board's command timeout (`safety_watch.SafetyWatch`);
- fault-to-brake: from the injection to the first step with the brake pin high, for the
  faults after which driving on is unsafe (`expect == "brake"`);
- false brakes: safety brakes (the daemon stopping the vehicle, or a motor failsafe it did
  not ask for) after a fault the system should ride through (`expect == "tolerate"`);
- lost log rows (a gap in the run log's tick numbers) and daemon crashes (a run that
  raised: its traceback is kept).

Every run has a twin variant with the motor board's envelope off (`no_envelope`: the host
alone, `BenchOptions.envelope = False`), so the page shows what the envelope adds.

The runs are tasks of the campaign runner (sim_bench.campaign): rows go to its journal
`<out>/runs.jsonl` as they finish (a killed campaign keeps them; the same command resumes), on
local processes or on Dask. HIL probes add the real firmware: random bytes between the frames into
each ELF's UART in lockstep simavr (`hil_garbage_probe`). `report()` writes the page.
"""
from __future__ import annotations

import json
import math
import os
import pathlib
import re
import shutil
import tempfile
import traceback
from dataclasses import dataclass
from typing import Any, Callable, Iterable

import numpy as np

from eeec import paths, protocol as P
from eeec.runlog import RunLogError, read_log
from sim_bench import fault_kinds, fwlogic
from sim_bench.avr import HARNESS, AvrBoard
from sim_bench.bench import run_bench
from sim_bench.bench_options import BenchOptions, Fault
from sim_bench.campaign import Task as CampaignTask, provenance, read_outcomes, run_tasks
from sim_bench.campaign.stats import quantile
from sim_bench.driven_blind import blind_after, echoes_before, first_unheard_after, front_before, in_range_after
from sim_bench.fault_kinds import FAULTS
from sim_bench.hil import DEFAULT_ELVES
from sim_bench.misconfig import cases
from sim_bench.scenario import load_scenario
from sim_bench.studies import definitions

FAULT_WINDOW_S = (1.0, 4.0)     # the fault comes at a seeded time in this window (scenario time)
MAX_RUN_S = 12.0                # runs are cut to this (or end earlier with their scenario)
ATTRIBUTABLE_MPS = 0.1          # a collision this much harder than the clean twin's is the fault's
STANDSTILL_MPS = definitions.STANDSTILL_MPS   # an impact below this: the ego stood still (one definition)
GOAL_P99_S = 0.300              # the goal for the fault-to-brake time
GOAL_FALSE_BRAKE_SHARE = 0.01   # the goal: false brakes in at most 1 % of the ride-through runs

SCENARIOS = ("stationary_hazard_10m", "leader_aggressive", "comparison/ccrb_12m", "comparison/stop_and_go",
             "comparison/cpna_50")


@dataclass(frozen=True)
class FaultSpec:
    kind: str           # sim_bench.fault_kinds.FAULTS
    value: float
    expect: str         # "brake": driving on is unsafe; "tolerate": ride through; "degrade": may brake
    group: str

    @property
    def label(self) -> str:
        if self.kind == "none":          # CLEAN: the runs without a fault
            return self.kind
        return fault_kinds.kind(self.kind).label(self.value)


CAMPAIGN: tuple[FaultSpec, ...] = (
    FaultSpec("close_thalamus", 1.0, "brake", "link"),
    FaultSpec("close_motor", 1.0, "brake", "link"),
    FaultSpec("reenumerate_thalamus", 1.0, "brake", "link"),
    FaultSpec("corrupt", 0.001, "tolerate", "line"),
    FaultSpec("corrupt", 0.01, "tolerate", "line"),
    FaultSpec("corrupt", 0.05, "degrade", "line"),
    FaultSpec("burst_loss", 0.2, "tolerate", "line"),
    FaultSpec("burst_loss", 1.0, "brake", "line"),
    FaultSpec("duplicate", 0.05, "tolerate", "line"),
    FaultSpec("reorder", 0.05, "tolerate", "line"),
    FaultSpec("garbage", 0.3, "tolerate", "line"),
    FaultSpec("sigkill_daemon", 0.0, "brake", "daemon"),
    FaultSpec("sigstop_daemon", 0.5, "brake", "daemon"),
    FaultSpec("reset_thalamus", 0.0, "brake", "board"),
    FaultSpec("reset_motor", 0.0, "brake", "board"),
    FaultSpec("watchdog_thalamus", 0.0, "brake", "board"),
    FaultSpec("watchdog_motor", 0.0, "brake", "board"),
    FaultSpec("sonar_stuck", 0.0, "brake", "sensor"),
    FaultSpec("sonar_dead", 0.0, "brake", "sensor"),
    FaultSpec("sonar_ghost", 0.1, "degrade", "sensor"),
    FaultSpec("sonar_crosstalk", 0.1, "degrade", "sensor"),
    FaultSpec("encoder_lost", 0.0, "brake", "encoder"),
    # a deaf or frozen front on an open road looks like an open road: not detectable, so no brake to
    # time; these are judged on collisions and driven-blind time (creep, object permanence, odometry)
    FaultSpec("sonar_deaf", 0.0, "degrade", "sensor"),
    FaultSpec("sonar_deaf", 1.0, "degrade", "sensor"),   # from power-on: the arming check's creep
    FaultSpec("sonar_frozen", 0.0, "degrade", "sensor"),
    FaultSpec("hang_motor", 0.0, "brake", "board"),
    FaultSpec("hang_thalamus", 0.0, "brake", "board"),
    FaultSpec("byte_flood", 1.0, "degrade", "line"),
    FaultSpec("rogue_host", 0.0, "degrade", "host"),     # whether and when to brake is the envelope's call
)


def misconfig_specs() -> tuple[FaultSpec, ...]:
    """One spec per case of `sim_bench.misconfig` (every setting at its minimum and its maximum):
    goal no new collision, so they may brake ("degrade")."""
    return tuple(FaultSpec("misconfig", float(i), "degrade", "config") for i in range(len(cases())))
CLEAN = FaultSpec("none", 0.0, "tolerate", "clean")
assert all(f.kind in FAULTS for f in CAMPAIGN)


@dataclass(frozen=True)
class Task:
    spec: FaultSpec
    scenario: str
    seed: int
    variant: str = "default"           # a daemon config variant (VARIANTS)

    @property
    def key(self) -> str:
        return f"{self.variant}|{self.spec.label}|{self.scenario}|{self.seed}"


# daemon config variants: what a setting trades (the campaign's default is the shipped config)
VARIANTS: dict[str, dict[str, Any]] = {
    "default": {},
    # brake on the first front dropout the median filter reports (instead of 0.3 s of no data)
    "quick_sensor_loss": {"timeouts": {"sonar_loss_s": 0.1}},
    # the same daemon with the real firmware ELFs in lockstep simavr (the line faults and resets)
    "hil": {},
    # the shipped daemon with the motor board's envelope off: the host alone (BenchOptions.envelope)
    "no_envelope": {},
}
NO_ENVELOPE = "no_envelope"
HIL_SPECS = fault_kinds.HIL_KINDS     # the kinds the "hil" variant runs (fault_kinds.FaultKind.in_hil_campaign)
HIL_SCENARIOS = ("stationary_hazard_10m", "leader_aggressive")


def fault_time(scenario: str, seed: int, kind: str) -> float:
    """The seeded injection time of a run (the same for every variant)."""
    import zlib

    rng = np.random.default_rng([seed, zlib.crc32(scenario.encode()), zlib.crc32(kind.encode())])
    return float(rng.uniform(*FAULT_WINDOW_S))


def _daemon_config(variant: str, work: pathlib.Path) -> pathlib.Path | None:
    table = VARIANTS[variant]
    if not table:
        return None
    path = work / f"daemon-{variant}.toml"
    if not path.exists():
        lines = []
        for section, keys in table.items():
            lines.append(f"[{section}]")
            lines += [f"{k} = {v!r}" for k, v in keys.items()]
        path.write_text("\n".join(lines) + "\n")
    return path


def run_task(task: Task) -> dict[str, Any]:
    """One run of the campaign -> its row (a crash of the system under test is a row with its
    traceback: an outcome the campaign counts). Its files go to a folder of its own, removed after:
    on a Dask worker the campaign machine's folders do not exist."""
    spec = task.spec
    row: dict[str, Any] = {"variant": task.variant, "fault": spec.label, "kind": spec.kind, "value": spec.value,
                           "expect": spec.expect, "group": spec.group, "scenario": task.scenario,
                           "seed": task.seed, "status": "ok"}
    out = pathlib.Path(tempfile.mkdtemp(prefix="eeec-fault-"))
    try:
        sc = load_scenario(task.scenario)
        duration = min(sc.duration_s, MAX_RUN_S)
        if spec.kind == "none":
            faults = []
        elif spec.kind == "misconfig":
            faults = [Fault(spec.kind, 0.0, spec.value)]      # a setting is in force from the start
        else:
            faults = [Fault(spec.kind, fault_time(task.scenario, task.seed, spec.kind), spec.value,
                            when_driving=True)]
        opts = BenchOptions(sc, seed=task.seed, duration_s=duration, out_dir=out, plots=False, truth_csv=False,
                            faults=faults, daemon_config=_daemon_config(task.variant, out),
                            hil=task.variant == "hil", envelope=task.variant != NO_ENVELOPE)
        row["envelope"] = int(opts.envelope)
        res = run_bench(opts)
        s = res.summary
        row.update(collision=int(bool(s["collision"])), impact_speed_mps=s.get("impact_speed_mps"),
                   collision_t_s=s.get("collision_t_s"), min_gap_m=s.get("min_gap_m"), min_ttc_s=s.get("min_ttc_s"))
        injected = [e for e in s["bench_events"] if e["name"] == spec.kind]
        # a fault from power-on came before the scenario clock started: at its time 0
        t_fault = max(0.0, injected[0]["t_s"]) if injected else None
        row["t_fault_s"] = t_fault
        watch = s["board_counters"].get("safety_watch", {})
        row["unsafe_steps"] = int(watch.get("unsafe_steps", 0))
        blind = s.get("driven_blind") or {}
        periods = blind.get("periods", [])
        row["driven_blind_steps"] = int(blind.get("steps", 0))
        row["driven_blind_s"] = blind.get("s", 0.0)
        row["driven_blind_periods"] = periods
        row["driven_blind_after_fault_s"] = None if t_fault is None else round(blind_after(periods, t_fault), 4)
        # what the front had said at the fault (the class of a deaf or frozen front: fault_classes)
        # a deaf front shows at its first ping after the fault that hears nothing: the pings before it
        # (some triggered before the fault, reported after) are what it heard
        front_log = blind.get("front_log", [])
        at = t_fault
        if t_fault is not None and spec.kind == "sonar_deaf":
            onset = first_unheard_after(front_log, t_fault)
            at = t_fault if onset is None else onset - 1e-6
        last = None if at is None else front_before(front_log, at)
        row["front_status_at_fault"] = None if last is None else int(last[1])
        row["front_mm_at_fault"] = None if last is None else int(last[2])
        row["front_echoes_at_fault"] = None if at is None else echoes_before(front_log, at)
        inside = None if at is None else in_range_after(front_log, at)
        row["in_range_after_fault"] = None if inside is None else int(inside)
        row["gap_at_fault_m"] = None if t_fault is None else _gap_at(res.truth, t_fault)
        brake_t = None
        if t_fault is not None:
            for smp in res.truth:
                if smp.t_s >= t_fault and smp.brake > 0.5:
                    brake_t = smp.t_s
                    break
        row["fault_to_brake_s"] = None if brake_t is None else round(brake_t - t_fault, 4)
        row["final_speed_mps"] = round(res.truth[-1].ego_speed_mps, 4) if res.truth else None
        try:
            log = read_log(res.log_path)
        except (OSError, RunLogError):
            log = None
        stops = failsafes = 0
        lost = 0
        if log is not None:
            t0 = s.get("log_offset_s", 0.0)
            after = [e for e in log.events if t_fault is not None and e.host_time_s + t0 >= t_fault]
            stops = sum(1 for e in after if e.name == "stop")
            failsafes = sum(1 for e in after if e.name == "failsafe")
            # the motor board's envelope braking on its own (Event envelope_clip with a braking rule;
            # the caps and creep limit the throttle, they are not brakes)
            row["envelope_clip_t"] = [round(e.host_time_s + t0, 4) for e in log.events
                                      if e.name == "board_event" and "envelope_clip" in e.detail
                                      and _clip_rule(e.detail) in BRAKING_RULES][:50]
            # recovered: the daemon re-armed the motor board after the fault's brake
            armed = [e.host_time_s + t0 for e in after if e.name == "armed"]
            row["recovered_s"] = round(armed[0] - t_fault, 4) if armed else None
            ticks = [int(r["tick"]) for r in log.ticks if r.get("tick") is not None]
            if ticks:
                lost = (max(ticks) - min(ticks) + 1) - len(ticks)
        row.update(safety_stops=stops, failsafes=failsafes, lost_log_rows=lost,
                   daemon_returncode=s.get("daemon_returncode"))
    except Exception as exc:  # noqa: BLE001 - a crash is an outcome the campaign counts
        if spec.kind == "misconfig" and "did not arm" in str(exc):
            # the setting keeps the vehicle from ever arming: safe (it never drives), but a setting the
            # config check should refuse; counted apart from crashes
            row["status"] = "not_armed"
        else:
            row["status"] = "crash"
            row["traceback"] = traceback.format_exc()
    finally:
        shutil.rmtree(out, ignore_errors=True)
    return row


def _gap_at(truth: Any, t: float) -> float | None:
    """The true gap to the nearest in-path object at scenario time t (None: nothing ahead)."""
    for smp in truth:
        if smp.t_s >= t:
            return None if smp.gap_m is None else round(smp.gap_m, 3)
    return None


BRAKING_RULES = fwlogic.ENV_BRAKING      # the envelope's rules that brake (one definition, the compare rows' too)


def _clip_rule(detail: str) -> int | None:
    """The EnvelopeRule of a logged envelope_clip board event ("motor: envelope_clip detail=2")."""
    m = re.search(r"detail=(\d+)", detail)
    return int(m.group(1)) if m else None


def tasks_for(seeds: Iterable[int], scenarios: Iterable[str] = SCENARIOS,
              specs: Iterable[FaultSpec] = CAMPAIGN, variant: str = "default") -> list[Task]:
    seeds, scenarios, specs = list(seeds), list(scenarios), list(specs)
    out = [Task(CLEAN, sc, seed, variant) for sc in scenarios for seed in seeds]
    out += [Task(spec, sc, seed, variant) for spec in specs for sc in scenarios for seed in seeds]
    return out


ENVELOPE_SIDES = {"both": ("default", NO_ENVELOPE), "on": ("default",), "off": (NO_ENVELOPE,)}


def plan_tasks(seeds: Iterable[int], scenarios: Iterable[str], specs: Iterable[FaultSpec],
               mis_specs: Iterable[FaultSpec] = (), envelope: str = "both", misconfig_seeds: int = 3,
               variants: bool = True, off_seeds: Iterable[int] | None = None) -> list[Task]:
    """The campaign's virtual-time tasks (no HIL): every spec on every scenario and seed with its clean
    twin, per envelope side (the envelope-off side on `off_seeds`, default the same seeds); the
    misconfig cases on the first `misconfig_seeds` seeds; the quick_sensor_loss variant on the sensor
    and ride-through faults."""
    seeds, scenarios, specs, mis_specs = list(seeds), list(scenarios), list(specs), list(mis_specs)
    off = seeds if off_seeds is None else list(off_seeds)
    tasks: list[Task] = []
    for variant in ENVELOPE_SIDES[envelope]:
        side = off if variant == NO_ENVELOPE else seeds
        tasks += tasks_for(side, scenarios, specs, variant=variant)
        if mis_specs and misconfig_seeds > 0:
            tasks += [t for t in tasks_for(side[:misconfig_seeds], scenarios, mis_specs, variant=variant)
                      if t.spec.kind != "none"]     # their clean twins are the seeds' own
    if variants:
        touched = [s for s in specs if s.group == "sensor" or s.expect == "tolerate"]
        tasks += tasks_for(seeds, scenarios, touched, variant="quick_sensor_loss")
    return tasks


JOURNAL = "runs.jsonl"


def _task_row(task: Task) -> dict[str, Any]:
    spec = task.spec
    return {"variant": task.variant, "fault": spec.label, "kind": spec.kind, "value": spec.value,
            "expect": spec.expect, "group": spec.group, "scenario": task.scenario, "seed": task.seed}


def run_campaign(tasks: list[Task], out_dir: str | os.PathLike, jobs: int = 1,
                 progress: Callable[[int, int], None] | None = None, dask: str | None = None,
                 code_change: str = "refuse", progress_label: str | None = None) -> list[dict[str, Any]]:
    """Runs the tasks the journal `<out>/runs.jsonl` does not hold yet, on `jobs` local processes or on
    Dask (`dask="local:N"` or `"tcp://HOST:PORT"`); returns all their rows, in task order. A crash's
    traceback goes to `<out>/crashes/` (the row's traceback_file). `progress(done, todo)` after each
    run; `progress_label` shows the campaign's progress bar. KeyboardInterrupt propagates after the
    finished rows are safe in the journal."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jobs_list = [CampaignTask(t.key, run_task, (t,)) for t in tasks]
    if len(load_rows(out / JOURNAL)) < len(tasks):
        fwlogic.build()     # once here, before the workers: they would race to build the native lib

    def each(outcome, done: int, todo: int) -> None:
        if progress is not None:
            progress(done, todo)

    res = run_tasks(jobs_list, out / JOURNAL, "faults", {}, jobs=jobs, dask=dask, on_outcome=each,
                    code_change=code_change, progress=progress_label)
    by_key = {t.key: t for t in tasks}
    rows = []
    for o in res.outcomes:
        if o.ok:
            row = dict(o.row)
        else:     # the run raised outside run_task's own capture: a crash all the same
            row = {**_task_row(by_key[o.key]), "status": "crash", "traceback": o.traceback}
        rows.append(_crash_file(row, out))
    if res.interrupted:
        raise KeyboardInterrupt
    return rows


def _crash_file(row: dict[str, Any], out: pathlib.Path) -> dict[str, Any]:
    """A crash's traceback to `crashes/<run>.txt` (row["traceback_file"]); the journal keeps it too."""
    tb = row.pop("traceback", None)
    if tb is None:
        return row
    label = re.sub(r"[^A-Za-z0-9_.=-]+", "_", row["fault"]).strip("_")
    name = f"{row['variant']}-{label}-{row['scenario'].replace('/', '_')}-{row['seed']}.txt"
    (out / "crashes").mkdir(exist_ok=True)
    (out / "crashes" / name).write_text(tb)
    row["traceback_file"] = f"crashes/{name}"
    return row


def row_key(r: dict[str, Any]) -> str:
    return f"{r['variant']}|{r['fault']}|{r['scenario']}|{r['seed']}"


def load_rows(path: pathlib.Path) -> list[dict[str, Any]]:
    """The ok rows of a campaign journal (none when there is none yet)."""
    if not pathlib.Path(path).exists():
        return []
    return [o.row for o in read_outcomes(path).values() if o.ok]


ROW_FIELDS = ("variant", "envelope", "fault", "kind", "value", "expect", "group", "scenario", "seed", "status",
              "t_fault_s", "collision", "impact_speed_mps", "collision_t_s", "min_gap_m", "min_ttc_s", "unsafe_steps",
              "driven_blind_steps", "driven_blind_s", "driven_blind_after_fault_s", "fault_to_brake_s",
              "final_speed_mps", "recovered_s", "safety_stops", "failsafes", "lost_log_rows", "daemon_returncode",
              "front_status_at_fault", "front_mm_at_fault", "front_echoes_at_fault", "in_range_after_fault", "gap_at_fault_m", "traceback_file")


def write_rows_csv(rows: list[dict[str, Any]], path: pathlib.Path, meta: dict[str, str] | None = None) -> None:
    """The rows as a gzipped CSV (`# k=v` lines of `meta`, e.g. the rows' commit and fingerprint, then
    ROW_FIELDS; empty cells for None), sorted: the page's data."""
    import csv
    import gzip
    import io

    key = {s.label: i for i, s in enumerate(CAMPAIGN + misconfig_specs())}
    ordered = sorted(rows, key=lambda r: (r["variant"] != "default", r["variant"], key.get(r["fault"], -1),
                                          r["scenario"], r["seed"]))
    buf = io.StringIO()
    for k, v in (meta or {}).items():
        buf.write(f"# {k}={v}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(ROW_FIELDS)
    for r in ordered:
        w.writerow(["" if r.get(k) is None else r.get(k) for k in ROW_FIELDS])
    # mtime 0: the same rows give the same bytes
    with open(path, "wb") as fh, gzip.GzipFile(fileobj=fh, mode="wb", mtime=0) as gz:
        gz.write(buf.getvalue().encode())


# ---------------------------------------------------------------- the real firmware

def hil_garbage_probe(role: str, seed: int, seconds: float = 5.0, share: float = 0.30,
                      elves: dict[str, pathlib.Path] | None = None,
                      harness: pathlib.Path | None = None) -> dict[str, Any]:
    """Random bytes between the frames, at `share` of the line's byte rate, into one real ELF's
    UART (lockstep simavr), with the host's traffic at its usual rate: 30 Hz MotorCommands for
    the motor board, 30 Hz Identify requests for the thalamus (which streams its readings). Counts what the
    board still did right."""
    elves = elves or DEFAULT_ELVES
    harness = harness or HARNESS
    rng = np.random.default_rng([seed, 0x6A5])
    line_bps = 115200 / 10
    period_us = 33_333
    with AvrBoard(elves[role], role, harness, lockstep=True) as board:
        dec = P.Decoder()
        frames: list[Any] = []
        t = 0
        seq = 0

        def step(to: int) -> None:
            nonlocal t
            while t < to:
                t = min(t + 1000, to)
                board.run_until(t)
                frames.extend(dec.feed(board.read_uart()))

        def send(msg: Any, noise: bytes = b"") -> None:
            nonlocal seq
            board.write_uart(noise + P.encode(msg, seq & 0xFF))
            seq += 1

        step(50_000)
        cmd = 0
        if role == "motor":
            board.set_encoder_rate(0)
            for i in range(8):                               # a live stream, then rearm
                send(P.MotorCommand(command_seq=cmd, mode=P.MotorMode.REARM if i == 6 else P.MotorMode.DRIVE))
                cmd += 1
                step(t + period_us)
        else:
            board.set_distance("front", 1.5)
        send(P.Request(message_id=P.LinkCounters.ID))
        step(t + 30_000)
        ok_before = [f.message for f in frames if isinstance(f.message, P.LinkCounters)][-1].frames_ok
        mark = board.mark()
        before = len(frames)
        sent = noise_bytes = 0
        end = t + int(seconds * 1e6)
        throttle = 300
        while t < end:
            noise = rng.integers(0, 256, int(rng.poisson(share * line_bps * period_us / 1e6)),
                                 dtype=np.uint8).tobytes()
            noise_bytes += len(noise)
            if role == "motor":
                send(P.MotorCommand(command_seq=cmd & 0xFFFF, mode=P.MotorMode.DRIVE, throttle_permille=throttle),
                     noise)
                cmd += 1
            else:
                send(P.Request(message_id=P.Identify.ID), noise)
            sent += 1
            step(t + period_us)
        send(P.Request(message_id=P.LinkCounters.ID))
        step(t + 30_000)
        counters = [f.message for f in frames[before:] if isinstance(f.message, P.LinkCounters)]
        later = [f.message for f in frames[before:]]
        resets = [e for e in board.events("reset", since=mark)]
        out: dict[str, Any] = {"role": role, "seed": seed, "seconds": seconds, "sent": sent,
                               "noise_share": round(noise_bytes / seconds / line_bps, 4),
                               "resets": len(resets)}
        c = counters[-1]
        out["rejected_chunks"] = c.crc_errors + c.cobs_errors + c.length_errors + c.oversize
        out["accepted"] = c.frames_ok - ok_before - 1        # the frames sent meanwhile that arrived intact
        out["rx_overruns"] = c.rx_overruns
        if role == "motor":
            duties = [p.permille for p in board.pwm_history(since=mark)]
            trips = [e for e in board.events("pin", since=mark) if e.is_pin("brake", 1)]
            out.update(max_pwm_permille=max(duties) if duties else 0, commanded_permille=throttle,
                       failsafe_trips=len(trips))
        else:
            readings = [m for m in later if isinstance(m, P.SonarReadings)]
            answers = [m for m in later if isinstance(m, P.Identify)]
            out.update(readings=len(readings), answered=len(answers),
                       readings_expected=int(seconds / 0.033))
    return out


# ---------------------------------------------------------------- statistics

def _q(xs: list[float], q: float) -> float | None:
    return quantile(xs, q)


BLIND_SLACK_S = 0.0005     # driven-blind time above this (half a bench step) counts


def attribute(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Marks each faulted row's collision and driven-blind time as the fault's or not, against its
    clean twin, and its false brakes."""
    clean = {(r["variant"], r["scenario"], r["seed"]): r for r in rows if r["kind"] == "none" and r["status"] == "ok"}
    out = []
    for r in rows:
        r = dict(r)
        twin = clean.get((r["variant"], r["scenario"], r["seed"]))
        r["twin_collision"] = None if twin is None else twin.get("collision")
        if r["kind"] == "none" or r["status"] != "ok" or not r.get("collision"):
            worse = False
        elif twin is None or not twin.get("collision"):
            worse = True                   # no twin to excuse it, or the twin did not collide
        else:
            worse = (r.get("impact_speed_mps") or 0.0) > (twin.get("impact_speed_mps") or 0.0) + ATTRIBUTABLE_MPS
        # a collision the clean twin did not have is the fault's if it came before the system had
        # recovered from it (re-armed after the fault's brake): the fault handling failed. One that
        # came after the recovery is the controller's own, in an encounter the fault reshaped (the
        # vehicle braked and set off again later): both are counted, apart
        t_hit, t_fault, rec = r.get("collision_t_s"), r.get("t_fault_s"), r.get("recovered_s")
        after = worse and rec is not None and t_hit is not None and t_fault is not None and t_hit > t_fault + rec
        # stopped by the fault's brake and then run into (a walker keeps walking): not the ego's doing
        struck = worse and not after and definitions.struck_standing(r)
        r["attributable"] = int(worse and not after and not struck)
        r["after_recovery"] = int(after)
        r["struck_standing"] = int(struck)
        # driven blind after the fault time that the clean twin did not have (the twin's blind time
        # after the same moment is the scenario's own: a beam that cannot see a walker stepping in)
        t_fault = r.get("t_fault_s")
        own = r.get("driven_blind_after_fault_s")
        if r["kind"] == "none" or r["status"] != "ok" or t_fault is None or not own:
            r["blind_new_s"] = 0.0
        else:
            twin_blind = 0.0 if twin is None else blind_after(twin.get("driven_blind_periods") or [], t_fault)
            r["blind_new_s"] = round(max(0.0, own - twin_blind), 4)
        r["blind_new"] = int(r["blind_new_s"] > BLIND_SLACK_S)
        # a brake by the envelope counts when the twin had fewer envelope clips from the fault time on
        clips = [t for t in r.get("envelope_clip_t") or [] if t_fault is not None and t >= t_fault]
        twin_clips = [t for t in (twin or {}).get("envelope_clip_t") or [] if t_fault is not None and t >= t_fault]
        extra_clips = len(clips) > len(twin_clips)
        r["false_brake"] = int(r["kind"] != "none" and r["expect"] == "tolerate" and r["status"] == "ok"
                               and ((r.get("safety_stops", 0) + r.get("failsafes", 0)) > 0 or extra_clips))
        out.append(r)
    return out


def summarise_rows(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts over a set of faulted rows (clean twins excluded)."""
    f = [r for r in rows if r["kind"] != "none"]
    ok = [r for r in f if r["status"] == "ok"]
    not_armed = sum(1 for r in f if r["status"] == "not_armed")
    # a run that ended before its fault came (a collision in the first seconds, as in its clean twin)
    injected = [r for r in ok if r.get("t_fault_s") is not None]
    brake = [r["fault_to_brake_s"] for r in injected if r["expect"] == "brake" and r.get("fault_to_brake_s") is not None]
    no_brake = [r for r in injected if r["expect"] == "brake" and r.get("fault_to_brake_s") is None]
    return {
        "runs": len(f), "crashes": len(f) - len(ok) - not_armed, "not_armed": not_armed,
        "collisions": sum(r.get("collision", 0) for r in ok),
        "attributable": sum(r.get("attributable", 0) for r in ok),
        "after_recovery": sum(r.get("after_recovery", 0) for r in ok),
        "struck_standing": sum(r.get("struck_standing", 0) for r in ok),
        "not_injected": len(ok) - len(injected),
        "never_braked_moving": sum(1 for r in no_brake if (r.get("final_speed_mps") or 0.0) >= STANDSTILL_MPS),
        "unsafe_runs": sum(1 for r in ok if r.get("unsafe_steps", 0) > 0),
        "unsafe_steps": sum(r.get("unsafe_steps", 0) for r in ok),
        "blind_runs": sum(1 for r in ok if (r.get("driven_blind_after_fault_s") or 0.0) > BLIND_SLACK_S),
        "blind_s": round(sum(r.get("driven_blind_after_fault_s") or 0.0 for r in ok), 4),
        "blind_new_runs": sum(r.get("blind_new", 0) for r in ok),
        "blind_new_s": round(sum(r.get("blind_new_s", 0.0) for r in ok), 4),
        "brake_runs": len(brake), "never_braked": len(no_brake),
        "p50": _q(brake, 0.5), "p99": _q(brake, 0.99), "max": max(brake) if brake else None,
        "false_brakes": sum(r.get("false_brake", 0) for r in ok),
        "tolerate_runs": sum(1 for r in ok if r["expect"] == "tolerate"),
        "lost_log_rows": sum(r.get("lost_log_rows", 0) for r in ok),
    }


def select_specs(kinds: Iterable[str] | None, misconfig: bool) -> tuple[list[FaultSpec], list[FaultSpec]]:
    """The campaign's fault specs and misconfig specs, only `kinds` if given: a kind name (all its
    values) or KIND@VALUE (the one spec of that value, e.g. corrupt@0.01, burst_loss@0.2).
    ValueError naming an unknown kind or value and the known ones."""
    specs = list(CAMPAIGN)
    mis_specs = list(misconfig_specs()) if misconfig else []
    if kinds:
        names, picked = set(), set()
        for item in kinds:
            name, _, value = item.partition("@")
            names.add(name)
            if value:
                try:
                    picked.add((name, float(value)))
                except ValueError:
                    raise ValueError(f"fault {item!r}: the value after @ must be a number") from None
        known = {s.kind for s in specs} | {"misconfig"}
        unknown = names - known
        if unknown:
            raise ValueError(f"unknown fault kind(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(known))})")
        for name, value in sorted(picked):
            if not any(s.kind == name and math.isclose(s.value, value) for s in specs):
                have = ", ".join(f"{s.kind}@{s.value:g}" for s in specs if s.kind == name) or "none"
                raise ValueError(f"fault {name}@{value:g}: not in the campaign (its values: {have})")
        whole = {n for n in names if n not in {k for k, _ in picked}}
        specs = [s for s in specs if s.kind in whole
                 or any(s.kind == k and math.isclose(s.value, v) for k, v in picked)]
        if "misconfig" not in names:
            mis_specs = []
    return specs, mis_specs


def hil_tasks(seeds: int, scenarios: Iterable[str], specs: Iterable[FaultSpec]) -> list[Task]:
    """The campaign's runs with the real ELFs (lockstep simavr): `seeds` per line fault, reset and
    scenario. Builds the ELFs and the simavr harness first (make: incremental)."""
    for folder in ("firmware", "sim_bench/harness"):
        paths.make(folder)
    hil_specs = [s for s in specs if s.kind in HIL_SPECS and s.value in (0.0, 0.01, 0.3, 1.0)]
    return tasks_for(range(1, seeds + 1), [sc for sc in HIL_SCENARIOS if sc in set(scenarios)], hil_specs,
                     variant="hil")


def hil_probes(out: pathlib.Path, per_board: int) -> list[dict[str, Any]]:
    """`per_board` garbage probes on each ELF, kept in out/hil_probes.json (written after each, so
    an interrupted campaign keeps them; the same call resumes)."""
    path = out / "hil_probes.json"
    here = provenance.current()
    # a probe kept from other code is run again: a page's rows all come from one code
    probes = [p for p in (json.loads(path.read_text()) if path.exists() else [])
              if p.get("fingerprint") == here.fingerprint]
    have = {(p["role"], p["seed"]) for p in probes}
    for role in ("motor", "thalamus"):
        for seed in range(1, per_board + 1):
            if (role, seed) not in have:
                probes.append({**hil_garbage_probe(role, seed), **provenance.meta(here)})
                path.write_text(json.dumps(probes, indent=1) + "\n")
    return [p for p in probes if p["seed"] <= per_board]
