"""Host speed loop: target acceleration -> target speed -> throttle, closed on the wheel speed."""
from __future__ import annotations

import pytest

from eeec.controller import Command
from eeec.daemon.actuation import MODE_BRAKE, MODE_DRIVE, MODE_EMERGENCY, SpeedController
from eeec.daemon.config import SpeedLoop
from sim_bench.vehicle import Actuation as Pins, Vehicle

DT = 0.06


def drive(ctrl: SpeedController, car: Vehicle, accel: float, seconds: float, t0: float = 0.0):
    t = t0
    acts = []
    while t < t0 + seconds:
        act = ctrl.actuate(Command(accel_mps2=accel), car.v, t)
        car.step(DT, Pins(act.throttle_permille, act.brake_permille / 1000.0))
        acts.append(act)
        t += DT
    return acts, t


def test_zero_acceleration_holds_the_speed_the_vehicle_has():
    car = Vehicle(speed_mps=2.0)
    ctrl = SpeedController()
    ctrl.reset(2.0)
    acts, _ = drive(ctrl, car, 0.0, 8.0)
    assert all(a.mode == MODE_DRIVE for a in acts)
    assert car.v == pytest.approx(2.0, abs=0.05)


def test_target_acceleration_is_integrated_and_followed():
    car = Vehicle(speed_mps=1.0)
    ctrl = SpeedController()
    ctrl.reset(1.0)
    _, t = drive(ctrl, car, 0.25, 4.0)          # +1 m/s over 4 s
    assert ctrl.target_mps == pytest.approx(2.0, abs=0.1)
    drive(ctrl, car, 0.0, 4.0, t)              # then hold
    assert car.v == pytest.approx(2.0, abs=0.1)


def test_deceleration_slows_the_vehicle_and_target_never_goes_below_zero():
    car = Vehicle(speed_mps=2.0)
    ctrl = SpeedController()
    ctrl.reset(2.0)
    acts, _ = drive(ctrl, car, -0.5, 6.0)
    assert ctrl.target_mps == 0.0
    assert car.v < 0.3
    assert min(a.throttle_permille for a in acts) >= 0   # slows without reversing


def test_target_speed_is_capped():
    ctrl = SpeedController(SpeedLoop(max_speed_mps=1.5, max_lead_mps=10.0))
    ctrl.reset(1.4)
    for i in range(100):
        act = ctrl.actuate(Command(accel_mps2=1.0), 1.4, i * DT)
    assert act.target_speed_mps == pytest.approx(1.5)
    assert act.throttle_permille <= 1000


def test_brake_request_bypasses_the_loop_and_resets_it():
    ctrl = SpeedController()
    ctrl.reset(2.0)
    ctrl.actuate(Command(accel_mps2=0.3), 2.0, 0.0)
    act = ctrl.actuate(Command(accel_mps2=-3.0, brake=1.0), 2.0, DT)
    assert (act.mode, act.throttle_permille, act.brake_permille) == (MODE_BRAKE, 0, 1000)
    emer = ctrl.actuate(Command(accel_mps2=-3.0, brake=1.0, emergency=True), 1.0, 2 * DT)
    assert emer.mode == MODE_EMERGENCY and emer.brake_permille == 1000
    # after the brake, driving resumes from the speed measured then (bumpless)
    act = ctrl.actuate(Command(accel_mps2=0.0), 0.4, 3 * DT)
    assert act.mode == MODE_DRIVE and act.target_speed_mps == pytest.approx(0.4)


def test_integrator_does_not_wind_up_while_the_vehicle_is_held():
    ctrl = SpeedController()
    ctrl.reset(0.0)
    # a blocked wheel: target accel positive, measured stays 0
    for i in range(200):
        act = ctrl.actuate(Command(accel_mps2=0.5), 0.0, i * DT)
    assert ctrl.target_mps <= ctrl.cfg.max_lead_mps + 1e-9
    assert abs(ctrl.integral) <= ctrl.cfg.integrator_limit_permille


def test_a_stale_target_does_not_make_a_stopped_vehicle_creep():
    ctrl = SpeedController()
    ctrl.reset(0.0)
    ctrl.target_mps = 0.8          # e.g. reset from a lagging speed estimate during a stop
    for i in range(20):
        act = ctrl.actuate(Command(accel_mps2=0.0), 0.0, i * DT)
    assert act.target_speed_mps <= ctrl.cfg.hold_tolerance_mps + 1e-9
    assert act.throttle_permille < ctrl.cfg.deadband_permille + 50   # not enough to move off


def test_ego_speed_from_a_coarse_encoder_is_fine_and_stops_at_once():
    from eeec.daemon.percept import EgoSpeed

    tick = 2 * 3.14159 * 0.05 / 20          # the prototype's ~16 mm per tick
    est = EgoSpeed()
    board_dt = 0.05
    v = 2.3
    errs = []
    for i in range(40):
        t = i * board_dt
        odo = int(v * t / tick) * tick      # the board counts whole ticks
        prev = int(v * (t - board_dt) / tick) * tick
        board = (odo - prev) / board_dt     # the board's own quantised speed
        errs.append(abs(est.update(t, odo, board) - v))
        board_err = abs(board - v)
    assert max(errs[10:]) < 0.1             # far finer than one tick per interval (~0.3 m/s)
    # the vehicle stops: the odometer freezes
    for j in range(1, 5):
        out = est.update(40 * board_dt + j * board_dt, odo, 0.0)
    assert out == 0.0
