"""eeec-plus is a controller like every other: the registry builds it, a bad parameter is refused
with its key, the bench drives it through the daemon with corner side sonars, SUMO through its twin."""
import pytest

from eeec.controller_registry import ControllerError, controllers, make_controller
from eeec.runlog import read_log
from sim_bench.bench import _side_sonar_heading, run_bench
from sim_bench.bench_options import BenchOptions


def test_registered_under_its_name_next_to_eeec():
    known = controllers()
    assert "eeec-plus" in known and "eeec" in known
    c = make_controller("eeec-plus")
    assert c.name == "eeec-plus" and c.closing_estimator == "tracker"
    assert make_controller().name == "eeec"          # eeec stays the default


def test_a_bad_parameter_is_refused_naming_key_and_value(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("headway_fear_s = 0.5\n")
    with pytest.raises(ControllerError, match="headway_fear_s = 0.5"):
        make_controller(f"eeec-plus:{f}")
    f.write_text("nope = 1\n")
    with pytest.raises(ControllerError, match="unknown key 'nope'"):
        make_controller(f"eeec-plus:{f}")


def test_the_bench_mounts_the_side_sonars_at_the_corners_for_it():
    assert _side_sonar_heading(BenchOptions("stationary_hazard_10m", controller="eeec-plus")) == 30.0
    assert _side_sonar_heading(BenchOptions("stationary_hazard_10m", controller="idm")) is None


@pytest.mark.slow
def test_bench_run_stops_for_the_hazard_and_logs_its_gap_law(tmp_path):
    res = run_bench(BenchOptions("stationary_hazard_10m", seed=1, duration_s=12.0, out_dir=tmp_path, plots=False,
                                 controller="eeec-plus"))
    s = res.summary
    assert not s["collision"] and s["final_speed_mps"] < 0.05 and s["min_gap_m"] > 0.3
    log = read_log(res.log_path)
    assert log.meta["controller"] == "eeec-plus"
    for col in ("desired_gap_m", "guard_gap_m", "ctrl_state", "fear_intensity", "level"):
        assert log.has(col), col
    assert "time_at_level_s" in s          # it has fear levels: the summary reports them


@pytest.mark.slow
def test_sumo_ring_runs_with_every_vehicle_eeec_plus():
    import dataclasses

    from sim_bench.traffic.cosim import RunOptions, run
    from sim_bench.traffic.scenarios import load_scenario

    sc = dataclasses.replace(load_scenario("ring"), duration_s=60.0, warmup_s=10.0)
    s = run(sc, RunOptions(controller="eeec-plus", penetration=1.0, seed=1, record=False)).summary
    assert s["controlled"] == s["vehicles"] and s["collisions"] == 0
    assert s["mean_speed_mps"] > 1.5        # not crawling (paper-faithful eeec: 0.34 m/s on this ring)


def test_config_show_names_its_parameter_file_and_its_amygdala():
    from eeec.effective_config import controller_rows

    rows, notes = controller_rows("eeec-plus", None, None)
    by_key = {r["key"]: r for r in rows}
    assert by_key["params.headway_fear_s"]["source"] == "eeec_plus.toml (shipped)"
    assert by_key["agent.fear.threshold"]["source"] == "default_config.toml (shipped)"
    assert "eeec-plus" in notes[0]


def test_daemon_cli_accepts_it():
    import argparse

    from eeec.controller_registry import controller_arg

    assert controller_arg("eeec-plus") == "eeec-plus"
    with pytest.raises(argparse.ArgumentTypeError):
        controller_arg("eeec-plux")


@pytest.mark.slow
def test_bench_with_a_fault_brakes_and_recovers(tmp_path):
    """The thalamus cable pulled for a second behind the aggressive leader: no collision (the
    daemon's failsafe and the controller's guard), and eeec-plus drives on after it."""
    from sim_bench.bench_options import Fault

    res = run_bench(BenchOptions("leader_aggressive", seed=3, duration_s=12.0, out_dir=tmp_path, plots=False,
                                 controller="eeec-plus", faults=[Fault("close_thalamus", 3.0, 1.0, when_driving=True)]))
    import csv

    assert not res.summary["collision"]
    truth = list(csv.DictReader(open(tmp_path / "truth.csv")))
    x_at = {round(float(r["t_s"]), 3): float(r["ego_x_m"]) for r in truth}
    assert x_at[12.0] - x_at[6.0] > 1.0     # driving again after the cable came back
