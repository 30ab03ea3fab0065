"""Line faults the system should ride through (issue 21's goal: false brakes in at most 1 % of
those runs), at the daemon's end, on the scripted rig (a virtual clock, no threads).

A burst of 0.2 s that loses every byte on both links, both ways: the motor board's command
timeout (250 ms) must not trip. Between sonar frames the daemon resends its command every
`command_period_s`; the board sees the last command before the burst up to one period before it
and the first one after up to one period after, so the period must stay under
(250 - 200) / 2 = 25 ms at every phase of the burst (at 50 ms, 14 of 350 campaign runs tripped)."""
from __future__ import annotations

import dataclasses

from eeec import protocol as proto
from eeec.daemon.config import DaemonConfig

OPEN = ("out_of_range", 0.0)
BURST_S = 0.2                 # the campaign's ride-through burst (sim_bench.studies.faults.CAMPAIGN)
COMMAND_TIMEOUT_S = proto.CONFIG_KEYS[proto.ConfigKey.COMMAND_TIMEOUT_MS].max / 1000.0


def run_with_burst(scripted, start_s: float, cfg: DaemonConfig | None = None):
    """The rig driving; from `start_s` every byte both ways is lost for BURST_S. Returns the rig
    and the longest time between two commands the motor board received."""
    rig = scripted(lambda t, odo: OPEN, cfg=cfg)
    rig.run(start_s)
    end = rig.t + BURST_S
    motor, thalamus = rig.ports["motor"], rig.ports["thalamus"]
    while rig.t < end - 1e-9:
        rig.run(0.002)
        rig.taken = len(motor.sent)          # what the host sent is lost
        motor.inbox.clear()                  # and so is what both boards sent
        thalamus.inbox.clear()
    rig.run(0.5)
    times = [t for t, _ in rig.commands if t >= start_s - 0.3]
    return rig, max(b - a for a, b in zip(times, times[1:]))


# every 3 ms over one front-ping cycle (three sonar frames): the burst's phase against the frames
PHASES_MS = range(0, 100, 3)


def test_a_0_2_s_burst_loss_never_trips_the_motor_boards_command_timeout(scripted):
    for phase_ms in PHASES_MS:
        rig, gap = run_with_burst(scripted, 2.0 + phase_ms / 1000.0)
        assert gap < COMMAND_TIMEOUT_S, (phase_ms, gap)
        assert rig.reason != proto.FailsafeReason.COMMAND_TIMEOUT, phase_ms


def test_the_command_period_leaves_room_for_the_burst_at_its_worst_phase():
    # the arithmetic the test above samples: one period each side of the burst
    period = DaemonConfig().timeouts.command_period_s
    assert BURST_S + 2 * period < COMMAND_TIMEOUT_S


def test_at_the_old_50_ms_period_some_phase_of_the_burst_trips_it(scripted):
    # what the rule is for: the same bursts with the period of before (the rig can tell)
    cfg = DaemonConfig()
    cfg = dataclasses.replace(cfg, timeouts=dataclasses.replace(cfg.timeouts, command_period_s=0.05))
    gaps = [run_with_burst(scripted, 2.0 + p / 1000.0, cfg)[1] for p in PHASES_MS]
    assert max(gaps) >= COMMAND_TIMEOUT_S, gaps


def expected_per_hour(frame: object, period_s: float, loss_s: float, byte_error: float = 0.01) -> float:
    """How often per hour a stream of `frame` every `period_s` loses everything for `loss_s`
    at `byte_error` of the bytes flipped: a frame is lost with 1 - (1 - p)^n (a flip costs that
    frame alone: tests/protocol/test_cross_language.py), and a gap of loss_s takes the reports
    of loss_s / period_s - 1 periods in a row lost (the one at the bound itself is late)."""
    lost = 1.0 - (1.0 - byte_error) ** len(proto.encode(frame, 0, proto.BoardRole.MOTOR))
    in_a_row = max(1, round(loss_s / period_s) - 1)
    return 3600.0 / period_s * lost ** in_a_row * (1.0 - lost)


def test_at_1_percent_corrupted_bytes_the_motor_status_stream_rides_through():
    # the daemon stops after motor_status_loss_s (0.3 s) without a MotorStatus; at the board's
    # default rate (25 ms) 1 % corrupted bytes (a report lost one time in three) take that from it
    # less than once an hour; at the old 50 ms about 200 times (40 of 350 campaign runs)
    period = proto.CONFIG_KEYS[proto.ConfigKey.STATUS_INTERVAL_MS].default / 1000.0
    loss = DaemonConfig().timeouts.motor_status_loss_s
    assert expected_per_hour(proto.MotorStatus(), period, loss) < 1.0
    assert expected_per_hour(proto.MotorStatus(), 0.05, loss) > 100.0


def test_at_1_percent_corrupted_bytes_the_command_stream_rides_through():
    # the motor board's command timeout (250 ms) against the daemon's resend period (20 ms)
    period = DaemonConfig().timeouts.command_period_s
    assert expected_per_hour(proto.MotorCommand(), period, COMMAND_TIMEOUT_S) < 1e-3
