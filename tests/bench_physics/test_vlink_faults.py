"""The virtual cables' line faults: what each does to the frames, seeded and counted."""
from __future__ import annotations

import numpy as np

from eeec import protocol as P
from sim_bench.vlink import Wire


def frames(n):
    return [P.encode(P.MotorCommand(command_seq=i, mode=P.MotorMode.DRIVE), i & 0xFF) for i in range(n)]


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def deliver(wire, clock, msgs, dt=0.033):
    for m in msgs:
        clock.t += dt
        wire.host_write(m)
    return [f.message.command_seq for f in P.Decoder().feed(wire.board_read())]


def test_duplicates_and_reorders_arrive_as_the_decoder_sees_them():
    clock = Clock()
    w = Wire("motor", np.random.default_rng(1), clock)
    w.duplicate = 0.2
    got = deliver(w, clock, frames(200))
    assert w.duplicated > 20 and len(got) == 200 + w.duplicated
    assert sorted(set(got)) == list(range(200))
    w2 = Wire("motor", np.random.default_rng(2), clock)
    w2.reorder = 0.2
    got = deliver(w2, clock, frames(200))
    assert w2.reordered > 20 and got != sorted(got)
    assert len(got) >= 199      # the last held frame may wait for a next one


def test_garbage_between_frames_loses_no_frame_and_a_burst_loses_exactly_its_window():
    clock = Clock()
    w = Wire("motor", np.random.default_rng(3), clock)
    w.garbage = 0.3
    got = deliver(w, clock, frames(300))
    assert got == list(range(300))                  # the leading delimiter: every frame survives
    share = w.garbage_bytes / (300 * 0.033) / (115200 / 10)
    assert 0.25 < share < 0.35
    w2 = Wire("motor", np.random.default_rng(4), clock)
    w2.lost_until = clock.t + 0.5
    got = deliver(w2, clock, frames(60))
    assert got == list(range(15, 60)) and w2.lost_bytes > 0   # 15 frames x 33 ms = 0.495 s lost
