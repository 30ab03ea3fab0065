"""The oracles: the physical one stops wherever stopping was possible and hits only what no
controller could miss; the sensor bound brakes from the first front echo on (the earliest a
controller on this sonar can act); the old sensor oracle brakes at the first echo inside its
stopping distance (kept as the reference the bound must beat)."""
from __future__ import annotations

import pytest

from eeec.controller_registry import ControllerError, make_controller
from sim_bench.bench import run_bench
from sim_bench.bench_options import BenchOptions
from sim_bench.fwlogic import build_constant
from sim_bench.scenario import load_scenario

pytestmark = pytest.mark.slow


def standing_pedestrian(ahead_m: float, appear_s: float = 4.0):
    """The ego accelerates from rest to its 3 m/s cruise; at appear_s a pedestrian stands in
    the lane ahead_m in front of it."""
    return load_scenario("pedestrian").with_changes({
        "road_users": [{"kind": "pedestrian", "appear_t_s": appear_s, "ahead_m": ahead_m, "mode": "stand",
                        "start_y_m": 0.0, "stop_y_m": 0.0}], "duration_s": 8.0})


def run(tmp_path, sc, controller):
    return run_bench(BenchOptions(sc, seed=1, out_dir=tmp_path / controller, plots=False, controller=controller)).summary


def test_where_stopping_is_possible_the_physical_oracle_stops(tmp_path):
    s = run(tmp_path, standing_pedestrian(2.0), "oracle-physical")
    assert not s["collision"] and s["final_speed_mps"] < 0.05 and s["min_gap_m"] < 2.0
    # and it stays stopped while the pedestrian stands there: no creep toward it
    assert s["final_gap_m"] == pytest.approx(s["min_gap_m"], abs=0.01)


def test_a_pedestrian_inside_the_braking_distance_is_unavoidable(tmp_path):
    # 0.3 m ahead at about 3 m/s: the tyres need 0.57 m, so every controller hits it
    sc = standing_pedestrian(0.3)
    for c in ("oracle-physical", "oracle-sensor"):
        s = run(tmp_path, sc, c)
        assert s["collision"] and s["impact_object"] == "pedestrian" and s["impact_speed_mps"] > 1.0, c


def test_the_sensor_oracle_brakes_on_the_echo(tmp_path):
    # it brakes on the echo and never reaches the pedestrian. Afterwards it edges closer: it brakes
    # only inside its stopping distance (issue 22: not a sensor bound) and the daemon holds it to
    # creep while the standing wheel gives no speed (it may still be creeping at the run's end, so
    # the final speed is bounded by creep, not by 0); the motor board's envelope keeps it outside
    # its margin
    s = run(tmp_path, standing_pedestrian(2.0), "oracle-sensor")
    margin_m = build_constant("EEEC_ENVELOPE_MARGIN_MM") / 1000.0
    assert not s["collision"] and s["min_gap_m"] > margin_m
    assert s["final_speed_mps"] < 0.3


def test_the_physical_oracle_refuses_a_real_time_run_and_parameters(tmp_path):
    with pytest.raises(ControllerError, match="no parameter file"):
        make_controller("oracle-physical:x.toml")
    c = make_controller("oracle-physical")
    from eeec.controller import Percept

    with pytest.raises(RuntimeError, match="lockstep bench"):
        c.step(Percept(front_m=1.0, ego_speed_mps=1.0, closing_speed_mps=1.0), 0.0)


@pytest.mark.parametrize("name", ["cpna_75", "cpfa_25"])
def test_the_physical_oracle_reads_a_crossing_dummys_script_and_stops(tmp_path, name):
    """Euro NCAP crossing: the dummy stands still, then accelerates across. The oracle predicts
    its scripted walk (not its present velocity, which is zero at the kerb) and stops for it."""
    for seed in (1, 2, 3):
        s = run_bench(BenchOptions(f"comparison/{name}", seed=seed, out_dir=tmp_path / f"{name}-{seed}",
                                   plots=False, controller="oracle-physical")).summary
        assert not s["collision"], (name, seed)


def test_side_intrusion_builds_corner_sonars_and_stops_for_the_issue_s_pedestrian(tmp_path):
    """Seed 9106 of the 6C pedestrian (issue 14): the paper's agent sees it with the front sonar
    0.8 m ahead at 2.9 m/s and hits it; with the side-intrusion option the right corner sonar sees
    it walk toward the lane and the agent stops short."""
    seen = {}

    def on_start(loop, daemon):
        seen["headings"] = [s.mount.heading_deg for s in loop.world.sonars.sonars]

    # the controllers' own decisions: the motor board's envelope (issue 21) stops the paper's agent too
    plain = run_bench(BenchOptions("pedestrian", seed=9106, out_dir=tmp_path / "plain", plots=False,
                                   controller="eeec", envelope=False)).summary
    side = run_bench(BenchOptions("pedestrian", seed=9106, out_dir=tmp_path / "side", plots=False,
                                  controller="eeec-side", envelope=False), on_start=on_start).summary
    assert plain["collision"] and plain["impact_object"] == "pedestrian"
    assert not side["collision"] and side["min_gap_m"] > 0.2
    assert seen["headings"] == [0, 30.0, -30.0]
    # and the motor board's envelope alone brakes the paper's agent for it: seen 0.8 m ahead at
    # 2.9 m/s it cannot stop (2.4 m at the envelope's reaction and brake), so the claim is the
    # slower impact (session 10: 1.68 against 3.03 m/s; at 45ea65a the envelope's run missed it)
    guarded = run_bench(BenchOptions("pedestrian", seed=9106, out_dir=tmp_path / "guarded", plots=False,
                                     controller="eeec")).summary
    assert not guarded["collision"] or guarded["impact_speed_mps"] < 0.7 * plain["impact_speed_mps"]


def test_the_physical_oracle_does_not_step_over_a_grazing_contact(tmp_path):
    """Seed 334 of 6C: a fast walker would just be leaving the lane as the ego arrives, a contact
    at the lane's far edge that lasts a few milliseconds of prediction time. An oracle that
    sampled its prediction every 20 ms saw it on alternate ticks only and hit at 2.8 m/s."""
    s = run_bench(BenchOptions("pedestrian", seed=334, out_dir=tmp_path / "p334", plots=False,
                               controller="oracle-physical")).summary
    assert not s["collision"]


def _summary(tmp_path, sc, seed, controller):
    name = sc if isinstance(sc, str) else "built"
    return run_bench(BenchOptions(sc, seed=seed, out_dir=tmp_path / f"{name.replace('/', '-')}-{seed}-{controller}",
                                  plots=False, truth_csv=False, controller=controller, envelope=False)).summary


@pytest.mark.parametrize("name", ["cpna_25", "cpna_75", "cpfa_25"])
def test_the_sensor_bound_avoids_whatever_the_old_sensor_oracle_avoided(tmp_path, name):
    """On fixed seeds of the crossing tests where the old oracle hit 9-11 in 100 (issue 22): the
    bound never collides where the last-moment oracle did not (it is at least as good on the same
    sonar), and it stops short (it brakes at the first echo, not inside the stopping distance)."""
    hits_old = hits_bound = 0
    for seed in range(1, 6):
        old = _summary(tmp_path, f"comparison/{name}", seed, "oracle-sensor")
        bound = _summary(tmp_path, f"comparison/{name}", seed, "oracle-sensor-bound")
        hits_old += int(old["collision"])
        hits_bound += int(bound["collision"])
        if not old["collision"]:
            assert not bound["collision"], (name, seed)
    assert hits_bound <= hits_old


def test_a_collision_avoidable_only_by_braking_at_first_sight(tmp_path):
    """Built by hand: Euro NCAP CPFA-25 with the ego at a fixed 35 km/h (scaled, 1.94 m/s), sonar
    seed 3. The dummy from the far side echoes 4.95 m ahead from the start, well off the path.
    The last-moment oracle waits until it is inside its stopping distance, lets go as it slows
    (the distance shrinks with the speed) and meets the dummy walking into its path; the bound
    brakes at that first echo and stops more than 4 m short. The physical oracle avoids it too,
    so the old oracle's collision was neither unavoidable nor sensor-limited: it was a decision."""
    sc = load_scenario("comparison/cpfa_25").with_changes({"ego": {"speed_mps": 1.9444}})
    old = _summary(tmp_path, sc, 3, "oracle-sensor")
    bound = _summary(tmp_path, sc, 3, "oracle-sensor-bound")
    phys = _summary(tmp_path, sc, 3, "oracle-physical")
    assert old["collision"] and old["impact_object"] == "pedestrian"
    assert not bound["collision"] and bound["min_gap_m"] > 4.0
    assert not phys["collision"]


def test_the_sensor_bound_brakes_on_any_front_echo_and_drives_on_a_clear_beam():
    from eeec.controller import Percept

    c = make_controller("oracle-sensor-bound")
    far = c.step(Percept(front_m=9.5, ego_speed_mps=1.0, closing_speed_mps=-2.0), 0.0)
    assert far.command.emergency and far.command.brake == 1.0 and far.command.accel_mps2 < -5.0
    held = c.step(Percept(front_m=3.0, ego_speed_mps=0.0, closing_speed_mps=0.0), 0.1)
    assert held.command.brake == 1.0           # standing, with something ahead: it stays
    clear = c.step(Percept(front_m=None, ego_speed_mps=0.0, closing_speed_mps=0.0), 0.2)
    assert clear.command.brake == 0.0 and clear.command.accel_mps2 > 0.0
    with pytest.raises(ControllerError, match="no parameter file"):
        make_controller("oracle-sensor-bound:x.toml")
