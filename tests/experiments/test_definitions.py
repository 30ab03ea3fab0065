"""One definition per metric (issue 22 part 6): collisions with the ego standing still counted in
every collision count and shown apart, alike on every page; the two 6 C setups named for what they are."""
from __future__ import annotations

from sim_bench.studies import definitions, faults
from sim_bench.studies.compare import load_suite
from sim_bench.studies.definitions import STANDSTILL_MPS, setup_of, split, standing_section, struck_standing


def _row(controller="aeb", collision=1, impact=None, sonar="nominal", status="ok"):
    return {"controller": controller, "sonar": sonar, "collision": collision, "impact_speed_mps": impact,
            "status": status}


def test_a_collision_below_the_standstill_speed_is_standing_and_still_a_collision():
    assert struck_standing(_row(impact=0.0)) and struck_standing(_row(impact=STANDSTILL_MPS - 1e-6))
    assert not struck_standing(_row(impact=STANDSTILL_MPS))           # the boundary is moving
    assert not struck_standing(_row(impact=None))                     # unknown speed: not called standing
    assert not struck_standing(_row(collision=0, impact=0.0))         # no collision, nothing struck
    rows = [_row(impact=0.01), _row(impact=1.2), _row(collision=0), _row(impact=0.0, status="error")]
    assert split(rows) == (2, 1)


def test_the_pages_show_the_standing_collisions_apart_and_every_page_uses_one_threshold():
    rows = [_row(impact=0.01), _row(impact=0.02), _row(impact=2.0), _row("eeec", impact=1.0)]
    lines = standing_section(rows, ["eeec", "aeb"], ["nominal"])
    assert lines[0] == "## Collisions with the ego standing still\n"
    assert "| `aeb` | nominal | 3 | 2 | 1 |" in lines[2]
    assert "`eeec`" not in lines[2]                 # no standing collision: no row
    assert standing_section([_row(impact=1.0)], ["aeb"], ["nominal"]) == []
    # the fault campaign's "struck standing" is the same threshold
    assert faults.STANDSTILL_MPS == definitions.STANDSTILL_MPS


def test_the_two_6c_setups_are_named_for_what_they_are():
    item = next(i for i in load_suite("pedestrian").scenarios if i.id == "6c_pedestrian")
    assert setup_of(item.scenario, item.duration_s) == "`pedestrian`, the ego from rest, 14 s runs"


def test_the_pedestrian_and_crossing_pages_are_titled_for_what_they_are():
    titles = {n: load_suite(n).title for n in ("comparison", "pedestrian", "crossing")}
    assert len(set(titles.values())) == 3
    assert "pedestrian" in titles["pedestrian"].lower() and "6C" in titles["pedestrian"]
    assert "side-intrusion" in titles["crossing"]


def test_type3c_names_its_setup_against_the_pedestrian_pages_and_its_standing_collisions():
    from sim_bench.studies.compare import SuiteScenario
    from sim_bench.studies.type3 import wide_setup_note

    rows = [_row("eeec", impact=0.0), _row("eeec", impact=1.5), _row("oracle-physical", impact=0.0)]
    note = wide_setup_note(SuiteScenario("6c_pedestrian", "pedestrian", 12.0), rows, "eeec")
    assert "Type 3 C's setup (`pedestrian`, the ego from rest, 12 s runs)" in note
    assert "(`eeec compare --suite pedestrian`: `pedestrian`, the ego from rest, 14 s runs)" in note
    assert "Of `eeec`'s 2 collisions here, 1 came with the ego standing still" in note
