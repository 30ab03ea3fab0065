"""The wire between the boards (UART1, crossed over) on the real ELFs, in lockstep simavr.

- the thalamus sends every SonarReadings on UART1 too (the right echo on D20 now: D18 is TX1),
  the motor board every MotorStatus;
- each obeys only the one message it expects from the other's role there: nothing a host
  (or anyone) sends on UART1 commands the motor board or changes a setting;
- the thalamus's sonar settings lock while the motor board's status says armed, and when
  its status falls silent (a cut wire: unknown); they unlock when it says failsafe.
"""
from __future__ import annotations

from eeec.protocol import (BoardRole, ConfigKey, ConfigSet, ConfigStatus, ConfigValue, Decoder, MotorCommand,
                           MotorMode, MotorStatus, SonarReadings, SonarStatus, encode)

from sim_bench.avr import AvrBoard, run_all
from sim_bench.hil import join_uart1

from .test_hardening import MotorHost
from .test_lockstep import MS, Host, motor, thalamus  # noqa: F401 - the lockstep boards' fixtures


def _frames(data: bytes):
    return Decoder().feed(data)


def test_the_thalamus_sends_every_reading_on_uart1_too(thalamus):
    thalamus.set_distance("front", 1.5)
    thalamus.set_distance("right", 0.9)            # D20 (INT1)
    host = Host(thalamus)
    uart1 = b""
    for t in range(50 * MS, 1000 * MS + 1, 50 * MS):
        host.step_to(t)
        uart1 += thalamus.read_uart1()
    peer = _frames(uart1)
    assert peer and all(f.sender == BoardRole.THALAMUS for f in peer)
    assert {type(f.message) for f in peer} == {SonarReadings}, "only SonarReadings go to the motor board"
    on_host = host.messages(SonarReadings)
    assert len(on_host) >= 20
    assert [f.message for f in peer] == on_host, "not the same readings on both ports"
    last = on_host[-1]
    assert last.right_status == SonarStatus.OK and abs(last.right_mm - 900) <= 10
    assert last.front_status == SonarStatus.OK and abs(last.front_mm - 1500) <= 10


def test_the_motor_board_sends_every_status_on_uart1_too(motor):
    host = Host(motor)
    uart1 = b""
    for t in range(50 * MS, 600 * MS + 1, 50 * MS):
        host.step_to(t)
        uart1 += motor.read_uart1()
    peer = _frames(uart1)
    assert len(peer) >= 10 and all(f.sender == BoardRole.MOTOR for f in peer)
    assert {type(f.message) for f in peer} == {MotorStatus}
    assert [f.message for f in peer] == host.messages(MotorStatus)


def test_nothing_on_uart1_commands_the_motor_board(motor):
    """A fresh command stream with a re-arm, as a host sends it, arms the board on UART0; the
    same on UART1 (from the host's role, or claiming the thalamus's) does nothing."""
    for sender in (BoardRole.HOST, BoardRole.THALAMUS):
        host = MotorHost(motor)
        host.t_us = motor.now_us
        before = len(host.frames)
        for i in range(12):
            mode = MotorMode.REARM if i == 6 else MotorMode.DRIVE
            frame = encode(MotorCommand(command_seq=i, mode=mode, throttle_permille=500), i, sender)
            motor.write_uart(frame, uart=1)
            host.step_to(host.t_us + 33 * MS)
        motor.write_uart(encode(ConfigSet(key=ConfigKey.COMMAND_TIMEOUT_MS, value=100), 13, sender), uart=1)
        host.step_to(host.t_us + 50 * MS)
        assert motor.brake == 1 and motor.pwm_permille == 0, f"armed by MotorCommands on UART1 from {sender.name}"
        assert not [f for f in host.frames[before:] if isinstance(f.message, ConfigValue)]
        motor.read_uart1()
    host = MotorHost(motor)
    host.t_us = motor.now_us
    host.arm()                                     # the same stream on UART0 does arm it


def test_the_motor_board_takes_front_readings_only_from_the_thalamus_role(motor):
    """The same SonarReadings on UART1: from the host's role (a host on the wrong port) they are
    refused, the board still has no front reading; from the thalamus's they are its front data."""
    from .fw_helpers import clear_front

    host = Host(motor)
    for role, expect_none in ((BoardRole.HOST, True), (BoardRole.THALAMUS, False)):
        start = len(host.frames)
        for i in range(15):
            motor.write_uart(encode(clear_front(host.t_us), i, role), uart=1)
            host.step_to(host.t_us + 20 * MS)
        ages = [f.message.front_age_ms for f in host.frames[start:] if isinstance(f.message, MotorStatus)]
        assert ages
        if expect_none:
            assert set(ages) == {0xFFFF}, f"front readings taken from {role.name}: {ages}"
        else:
            assert ages[-1] < 100, ages


class Pair:
    """Both ELFs in parallel, their UART1s joined after every step (as LockstepHilRig does)."""

    def __init__(self, thalamus: AvrBoard, motor: AvrBoard) -> None:
        self.thalamus, self.motor = thalamus, motor
        self.t_us = 0
        self.connected = True
        self.th_host = Host(thalamus)
        self.mo_host = MotorHost(motor)

    def step_to(self, t_us: int, quantum_us: int = 2 * MS) -> None:
        while self.t_us < t_us:
            self.t_us = min(self.t_us + quantum_us, t_us)
            for host, evs in zip((self.th_host, self.mo_host), run_all([self.thalamus, self.motor], self.t_us)):
                host.t_us = self.t_us
                host.events += evs
                data = host.board.read_uart()
                host.uart += data
                host.frames += host.decoder.feed(data)
            join_uart1(self.thalamus, self.motor, connected=self.connected)

    def drive(self, until_us: int, mode: MotorMode = MotorMode.DRIVE) -> None:
        while self.t_us < until_us:
            self.mo_host.command(mode)
            self.step_to(self.t_us + 33 * MS)

    def set_range(self, mm: int) -> ConfigValue:
        self.th_host.send(ConfigSet(key=ConfigKey.SONAR_MAX_RANGE_MM, value=mm))
        before = len(self.th_host.frames)
        self.step_to(self.t_us + 20 * MS)
        got = [f.message for f in self.th_host.frames[before:] if isinstance(f.message, ConfigValue)]
        assert got, "no ConfigValue from the thalamus"
        return got[-1]


def test_the_thalamus_settings_lock_while_the_motor_board_says_armed(firmware_elves, avr_harness):
    with AvrBoard(firmware_elves["thalamus"], "thalamus", avr_harness, lockstep=True) as th, \
            AvrBoard(firmware_elves["motor"], "motor", avr_harness, lockstep=True) as mo:
        th.set_distance("front", 3.0)
        mo.set_encoder_rate(0)
        pair = Pair(th, mo)
        pair.step_to(300 * MS)
        assert pair.set_range(3500).status == ConfigStatus.OK      # the motor board in failsafe: unlocked
        for i in range(8):                                         # the host arms the motor board
            pair.mo_host.command(MotorMode.REARM if i == 6 else MotorMode.DRIVE)
            pair.step_to(pair.t_us + 33 * MS)
        pair.drive(pair.t_us + 100 * MS)
        assert mo.brake == 0, "the motor board did not arm"
        locked = pair.set_range(3000)
        assert locked.status == ConfigStatus.LOCKED and locked.value == 3500
        pair.mo_host.command(MotorMode.EMERGENCY_STOP)             # failsafe: the lock opens
        pair.step_to(pair.t_us + 150 * MS)
        assert mo.brake == 1
        assert pair.set_range(3200).status == ConfigStatus.OK
        pair.connected = False                                     # the wire is cut: unknown, locked
        pair.step_to(pair.t_us + 600 * MS)
        assert pair.set_range(3100).status == ConfigStatus.LOCKED
        pair.connected = True                                      # back, and in failsafe: unlocked
        pair.step_to(pair.t_us + 200 * MS)
        assert pair.set_range(3300).status == ConfigStatus.OK


def test_the_real_time_rig_joins_the_uart1_ptys(firmware_elves, avr_harness):
    """Paced boards (HilRig): UART1 on a pty of each harness, joined by Uart1Bridge. The motor
    board's MotorStatus.front_age_ms (65535: no front reading since boot) shows the thalamus's
    readings arrive, and stop arriving when the bridge is closed."""
    from sim_bench.hil import Uart1Bridge

    from .fw_helpers import link_to

    with AvrBoard(firmware_elves["thalamus"], "thalamus", avr_harness) as th, \
            AvrBoard(firmware_elves["motor"], "motor", avr_harness) as mo:
        th.set_distance("front", 2.0)
        bridge = Uart1Bridge(th, mo)
        try:
            with link_to(mo) as link:
                fresh = link.wait_for(MotorStatus, 10.0, lambda s: s.front_age_ms < 1000)
                assert fresh is not None, "no front reading reached the motor board over the bridge"
                assert bridge.bytes[0] > 0 and bridge.bytes[1] > 0     # both ways
                bridge.close()
                bridge = None
                stale = link.wait_for(MotorStatus, 10.0, lambda s: 1000 < s.front_age_ms < 0xFFFF)
                assert stale is not None, "the front age did not grow once the wire was cut"
        finally:
            if bridge is not None:
                bridge.close()
