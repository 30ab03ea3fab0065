"""The World: gap, TTC, collisions and sonar readings from ground truth, controller-free."""
from __future__ import annotations

import numpy as np
import pytest

from sim_bench.road_users import StationaryHazard
from sim_bench.sonar import SonarArray, SonarParams, SonarStatus
from sim_bench.vehicle import BRAKE, COAST, Actuation, Vehicle, VehicleParams
from sim_bench.world import World


def hazard_world(distance: float, speed: float, **sonar) -> World:
    ego = Vehicle(VehicleParams(), speed_mps=speed)
    return World(ego, [StationaryHazard(distance)], SonarArray(SonarParams(**sonar)),
                 sonar_rng=np.random.default_rng(1))


def test_gap_and_ttc_follow_the_approach():
    world = hazard_world(8.0, 2.0)
    cruise = Actuation(int(VehicleParams().duty_for_speed(2.0) * 1000))
    s = world.step(1.0, cruise)
    assert s.lead == "hazard" and s.lead_speed_mps == 0.0
    assert s.gap_m == pytest.approx(6.0, abs=0.05)
    assert s.closing_speed_mps == pytest.approx(2.0, abs=0.02)
    assert s.ttc_s == pytest.approx(s.gap_m / s.closing_speed_mps)
    assert not s.collided


def test_driving_into_the_hazard_is_a_collision_and_the_car_stays_behind_it():
    world = hazard_world(2.0, 2.0)
    states = [world.step(0.01, Actuation(600)) for _ in range(300)]
    hit = next(s for s in states if s.collided)
    assert hit.gap_m <= 1e-9
    assert hit.impact_speed_mps > 1.5
    assert states[-1].collided and states[-1].collision_t == hit.collision_t   # latched
    assert all(s.gap_m >= -0.01 for s in states)                               # not driven through


def test_braking_in_time_avoids_the_hazard():
    world = hazard_world(3.0, 2.0)
    states = [world.step(0.01, BRAKE) for _ in range(300)]
    assert not states[-1].collided
    assert states[-1].ego.speed_mps == 0.0
    assert states[-1].gap_m == pytest.approx(3.0 - 2.0 ** 2 / (2 * 0.8 * 9.81), abs=0.1)


def test_front_sonar_reads_the_gap_on_the_firmware_schedule():
    world = hazard_world(6.0, 1.0, dropout_prob=0.0)
    readings = []
    for _ in range(1000):
        s = world.step(0.001, COAST)
        readings += [(r, s.gap_m) for r in s.readings]
    assert [r.name for r, _ in readings[:3]] == ["front", "left", "right"]
    assert len(readings) == pytest.approx(1.0 / SonarParams().interval_s, abs=1)
    fronts = [(r, gap) for r, gap in readings if r.name == "front"]
    assert all(r.status is SonarStatus.OK and r.distance_m == pytest.approx(gap, abs=0.05) for r, gap in fronts)
    # nothing beside the road: the side sonars hear nothing (never a clear road by itself)
    assert all(r.status is SonarStatus.NO_TARGET for r, _ in readings if r.name != "front")


def test_ping_on_demand_for_a_board_emulation():
    world = hazard_world(4.0, 0.0, dropout_prob=0.0)
    world.auto_sonar = False
    assert world.step(0.5, COAST).readings == ()
    r = world.ping(0)
    assert r.status is SonarStatus.OK and r.distance_m == pytest.approx(4.0, abs=0.03)


def test_nothing_ahead_means_no_gap_and_no_ttc():
    world = World(Vehicle(speed_mps=1.0), [])
    s = world.step(0.1, COAST)
    assert s.gap_m is None and s.ttc_s is None and s.closing_speed_mps == 0.0 and not s.collided


def test_objects_outside_the_lane_are_not_in_the_path():
    ego = Vehicle(speed_mps=2.0)
    world = World(ego, [StationaryHazard(1.0, y_m=0.7, name="kerb")])
    s = world.step(2.0, Actuation(500))
    assert s.gap_m is None and not s.collided


def test_a_scripted_collision_reports_the_true_impact_speed_in_the_summary():
    """A car held at 2 m/s hits a hazard: the summary gives the speed at contact, not the
    0 m/s of the truth samples after it (the ego is held behind the object from then on)."""
    from sim_bench.physics_loop import BenchLoop
    from sim_bench.rig import MotorPins
    from sim_bench.summary import summarise

    params = VehicleParams()
    world = hazard_world(1.0, 2.0)
    world.auto_sonar = False
    hold = Actuation(int(params.duty_for_speed(2.0) * 1000))

    class Rig:   # a motor board that holds the cruise duty, armed, whatever happens
        def feed(self, *a):
            pass

        def poll(self, now, world):
            return MotorPins(hold, True)

    loop = BenchLoop(world, Rig(), duration_s=1.5)
    k = 0
    while not loop.done:
        loop.tick(k * 0.001, 0.001 if k else 0.0)
        k += 1
    speed_before = max(s.ego_speed_mps for s in loop.truth if not s.collided)
    s = summarise(loop.truth, None, impact_speed_mps=world.impact_speed, impact_object=world.impact_object)
    assert s["collision"] and s["impact_object"] == "hazard"
    assert s["impact_speed_mps"] == pytest.approx(speed_before, abs=0.02)
    assert s["impact_speed_mps"] == pytest.approx(2.0, abs=0.1)
    # the truth after contact shows the held car, which is why the World keeps the impact
    assert next(x for x in loop.truth if x.collided).ego_speed_mps < 0.05
    # no collision: no impact figures
    clear = summarise(loop.truth[:10], None, impact_speed_mps=None)
    assert not clear["collision"] and clear["impact_speed_mps"] is None


def test_the_pre_drive_check_is_heard_while_the_boards_start_and_changes_no_noise_stream():
    """The operator's check before driving: while it is on, the front hears a board at the range's
    edge; the noise draws are the ones a run without the check makes, so the scenario's sonar
    stream is unchanged."""
    from sim_bench.world import PRE_DRIVE_CHECK_M

    checked, plain = hazard_world(20.0, 0.0), hazard_world(20.0, 0.0)
    checked.pre_drive_check = True
    front = [checked.ping(0) for _ in range(3)]
    assert all(r.status == SonarStatus.OK and r.distance_m == PRE_DRIVE_CHECK_M for r in front)
    checked.ping(1)   # a side sensor: never the check board
    checked.pre_drive_check = False
    assert checked.ping(0).status == SonarStatus.NO_TARGET
    for _ in range(4):
        plain.ping(0)
    assert plain.ping(1).status == SonarStatus.NO_TARGET
    assert checked.sonar_rng.random() == plain.sonar_rng.random()    # the same draws were made


def test_the_bench_loop_holds_the_check_from_power_on_until_the_scenario_starts():
    from sim_bench.physics_loop import BenchLoop
    from sim_bench.rig import MotorPins
    from sim_bench.vehicle import BRAKE
    from sim_bench.world import PRE_DRIVE_CHECK_S

    class Rig:
        def __init__(self, arm_at):
            self.arm_at = arm_at

        def feed(self, *a):
            pass

        def poll(self, now, world):
            return MotorPins(BRAKE, now > self.arm_at)

    world = hazard_world(20.0, 0.0)
    loop = BenchLoop(world, Rig(0.5), duration_s=1.0)
    loop.tick(0.0, 0.0)
    loop.tick(0.1, 0.001)
    assert loop.started is None and world.pre_drive_check      # held: still there
    loop.tick(0.6, 0.001)
    assert loop.started is not None and not world.pre_drive_check   # gone when the clock starts
    # a long hold (a real-time daemon's boot wait): the check ends after PRE_DRIVE_CHECK_S
    world = hazard_world(20.0, 0.0)
    loop = BenchLoop(world, Rig(100.0), duration_s=1.0)
    loop.tick(10.0, 0.0)                                         # the clock's origin is the first tick
    loop.tick(10.0 + PRE_DRIVE_CHECK_S - 0.01, 0.001)
    assert world.pre_drive_check
    loop.tick(10.0 + PRE_DRIVE_CHECK_S + 0.01, 0.001)
    assert loop.started is None and not world.pre_drive_check
    assert not BenchLoop(hazard_world(20.0, 0.0), Rig(0.5), 1.0, pre_drive_check=False).world.pre_drive_check


def test_the_bench_step_is_the_same_step_to_the_last_bit():
    """World.advance_one (the bench's every millisecond) gives exactly what advance gives: a
    scenario with a randomly driven leader and a hazard, throttle changes, brakes and a contact."""
    from sim_bench.scenario import load_scenario

    worlds = [load_scenario("leader_aggressive").build(5, auto_sonar=False) for _ in range(2)]
    worlds[0].users.append(StationaryHazard(worlds[0].ego.x + 40.0))
    worlds[1].users.append(StationaryHazard(worlds[1].ego.x + 40.0))
    rng = np.random.default_rng(3)
    inputs = [Actuation(int(rng.integers(0, 1001))) if rng.random() < 0.7 else BRAKE for _ in range(60)]
    h = 0.001
    assert worlds[1].one_step(h) and not worlds[1].one_step(0.002)
    for i in range(20000):
        act = inputs[(i // 400) % len(inputs)]
        worlds[0].advance(h, act)
        worlds[1].advance_one(h, act)
        if i % 97 == 0:
            assert worlds[0].state == worlds[1].state
    a, b = worlds[0].state, worlds[1].state
    assert a == b and a.ego.encoder_ticks > 100
    assert (worlds[0].collision_t, worlds[0].impact_speed) == (worlds[1].collision_t, worlds[1].impact_speed)
