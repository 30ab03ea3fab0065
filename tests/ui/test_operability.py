"""An operable daemon: `eeec run --check` against the emulated boards on ptys, the operator log
(stderr and --log-file JSON lines), `eeec config show` with the source of every value,
`eeec bench --list` with descriptions, bench progress, and --ui misuse refused clearly."""
from __future__ import annotations

import json

import pytest

from .ui_util import eeec


@pytest.fixture
def emulated_boards(tmp_path):
    """Both board emulations (the firmware logic) on ptys, paced by the real-time physics thread."""
    from sim_bench.emulated_rig import EmulatedRig
    from sim_bench.physics_loop import Physics
    from sim_bench.scenario import load_scenario

    world = load_scenario("stationary_hazard_10m").build(1, auto_sonar=False)
    rig = EmulatedRig(world, tmp_path / "dev", seed=1)
    physics = Physics(world, rig, duration_s=600.0)
    physics.start()
    yield rig
    physics.stop_flag.set()
    physics.join(5)
    rig.close()


@pytest.mark.slow
def test_run_check_identifies_both_boards_and_prints_their_config(emulated_boards, tmp_path):
    cfg = tmp_path / "daemon.toml"
    cfg.write_text("[boards.thalamus]\nmedian_window = 1\n[timeouts]\nsonar_loss_s = 0.25\n")
    jlog = tmp_path / "daemon.jsonl"
    proc = eeec("run", "--thalamus", emulated_boards.thalamus_path, "--motor", emulated_boards.motor_path,
                "--config", str(cfg), "--check", "--log-file", str(jlog))
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, out + err
    for role in ("thalamus", "motor"):
        assert f"{role} board on" in out
    assert out.count("schema          0x") == 2 and "matches the host's" in out and "DIFFERS" not in out
    assert "firmware        0.1.0, build" in out
    lines = out.splitlines()
    median = next(ln for ln in lines if ln.strip().startswith("median_window"))
    assert median.split()[1] == "1" and "daemon config [boards.thalamus]" in median
    interval = next(ln for ln in lines if ln.strip().startswith("sonar_interval_ms"))
    assert interval.split()[1] == "33" and "board default" in interval
    timeout = next(ln for ln in lines if ln.strip().startswith("command_timeout_ms"))  # the motor board's
    assert timeout.split()[1] == "250"
    # the operator log: connects and identify on stderr, the same as JSON lines in the file
    assert "INFO    eeec.daemon identified: thalamus" in err and "identified: motor" in err
    assert "sonar_loss_s = 0.25 (default 0.3)" in err
    records = [json.loads(ln) for ln in jlog.read_text().splitlines()]
    events = {r.get("event") for r in records}
    assert {"config_loaded", "config_value", "connect", "identified"} <= events
    assert all({"ts", "level", "logger", "msg"} <= r.keys() for r in records)


def test_run_check_names_a_board_that_does_not_answer(tmp_path):
    """A port that is there but silent: the check waits for Identify and names the board; a port
    that is not there at all is refused at once (issue 25: "no such port", with the ports seen)."""
    import os
    import pty

    masters = []
    names = []
    for _ in range(2):
        master, slave = pty.openpty()     # a serial port with nobody behind it
        masters.append(master)
        names.append(os.ttyname(slave))
        masters.append(slave)
    try:
        proc = eeec("run", "--thalamus", names[0], "--motor", names[1], "--check")
        out, err = proc.communicate(timeout=120)
    finally:
        for fd in masters:
            os.close(fd)
    assert proc.returncode == 1, out + err
    assert "thalamus board on" in out and "no Identify answer within" in out and "Traceback" not in err
    proc = eeec("run", "--thalamus", str(tmp_path / "nothing"), "--motor", str(tmp_path / "nothing2"), "--check")
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 2 and "no such port" in err and "Traceback" not in err


def test_config_show_gives_every_value_and_its_source(tmp_path):
    cfg = tmp_path / "d.toml"
    cfg.write_text("[speed_loop]\nkp_permille_per_mps = 300.0\n[boards.motor]\ncommand_timeout_ms = 200\n")
    agent = tmp_path / "a.toml"
    agent.write_text("[levels]\nhysteresis = 0.04\n")
    proc = eeec("config", "show", "--config", str(cfg), "--agent-config", str(agent))
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    rows = {ln.split()[0]: ln for ln in out.splitlines() if ln and not ln.startswith("#")}
    assert rows["speed_loop.kp_permille_per_mps"].split()[1:] == ["300.0", str(cfg)]
    assert rows["speed_loop.ki_permille_per_m"].split()[1:] == ["150.0", "default"]
    assert rows["boards.motor.command_timeout_ms"].split()[1:] == ["200", str(cfg)]
    assert rows["agent.levels.hysteresis"].split()[1:] == ["0.04", str(agent)]
    assert rows["agent.learning.window_s"].split()[-1] == "default"
    proc = eeec("config", "show", "--json")
    out, _ = proc.communicate(timeout=60)
    doc = json.loads(out)
    fear = next(r for r in doc["controller"] if r["key"] == "agent.fear.threshold")
    assert fear["source"] == "default_config.toml (shipped)" and fear["value"] == 0.04
    proc = eeec("config", "show", "--controller", "idm")
    out, _ = proc.communicate(timeout=60)
    assert "params.min_gap_m" in out and "idm.toml (shipped)" in out
    bad = tmp_path / "bad.toml"
    bad.write_text("[timeouts]\nsonar_loss_s = -1\n")
    proc = eeec("config", "show", "--config", str(bad))
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "sonar_loss_s" in err and "-1" in err and "Traceback" not in err


def test_bench_list_describes_each_scenario():
    proc = eeec("bench", "--list")
    out, _ = proc.communicate(timeout=60)
    lines = {ln.split()[0]: ln for ln in out.splitlines()}
    assert "Stationary road hazard 10 m ahead" in lines["stationary_hazard_10m"]
    assert "Pedestrian" in lines["pedestrian"] and "comparison/ccrs" in lines
    assert all("(no description)" not in ln and "cannot be loaded" not in ln for ln in lines.values())


def test_ui_misuse_on_the_bench_is_refused_clearly(tmp_path):
    for args, why in ((["--ui"], "--ui needs --realtime"),
                      (["--realtime", "--seeds", "1-2", "--ui"], "--ui with --seeds"),
                      (["--realtime", "--ui", "0.0.0.0:8123"], "--ui-allow-remote"),
                      (["--realtime", "--ui", "tablet:80"], "not an IP address")):
        proc = eeec("bench", *args, "--out", str(tmp_path / "x"))
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 2 and why in err and "Traceback" not in err, (args, err)
    assert not (tmp_path / "x").exists()


def test_a_bench_run_reports_progress(tmp_path):
    """run_bench calls progress as scenario time goes; the CLI shows it (redrawn on a terminal,
    a line per tenth on a pipe once a run has taken a few seconds, nothing with --quiet)."""
    import io

    from sim_bench.bench import run_bench

    from sim_bench.bench_options import BenchOptions
    from sim_bench.cli import _RunProgress

    calls: list[tuple[float, float]] = []
    run_bench(BenchOptions("stationary_hazard_10m", duration_s=5.0, out_dir=tmp_path / "r", plots=False),
              progress=lambda st, d: calls.append((st, d)))
    assert len(calls) >= 4 and calls[-1][0] >= 4.0 and all(d == 5.0 for _, d in calls)
    assert [st for st, _ in calls] == sorted(st for st, _ in calls)

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty = Tty()
    bar = _RunProgress("run", stream=tty)
    for k in range(11):
        bar(k * 6.0, 60.0)
    bar.close()
    assert tty.getvalue().count("\r") >= 11 and "60.0/60 s" in tty.getvalue()
    pipe = io.StringIO()
    bar = _RunProgress("run", stream=pipe)
    bar.PLAIN_AFTER_S = 0.0
    for k in range(101):
        bar(k * 0.6, 60.0)
    lines = pipe.getvalue().splitlines()
    assert len(lines) == 11 and lines[-1].startswith("run: 60.0/60 s of scenario time")
    quiet = io.StringIO()
    bar = _RunProgress("run", stream=quiet, enabled=False)
    bar(30.0, 60.0)
    assert quiet.getvalue() == ""
