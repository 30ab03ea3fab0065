"""Ego longitudinal physics: steady speeds, braking distances, delays, no reversing."""
from __future__ import annotations

import math

import pytest

from sim_bench.vehicle import BRAKE, COAST, G, SURFACES, Actuation, ParamError, Vehicle, VehicleParams


def run(vehicle: Vehicle, actuation: Actuation, seconds: float, dt: float = 0.01):
    states = []
    for _ in range(round(seconds / dt)):
        states.append(vehicle.step(dt, actuation))
    return states


@pytest.mark.parametrize("duty", [0.3, 0.54, 0.8, 1.0])
def test_a_constant_duty_settles_to_its_steady_speed(duty):
    car = Vehicle(VehicleParams())
    final = run(car, Actuation(int(duty * 1000)), 12.0)[-1]
    assert final.speed_mps == pytest.approx(car.steady_speed(duty), rel=0.01)
    assert abs(final.accel_mps2) < 0.01


def test_the_prototype_speeds_sit_mid_duty_range():
    p = VehicleParams()
    assert 0.2 < p.duty_for_speed(1.0) < 0.4
    assert 0.7 < p.duty_for_speed(3.0) < 0.9
    assert p.steady_speed(1.0) > 3.0                       # headroom above 3 m/s
    assert p.steady_speed(0.03) == 0.0                     # the dead band: rolling resistance wins
    for v in (0.5, 1.0, 2.0, 3.0):
        assert p.steady_speed(p.duty_for_speed(v)) == pytest.approx(v, rel=1e-9)


def stopping_distance(params: VehicleParams, mu: float, v0: float) -> tuple[float, list]:
    car = Vehicle(params, mu=mu, speed_mps=v0)
    x0 = car.x
    states = []
    while True:
        s = car.step(0.001, BRAKE)
        states.append(s)
        if s.speed_mps == 0.0:
            return s.position_m - x0, states
        assert s.t < 20.0


@pytest.mark.parametrize("surface", ["dry", "wet", "icy"])
def test_braking_distance_is_v2_over_2_mu_g(surface):
    mu = SURFACES[surface]
    v0 = 2.5
    # no resistances, no delays: the tyre limit alone
    ideal = VehicleParams(rolling_resistance=0.0, drag_coeff=0.0, dead_time_s=0.0, brake_lag_s=0.0, motor_lag_s=0.0)
    d, _ = stopping_distance(ideal, mu, v0)
    assert d == pytest.approx(v0 ** 2 / (2 * mu * G), rel=0.01)
    # the default car: rolling resistance shortens it, the actuation delay lengthens it
    d_real, _ = stopping_distance(VehicleParams(), mu, v0)
    assert d_real == pytest.approx(v0 ** 2 / (2 * mu * G), rel=0.12)


def test_icy_road_stops_much_later_than_dry():
    d_dry, _ = stopping_distance(VehicleParams(), SURFACES["dry"], 3.0)
    d_icy, _ = stopping_distance(VehicleParams(), SURFACES["icy"], 3.0)
    # friction-limited: distances scale roughly with 1/mu (0.8 / 0.15 = 5.3; resistances narrow it)
    assert 4.0 < d_icy / d_dry < 5.6


def test_dead_time_delays_the_brake():
    params = VehicleParams(dead_time_s=0.1, brake_lag_s=0.0, engine_braking=False)
    car = Vehicle(params, speed_mps=2.0)
    states = run(car, BRAKE, 0.3, dt=0.001)
    rolling_only = params.rolling_resistance * G + 0.01
    before = [s for s in states if s.t < 0.099]
    after = [s for s in states if s.t > 0.101]
    assert all(s.brake == 0.0 and -s.accel_mps2 < rolling_only for s in before)
    assert all(s.brake == 1.0 for s in after)
    assert -after[0].accel_mps2 > 0.8 * SURFACES["dry"] * G


def test_first_order_lag_reaches_63_percent_after_one_time_constant():
    car = Vehicle(VehicleParams(dead_time_s=0.0, brake_lag_s=0.05), speed_mps=2.0)
    s = None
    for _ in range(50):
        s = car.step(0.001, BRAKE)
    assert s.brake == pytest.approx(1 - math.exp(-1), abs=0.01)


def test_braking_never_reverses_the_car():
    car = Vehicle(VehicleParams(), speed_mps=1.0)
    states = run(car, BRAKE, 3.0, dt=0.001)
    xs = [s.position_m for s in states]
    assert all(b >= a for a, b in zip(xs, xs[1:]))
    assert states[-1].speed_mps == 0.0
    assert min(s.speed_mps for s in states) == 0.0
    # a reverse duty against the applied brake does not move the stopped car either
    held = run(car, Actuation(-500, 1.0), 2.0)
    assert all(s.speed_mps == 0.0 for s in held)


def test_coasting_slows_to_rest_without_reversing():
    car = Vehicle(VehicleParams(), speed_mps=3.0)
    states = run(car, COAST, 20.0)
    assert min(s.speed_mps for s in states) >= 0.0
    assert states[-1].speed_mps == 0.0


def test_reverse_duty_drives_backwards_from_rest():
    car = Vehicle(VehicleParams())
    s = run(car, Actuation(-500), 5.0)[-1]
    assert s.speed_mps == pytest.approx(-car.steady_speed(0.5), rel=0.02)
    assert s.position_m < 0.0
    assert s.odometer_m == pytest.approx(-s.position_m)


def test_encoder_counts_distance_travelled():
    p = VehicleParams()
    car = Vehicle(p)
    s = run(car, Actuation(600), 5.0)[-1]
    assert s.encoder_ticks == int(s.odometer_m / p.tick_length_m)
    assert s.encoder_ticks > 0


def test_ice_limits_traction():
    car = Vehicle(VehicleParams(dead_time_s=0.0, motor_lag_s=0.0), mu=SURFACES["icy"])
    s = car.step(0.01, Actuation(1000))
    assert s.accel_mps2 <= SURFACES["icy"] * G + 1e-9


def test_substepping_is_deterministic_and_step_size_independent():
    seq = [Actuation(700)] * 200 + [BRAKE] * 100
    a, b = Vehicle(VehicleParams(), speed_mps=1.0), Vehicle(VehicleParams(), speed_mps=1.0)
    for act in seq:
        sa = a.step(0.01, act)
        for _ in range(10):
            sb = b.step(0.001, act)
    assert sa.position_m == pytest.approx(sb.position_m, abs=1e-9)
    c = Vehicle(VehicleParams(), speed_mps=1.0)
    for act in seq:
        sc = c.step(0.01, act)
    assert sc == sa


@pytest.mark.parametrize("field,value,needle", [
    ("mass_kg", -1.0, "VehicleParams.mass_kg = -1.0: must be > 0"),
    ("rolling_resistance", 0.9, "VehicleParams.rolling_resistance = 0.9: must be <= 0.5"),
    ("dead_time_s", float("nan"), "VehicleParams.dead_time_s = nan: must be a finite number"),
    ("encoder_ticks_per_rev", 0, "VehicleParams.encoder_ticks_per_rev = 0"),
])
def test_bad_parameters_are_named_with_their_value(field, value, needle):
    with pytest.raises(ParamError) as err:
        VehicleParams(**{field: value})
    assert needle in str(err.value)
    assert err.value.param == field


def test_bad_inputs_are_refused():
    with pytest.raises(ParamError, match="duty_permille = 1200"):
        Actuation(1200)
    with pytest.raises(ParamError, match="brake = 1.5"):
        Actuation(0, 1.5)
    with pytest.raises(ParamError, match="surface = 'mud'"):
        Vehicle(mu="mud")
    assert Actuation.from_pins(400, forward=False, brake=True) == Actuation(-400, 1.0)
