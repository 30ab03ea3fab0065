"""Fear expression from the daemon's core (paper step 6a): FearState to the motor board on
every level change and every fear_state_period_s, and a FearBroadcast through the V2V sink
at rate_hz and on level changes; a controller without a fear level expresses nothing.

The boards are the bench's emulations (the firmware's logic, FearDisplay included) on
virtual cables, stepped on a virtual clock as in test_core_step."""
from __future__ import annotations


import numpy as np

from eeec import protocol as proto
from eeec.controller import Command, Decision
from eeec.daemon.config import DaemonConfig, V2VCfg
from eeec.daemon.core import RUNNING, DaemonCore
from eeec.v2v import FearMessage, Receiver, decode, encode
from sim_bench.boards import MotorBoard, ThalamusBoard
from sim_bench.road_users import StationaryHazard
from sim_bench.sonar import SonarArray, SonarParams
from sim_bench.vehicle import Vehicle, VehicleParams
from sim_bench.vlink import BoardEnd, Cables
from sim_bench.world import World

STEP_S = 0.001


class Scripted:
    """Level by time (s) from a list of (t_from, level); no level at all with levels=None."""

    name = "scripted"

    def __init__(self, levels: list[tuple[float, int]] | None) -> None:
        self.levels = levels

    def reset(self) -> None:
        pass

    def step(self, percept, t):
        if self.levels is None:
            return Decision(Command(accel_mps2=0.2))
        level = [lv for t0, lv in self.levels if t >= t0][-1]
        return Decision(Command(accel_mps2=0.2, brake=0.5 if level >= 3 else 0.0),
                        {"level": level, "fear_intensity": 0.1 + 0.2 * level})


class Rig:
    def __init__(self, controller, cfg: DaemonConfig | None = None, sink=None) -> None:
        self.t, self.k = 0.0, 0
        clock = lambda: self.t  # noqa: E731
        self.cables = Cables(seed=1)
        self.motor = MotorBoard(clock=clock, port=BoardEnd(self.cables, "motor"), loop_timer=lambda: 0.0)
        world = World(Vehicle(VehicleParams()), [StationaryHazard(2.5)], SonarArray(SonarParams()),
                      sonar_rng=np.random.default_rng(3), auto_sonar=False)
        self.thalamus = ThalamusBoard(world.ping, clock=clock, port=BoardEnd(self.cables, "thalamus"),
                                      loop_timer=lambda: 0.0)
        cfg = cfg or DaemonConfig()
        self.ticks = 0    # the World is never stepped: the encoder ticks every 20 ms while driven
        self.core = DaemonCore(controller, cfg,
                               {r: (self.cables.path(r), self.cables.factory(r)) for r in ("thalamus", "motor")},
                               clock=clock, started=0.0)
        self.core.v2v_sink = sink
        self.fear: list[tuple[float, proto.FearState]] = []
        self.shown: list[tuple[float, int, int]] = []     # (t, duty, show) of the emulated indicator

    def step(self, seconds: float) -> None:
        for _ in range(round(seconds / STEP_S)):
            self.k += 1
            self.t = self.k * STEP_S
            n = len(self.motor.received)
            out = self.motor.output
            if out is not None and out.applied_permille > 0 and self.k % 20 == 0:
                self.ticks += 1
            self.motor.feed_encoder(self.ticks)
            self.motor.poll(self.t)
            self.thalamus.poll(self.t)
            self.core.step(self.t)
            self.fear += [(self.t, f.message) for f in self.motor.received[n:]
                          if isinstance(f.message, proto.FearState)]
            s = self.motor.fear_shown(self.t)
            if not self.shown or self.shown[-1][1:] != (s.duty_permille, s.show):
                self.shown.append((self.t, s.duty_permille, s.show))


LEVELS = [(0.0, 0), (0.8, 1), (1.2, 2), (1.6, 4), (2.0, 3), (2.4, 0)]


def test_fearstate_goes_to_the_motor_board_on_every_level_change_and_periodically():
    sent: list[FearMessage] = []
    rig = Rig(Scripted(LEVELS), sink=sent.append)
    rig.step(3.0)
    assert rig.core.state == RUNNING
    levels = [m.level for _, m in rig.fear]
    # every level, in order, each one at once: at the first sonar tick after the scripted change
    changes = [(t, m.level) for (t, m), prev in zip(rig.fear, [None] + rig.fear) if prev is None or prev[1].level != m.level]
    assert [lv for _, lv in changes] == [0, 1, 2, 4, 3, 0]
    for (t0, lv), (t, got) in zip(LEVELS[1:], changes[1:]):
        assert got == lv and t0 <= t <= t0 + 0.05, (t0, t, lv)   # a ping interval + the cable
    # and at least every fear_state_period_s (0.2 s) in between
    period = rig.core.cfg.timeouts.fear_state_period_s
    times = [t for t, _ in rig.fear]
    assert max(b - a for a, b in zip(times, times[1:])) <= period + 2 * STEP_S
    assert len(levels) >= 3.0 / period - 2
    assert {m.intensity_permille for _, m in rig.fear if m.level == 2} == {500}
    # the emulated board (the firmware's FearDisplay) showed each level: failsafe (full) until armed,
    # then by level (0 off, 1 10 %, 2 30 %, 4 full, 3 60 %, 0 off)
    duties = [d for _, d, show in rig.shown if show == proto.FearDisplay.LEVEL]
    assert duties[-6:] == [0, 100, 300, 1000, 600, 0]
    assert rig.shown[0][1:] == (1000, proto.FearDisplay.FAILSAFE)
    st = rig.motor.status(rig.t)
    assert (st.fear_level, st.fear_display) == (0, proto.FearDisplay.LEVEL)

    # the V2V broadcast: through the sink, at rate_hz (10) plus one at every level change
    assert sent and all(isinstance(m, FearMessage) for m in sent)
    assert [m.seq for m in sent] == list(range(len(sent)))
    assert {m.vehicle_id for m in sent} == {rig.core.cfg.v2v.vehicle_id}
    assert 3.0 * 10 <= len(sent) <= 3.0 * 10 + 6 + 1
    v_levels = [m.level for m in sent]
    assert [lv for i, lv in enumerate(v_levels) if i == 0 or v_levels[i - 1] != lv] == [0, 1, 2, 4, 3, 0]
    assert all(m.braking for m in sent if m.level >= 3 and m.t_s > 1.7)
    assert all(abs(m.intensity - (0.1 + 0.2 * m.level)) < 1e-9 for m in sent)
    # each one encodes to a valid datagram a neighbour accepts
    rx = Receiver(known={rig.core.cfg.v2v.vehicle_id})
    assert all(rx.accept(encode(m), m.t_s) == decode(encode(m)) for m in sent)
    assert rx.counters["accepted"] == len(sent)


def test_a_rebooted_motor_board_gets_the_level_again_at_once():
    rig = Rig(Scripted([(0.0, 2)]))
    rig.step(1.0)
    n = len(rig.fear)
    rig.core._board_fresh("motor", rebooted=False)     # what a reconnect / reboot does
    rig.step(0.002)
    assert len(rig.fear) > n


def test_a_controller_without_fear_levels_sends_no_fearstate_and_no_broadcast():
    sent: list[FearMessage] = []
    rig = Rig(Scripted(None), sink=sent.append)
    rig.step(2.0)
    assert rig.core.state == RUNNING
    assert rig.fear == [] and sent == []
    assert rig.motor.status(rig.t).fear_display == proto.FearDisplay.STALE   # the board says: no level


def test_a_failing_sink_is_counted_and_never_stops_the_loop():
    def boom(msg):
        raise OSError("network down")

    rig = Rig(Scripted([(0.0, 1)]), sink=boom)
    rig.step(1.5)
    assert rig.core.state == RUNNING
    assert rig.core.v2v_errors >= 10 and rig.core.v2v_sent == 0


def test_rate_hz_sets_the_broadcast_rate():
    cfg = DaemonConfig(v2v=V2VCfg(rate_hz=2.0, vehicle_id=42))
    sent: list[FearMessage] = []
    rig = Rig(Scripted([(0.0, 1)]), cfg=cfg, sink=sent.append)
    rig.step(3.0)
    assert 5 <= len(sent) <= 7 and {m.vehicle_id for m in sent} == {42}
