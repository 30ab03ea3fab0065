"""The fault-kind table (sim_bench/fault_kinds.py) is the one place a kind is defined: every rig
takes exactly the kinds the table gives it, through the injection the table names."""
from __future__ import annotations

import numpy as np
import pytest

from sim_bench import fault_kinds as F, fault_plan
from sim_bench.bench_options import Fault
from sim_bench.emulated_rig import EmulatedRig
from sim_bench.rig import BenchError
from sim_bench.hil import LockstepHilRig, _HilBoards
from sim_bench.road_users import StationaryHazard
from sim_bench.sonar import SonarArray, SonarParams
from sim_bench.studies import faults as campaign
from sim_bench.vehicle import Vehicle, VehicleParams
from sim_bench.vlink import Cables
from sim_bench.world import World

RIG_CLASSES = {"emulated": EmulatedRig, "lockstep": EmulatedRig, "hil": LockstepHilRig}


def test_every_row_is_well_formed():
    assert len(F.KINDS) == len(F.TABLE)
    for row in F.TABLE:
        assert row.doc and row.unit in F.UNITS and row.rigs and set(row.rigs) <= set(F.RIGS), row
        if "VALUE" in row.doc:
            assert row.unit, f"{row.name}: its text speaks of VALUE, its unit is none"


def test_the_plan_handles_every_plan_injection_and_the_rigs_the_rest():
    plan = set(fault_plan.PLAN_HANDLERS) | set(fault_plan.STREAM_INJECTIONS)
    assert plan == set(F.PLAN_INJECTIONS)
    board_level = {row.injection for row in F.TABLE} - plan
    for rig, cls in RIG_CLASSES.items():
        # no injection a rig has that no row gives it (a dead handler), none missing
        given = {row.injection for row in F.TABLE if rig in row.rigs} - plan
        assert given <= set(cls.FAULT_INJECTIONS), rig
        assert set(cls.FAULT_INJECTIONS) <= board_level
        # the follow-ups a rig takes through fault(); reopen_thalamus is every rig's own method
        follow = {row.follow_up for row in F.TABLE if rig in row.rigs and row.follow_up} - {"reopen_thalamus"}
        assert follow <= set(cls.FAULT_FOLLOW_UPS), rig
    for injection in EmulatedRig.FAULT_INJECTIONS:          # one method per injection
        assert callable(getattr(EmulatedRig, "_fault_" + injection, None)), injection


@pytest.mark.parametrize("rig", F.RIGS)
def test_a_rig_takes_a_board_level_kind_exactly_when_the_table_says(rig):
    cls = RIG_CLASSES[rig]
    for row in F.TABLE:
        if row.injection in F.PLAN_INJECTIONS:
            continue
        # "emulated" and "lockstep" are one class: a board-level kind is the same on both clocks
        same_class = [r for r, c in RIG_CLASSES.items() if c is cls]
        listed = any(r in row.rigs for r in same_class)
        assert (row.injection in cls.FAULT_INJECTIONS) == listed, (rig, row.name)


def test_a_kind_that_needs_the_cables_is_not_given_to_the_wall_clock_rig():
    for row in F.TABLE:
        if row.needs_cables:
            assert "emulated" not in row.rigs, row.name
    # the re-enumeration's follow-up renames a virtual cable's port
    assert F.KINDS["reenumerate_thalamus"].rigs == ("lockstep",)


def _rig() -> EmulatedRig:
    world = World(Vehicle(VehicleParams()), [StationaryHazard(10.0)], SonarArray(SonarParams()),
                  sonar_rng=np.random.default_rng(3), auto_sonar=False)
    return EmulatedRig(world, seed=1, clock=lambda: 0.0, cables=Cables(1, clock=lambda: 0.0))


@pytest.mark.parametrize("row", [r for r in F.TABLE if r.injection not in F.PLAN_INJECTIONS], ids=lambda r: r.name)
def test_the_emulated_rig_injects_each_of_its_board_level_kinds(row):
    rig = _rig()
    value = 0.1 if row.unit == "share" else 0.0
    text = rig.fault(row.name, value, 0.0)
    assert isinstance(text, str) and text
    if row.injection == "sonar":
        assert rig.thalamus.sense_fault is not None and rig.thalamus.sense_fault.kind == row.name[len("sonar_"):]
    if row.injection == "hang":
        assert rig.hung_until[row.board] is not None
    if row.injection == "encoder_lost":
        assert rig.encoder_lost


def test_a_rig_refuses_a_kind_the_table_does_not_give_it():
    rig = _rig()
    with pytest.raises(BenchError, match="'burst_loss': not something the emulated rig can do"):
        rig.fault("burst_loss", 0.5, 0.0)      # the plan's, on the cables

    class Hil(_HilBoards):
        thalamus = motor = None

    with pytest.raises(BenchError, match=r"'sonar_dead': the HIL rigs take close_thalamus, .*hang_thalamus, byte_flood"):
        Hil().fault("sonar_dead", 0.0, 0.0)
    with pytest.raises(BenchError, match="the thalamus ELF is not running"):
        Hil().fault("reset_motor", 0.0, 0.0)


class _Recorder:
    """The daemon and the cables as the plan's injections see them: what was done to them."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def __getattr__(self, name):
        if name.startswith("_") or name == "proc":       # not a subprocess
            raise AttributeError(name)
        return lambda *a: self.calls.append((name, *a))


@pytest.mark.parametrize("kind, value, call, follow", [
    ("close_thalamus", 1.5, ("rig", "close_thalamus"), "reopen_thalamus"),
    ("close_thalamus", 0.0, ("rig", "close_thalamus"), None),
    ("reenumerate_thalamus", 1.0, ("rig", "close_thalamus"), "reenumerate_thalamus"),
    ("close_motor", 2.0, ("rig", "fault", "close_motor", 2.0, 7.0), "reopen_motor"),
    ("sigkill_daemon", 0.0, ("daemon", "kill"), None),
    ("sigstop_daemon", 0.5, ("daemon", "pause", 0.5), None),
    ("corrupt", 0.02, ("rig", "set_corruption", 0.02), None),
    ("burst_loss", 0.2, ("cables", "lose", 7.2), None),
    ("reorder", 0.05, ("cables", "set_fault", "reorder", 0.05), None),
    ("reset_motor", 0.0, ("rig", "fault", "reset_motor", 0.0, 7.0), None),
])
def test_the_plan_injects_each_kind_as_its_row_says(kind, value, call, follow):
    parts = {"rig": _Recorder(), "daemon": _Recorder(), "cables": _Recorder()}
    parts["rig"].fault = lambda *a: parts["rig"].calls.append(("fault", *a)) or "done"
    events: list = []
    got = fault_plan.inject(Fault(kind, 1.0, value), parts["rig"], parts["daemon"], lambda *a: events.append(a),
                        parts["cables"], clock=lambda: 7.0)
    assert got == follow
    assert parts[call[0]].calls == [call[1:]]
    assert events and events[0][0] == kind


def test_a_cable_kind_without_the_cables_is_a_clear_error():
    with pytest.raises(BenchError, match="fault duplicate: needs the virtual cables"):
        fault_plan.inject(Fault("duplicate", 1.0, 0.1), _Recorder(), _Recorder(), lambda *a: None, None)


@pytest.mark.parametrize("kind, value, label", [
    ("corrupt", 0.001, "corrupt 0.1 %"), ("sonar_ghost", 0.1, "sonar_ghost 10 %"),
    ("burst_loss", 0.2, "burst_loss 0.2 s"), ("byte_flood", 1.0, "byte_flood 1 s"),
    ("rogue_host", 0.0, "rogue_host"), ("rogue_host", 2.0, "rogue_host 2 s"),
    ("sonar_deaf", 1.0, "sonar_deaf from power-on"), ("sonar_deaf", 0.0, "sonar_deaf mid-run"),
    ("reset_motor", 0.0, "reset_motor"),
])
def test_the_campaign_labels_come_from_the_table(kind, value, label):
    assert campaign.FaultSpec(kind, value, "brake", "x").label == label
    assert campaign.CLEAN.label == "none"
    assert campaign.FaultSpec("misconfig", 0.0, "degrade", "config").label.startswith("misconfig ")


def test_the_campaign_and_its_hil_variant_read_the_table():
    assert {s.kind for s in campaign.CAMPAIGN} <= set(F.KINDS)
    assert set(campaign.HIL_SPECS) == {r.name for r in F.TABLE if r.in_hil_campaign}
    for name in campaign.HIL_SPECS:
        assert "hil" in F.KINDS[name].rigs, name


def test_a_bad_kind_or_value_is_refused_naming_it():
    with pytest.raises(ValueError, match="fault kind 'sonar_bad': must be one of close_thalamus, "):
        Fault("sonar_bad", 1.0)
    with pytest.raises(ValueError, match=r"sonar_deaf=2: VALUE must be 1 \(sonar_deaf from power-on\) or 0"):
        Fault("sonar_deaf", 1.0, 2.0)
    assert Fault("sonar_deaf", 3.0, 1.0).at_power_on and not Fault("sonar_deaf", 3.0, 0.0).at_power_on
