"""Road users: seeded determinism, calm vs aggressive drivers, the pedestrian, hazards."""
from __future__ import annotations

import numpy as np
import pytest

from sim_bench.road_users import PROFILES, DriverProfile, HumanDrivenVehicle, ParamError, Pedestrian, \
    PedestrianParams, StationaryHazard
from sim_bench.sonar import Sonar, SonarParams, SonarStatus, default_mounts
from sim_bench.vehicle import G


def drive(profile: str, seed: int, seconds: float = 120.0, dt: float = 0.01, mu: float = 0.8):
    car = HumanDrivenVehicle(10.0, 2.0, PROFILES[profile], np.random.default_rng(seed), mu=mu)
    speeds, accels = [], []
    for k in range(round(seconds / dt)):
        car.step(k * dt, dt, 0.0)
        speeds.append(car.speed_mps)
        accels.append(car.a)
    return car, np.array(speeds), np.array(accels)


def test_same_seed_same_driver_different_seed_different_driver():
    _, a, _ = drive("aggressive", 4, seconds=30)
    _, b, _ = drive("aggressive", 4, seconds=30)
    _, c, _ = drive("aggressive", 5, seconds=30)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_brake_event_times_do_not_depend_on_the_step_size():
    coarse, _, _ = drive("aggressive", 8, seconds=30, dt=0.01)
    fine, _, _ = drive("aggressive", 8, seconds=30, dt=0.001)
    assert [e.t for e in coarse.brake_events] == pytest.approx([e.t for e in fine.brake_events])


def test_aggressive_drivers_brake_suddenly_much_more_often_than_calm_ones():
    seconds = 300.0
    calm = [len(drive("calm", s, seconds)[0].brake_events) for s in range(5)]
    aggressive = [len(drive("aggressive", s, seconds)[0].brake_events) for s in range(5)]
    # Poisson rates 1/30 Hz vs 1/2 Hz: ~10 vs ~150 events per run
    assert np.mean(aggressive) > 4 * np.mean(calm)
    assert min(aggressive) > max(calm)
    assert np.mean(aggressive) / seconds == pytest.approx(PROFILES["aggressive"].brake_rate_hz, rel=0.15)


def test_aggressive_brakes_are_harder():
    car, _, accels = drive("aggressive", 2)
    calm, _, calm_accels = drive("calm", 2)
    assert min(e.decel_mps2 for e in car.brake_events) >= PROFILES["aggressive"].brake_decel_min_mps2
    assert accels.min() < calm_accels.min()


def test_speed_stays_within_zero_and_v_max():
    for profile in PROFILES:
        for seed in range(3):
            _, v, _ = drive(profile, seed)
            assert v.min() >= 0.0 and v.max() <= 3.0


def test_random_accelerations_stay_within_comfort_bounds_outside_sudden_brakes():
    p = PROFILES["calm"]
    car, _, accels = drive("calm", 1, seconds=60)
    braking_free = accels[accels > -p.decel_max_mps2 - 1e-9]
    assert braking_free.max() <= p.accel_max_mps2 + 1e-9


def test_brakes_are_limited_by_road_friction():
    car, _, accels = drive("aggressive", 3, mu=0.15)
    assert all(e.decel_mps2 <= 0.15 * G + 1e-9 for e in car.brake_events)
    assert accels.min() >= -0.15 * G - 1e-9


def test_profile_validation_names_the_field():
    with pytest.raises(ParamError, match="brake_decel_min_mps2 = 5.0: must be <= brake_decel_max_mps2"):
        DriverProfile(brake_decel_min_mps2=5.0, brake_decel_max_mps2=2.0)
    with pytest.raises(ParamError, match="speed_mps = 5.0"):
        HumanDrivenVehicle(0.0, 5.0, PROFILES["calm"], np.random.default_rng(0), v_max_mps=3.0)


def test_pedestrian_is_absent_until_it_steps_out_then_appears_ahead_of_the_ego():
    ped = Pedestrian(PedestrianParams(appear_t_s=2.0, ahead_m=3.0, mode="stand"))
    ego_x = 0.0
    for k in range(400):
        t = k * 0.01
        ego_x += 0.02
        ped.step(t, 0.01, ego_x)
        if t + 0.01 < 2.0:
            assert ped.box() is None
    box = ped.box()
    assert box is not None
    assert ped.appeared_t == pytest.approx(2.0, abs=0.011)
    assert box.x_rear == pytest.approx(ped.appeared_t * 2.0 + 3.0, abs=0.03)
    assert (box.y_left + box.y_right) / 2 == pytest.approx(0.0)   # stood still in the lane


def test_pedestrian_is_seen_by_the_front_sonar_only_while_in_its_beam():
    front = Sonar(default_mounts()[0], SonarParams(dropout_prob=0.0))
    rng = np.random.default_rng(0)
    ped = Pedestrian(PedestrianParams(appear_t_s=0.0, ahead_m=2.0, mode="cross", start_y_m=-1.2,
                                      walk_speed_mps=1.0))
    seen = []
    for k in range(400):
        t = k * 0.01
        ped.step(t, 0.01, 0.0)
        box = ped.box()
        r = front.ping(t, 0.0, [box] if box else [], rng)
        seen.append(r.status is SonarStatus.OK)
    seen = np.array(seen)
    assert seen.any()
    first, last = np.argmax(seen), len(seen) - 1 - np.argmax(seen[::-1])
    assert seen[first:last + 1].all()      # one continuous pass through the beam
    assert first > 10 and last < 399       # not visible at the kerb, nor after it crossed
    assert ped.gone


def test_stationary_hazard_stays_put():
    h = StationaryHazard(7.0)
    h.step(0.0, 1.0, 0.0)
    assert h.box().x_rear == 7.0 and h.speed_mps == 0.0


def test_pedestrian_mode_is_checked():
    with pytest.raises(ParamError, match="mode = 'run'"):
        PedestrianParams(mode="run")
