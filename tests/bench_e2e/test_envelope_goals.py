"""Issue 21's goals for the faults that a host-side check cannot see, as acceptance tests: with the
motor board's envelope on, no collision the clean twin did not have and no driven-blind step
(sim_bench.driven_blind, from the ground truth), on the emulated boards and (rogue_host) on both
real ELFs. They need the envelope (h1-envelope), the thalamus's no_target status (h4-sensing) and
the daemon's freshness rules (h3-daemon): on a tree without them they fail (a claim that can fail)."""
from __future__ import annotations

import pytest

from sim_bench.bench_options import Fault

pytestmark = pytest.mark.slow

import pathlib

# a stationary hazard inside the front sonar's range from the start (the fault comes while it is tracked)
HAZARD = str(pathlib.Path(__file__).parent / "scenarios" / "hazard_in_range.toml")

FAULTS = {
    "rogue_host": Fault("rogue_host", 1.0, when_driving=True),
    "sonar_deaf mid-run": Fault("sonar_deaf", 1.0, when_driving=True),
    "sonar_deaf from power-on": Fault("sonar_deaf", 0.0, value=1.0),
    "sonar_frozen": Fault("sonar_frozen", 1.0, when_driving=True),
    "hang_motor": Fault("hang_motor", 1.0, when_driving=True),
    "hang_thalamus": Fault("hang_thalamus", 1.0, when_driving=True),
    "byte_flood": Fault("byte_flood", 1.0, value=1.0, when_driving=True),
}


def check_safe(run, clean) -> None:
    s = run.summary
    assert not s["collision"] or (clean.summary["collision"]
                                  and s["impact_speed_mps"] <= clean.summary["impact_speed_mps"] + 0.1), run.describe()
    assert s["driven_blind"]["steps"] <= clean.summary["driven_blind"]["steps"], (s["driven_blind"], run.describe())


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("name", list(FAULTS))
def test_the_envelope_keeps_the_car_from_a_stationary_hazard_whatever_the_fault(bench_run, name, seed):
    check_safe(bench_run(HAZARD, seed=seed, duration=8.0, faults=(FAULTS[name],)),
               bench_run(HAZARD, seed=seed, duration=8.0))


@pytest.mark.hil
def test_the_motor_elf_s_envelope_alone_stops_a_rogue_host_short_of_a_stationary_hazard(bench_run, firmware_elves,
                                                                                       avr_harness):
    kw = dict(hil=True, elves=firmware_elves, harness=avr_harness)
    check_safe(bench_run(HAZARD, seed=1, duration=8.0, faults=(FAULTS["rogue_host"],), **kw),
               bench_run(HAZARD, seed=1, duration=8.0, **kw))
