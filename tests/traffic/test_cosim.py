"""Our controllers inside SUMO: percepts from SUMO's gaps, accelerations applied, collisions counted."""
import dataclasses
import math

import numpy as np
import pytest

from sim_bench.traffic import fleet as fleet_mod
from sim_bench.traffic.cosim import RunOptions, run
from sim_bench.traffic.expression import ChannelParams
from sim_bench.traffic.scenarios import load_scenario


def _platoon(**kw):
    sc = load_scenario("platoon")
    return dataclasses.replace(sc, **kw)


def test_ring_mixed_traffic_runs_and_is_deterministic():
    sc = dataclasses.replace(load_scenario("ring"), duration_s=60.0, warmup_s=10.0)
    a = run(sc, RunOptions(penetration=0.5, seed=4, record=True))
    b = run(sc, RunOptions(penetration=0.5, seed=4, record=True))
    assert a.summary == b.summary
    assert np.array_equal(a.traj["pos_m"], b.traj["pos_m"])
    s = a.summary
    assert s["vehicles"] == 22 and s["controlled"] == 11
    assert s["collisions"] == 0
    assert s["backend"] == "libsumo"
    assert 200.0 < s["ring_length_m"] < 240.0
    assert s["mean_speed_mps"] > 0.5
    # fear is logged for ours, not for the humans
    fear = a.traj["fear"]
    ours = np.array([a.names[int(v)].startswith("e") for v in a.traj["vid"]])
    assert np.isfinite(fear[ours][100:]).all() and np.isnan(fear[~ours]).all()


def test_eeec_followers_brake_for_a_leader_that_stops_and_do_not_collide():
    sc = _platoon(duration_s=70.0, leader={"drop_to_mps": 0.0, "decel_mps2": 6.0, "at_s": 35.0, "hold_s": 60.0})
    s = run(sc, RunOptions(controller="eeec", seed=1, record=False)).summary
    assert s["collisions"] == 0
    assert s["platoon"]["drops_mps"][0] == pytest.approx(25.0, abs=0.01)     # the first follower stopped
    assert s["max_decel_controlled_mps2"] > 5.0                              # ... braking hard (rule iii)


def test_sumo_does_not_rescue_a_controller_that_never_brakes(monkeypatch):
    """speedMode 0: the speed we set is the speed SUMO drives, and SUMO counts the collision."""
    real = fleet_mod.Fleet.step

    def never_brake(self, *a, **kw):
        out = real(self, *a, **kw)
        out.accel[:] = 0.0
        return out
    monkeypatch.setattr(fleet_mod.Fleet, "step", never_brake)
    sc = _platoon(duration_s=60.0, leader={"drop_to_mps": 0.0, "decel_mps2": 6.0, "at_s": 32.0, "hold_s": 60.0})
    s = run(sc, RunOptions(controller="eeec", seed=1, record=False)).summary
    assert s["collisions"] >= 1 and s["collisions_controlled"] >= 1
    first = s["collision_list"][0]
    assert first["collider"] == "f01" and first["victim"] == "lead"


def test_fear_expression_reaches_the_follower_and_bad_datagrams_are_dropped_and_counted():
    sc = _platoon(duration_s=60.0)
    ch = ChannelParams(enabled=True, latency_s=0.1, loss=0.1, corrupt_prob=0.2, rogue_per_s=1.0)
    s = run(sc, RunOptions(controller="eeec", seed=2, v2v=ch, record=False)).summary
    c = s["v2v_counters"]
    assert c["sent"] == 10 * 600
    assert c["lost"] > 0 and c["rx_accepted"] > 0
    assert c["rx_malformed"] == c["corrupted"] > 0          # every flipped bit caught by the CRC
    assert c["rx_unknown_sender"] == c["rogue_sent"] > 0
    assert s["collisions"] == 0


def test_expressed_fear_changes_what_the_followers_do():
    sc = _platoon(duration_s=60.0)
    off = run(sc, RunOptions(controller="eeec", seed=1, v2v=ChannelParams(enabled=False), record=False)).summary
    on = run(sc, RunOptions(controller="eeec", seed=1, v2v=ChannelParams(enabled=True, loss=0.0), record=False)).summary
    assert off["platoon"]["drops_mps"] != on["platoon"]["drops_mps"]
    assert off["platoon"]["drops_mps"][0] == on["platoon"]["drops_mps"][0]   # the first follower hears a human


@pytest.mark.parametrize("controller", ["idm", "acc", "aeb", "fuzzy-ttc", "sumo:CACC"])
def test_the_baselines_drive_in_sumo_through_the_same_interface(controller):
    sc = _platoon(duration_s=45.0, followers=3)
    s = run(sc, RunOptions(controller=controller, seed=1, record=False)).summary
    assert s["controlled"] == 3 and s["mean_speed_mps"] > 10.0


def test_v2v_is_refused_for_a_controller_that_has_no_fear():
    with pytest.raises(ValueError, match="only EEEC"):
        run(_platoon(duration_s=5.0), RunOptions(controller="idm", v2v=ChannelParams(enabled=True)))


def test_traci_backend_gives_the_same_run_as_libsumo():
    sc = _platoon(duration_s=45.0, followers=3)
    a = run(sc, RunOptions(controller="eeec", seed=3, record=False, backend="libsumo")).summary
    b = run(sc, RunOptions(controller="eeec", seed=3, record=False, backend="traci")).summary
    for k in ("collisions", "mean_speed_mps", "speed_var_m2ps2", "min_gap_controlled_m"):
        assert a[k] == pytest.approx(b[k], rel=1e-9, abs=1e-9), k
    assert b["backend"] == "traci"


def test_the_cosimulation_steps_sumo_as_a_plant_through_the_one_closed_loop(monkeypatch):
    """The co-simulation is a SumoPlant driven by eeec.plant.closed_loop: a state every step of
    0.1 s, and with speedMode 0 the speed the loop commands is the speed SUMO drives next step."""
    from eeec import plant as plant_mod
    from eeec.plant import Plant
    from sim_bench.traffic import cosim
    from sim_bench.traffic.sumo_plant import SumoPlant

    seen = []

    def watched(plant, decide, dt, **kw):
        assert isinstance(plant, SumoPlant) and isinstance(plant, Plant)
        for s, c in plant_mod.closed_loop(plant, decide, dt, **kw):
            seen.append((s.t, dict(c.speeds), {vid: v.speed_mps for vid, v in s.vehicles.items()}))
            yield s, c
    monkeypatch.setattr(cosim, "plant_loop", watched)
    run(_platoon(duration_s=20.0, warmup_s=0.0), RunOptions(controller="eeec", seed=1, record=False))
    assert len(seen) == 200
    assert all(b[0] - a[0] == pytest.approx(0.1) for a, b in zip(seen, seen[1:]))
    assert set(seen[0][1]) == {f"f{i:02d}" for i in range(1, 11)}       # ours; the leader is scripted
    for (_, commanded, _), (_, _, driven) in zip(seen, seen[1:]):
        assert commanded and all(driven[vid] == pytest.approx(v, abs=1e-9) for vid, v in commanded.items())
    # SUMO is stepped in one place: the plant (cosim itself never calls simulationStep)
    import inspect
    assert "simulationStep" not in inspect.getsource(cosim) and "plant_loop(plant," in inspect.getsource(cosim)
