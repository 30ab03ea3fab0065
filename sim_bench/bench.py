"""`eeec bench`: a scenario's World, the two boards and the real daemon, on one clock.

    result = run_bench(BenchOptions("stationary_hazard_10m", seed=1, out_dir="runs/x"))
    result.summary["collision"]

The orchestration: it builds the rig (sim_bench.emulated_rig, or the ELFs in simavr:
sim_bench.hil, --hil), the daemon, the fault plan (sim_bench.fault_plan) and the safety watch
(sim_bench.safety_watch), runs the bench step (sim_bench.physics_loop) on one of two clocks, and
writes the outputs (run log, truth, summary, plots).
- virtual time (the default): one thread steps the World, the boards and the daemon's core
  (sim_bench.lockstep_daemon) in lockstep on the bench's clock, the bytes between them on virtual
  cables (`sim_bench.vlink`); simavr boards run unpaced and are stepped to the bench time. The
  same scenario and seed give byte-identical logs, whatever the load.
- real time (`realtime=True`): the step runs on a 1 kHz wall-clock thread and the daemon is a
  subprocess (sim_bench.daemon_process); simavr boards are paced to the wall clock.
"""
from __future__ import annotations

import json
import pathlib
import time
from typing import Any, Callable

from eeec import paths
from eeec.controller_registry import is_eeec, make_controller
from eeec.mcap_log import export
from eeec.plot import plot_log
from eeec.runlog import RunLogError, read_log
from sim_bench import fault_kinds, misconfig
from sim_bench.bench_options import BenchOptions, BenchResult
from sim_bench.daemon_process import DaemonProcess, daemon_command
from sim_bench.emulated_rig import EmulatedRig
from sim_bench.fault_models import ArmedWatch
from sim_bench.fault_plan import Events, FaultPlan
from sim_bench.lockstep_daemon import LockstepDaemon, VirtualClock
from sim_bench.physics_loop import BenchLoop, Physics
from sim_bench.rig import BenchError, Rig
from sim_bench.safety_watch import SafetyWatch, blind_watch, monitors
from sim_bench.scenario import Scenario, load_scenario
from sim_bench.sonar import SonarArray, corner_mounts
from sim_bench.summary import TruthSample, TruthStream, summarise
from sim_bench.vlink import Cables
from sim_bench.world import World


START_TIMEOUT_S = 20.0                   # daemon start + identify + arm + ramp
LOCKSTEP_START_S = 10.0                  # the same in virtual time (no process start-up to wait for)


# ------------------------------------------------------------------ orchestration

def _default_out(opts: BenchOptions, sc: Scenario, seed: int) -> pathlib.Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    kind = ("hil" if opts.hil else "emu") + ("-rt" if opts.realtime else "")
    return paths.runs_dir() / f"bench-{sc.name}-s{seed}-{kind}-{stamp}"


def make_rig(opts: BenchOptions, world: World, out: pathlib.Path, seed: int, cables: Any = None,
             clock: Callable[[], float] = time.monotonic) -> Rig:
    if opts.hil:
        # imported here: simavr's side (sim_bench.hil, sim_bench.avr) is start-up time an emulated run never uses
        from sim_bench.hil import HilRig, LockstepHilRig

        if cables is not None:
            return LockstepHilRig(world, cables, elves=opts.elves, harness=opts.harness)
        return HilRig(world, elves=opts.elves, harness=opts.harness, seed=seed)
    return EmulatedRig(world, out / "dev", seed=seed, clock=clock, cables=cables, motor_start_s=opts.motor_start_s,
                       envelope=opts.envelope)


def _side_sonar_heading(opts: BenchOptions) -> float | None:
    """The side-sonar heading the controller's config declares (None: the paper's sideways sonars)."""
    if is_eeec(opts.controller):
        controller = make_controller(opts.controller, str(opts.model) if opts.model else None, opts.agent_config)
    else:
        controller = make_controller(opts.controller)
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
    event = Events(loop, rig, clock)
    stream = _start_outputs(opts, sc, seed, duration, out, "virtual")
    # the loop allocates a truth sample, states and frames per step and makes no reference
    # cycles: the cyclic collector's passes over a growing truth list cost a quarter of the run
    gc_was_enabled = gc.isenabled()
    gc.disable()
    watch: SafetyWatch | None = None     # set before the try: a failing daemon start must show its own error
    faults: FaultPlan | None = None
    k = 0
    t_loop0 = time.perf_counter()
    try:
        watch = SafetyWatch(cables, clock, rig.command_timeout_s()) if opts.faults else None
        blind = blind_watch(world, rig, cables, clock, opts.period_s)
        if rig.mode == "hil":
            armed = ArmedWatch()
            cables.watch_board_tx("motor", armed)
            loop.armed_hint = armed.is_armed
        loop.monitor = monitors(loop, watch, blind)
        faults = FaultPlan(opts.faults, rig, None, event, world, cables, clock, seed=seed,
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
    event = Events(physics.loop, rig, time.monotonic)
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
        faults = FaultPlan(opts.faults, rig, daemon, event, world, seed=seed)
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


__all__ = ["make_rig", "run_bench", "run_seed", "first_after"]
