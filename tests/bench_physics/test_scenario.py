"""Scenarios as data: every shipped file loads and runs; bad files are refused clearly."""
from __future__ import annotations

import pathlib

import pytest

from sim_bench.road_users import PROFILES, HumanDrivenVehicle, Pedestrian, StationaryHazard
from sim_bench.scenario import ScenarioError, list_scenarios, load_scenario
from sim_bench.vehicle import COAST

REQUIRED = {"stationary_hazard", "leader_calm", "leader_aggressive", "pedestrian", "neighbours"}


def test_the_paper_scenarios_are_shipped():
    assert REQUIRED <= set(list_scenarios())


@pytest.mark.parametrize("name", list_scenarios())
def test_every_shipped_scenario_loads_builds_and_runs(name):
    sc = load_scenario(name)
    assert sc.name == name and sc.description and sc.duration_s > 0
    world = sc.build()
    state = None
    for _ in range(20):
        state = world.step(0.05, COAST)
    assert state.t == pytest.approx(1.0)
    assert state.readings or world.auto_sonar is False


def test_stationary_hazard_draws_distance_and_speed_from_the_paper_ranges():
    sc = load_scenario("stationary_hazard")
    for seed in range(20):
        world = sc.build(seed=seed)
        hazard = world.user("hazard")
        assert isinstance(hazard, StationaryHazard)
        assert 5.0 <= world.state.gap_m <= 17.0
        assert 1.0 <= world.ego.v <= 3.0


def test_leader_scenarios_start_7_m_apart_at_1_to_3_mps():
    for name in ("leader_calm", "leader_aggressive"):
        world = load_scenario(name).build(seed=3)
        leader = world.user("leader")
        assert isinstance(leader, HumanDrivenVehicle)
        assert world.state.gap_m == pytest.approx(7.0)
        assert 1.0 <= leader.speed_mps <= 3.0 and 1.0 <= world.ego.v <= 3.0
    assert load_scenario("leader_aggressive").build().user("leader").profile.name == "aggressive"
    assert load_scenario("leader_calm").build().user("leader").profile.name == "calm"


def test_same_seed_same_traffic_other_seed_other_traffic():
    sc = load_scenario("leader_aggressive")

    def trace(seed):
        w = sc.build(seed=seed)
        return [round(w.step(0.1, COAST).gap_m, 9) for _ in range(100)]

    assert sc.draw(seed=4) == sc.draw(seed=4)
    assert sc.draw(seed=4) != sc.draw(seed=5)
    assert trace(4) == trace(4)
    assert trace(4) != trace(5)


def test_pedestrian_scenario_is_random_in_time_distance_and_behaviour():
    sc = load_scenario("pedestrian")
    draws = [sc.draw(seed=s)["road_users"][0] for s in range(30)]
    assert all(3.0 <= d["appear_t_s"] <= 8.0 and 1.6 <= d["ahead_m"] <= 2.4 for d in draws)
    assert {d["mode"] for d in draws} == {"stand", "cross"}
    assert isinstance(sc.build().user("pedestrian"), Pedestrian)


def test_neighbours_are_seen_by_the_side_sonars():
    world = load_scenario("neighbours").build(seed=2)
    names = set()
    for _ in range(40):
        for r in world.step(0.01, COAST).readings:
            if r.distance_m is not None:
                names.add(r.name)
    assert {"left", "right"} <= names


def test_adding_a_road_user_does_not_change_the_others_draws(tmp_path):
    base = (pathlib.Path(load_scenario("leader_calm").source).name)
    assert base == "leader_calm.toml"
    one = write(tmp_path, "one", LEADER)
    two = write(tmp_path, "two", LEADER + HAZARD)
    a, b = load_scenario(one).draw(), load_scenario(two).draw()
    assert a["road_users"][0] == b["road_users"][0]
    assert a["ego_speed_mps"] == b["ego_speed_mps"]


LEADER = """
seed = 3
[ego]
speed_mps = { uniform = [1.0, 3.0] }
[[road_users]]
kind = "leader"
gap_m = 7.0
speed_mps = { uniform = [1.0, 3.0] }
"""
HAZARD = """
[[road_users]]
kind = "stationary_hazard"
distance_m = { uniform = [30.0, 40.0] }
"""


def write(tmp_path, name, text) -> pathlib.Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text,needle", [
    ("seed = 1\nduratoin_s = 5\n", "bad.toml: duratoin_s: unknown key"),
    ("seed = -2\n", "bad.toml: seed = -2: must be >= 0"),
    ("seed = 'one'\n", "bad.toml: seed = 'one': must be an integer"),
    ("surface = 'mud'\n", "bad.toml: surface = 'mud'"),
    ("[ego]\nspeed_mps = -1.0\n", "bad.toml: ego.speed_mps = -1.0: must be >= 0"),
    ("[ego]\nspeed_mps = 9.0\n", "bad.toml: ego.speed_mps = 9.0: above the vehicle's top speed"),
    ("[ego]\nspeed_mps = { uniform = [3.0, 1.0] }\n", "ego.speed_mps.uniform = [3.0, 1.0]: lo must be <= hi"),
    ("[ego]\nspeed_mps = { uniform = [-1.0, 2.0] }\n", "bad.toml: ego.speed_mps = -1.0: must be >= 0"),
    ("[ego]\nspeed_mps = { gauss = 1 }\n", "ego.speed_mps = {'gauss': 1}: a random value is one of"),
    ("[ego.vehicle]\nmass_kg = 0\n", "bad.toml: ego.vehicle.mass_kg = 0: must be > 0"),
    ("[ego.vehicle]\nmass = 3\n", "bad.toml: ego.vehicle.mass: unknown key"),
    ("[ego.vehicle]\nengine_braking = 1\n", "bad.toml: ego.vehicle.engine_braking = 1: must be true or false"),
    ("[ego.vehicle]\nencoder_ticks_per_rev = 20.5\n", "ego.vehicle.encoder_ticks_per_rev = 20.5: must be an integer"),
    ("[sonar]\nmax_range_m = 100\n", "bad.toml: sonar.max_range_m = 100: must be <= 50"),
    ("[[road_users]]\nkind = 'cow'\n", "bad.toml: road_users[0].kind = 'cow': must be one of"),
    ("[[road_users]]\nkind = 'leader'\n", "bad.toml: road_users[0].gap_m: missing (required)"),
    ("[[road_users]]\nkind = 'leader'\ngap_m = 7\nprofile = 'wild'\n", "road_users[0].profile = 'wild'"),
    ("[[road_users]]\nkind = 'leader'\ngap_m = 7\nspeed_mps = 4.0\n",
     "road_users[0].speed_mps = 4.0: must be in [0, v_max_mps = 3.0]"),
    ("[[road_users]]\nkind = 'leader'\ngap_m = 7\nprofile = { base = 'calm', brake_rate_hz = -1 }\n",
     "road_users[0].profile.brake_rate_hz = -1: must be >= 0.0"),
    ("[[road_users]]\nkind = 'pedestrian'\nmode = 'dance'\n", "road_users[0].mode = 'dance'"),
    ("[[road_users]]\nkind = 'stationary_hazard'\ndistance_m = 5\n[[road_users]]\n"
     "kind = 'stationary_hazard'\ndistance_m = 8\n", "road_users[1].name = 'hazard': another road user has it"),
    ("seed = [1\n", "bad.toml: not valid TOML"),
])
def test_bad_scenarios_name_the_key_and_the_value(tmp_path, text, needle):
    with pytest.raises(ScenarioError) as err:
        load_scenario(write(tmp_path, "bad", text))
    assert needle in str(err.value)


def test_unknown_scenario_lists_the_shipped_ones():
    with pytest.raises(ScenarioError, match="no such file or shipped scenario.*leader_calm"):
        load_scenario("leader_clam")


def test_a_profile_table_overrides_a_base_profile(tmp_path):
    path = write(tmp_path, "custom", "[[road_users]]\nkind = 'leader'\ngap_m = 7\n"
                                     "profile = { base = 'aggressive', brake_rate_hz = 1.0 }\n")
    prof = load_scenario(path).build().user("leader").profile
    assert prof.brake_rate_hz == 1.0 and prof.brake_decel_min_mps2 == PROFILES["aggressive"].brake_decel_min_mps2


def test_a_scenario_variant_is_checked_like_a_file():
    sc = load_scenario("stationary_hazard")
    icy = sc.with_changes({"surface": "icy", "ego": {"vehicle": {"dead_time_s": 0.05}}})
    world = icy.build()
    assert world.ego.mu == 0.15 and world.ego.params.dead_time_s == 0.05
    assert icy.draw()["road_users"] == sc.draw()["road_users"]       # same seed, same hazard
    assert world.ego.v == sc.build().ego.v                             # ego speed still drawn, same seed
    with pytest.raises(ScenarioError, match=r"ego.vehicle.dead_time_s = -1: must be >= 0.0"):
        sc.with_changes({"ego": {"vehicle": {"dead_time_s": -1}}})
