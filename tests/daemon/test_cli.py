"""`eeec run` as a process on real ptys: refused boards and bad configs exit 2, SIGTERM brakes."""
from __future__ import annotations

import signal
import subprocess
import sys
import time

from eeec import protocol as proto
from eeec.runlog import RunLogError, read_log

EEEC = [sys.executable, "-m", "eeec.cli", "run"]


def sonar(t: float):
    return proto.SonarReadings(timestamp_us=int(t * 1e6), front_mm=3000, left_mm=0, right_mm=0,
                               front_status=proto.SonarStatus.OK, left_status=proto.SonarStatus.OUT_OF_RANGE,
                               right_status=proto.SonarStatus.OUT_OF_RANGE, fresh_mask=proto.SonarMask.FRONT)


def motor_status(t: float):
    # a motor board streams its status (a silent link is dropped after link_silence_s)
    return proto.MotorStatus(board_time_ms=int(t * 1000), applied_permille=0, target_permille=0,
                             wheel_speed_mm_s=0, odometer_mm=0, direction=proto.Direction.STOPPED,
                             brake_state=proto.BrakeState.APPLIED, brake_level=255,
                             failsafe_state=proto.FailsafeState.FAILSAFE, failsafe_reason=proto.FailsafeReason.BOOT,
                             command_age_ms=0, last_command_seq=0, fear_level=0)


def test_swapped_ports_are_refused_with_a_clear_message(pty_boards, tmp_path):
    thal = pty_boards(proto.BoardRole.THALAMUS)
    motor = pty_boards(proto.BoardRole.MOTOR)
    # the user swapped the two devices
    proc = subprocess.run(EEEC + ["--thalamus", motor.path, "--motor", thal.path,
                                  "--log", str(tmp_path / "r.csv")],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    # whichever board answers first is refused, naming its device and what it claims to be
    err = proc.stderr
    assert "refused" in err
    assert (motor.path in err and "says it is the motor board" in err) or \
        (thal.path in err and "says it is the thalamus board" in err), err
    assert "identity_mismatch" in [e.name for e in read_log(tmp_path / "r.csv").events]


def test_foreign_firmware_schema_is_refused(pty_boards):
    thal = pty_boards(proto.BoardRole.THALAMUS, schema_hash=0x12345678)
    motor = pty_boards(proto.BoardRole.MOTOR)
    proc = subprocess.run(EEEC + ["--thalamus", thal.path, "--motor", motor.path],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2 and "schema hash is 0x12345678" in proc.stderr


def test_invalid_config_exits_2_naming_key_and_value(tmp_path):
    cfg = tmp_path / "d.toml"
    cfg.write_text("[speed_loop]\nki_permille_per_m = -5\n")
    proc = subprocess.run(EEEC + ["--thalamus", "/dev/null", "--motor", "/dev/null", "--config", str(cfg)],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert "ki_permille_per_m" in proc.stderr and "-5" in proc.stderr


def test_sigterm_brakes_flushes_and_exits_0(pty_boards, tmp_path):
    thal = pty_boards(proto.BoardRole.THALAMUS, stream=sonar)
    motor = pty_boards(proto.BoardRole.MOTOR, stream=motor_status)
    log = tmp_path / "r.csv"
    proc = subprocess.Popen(EEEC + ["--thalamus", thal.path, "--motor", motor.path, "--log", str(log)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            try:
                if log.exists() and len(read_log(log).ticks) >= 10:
                    break
            except RunLogError:
                pass      # created, its version line not written yet
            time.sleep(0.05)
        n_before = sum(isinstance(m, proto.MotorCommand) for m in motor.received)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=10)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert out == ""                      # not a TTY: no status line
    cmds = [m for m in motor.received if isinstance(m, proto.MotorCommand)]
    assert n_before > 0 and len(cmds) > n_before   # the brake came after the signal
    assert proto.MotorMode(cmds[-1].mode) in (proto.MotorMode.BRAKE, proto.MotorMode.EMERGENCY_STOP)
    run = read_log(log)
    assert len(run.ticks) >= 10 and run.events[-1].name == "shutdown"
