"""The motor board's envelope on the real ELFs, both in lockstep simavr with their UART1s
joined (sim_bench.hil.LockstepHilRig), the World's physics on their pins; no daemon.

- a rogue host that sends DRIVE at full throttle at 30 Hz toward a stationary hazard: the
  motor ELF's envelope alone stops the car before it (0 collisions);
- the thalamus ELF stops (its CPU held) while the motor is driven: the front goes stale and
  the motor board brakes within EEEC_FRONT_STALE_MS of its newest front reading.
"""
from __future__ import annotations

import pytest
from eeec import protocol as P

from sim_bench.physics_loop import BenchLoop
from sim_bench.fwlogic import build_constant
from sim_bench.hil import LockstepHilRig
from sim_bench.vlink import Cables

from ..bench_physics.test_envelope_board import Clock, Host, hazard_world

FRONT_STALE_MS = build_constant("EEEC_FRONT_STALE_MS")
PERIOD_S = 0.002            # bench step: each one runs both ELFs 2 ms of board time


def _rig(distance: float, firmware_elves, avr_harness):
    clock = Clock()
    cables = Cables(1, clock=clock)
    world = hazard_world(distance)
    rig = LockstepHilRig(world, cables, elves=firmware_elves, harness=avr_harness)
    return clock, cables, world, rig


def _run(loop: BenchLoop, clock: Clock, host: Host, seconds: float, throttle: int, step=None) -> None:
    """The rogue host: three brakes prove the stream, a rearm, then DRIVE `throttle` at 30 Hz
    whatever the sonar says."""
    k, next_cmd, sent = 0, 0.0, 0
    while not loop.done and k * PERIOD_S < seconds:
        now = k * PERIOD_S
        clock.t = now
        loop.tick(now, PERIOD_S if k else 0.0)
        if now >= next_cmd:
            if sent < 3:
                host.send(P.MotorMode.BRAKE, brake=255)
            elif sent == 3:
                host.send(P.MotorMode.REARM)
            else:
                host.send(P.MotorMode.DRIVE, throttle)
            sent += 1
            next_cmd = now + 1 / 30
        host.read()
        if step is not None:
            step(now)
        k += 1


def test_a_rogue_host_at_full_throttle_is_stopped_by_the_motor_elf_envelope(firmware_elves, avr_harness):
    clock, cables, world, rig = _rig(5.0, firmware_elves, avr_harness)
    try:
        loop = BenchLoop(world, rig, 9.0)
        host = Host(cables)
        _run(loop, clock, host, 9.0, 1000)
    finally:
        rig.close()
    assert loop.started is not None, "the motor ELF never armed"
    truth = loop.truth
    top = max(s.ego_speed_mps for s in truth)
    gap_min = min(s.gap_m for s in truth if s.gap_m is not None)
    assert world.collision_t is None, f"collided at {world.impact_speed} m/s"
    assert top > 1.0, top                       # it did drive: the rogue host got its speed first
    assert gap_min > 0.0
    assert truth[-1].ego_speed_mps == pytest.approx(0.0, abs=0.02)
    rules = {s.envelope_rule for s in host.statuses}
    assert P.EnvelopeRule.STOPPING_DISTANCE in rules, rules
    braking = [s for s in host.statuses if s.envelope_rule == P.EnvelopeRule.STOPPING_DISTANCE]
    assert all(s.front_age_ms < FRONT_STALE_MS and s.envelope_gap_mm < 3000 for s in braking)
    assert host.statuses[-1].failsafe_state == P.FailsafeState.ARMED   # clipped, not a failsafe
    assert [e for e in host.events if e.code == P.EventCode.ENVELOPE_CLIP]


def test_the_motor_elf_brakes_when_the_thalamus_elf_stops(firmware_elves, avr_harness):
    clock, cables, world, rig = _rig(30.0, firmware_elves, avr_harness)
    stopped: list[float] = []

    def stop_thalamus(now: float) -> None:
        # driving for a second: the thalamus's CPU stops (as held in reset), its UART1 falls silent
        if not stopped and loop.started is not None and now - loop.started > 1.0:
            rig.close_thalamus()
            stopped.append(now)

    try:
        loop = BenchLoop(world, rig, 3.0)
        host = Host(cables)
        _run(loop, clock, host, 4.0, 400, step=stop_thalamus)
        brakes = rig.brake_edges()
        board_now = rig.board_time_s()
    finally:
        rig.close()
    assert stopped, "the run never drove"
    at = stopped[0]
    driving = [s for s in loop.truth if s.t_s + (loop.started or 0) < at]
    assert driving and driving[-1].pwm_permille > 0 and driving[-1].brake == 0
    after = [b for b in brakes if b >= at - 0.001]
    assert after, f"no brake after the thalamus stopped (board time {board_now})"
    # its newest front reading was at most a ping round (3 pings) old when it stopped
    assert after[0] - at <= (FRONT_STALE_MS + 5) / 1000, after[0] - at
    stale = [s for s in host.statuses if s.envelope_rule == P.EnvelopeRule.FRONT_STALE]
    assert stale and all(s.brake_state == P.BrakeState.APPLIED for s in stale)
