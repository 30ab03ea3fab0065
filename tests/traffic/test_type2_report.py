"""Type 2 in SUMO agrees with the NetLogo re-implementation; the traffic page is computed from its rows."""
import json
import re

import pytest

from sim_bench.studies import netlogo, paper
from sim_bench.studies.netfear import NetLogoFear
from sim_bench.traffic import type2
from sim_bench.traffic.report import write_report
from sim_bench.traffic.suite import Task, run_suite
from sim_bench.campaign import provenance


@pytest.mark.parametrize("rule", netlogo.RULES)
def test_sumo_type2_reproduces_the_netlogo_reimplementation(rule):
    setup = netlogo.Setup.from_table7(paper.TABLE7[0])
    fear = NetLogoFear()
    a = netlogo.simulate(setup, 11, fear, ticks=paper.TICKS, rule=rule)
    fear.reset()
    b = type2.sumo_run(setup, 11, fear, ticks=paper.TICKS, rule=rule)
    assert len(a) == len(b) == paper.TICKS
    # the SUMO ring is 1 cm shorter than the torus: NetLogo's wrap-around distance moves by that
    assert max(abs(x["distance"] - y["distance"]) for x, y in zip(a, b)) < 0.001      # patches (3 cm)
    assert max(abs(x["fear"] - y["fear"]) for x, y in zip(a, b)) < 1e-3
    assert [x["collision"] for x in a] == [y["collision"] for y in b]
    assert [x["target_speed"] for x in a] == [y["target_speed"] for y in b]        # the same coin flips


def test_eeec_drives_the_type2_bullet_without_collision():
    r = type2.closed_loop(netlogo.Setup.from_table7(paper.TABLE7[0]), 1)
    assert r["collisions"] == 0 and r["min_gap_m"] > 5.0 and r["max_level"] >= 3


def test_the_page_is_computed_from_the_rows(tmp_path):
    tasks = [Task("ring", "eeec", 0.0, 1, record=True), Task("ring", "eeec", 1.0, 1, record=True),
             Task("platoon", "eeec", 1.0, 1), Task("platoon", "eeec+v2v", 1.0, 1)]
    out = tmp_path / "traffic"
    rows = run_suite(out, tasks, duration=60.0)           # the platoon's leader brakes at 40 s
    assert len(rows) == 4 and all("error" not in r for r in rows)
    again = run_suite(out, tasks, duration=60.0)                    # resumed: nothing run twice
    assert [r["wall_s"] for r in again] == [r["wall_s"] for r in rows]
    t2 = {"compare": type2.compare(reps=1, setups=(2,)), "closed_loop": []}
    md = tmp_path / "traffic.md"
    write_report(rows, t2, md, out, "test", 1.0)
    text = md.read_text()
    ring0 = next(r for r in rows if r["scenario"] == "ring" and r["penetration"] == 0.0)
    ring1 = next(r for r in rows if r["scenario"] == "ring" and r["penetration"] == 1.0)
    assert f"{ring0['throughput_veh_h']:.0f} to {ring1['throughput_veh_h']:.0f} veh/h" in text
    assert "| 0 % | off | 1 | 0 (0) |" in text
    for img in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text):
        assert (md.parent / img).exists(), img
    assert "### String stability" in text and "| eeec+v2v | 1 |" in text
    assert "## The paper's Type 2 setups in SUMO" in text
    assert "## Where EEEC loses or differs" in text


def test_the_closed_type2_is_a_plant_driven_by_the_fleets_actuation():
    """One plant loop and one actuation: traffic.type2's closed loop steps a RingPlant through
    eeec.plant.closed_loop, and its bullet's braking, limits and delay are the Fleet's (none of
    the profile's actuation numbers is read in type2.py itself)."""
    import inspect

    from eeec.plant import Plant
    from sim_bench.traffic import type2 as t2

    source = inspect.getsource(t2)
    assert "plant_loop(plant," in source and 'Fleet("eeec"' in source
    for own in ("brake_max_mps2", "accel_max_mps2", "actuation_delay_s"):
        assert own not in source, own
    plant = object.__new__(t2.RingPlant)        # the protocol's members, without a SUMO run
    plant._state = t2.RingState(1.5, 1.4, 3.0, 2.0, 10.0)
    assert isinstance(plant, Plant) and plant.t == 1.5 and plant.state.gap_m == 10.0


def test_the_type2_study_is_kept_in_its_file_and_not_run_again(tmp_path, monkeypatch):
    from sim_bench.traffic import type2 as t2

    runs = []
    monkeypatch.setattr(t2, "study", lambda *a, **k: runs.append(a) or {"compare": [{"setup": 1}], "closed_loop": []})
    path = tmp_path / "type2.json"
    first = t2.study_kept(path, 2, 1, (1,))
    here = provenance.current()
    assert first == {"compare": [{"setup": 1}], "closed_loop": [], **provenance.meta(here)} and runs == [(2, 1, (1,))]
    assert t2.study_kept(path, 2, 1, (1,)) == first and len(runs) == 1     # read back, not run
