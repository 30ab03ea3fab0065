"""The plant interface (eeec.plant): every simulated plant offers it, and its one loop."""
from __future__ import annotations

import math

from eeec.approach import ApproachPlant
from eeec.controller import Command
from eeec.plant import Plant, closed_loop
from sim_bench.scenario import load_scenario
from sim_bench.studies import netlogo, paper, sumo_xcheck
from sim_bench.vehicle import COAST


def test_every_plant_has_a_clock_a_state_and_a_step():
    world = load_scenario("stationary_hazard_10m").build(1)
    torus = netlogo.NetLogoTorus(netlogo.Setup.from_table7(paper.TABLE7[0]), seed=1)
    tr = sumo_xcheck.Trace([0.0, 0.1], [40.0, 41.0], [10.0, 10.0], [0.0, 1.0], [10.0, 10.0])
    for plant in (world, ApproachPlant(2.0, 12.0), torus, sumo_xcheck.Replay(tr, sumo_xcheck.FOLLOWER_TYPES["IDM"])):
        assert isinstance(plant, Plant), type(plant).__name__
    t0 = world.t
    s = world.step(0.01, COAST)
    assert s is world.state and math.isclose(world.t, t0 + 0.01)


def test_the_loop_decides_on_every_state_and_stops_where_it_is_told():
    plant = ApproachPlant(speed=2.0, start=3.0, brake_decel=3.0, lag=0.0)
    seen = []
    for s, c in closed_loop(plant, lambda s: Command(1.0), 0.1, running=lambda s: s.t < 10.0,
                            final=lambda s: s.gap_m <= 0.0):
        seen.append(s)
    # it drives into the hazard: the state at the contact is decided on and is the last one
    assert seen[-1].gap_m == 0.0 and all(s.gap_m > 0.0 for s in seen[:-1])
    assert [round(s.t, 9) for s in seen] == [round(0.1 * i, 9) for i in range(len(seen))]
    plant = ApproachPlant(speed=2.0, start=30.0)
    calls = []
    states = list(closed_loop(plant, lambda s: calls.append(s.t) or Command(-1.0, brake=1.0), 0.1,
                              running=lambda s: s.still_s < 1.0))
    # braked to a stop; the loop ends before deciding on the state 1 s into the standstill
    assert plant.state.still_s >= 1.0 and len(calls) == len(states)
    assert states[-1][0].still_s < 1.0 and plant.state.speed_mps == 0.0


def test_the_approach_plant_brakes_at_its_decel_and_the_drive_lags():
    p = ApproachPlant(speed=3.0, start=20.0, brake_decel=3.0, lag=0.5)
    s = p.step(0.1, Command(0.0, brake=1.0))
    assert math.isclose(s.speed_mps, 3.0 - 0.3)
    p = ApproachPlant(speed=0.0, start=20.0, lag=0.5)
    s = p.step(0.1, Command(1.0))
    assert math.isclose(s.speed_mps, 0.1 * 0.2)        # a fifth of the way to 1 m/s^2 in 0.1 s
