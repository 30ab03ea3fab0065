"""Virtual time: the same seed gives the same bytes, and the outcome agrees with real time."""
from __future__ import annotations

import hashlib
import json
import subprocess
import sys

import pytest

from sim_bench.bench import run_bench

from sim_bench.bench_options import BenchOptions

pytestmark = pytest.mark.slow

OUTPUTS = ("run.csv", "truth.csv", "summary.json")


def digests(out) -> dict[str, str]:
    return {name: hashlib.sha256((out / name).read_bytes()).hexdigest() for name in OUTPUTS}


def run_twice(tmp_path, scenario, seed, duration, load: bool = False, **kw):
    outs = []
    burners: list[subprocess.Popen] = []
    try:
        for i in range(2):
            if load and i == 1:
                # the second run on a loaded machine: both cores busy with something else
                burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
            out = tmp_path / f"run{i}"
            run_bench(BenchOptions(scenario, seed=seed, duration_s=duration, out_dir=out, plots=False, **kw))
            outs.append(out)
    finally:
        for b in burners:
            b.kill()
            b.wait()
    return outs


def test_the_same_seed_gives_byte_identical_outputs_even_under_load(tmp_path):
    a, b = run_twice(tmp_path, "leader_aggressive", 7, 20.0, load=True)
    assert digests(a) == digests(b)
    s = json.loads((a / "summary.json").read_text())
    assert s["clock"] == "virtual" and s["ticks"] > 500   # a real run, not an empty one
    # and another seed is another run
    run_bench(BenchOptions("leader_aggressive", seed=8, duration_s=20.0, out_dir=tmp_path / "other", plots=False))
    assert digests(tmp_path / "other")["truth.csv"] != digests(a)["truth.csv"]


def test_faults_repeat_exactly_too(tmp_path):
    from sim_bench.bench_options import Fault

    faults = [Fault("corrupt", 0.0, value=0.01), Fault("close_thalamus", 3.0, value=1.0)]
    a, b = run_twice(tmp_path, "stationary_hazard_10m", 1, 8.0, faults=faults)
    assert digests(a) == digests(b)
    s = json.loads((a / "summary.json").read_text())
    assert s["link"]["thalamus"]["crc_errors"] > 0 and s["link"]["events"].get("reconnect", 0) >= 1


def test_skipping_idle_board_polls_changes_no_byte(tmp_path, monkeypatch):
    """The lockstep bench polls a board only when it is due (EmulatedBoard.due); polling every
    step must give the very same run, faults and all."""
    from sim_bench import boards
    from sim_bench.bench_options import Fault

    faults = [Fault("corrupt", 0.0, value=0.005), Fault("close_thalamus", 4.0, value=1.0)]
    outs = []
    for skip in (False, True):
        monkeypatch.setattr(boards.EmulatedBoard, "skip_idle_polls", skip)
        out = tmp_path / f"skip{skip}"
        run_bench(BenchOptions("leader_aggressive", seed=3, duration_s=15.0, out_dir=out, plots=False,
                               faults=faults))
        outs.append(out)
    assert digests(outs[0]) == digests(outs[1])


def test_the_short_paths_change_no_byte_through_board_resets(tmp_path, monkeypatch):
    """The short poll of a board with nothing on its ports, and the motor board's skipped call for
    an unchanged encoder count, give the very run the full calls give, through a motor board reset
    and a watchdog reset (the logic forgets the count when it boots) and a line fault."""
    from sim_bench import boards
    from sim_bench.bench_options import Fault

    faults = [Fault("reset_motor", 3.0), Fault("watchdog_motor", 6.0), Fault("watchdog_thalamus", 7.0),
              Fault("burst_loss", 9.0, value=0.3)]
    outs = []
    for skip in (False, True):
        monkeypatch.setattr(boards.EmulatedBoard, "skip_idle_polls", skip)
        out = tmp_path / f"skip{skip}"
        run_bench(BenchOptions("leader_aggressive", seed=2, duration_s=12.0, out_dir=out, plots=False,
                               faults=faults))
        outs.append(out)
    assert digests(outs[0]) == digests(outs[1])
    s = json.loads((outs[1] / "summary.json").read_text())
    assert s["ticks"] > 200 and {e["name"] for e in s["bench_events"]} >= {"reset_motor", "watchdog_motor"}


@pytest.mark.hil
def test_hil_in_virtual_time_is_deterministic(tmp_path, firmware_elves, avr_harness):
    a, b = run_twice(tmp_path, "stationary_hazard_10m", 1, 6.0, hil=True, elves=firmware_elves,
                     harness=avr_harness)
    assert digests(a) == digests(b)
    s = json.loads((a / "summary.json").read_text())
    assert s["mode"] == "hil" and s["clock"] == "virtual" and s["ticks"] > 100


# ------------------------------------------------------------------ agreement with real time

# (scenario, seed, duration): a hazard stop, a pedestrian stop, car following
AGREEMENT_RUNS = [("stationary_hazard_10m", 2, 14.0), ("pedestrian", 3, 12.0), ("leader_calm", 2, 15.0)]
LEVEL_GAP_TOL_M = 0.15
MIN_GAP_TOL_M = 0.10
REALTIME_REPS = 3
# what the wall clock varies and virtual time fixes: the bench step (about 1 ms) and when the
# daemon process starts against the sonar round robin (one of its three 33 ms slots)
STEPS_S = (0.0009, 0.00095, 0.001, 0.00105, 0.0011)
DAEMON_STARTS_S = (0.0, 0.033, 0.066)
# ... and when the motor board powers up against the thalamus: the vehicle arms on its status
# frames, so this sets the scenario clock against the pings (pedestrian seed 3: 0.36, 0.45 or
# 0.55 m of min gap by which 33 ms slot; a CI run met 0.55 m when only the daemon's start varied)
MOTOR_STARTS_S = (0.0, 0.033, 0.066)


def host_stalled(run) -> bool:
    """The daemon process went without a tick during the scenario for longer than the motor
    board's command timeout (the machine was busy): the board stops the car, as it must, and
    the run is no reference."""
    times = [r["t_s"] for r in run.rows]
    timeout = run.summary["motor_command_timeout_s"]
    return any(b - a > timeout for a, b in zip(times, times[1:]))


def test_real_time_outcomes_are_outcomes_of_virtual_time(bench_run, tmp_path):
    """Every real-time run of a seed ends as one of the virtual-time runs of that seed does.

    A single pair cannot be compared to 0.1 m: near a level boundary (fear 0.620 against a
    boundary at 0.62, seen on stationary_hazard_10m seed 2) a difference in the fourth decimal
    moves the decision by one front-sonar cycle, 0.3 m at 3 m/s, and two real-time runs of
    the seed differ in the same way. So virtual time runs the seed over what the wall clock
    varies (STEPS_S x DAEMON_STARTS_S x MOTOR_STARTS_S), and each real-time run's outcome must lie within that
    ensemble's range widened by the tolerance: the same collision outcome, the min gap within
    0.1 m (or half the ensemble's own spread, if wider), the gap at each level's first tick within 0.15 m, for each level that both reach
    (whether fear touches a level at all can flip in the same way). A real-time run whose
    physics or daemon stalled (the machine was busy) is no reference and is run again. A late
    physics tick catches up a period at a time (bench.Physics): stepped at once, the motor board
    saw a stall's encoder edges together and its encoder check stopped the car (leader_calm seed
    2 kept a 3.7-4.5 m min gap under load). docs/virtual-time.md."""
    for scenario, seed, duration in AGREEMENT_RUNS:
        virt = []
        for k, step in enumerate(STEPS_S):
            for start in DAEMON_STARTS_S:
                for motor in MOTOR_STARTS_S:
                    out = tmp_path / f"{scenario}-{k}-{start}-{motor}"
                    virt.append(run_bench(BenchOptions(scenario, seed=seed, duration_s=duration, out_dir=out,
                                                       plots=False, truth_csv=False, period_s=step,
                                                       daemon_start_s=start, motor_start_s=motor)).summary)
        clean = []
        for i in range(2 * REALTIME_REPS):
            if len(clean) == REALTIME_REPS:
                break
            run = bench_run(scenario, seed, duration, realtime=True, rep=i)
            real = run.summary
            # a run whose physics thread stalled (a step later than 50 ms) or whose daemon did
            # (the board's command timeout: a failsafe stop) is not real time any more: the
            # machine was busy; it is run again
            if not real["physics_overruns"] and not host_stalled(run):
                clean.append((i, real))
        assert len(clean) >= 2, f"{scenario}: the real-time runs kept stalling"
        for i, real in clean:
            where = f"{scenario} seed {seed}, real-time rep {i}"
            assert {v["collision"] for v in virt} == {real["collision"]}, where
            gaps = [v["min_gap_m"] for v in virt]
            # car following amplifies timing: on leader_calm seed 2 the ensemble's min gap spans
            # 1.82-2.26 m and a real-time run reached 2.36 m (CI, 2026-12-15), since the wall clock
            # also varies the daemon's latency, which the ensemble does not. The band widens with
            # the spread the ensemble itself shows, by half of it.
            tol = max(MIN_GAP_TOL_M, 0.5 * (max(gaps) - min(gaps)))
            assert min(gaps) - tol <= real["min_gap_m"] <= max(gaps) + tol, \
                (where, real["min_gap_m"], sorted(gaps), tol)
            for level, entry in real["level_entry"].items():
                refs = [v["level_entry"][level]["gap_m"] for v in virt
                        if level in v["level_entry"] and v["level_entry"][level]["gap_m"] is not None]
                if level == "very_low" or entry["gap_m"] is None or not refs:
                    # the first tick (the starting gap, not a decision), or nothing in the lane
                    # (a pedestrian the sonar sees at the kerb: no true in-path gap to compare)
                    continue
                assert min(refs) - LEVEL_GAP_TOL_M <= entry["gap_m"] <= max(refs) + LEVEL_GAP_TOL_M, \
                    (where, level, entry["gap_m"], sorted(refs))


# ------------------------------------------------------------------ sweeps

def eeec(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "eeec.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def rows(path) -> list[str]:
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")]
    return [lines[0]] + sorted(lines[1:])


def test_a_sweep_writes_one_row_per_seed_whatever_the_jobs(tmp_path):
    one, two = tmp_path / "j1.csv", tmp_path / "j2.csv"
    p1 = eeec("bench", "stationary_hazard_10m", "--seeds", "1-4", "--duration", "10", "--out", str(one))
    p2 = eeec("bench", "stationary_hazard_10m", "--seeds", "1-4", "--duration", "10", "--jobs", "2",
              "--out", str(two))
    assert p1.returncode == 0 and p2.returncode == 0, p1.stderr + p2.stderr
    assert rows(one) == rows(two)
    assert len(rows(one)) == 5
    assert "collisions    0/4 = 0.00 % (95 % Wilson CI 0.00-" in p1.stdout, p1.stdout
    assert "min gap" in p1.stdout
    # each row is the single run of its seed
    single = run_bench(BenchOptions("stationary_hazard_10m", seed=3, duration_s=10.0, out_dir=tmp_path / "s3",
                                    plots=False)).summary
    row3 = next(ln for ln in rows(one)[1:] if ln.startswith("3,"))
    assert f"{single['min_gap_m']:g}" in row3.split(",") or str(single["min_gap_m"]) in row3, (row3, single)
    # a rerun resumes: nothing left to do
    p3 = eeec("bench", "stationary_hazard_10m", "--seeds", "1-4", "--duration", "10", "--out", str(one))
    assert p3.returncode == 0 and "(4 resumed, 0 run now)" in p3.stdout, p3.stdout + p3.stderr


@pytest.mark.parametrize("args,names", [
    (["--seeds", "1-x"], "--seeds"),
    (["--seeds", "9-3"], "--seeds"),
    (["no_such_scenario", "--seeds", "1-3"], "no_such_scenario"),
    (["--seeds", "1-3", "--jobs", "0"], "--jobs"),
    (["--seeds", "1-3", "--realtime"], "--realtime"),
    (["--seed", "2", "--seeds", "1-3"], "--seeds"),
    (["--jobs", "2"], "--jobs"),
])
def test_bad_bench_arguments_get_a_clear_error_and_no_traceback(args, names):
    p = eeec("bench", *args, timeout=60)
    assert p.returncode == 2, p.stdout + p.stderr
    assert names in p.stderr and "Traceback" not in p.stderr, p.stderr


def test_ctrl_c_keeps_the_finished_rows_and_the_same_command_resumes(tmp_path):
    import signal
    import time

    csv_path = tmp_path / "sweep.csv"
    cmd = [sys.executable, "-m", "eeec.cli", "bench", "leader_aggressive", "--seeds", "1-12", "--jobs", "2",
           "--duration", "30", "--out", str(csv_path)]
    # a background job of a non-interactive shell ignores SIGINT: give the child the default, as a terminal would
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(rows(csv_path) if csv_path.exists() else []) < 3:
        time.sleep(0.1)     # until two seeds are done
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 130, out + err
    assert "Run the same command again to resume" in err and "Traceback" not in err, err
    kept = rows(csv_path)[1:]
    assert 2 <= len(kept) < 12
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"({len(kept)} resumed, {12 - len(kept)} run now)" in again.stdout, again.stdout
    assert len(rows(csv_path)) == 13 and set(kept) <= set(rows(csv_path))
