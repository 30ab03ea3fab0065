"""The reliability page's range-edge paragraph (`faults_report._edge_lines`): of the collisions whose
object the front had heard, how many had it last heard in the band at the range's edge where the vanish
rule lets a vanished object go (`gap + vanish_leave_m > range`, as `eeec.daemon.front` decides) and how
many nearer, where the rule keeps it. Hand-built rows at the band's bound and on either side of it."""
from __future__ import annotations

import re

import pytest

from eeec import protocol as P
from eeec.daemon.config import SafetyCfg
from sim_bench.studies import fault_classes as C
from sim_bench.studies.faults_report import _edge_lines

OK, NO_TARGET = int(P.SonarStatus.OK), int(P.SonarStatus.NO_TARGET)
RANGE_MM = P.CONFIG_KEYS[P.ConfigKey.SONAR_MAX_RANGE_MM].default
LEAVE_MM = round(SafetyCfg().vanish_leave_m * 1000)
BOUND_MM = RANGE_MM - LEAVE_MM          # last heard here: exactly vanish_leave_m from the edge, kept


def collided(front_mm, kind="sonar_deaf", echoes=3, status=OK, attributable=1, value=0.0):
    """A faulted row whose run ended in a collision the fault is blamed for (or not)."""
    return {"variant": "default", "kind": kind, "value": value, "group": "sensor", "status": "ok",
            "collision": 1, "attributable": attributable, "front_status_at_fault": status,
            "front_echoes_at_fault": echoes, "front_mm_at_fault": front_mm}


def counts(lines):
    """(collisions counted, in the edge band, nearer, lowest last echo, highest last echo) from the words."""
    text = " ".join(lines)
    m = re.search(r"Of the (\d+) collisions of the detectable and heard-once classes, (\d+) had their object "
                  r"last heard within ([\d.]+) m of the ([\d.]+) m range's edge \(last echoes (\d+)-(\d+) mm\)", text)
    assert m, text
    nearer = re.search(r"(\d+) were last heard nearer, where the rule keeps the object\.", text)
    assert nearer, text
    assert float(m.group(3)) == pytest.approx(LEAVE_MM / 1000.0)
    assert float(m.group(4)) == pytest.approx(RANGE_MM / 1000.0)
    return int(m.group(1)), int(m.group(2)), int(nearer.group(1)), int(m.group(5)), int(m.group(6))


def test_the_band_is_the_leave_distance_below_the_range_and_its_bound_is_kept():
    assert 0 < LEAVE_MM < RANGE_MM
    rows = [collided(BOUND_MM - 1), collided(BOUND_MM), collided(BOUND_MM + 1), collided(RANGE_MM - 1)]
    # the bound itself is where the vanish rule still keeps the object: gap + leave == range is not beyond it
    assert counts(_edge_lines(rows)) == (4, 2, 2, BOUND_MM - 1, RANGE_MM - 1)


@pytest.mark.parametrize("front_mm, in_band", [
    (BOUND_MM - 1, False), (BOUND_MM, False), (BOUND_MM + 1, True), (RANGE_MM - 1, True), (1000, False)])
def test_one_collision_is_counted_on_its_side_of_the_band(front_mm, in_band):
    assert counts(_edge_lines([collided(front_mm)])) == (1, int(in_band), int(not in_band), front_mm, front_mm)


def test_heard_once_collisions_count_and_the_rest_are_left_out():
    rows = [collided(BOUND_MM + 100, echoes=1),                     # heard once, in the band
            collided(2000),                                         # tracked, nearer
            collided(4900, attributable=0),                         # the clean twin collided too
            collided(4900, status=NO_TARGET, echoes=0),             # nothing in range at the fault
            collided(4900, value=1.0),                              # deaf from power-on: never heard it
            collided(4900, kind="sonar_dead"),                      # a fault the daemon sees
            collided(None), collided("")]                           # no last echo recorded
    assert [C.blind_class(r) for r in rows[:2]] == [C.HEARD_ONCE, C.DETECTABLE]
    assert counts(_edge_lines(rows)) == (2, 1, 1, 2000, BOUND_MM + 100)


def test_no_heard_object_run_into_writes_no_paragraph():
    assert _edge_lines([]) == []
    assert _edge_lines([collided(4900, attributable=0), collided(4900, status=NO_TARGET, echoes=0)]) == []
