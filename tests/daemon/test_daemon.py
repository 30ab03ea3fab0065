"""The daemon loop against fake boards: identify, arm, drive, brake on loss, reconnect, stop."""
from __future__ import annotations

import dataclasses
import io
import threading
import time

from eeec import protocol as proto
from eeec.daemon.config import DaemonConfig, Reconnect, Timeouts
from eeec.daemon.core import RUNNING, WAITING, Daemon
from eeec.runlog import RunLogWriter, read_log

M = proto.MotorMode


def make(fakes, thal, motor, tmp_path, cfg=None, controller=None):
    cfg = cfg or DaemonConfig(reconnect=Reconnect(backoff_initial_s=0.05, backoff_max_s=0.2))
    log = RunLogWriter(tmp_path / "run.csv")
    ports = {"thalamus": ("fake-thalamus", lambda: fakes.Port("thalamus", thal)),
             "motor": ("fake-motor", lambda: fakes.Port("motor", motor))}
    err = io.StringIO()
    d = Daemon(controller or fakes.Controller(), cfg, ports, log=log, err=err)
    d.err_text = err
    return d


class Running:
    def __init__(self, daemon):
        self.d = daemon
        self.code = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        self.code = self.d.run()

    def stop(self):
        self.d.request_stop()
        self.thread.join(5)
        assert not self.thread.is_alive()
        return self.code


def wait_for(cond, timeout=3.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.01)
    return False


def modes_after(motor, t0):
    return [M(m.mode) for t, m in motor.commands() if t >= t0]


def test_identifies_rearms_and_drives_one_command_per_sonar_frame(fakes, tmp_path):
    thal, motor = fakes.thalamus(lambda t: 3.0), fakes.motor()
    d = make(fakes, thal, motor, tmp_path)
    r = Running(d)
    assert wait_for(lambda: d.state == RUNNING), "never armed"
    assert not motor.failsafe
    modes = [M(m.mode) for _, m in motor.commands()]
    first_rearm = modes.index(M.REARM)
    assert first_rearm >= 3 and all(m != M.DRIVE for m in modes[:first_rearm])   # brake stream first
    time.sleep(0.5)
    assert r.stop() == 0
    run = read_log(tmp_path / "run.csv")
    drive_rows = [row for row in run.ticks if row["mode"] == "drive"]
    assert len(drive_rows) >= 5
    # the controller accelerates: the target speed grows and the throttle follows
    assert drive_rows[-1]["target_speed_mps"] > drive_rows[0]["target_speed_mps"]
    assert all(row["throttle_permille"] > 0 for row in drive_rows[1:])
    assert [e.name for e in run.events].count("identified") == 2
    # SIGINT/SIGTERM path: the last command asks for a brake
    assert M(motor.commands()[-1][1].mode) in (M.BRAKE, M.EMERGENCY_STOP)
    assert run.events[-1].name == "shutdown"


def test_wrong_board_on_a_port_is_refused_with_exit_2(fakes, tmp_path):
    thal = fakes.thalamus(lambda t: 3.0, role=proto.BoardRole.MOTOR)   # ports swapped
    motor = fakes.motor()
    d = make(fakes, thal, motor, tmp_path)
    r = Running(d)
    r.thread.join(3)
    assert r.code == 2
    msg = d.err_text.getvalue()
    assert "fake-thalamus" in msg and "motor board" in msg
    assert not any(M(m.mode) == M.DRIVE for _, m in motor.commands())


def test_foreign_schema_hash_is_refused(fakes, tmp_path):
    thal = fakes.thalamus(lambda t: 3.0)
    motor = fakes.motor(schema_hash=proto.SCHEMA_HASH ^ 0x5A5A0000)
    d = make(fakes, thal, motor, tmp_path)
    r = Running(d)
    r.thread.join(3)
    assert r.code == 2 and "schema hash" in d.err_text.getvalue()


def test_sonar_loss_brakes_then_resumes_after_fresh_data(fakes, tmp_path):
    thal, motor = fakes.thalamus(lambda t: 3.0), fakes.motor()
    d = make(fakes, thal, motor, tmp_path)
    r = Running(d)
    assert wait_for(lambda: d.state == RUNNING)
    time.sleep(0.2)
    thal.paused = True            # the thalamus link stays up but no frames arrive
    t_pause = time.monotonic()
    assert wait_for(lambda: d.state == WAITING, 1.0)
    brakes = [(t, m) for t, m in motor.commands()
              if t > t_pause and M(m.mode) in (M.BRAKE, M.EMERGENCY_STOP)]
    assert brakes, "no brake after the sonar data stopped"
    # braked within the daemon's timeout (+ one loop period of slack)
    assert brakes[0][0] - t_pause < d.cfg.timeouts.sonar_loss_s + 0.1
    thal.paused = False
    t_resume = time.monotonic()
    assert wait_for(lambda: d.state == RUNNING, 2.0), "did not resume"
    time.sleep(0.2)
    modes = modes_after(motor, t_resume)
    assert M.REARM in modes and M.DRIVE in modes[modes.index(M.REARM):]
    r.stop()
    names = [e.name for e in read_log(tmp_path / "run.csv").events]
    assert "stop" in names and "armed" in names


def test_disconnect_brakes_reconnects_with_backoff_and_resumes(fakes, tmp_path):
    thal, motor = fakes.thalamus(lambda t: 3.0), fakes.motor()
    d = make(fakes, thal, motor, tmp_path)
    r = Running(d)
    assert wait_for(lambda: d.state == RUNNING)
    thal.unplug()
    t_cut = time.monotonic()
    assert wait_for(lambda: d.state == WAITING, 1.0)
    assert any(M(m.mode) in (M.BRAKE, M.EMERGENCY_STOP) for t, m in motor.commands() if t > t_cut)
    time.sleep(0.4)               # several failed reopen attempts
    thal.replug()
    assert wait_for(lambda: d.state == RUNNING, 3.0), "did not resume after the board came back"
    assert thal.opens >= 2
    r.stop()
    run = read_log(tmp_path / "run.csv")
    names = [e.name for e in run.events]
    assert "disconnect" in names and "reconnect" in names and "open_failed" in names


def test_motor_board_failsafe_is_noticed_and_rearmed(fakes, tmp_path):
    thal, motor = fakes.thalamus(lambda t: 3.0), fakes.motor()
    d = make(fakes, thal, motor, tmp_path)
    r = Running(d)
    assert wait_for(lambda: d.state == RUNNING)
    motor._trip(proto.FailsafeReason.COMMAND_TIMEOUT)   # e.g. a stalled USB hub
    assert wait_for(lambda: d.state != RUNNING, 1.0)
    assert wait_for(lambda: d.state == RUNNING and not motor.failsafe, 2.0)
    r.stop()
    assert "failsafe" in [e.name for e in read_log(tmp_path / "run.csv").events]


def test_emergency_stop_from_the_controller_then_rearm_when_it_lets_go(fakes, tmp_path):
    gap = {"d": 3.0}
    thal, motor = fakes.thalamus(lambda t: gap["d"]), fakes.motor()
    d = make(fakes, thal, motor, tmp_path)
    r = Running(d)
    assert wait_for(lambda: d.state == RUNNING)
    gap["d"] = 0.4                # a pedestrian steps in: the controller asks for an emergency stop
    t_ped = time.monotonic()
    assert wait_for(lambda: motor.failsafe, 1.0)
    first = [t for t, m in motor.commands() if t > t_ped and M(m.mode) == M.EMERGENCY_STOP][0]
    assert first - t_ped < 0.2    # within a frame or two (50 ms frames)
    time.sleep(0.3)
    assert d.state == RUNNING     # an emergency the host asked for is not a fault
    gap["d"] = 3.0                # the pedestrian is gone
    assert wait_for(lambda: not motor.failsafe and motor.throttle > 0, 2.0)
    r.stop()


def test_sonar_loss_timeout_is_configurable(fakes, tmp_path):
    # the link's own silence limit above it, so that the sonar timeout is what acts
    cfg = DaemonConfig(timeouts=dataclasses.replace(Timeouts(), sonar_loss_s=0.8, link_silence_s=2.0))
    thal, motor = fakes.thalamus(lambda t: 3.0), fakes.motor()
    d = make(fakes, thal, motor, tmp_path, cfg=cfg)
    r = Running(d)
    assert wait_for(lambda: d.state == RUNNING)
    thal.paused = True
    time.sleep(0.5)
    still = d.state
    assert wait_for(lambda: d.state == WAITING, 1.0)
    r.stop()
    assert still == RUNNING


def test_status_line_shows_distance_speed_fear_rule_mode_and_links():
    from eeec.daemon.status import StatusLine

    out = io.StringIO()
    quiet = StatusLine(out)                    # not a TTY: nothing
    quiet.update(1.0, {"front_m": 2.5})
    assert out.getvalue() == ""
    line = StatusLine(out, force=True)
    line.update(1.0, {"front_m": 2.5, "ego_speed_mps": 1.2, "fear_intensity": 0.55, "level_name": "Medium",
                      "rule": 2, "learned_mode": 1, "mode": "drive", "state": "running",
                      "thalamus": "up", "motor": "up"})
    text = out.getvalue()
    for part in ("2.50 m", "1.20 m/s", "0.55 Medium", "rule 2", "drive", "thal up", "motor up"):
        assert part in text, text


def test_a_controller_that_raises_still_leaves_the_vehicle_braked(fakes, tmp_path):
    class Broken(fakes.Controller):
        def step(self, percept, t):
            if len(self.steps) > 20:
                raise RuntimeError("bug")
            return super().step(percept, t)

    thal, motor = fakes.thalamus(lambda t: 3.0), fakes.motor()
    d = make(fakes, thal, motor, tmp_path, controller=Broken())
    errors = []

    def run():
        try:
            d.run()
        except RuntimeError as exc:
            errors.append(exc)

    th = threading.Thread(target=run, daemon=True)
    th.start()
    th.join(5)
    assert errors and not th.is_alive()
    assert M(motor.commands()[-1][1].mode) in (M.BRAKE, M.EMERGENCY_STOP)
    assert read_log(tmp_path / "run.csv").events[-1].name == "shutdown"


def test_board_settings_from_the_config_are_pushed_after_identify(fakes, tmp_path):
    from eeec.daemon.config import BoardSettings

    cfg = DaemonConfig(boards=BoardSettings(thalamus=(("sonar_max_range_mm", 4500),),
                                            motor=(("command_timeout_ms", 200),)))
    thal, motor = fakes.thalamus(lambda t: 3.0), fakes.motor()
    d = make(fakes, thal, motor, tmp_path, cfg=cfg)
    r = Running(d)
    assert wait_for(lambda: d.state == RUNNING)
    r.stop()
    sets = {b: [(proto.ConfigKey(m.key), m.value) for _, m in board.received if isinstance(m, proto.ConfigSet)]
            for b, board in (("thalamus", thal), ("motor", motor))}
    assert sets == {"thalamus": [(proto.ConfigKey.SONAR_MAX_RANGE_MM, 4500)],
                    "motor": [(proto.ConfigKey.COMMAND_TIMEOUT_MS, 200)]}
