"""The fault page's split of collisions and driven-blind runs by what the sensors could show
(`sim_bench.studies.fault_classes`, H27): the class of a row comes from the front's own output at
the fault, and the page's split and its encoder line are computed from the rows."""
from __future__ import annotations

import pytest

from eeec import protocol as P
from eeec.daemon.config import Timeouts
from sim_bench.studies import fault_classes as C
from sim_bench.studies import faults as F
from sim_bench.studies.faults_report import _class_section, class_split, encoder_text, report

OK, TOO_CLOSE = int(P.SonarStatus.OK), int(P.SonarStatus.TOO_CLOSE)
NO_TARGET, OUT_OF_RANGE = int(P.SonarStatus.NO_TARGET), int(P.SonarStatus.OUT_OF_RANGE)


def row(kind="sonar_deaf", value=0.0, status=OK, seed=1, collision=0, blind=0.0, scenario="stationary_hazard_10m",
        t_fault=2.0, **extra):
    label = "none" if kind == "none" else F.FaultSpec(kind, value, "degrade", "sensor").label
    r = {"variant": "default", "fault": label, "kind": kind, "value": value, "expect": "degrade", "group": "sensor",
         "scenario": scenario, "seed": seed, "status": "ok", "t_fault_s": None if kind == "none" else t_fault,
         "collision": collision, "impact_speed_mps": 2.0 if collision else None,
         "collision_t_s": 4.0 if collision else None, "recovered_s": None,
         "driven_blind_after_fault_s": blind, "driven_blind_periods": [[t_fault, t_fault + blind]] if blind else [],
         "envelope_clip_t": [], "front_status_at_fault": status, "front_echoes_at_fault": 3 if status == OK else 0, "front_mm_at_fault": 4000 if status == OK else 0,
         "gap_at_fault_m": 4.0, "fault_to_brake_s": None, "unsafe_steps": 0, "final_speed_mps": 0.0}
    r.update(extra)
    return r


@pytest.mark.parametrize("kind, value, status, expect", [
    ("sonar_deaf", 0.0, OK, C.DETECTABLE),             # tracked before it went deaf (two echoes or more)
    ("sonar_deaf", 0.0, TOO_CLOSE, C.DETECTABLE),
    ("sonar_deaf", 0.0, NO_TARGET, C.UNDETECTABLE),    # nothing in range, then nothing heard
    ("sonar_deaf", 0.0, OUT_OF_RANGE, C.UNDETECTABLE),  # an echo beyond the range: nothing within it
    ("sonar_deaf", 0.0, None, C.UNDETECTABLE),         # no ping before the fault
    ("sonar_deaf", 1.0, OK, C.UNDETECTABLE),           # deaf from power-on: it never heard anything
    ("sonar_frozen", 0.0, OK, C.DETECTABLE),           # frozen at a distance: odometry contradicts it
    ("sonar_frozen", 0.0, NO_TARGET, C.UNDETECTABLE),  # frozen at "nothing heard": an open road
    ("rogue_host", 0.0, OK, C.ENVELOPE_ALONE),
    ("sonar_dead", 0.0, OK, C.OTHER),
    ("close_thalamus", 1.0, None, C.OTHER),
])
def test_a_row_is_classed_by_what_the_front_said_at_the_fault(kind, value, status, expect):
    assert C.blind_class(row(kind, value, status)) == expect


def test_a_deaf_front_right_after_the_first_echo_is_heard_once_and_two_echoes_are_tracked():
    assert C.blind_class(row(front_echoes_at_fault=1)) == C.HEARD_ONCE
    assert C.blind_class(row(front_echoes_at_fault=2)) == C.DETECTABLE
    assert C.blind_class(row("sonar_frozen", front_echoes_at_fault=1)) == C.DETECTABLE   # a repeated echo
    assert C.blind_class(row(status=NO_TARGET, front_echoes_at_fault=0)) == C.UNDETECTABLE


def test_an_object_that_left_the_range_as_the_front_went_deaf_is_undetectable():
    # the next ping would have said no_target from a working front too (a leader pulling away)
    assert C.blind_class(row(in_range_after_fault=0)) == C.UNDETECTABLE
    assert C.blind_class(row(in_range_after_fault=1)) == C.DETECTABLE
    assert C.blind_class(row(in_range_after_fault=1, front_echoes_at_fault=1)) == C.HEARD_ONCE
    # a frozen distance is checked against the odometer wherever the object went
    assert C.blind_class(row("sonar_frozen", in_range_after_fault=0)) == C.DETECTABLE


def test_a_row_from_before_the_front_was_recorded_is_unclassified_not_guessed():
    r = row("sonar_deaf", 0.0, OK)
    del r["front_status_at_fault"]
    assert C.blind_class(r) == C.UNCLASSIFIED
    assert C.blind_class(dict(r, kind="sonar_frozen")) == C.UNCLASSIFIED
    # a CSV row's empty cell is no ping before the fault
    assert C.blind_class(dict(r, front_status_at_fault="")) == C.UNDETECTABLE
    assert C.blind_class(dict(r, front_status_at_fault="0")) == C.DETECTABLE


def campaign_rows():
    rows = [row("none", seed=s, status=None) for s in (1, 2, 3, 4)]
    rows += [row("sonar_deaf", status=OK, seed=1, collision=1, blind=0.3),        # detectable: the fault's
             row("sonar_deaf", status=NO_TARGET, seed=2, collision=1, blind=0.2),  # undetectable
             row("sonar_deaf", status=NO_TARGET, seed=3),
             row("sonar_frozen", status=NO_TARGET, seed=4, blind=0.1),             # driven blind only
             row("rogue_host", status=OK, seed=1, collision=1, blind=0.05)]
    return F.attribute(rows)


def test_the_split_counts_each_class_and_keeps_the_totals_beside_it():
    rows = campaign_rows()
    split = class_split(rows)
    assert list(split) == [C.DETECTABLE, C.UNDETECTABLE, C.ENVELOPE_ALONE]     # the page's order, empty left out
    assert (split[C.DETECTABLE]["runs"], split[C.DETECTABLE]["attributable"], split[C.DETECTABLE]["blind_new_runs"]) == (1, 1, 1)
    assert (split[C.UNDETECTABLE]["runs"], split[C.UNDETECTABLE]["attributable"],
            split[C.UNDETECTABLE]["blind_new_runs"]) == (3, 1, 2)
    assert split[C.ENVELOPE_ALONE]["attributable"] == 1
    h = F.summarise_rows([r for r in rows if r["kind"] != "none"])
    text = "\n".join(_class_section(rows, h))
    assert "| **detectable** | 1 | 1 | 1 |" in text
    assert "| **undetectable** | 3 | 1 | 2 |" in text
    assert f"| all | 5 | {h['attributable']} | {h['blind_new_runs']} |" in text and h["attributable"] == 3
    assert "The 1 collisions and 2 driven-blind runs of the undetectable class" in text
    # a row whose front had heard the object moves to the detectable class: the page follows
    moved = F.attribute([dict(r, front_status_at_fault=OK) if r["kind"] == "sonar_deaf" and r["seed"] == 2 else r
                         for r in rows])
    assert "| **detectable** | 2 | 2 | 2 |" in "\n".join(_class_section(moved, h))


def test_the_page_shows_the_split_and_names_the_sensor_that_would_close_the_undetectable_class():
    page = report(campaign_rows(), [], "eeec faults --test", [1, 2, 3, 4])
    assert "### The collisions and driven-blind runs by what the sensors could show" in page
    assert "| **undetectable** | 3 | 1 | 2 |" in page
    assert "PGA460" in page and "ring-down" in page


def test_the_encoder_line_names_the_rules_in_force_and_counts_the_rows():
    t = Timeouts()
    enc = [row("encoder_lost", status=None, seed=s, group="encoder", expect="brake",
               fault_to_brake_s=b, final_speed_mps=v) for s, b, v in ((1, 0.2, 0.0), (2, 3.5, 0.0), (3, None, 0.0),
                                                                        (4, None, 0.4))]
    text = encoder_text(enc, F.summarise_rows(enc))
    assert f"after {t.encoder_silence_s * 1000:.0f} ms without a tick" in text
    assert f"{t.encoder_min_permille} permille or more with no tick for {t.encoder_start_s:g} s" in text
    assert "4 runs: 2 braked, 1 of them later than 300 ms after the fault; 2 never braked, 1 of them standing " \
           "still at the end and 1 still moving." in text
