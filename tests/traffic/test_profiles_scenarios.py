"""Platform profiles and traffic scenarios are data; bad values are refused by name."""
import pytest

from eeec.amygdala.appraisal import stopping_sight_distance
from sim_bench.traffic.profiles import ProfileError, load_profile, profile_names
from sim_bench.traffic.scenarios import ScenarioError, load_scenario, scenario_names


def test_both_profiles_ship_and_scale_the_appraisal():
    assert {"prototype", "passenger"} <= set(profile_names())
    proto, car = load_profile("prototype"), load_profile("passenger")
    from eeec.amygdala.config import load_config
    assert proto.agent_config() == load_config()          # the prototype is the shipped default
    a = car.agent_config().appraisal
    assert a.v_ref_mps == car.vehicle.v_max_mps           # Speed = 1 at top speed
    g_top = a.margin_m + stopping_sight_distance(car.vehicle.v_max_mps, a.reaction_time_s, a.decel_mps2)
    assert a.horizon_m == pytest.approx(g_top, rel=0.1)   # the horizon is about G at top speed
    assert car.sensor.max_range_m >= a.horizon_m * 0.9
    assert car.agent_config(25.0).rules.v_max_mps == 25.0
    assert car.controller_overrides("idm", 25.0)["desired_speed_mps"] == 25.0


@pytest.mark.parametrize("text, needle", [
    ('[vehicle]\nlength_m = -1\n[sensor]\nkind="radar"\nmax_range_m=10\nperiod_s=0.1\nhold_s=0.1', "vehicle.length_m = -1"),
    ('[vehicle]\nlength_m = 1\nwidth_m=1\nv_max_mps=1\naccel_max_mps2=1\nbrake_max_mps2=1\nactuation_delay_s=0\n'
     'min_gap_m=1\n[sensor]\nkind="lidar"\nmax_range_m=10\nperiod_s=0.1\nhold_s=0.1', "sensor.kind = 'lidar'"),
    ('colour = 3\n', "unknown key 'colour'"),
    ('[vehicle]\nlength_m = 1\nwidth_m=1\nv_max_mps=1\naccel_max_mps2=1\nbrake_max_mps2=1\nactuation_delay_s=0\n'
     'min_gap_m=1\n[sensor]\nkind="radar"\nmax_range_m=10\nperiod_s=0.1\nhold_s=0.1\n[agent.appraisal]\nhorizon_m=-3',
     "horizon_m"),
    ('[vehicle]\nlength_m = 1\nwidth_m=1\nv_max_mps=1\naccel_max_mps2=1\nbrake_max_mps2=1\nactuation_delay_s=0\n'
     'min_gap_m=1\n[sensor]\nkind="radar"\nmax_range_m=10\nperiod_s=0.1\nhold_s=0.1\n[controllers.idm]\nmin_gap_m="x"',
     "controllers.idm"),
])
def test_a_bad_profile_names_the_key(tmp_path, text, needle):
    f = tmp_path / "p.toml"
    f.write_text(text)
    with pytest.raises(ProfileError, match=None) as ei:
        load_profile(str(f))
    assert needle in str(ei.value)


def test_every_shipped_scenario_loads_and_names_its_network():
    for name in scenario_names():
        sc = load_scenario(name)
        assert sc.network_file().exists(), name
        assert sc.description


@pytest.mark.parametrize("text, needle", [
    ('kind = "ring"\nnetwork = "ring230"\nlanes = 3', "unknown key 'lanes'"),
    ('kind = "roundabout"\nnetwork = "ring230"', "kind = 'roundabout'"),
    ('kind = "ring"\nnetwork = "ring230"\nduration_s = 10\nwarmup_s = 20', "warmup_s = 20"),
    ('kind = "ring"\nnetwork = "ring230"\npenetrations = [0.5, 1.5]', "penetrations[] = 1.5"),
    ('kind = "ring"\nnetwork = "ring230"\n[v2v]\nloss = 2', "v2v.loss = 2"),
    ('kind = "ring"\nnetwork = "ring230"\nprofile = "truck"', "profile 'truck'"),
    ('kind = "ring"\nnetwork = "ring230"\nvehicles = 0', "vehicles = 0"),
])
def test_a_bad_scenario_names_the_key(tmp_path, text, needle):
    f = tmp_path / "s.toml"
    f.write_text(text)
    with pytest.raises(ScenarioError) as ei:
        load_scenario(str(f))
    assert needle in str(ei.value)
    assert str(f) in str(ei.value)
