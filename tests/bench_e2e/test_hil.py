"""The same acceptance runs with the real firmware ELFs in simavr (1 seed each): in virtual time
(both ELFs stepped in lockstep with the bench), and the SIGKILL test also in real time, where a
real daemon process dies and the paced firmware brakes on its own clock."""
from __future__ import annotations

import pytest

from sim_bench.bench_options import Fault

from .test_car_following import DURATION as CAR_FOLLOWING_S, check_aggressive_run
from .test_faults import check_sigkill
from .test_pedestrian import check_pedestrian_run
from .test_stationary_hazard import check_hazard_run

pytestmark = [pytest.mark.hil, pytest.mark.slow]


@pytest.fixture(scope="module")
def hil(bench_run, firmware_elves, avr_harness):
    def run(scenario, seed, duration, **kw):
        return bench_run(scenario, seed, duration, hil=True, elves=firmware_elves, harness=avr_harness, **kw)
    return run


def test_hil_stationary_hazard(hil):
    check_hazard_run(hil("stationary_hazard_10m", 1, 14.0))


def test_hil_aggressive_leader(hil):
    check_aggressive_run(hil("leader_aggressive", 1, CAR_FOLLOWING_S))


def test_hil_pedestrian(hil):
    check_pedestrian_run(hil("pedestrian", 1, 12.0))


@pytest.mark.parametrize("seed, t_kill", [(3, 1.5), (1, 1.276)])
def test_hil_sigkill_of_the_daemon_lets_the_motor_firmware_brake(hil, seed, t_kill):
    # seed 1 at 1.276 s: the fault campaign's run where the motor ELF, tripping at 250 ms by its own
    # clock, still drove 253 ms after the last command's last byte (EEEC_COMMAND_AGE_GUARD_MS)
    check_sigkill(hil("stationary_hazard_10m", seed, 4.0, faults=(Fault("sigkill_daemon", t_kill, when_driving=True),)))


def test_hil_real_time_sigkill_of_the_daemon_lets_the_motor_firmware_brake(hil):
    check_sigkill(hil("stationary_hazard_10m", 3, 4.0, realtime=True,
                      faults=(Fault("sigkill_daemon", 1.5, when_driving=True),)))
