"""Boards found by themselves (issue 25): `eeec boards`, `eeec run` without ports, port names.

On a faked port list (pyserial's list_ports monkeypatched: USB ids, by-id links, COM
names) and on boards on real ptys: the bench's emulated boards (the firmware's C++
through fwlogic: they answer Identify and ConfigGet) and the minimal PtyBoard (for
duplicates and a foreign schema).
"""
from __future__ import annotations

import dataclasses
import os
from types import SimpleNamespace

import pytest

from eeec import protocol as proto
from eeec.cli import main as eeec_main
from eeec.daemon import discovery as D
from eeec.daemon.config import DaemonConfig

FAST = "[timeouts]\nboot_wait_s = 0.2\nidentify_s = 1.0\n"
MEGA = (0x2341, 0x0042)


def fast_cfg() -> DaemonConfig:
    cfg = DaemonConfig()
    return dataclasses.replace(cfg, timeouts=dataclasses.replace(cfg.timeouts, boot_wait_s=0.2, identify_s=1.0))


def info(device: str, vid: int | None = None, pid: int | None = None, description: str = "n/a"):
    return SimpleNamespace(device=device, vid=vid, pid=pid, description=description)


@pytest.fixture
def ports(monkeypatch, tmp_path):
    """Sets what pyserial's list_ports reports; by-id links go in tmp_path/by-id."""
    from serial.tools import list_ports

    listed: list = []
    by_id = tmp_path / "by-id"
    by_id.mkdir()
    monkeypatch.setattr(list_ports, "comports", lambda *a, **kw: list(listed))
    monkeypatch.setattr(D, "BY_ID_DIR", str(by_id))

    def set_ports(*items):
        listed[:] = items

    set_ports.by_id = by_id
    return set_ports


# ------------------------------------------------------------------ the port list

def test_only_mega_like_ports_are_candidates_with_their_by_id_names(ports, tmp_path):
    real = tmp_path / "ttyACM0"
    real.touch()
    (ports.by_id / "usb-Arduino__www.arduino.cc__0042_85736323-if00").symlink_to(real)
    ports(info("/dev/ttyS0"),                                   # a legacy UART: no USB id
          info(str(real), *MEGA, "ttyACM0"),                    # a Mega R3 (16U2)
          info("/dev/ttyUSB0", 0x1A86, 0x7523, "USB2.0-Serial"),   # a CH340 clone
          info("/dev/ttyUSB1", 0x0403, 0x6001, "FT232R"),       # an FTDI clone
          info("/dev/ttyACM1", 0x1366, 0x0105, "J-Link"))       # a debugger: not a Mega
    seen = D.seen_ports()
    mega = {p.device: p for p in seen if D.looks_like_mega(p)}
    assert sorted(mega) == sorted([str(real), "/dev/ttyUSB0", "/dev/ttyUSB1"])
    r3 = mega[str(real)]
    assert r3.name == str(ports.by_id / "usb-Arduino__www.arduino.cc__0042_85736323-if00")   # what is opened
    assert r3.usb_id == "2341:0042" and "16U2" in r3.kind
    assert "CH340" in mega["/dev/ttyUSB0"].kind and "FTDI" in mega["/dev/ttyUSB1"].kind


def test_windows_com_names_are_ports(ports):
    ports(info("COM3", *MEGA), info("COM12", 0x1A86, 0x7523))
    seen = D.seen_ports()
    assert D.require_port("--thalamus", "COM3", seen) == "COM3"
    assert D.require_port("--motor", r"\\.\COM12", seen) == "COM12"     # the long form of COM10 and up
    assert D.require_port("--motor", "com12", seen) == "COM12"
    with pytest.raises(D.DiscoveryError, match=r"--motor COM4: no such port \(ports seen: COM12 \[1a86:7523"):
        D.require_port("--motor", "COM4", seen)
    assert D.port_present("loop://", seen)       # a pyserial URL is not looked up


def test_a_missing_path_gets_no_such_port_at_once_naming_the_ports_seen(ports, capsys, monkeypatch):
    import serial

    opened = []
    monkeypatch.setattr(serial, "serial_for_url", lambda url, *a, **kw: opened.append(url))
    ports(info("/dev/ttyS0"), info("COM5", *MEGA))
    for args in (["run", "--check"], ["run"]):
        rc = eeec_main(args + ["--thalamus", "/dev/ttyACM0", "--motor", "/dev/ttyACM1"])
        err = capsys.readouterr().err
        assert rc == 2
        assert "--thalamus /dev/ttyACM0: no such port (ports seen: /dev/ttyS0, COM5 [2341:0042" in err
        assert "no Identify answer" not in err
    assert eeec_main(["boards", "--port", "/dev/ttyACM9"]) == 2
    assert "--port /dev/ttyACM9: no such port (ports seen: /dev/ttyS0, COM5" in capsys.readouterr().err
    assert opened == []          # at once: no port was opened, so no identify wait


def test_no_mega_at_all_is_reported_by_eeec_run(ports, capsys):
    ports(info("/dev/ttyS0"))
    assert eeec_main(["run", "--check"]) == 2
    err = capsys.readouterr().err
    assert "no thalamus board found" in err and "no motor board found" in err
    assert "no serial port looks like a Mega" in err


# ------------------------------------------------------------------ assigning roles

def _probe(device: str, role: str, schema: int = proto.SCHEMA_HASH) -> D.Probe:
    from eeec.daemon.wire import Identity

    return D.Probe(device, identity=Identity(role, "0.1.0", 1, schema, "power_on"))


def test_roles_are_assigned_and_every_wrong_set_names_its_ports():
    ok = [_probe("/dev/a", "motor"), _probe("/dev/b", "thalamus")]
    assert D.assign_roles(ok) == {"thalamus": "/dev/b", "motor": "/dev/a"}
    with pytest.raises(D.DiscoveryError, match=r"two thalamus boards: /dev/a and /dev/b"):
        D.assign_roles([_probe("/dev/a", "thalamus"), _probe("/dev/b", "thalamus"), _probe("/dev/c", "motor")])
    with pytest.raises(D.DiscoveryError, match=r"no motor board found .*ports tried: /dev/b: thalamus board") as e:
        D.assign_roles([_probe("/dev/b", "thalamus"), D.Probe("/dev/x", error="no Identify answer within 4 s")])
    assert "/dev/x: no Identify answer within 4 s" in str(e.value)
    with pytest.raises(D.DiscoveryError, match=r"/dev/c: the motor board speaks protocol schema 0x12345678"):
        D.assign_roles(ok[1:] + [_probe("/dev/c", "motor", 0x12345678)])
    # a role given by the user is not looked for
    assert D.assign_roles(ok[1:], given={"motor": "COM7"}) == {"thalamus": "/dev/b", "motor": "COM7"}


# ------------------------------------------------------------------ boards on ptys

def test_emulated_boards_are_found_with_role_firmware_and_settings(emulated, ports, tmp_path, capsys):
    thal, motor = emulated("thalamus"), emulated("motor")
    ports(info("/dev/ttyS0"), info(motor.path, *MEGA), info(thal.path, 0x1A86, 0x7523))
    cfg = tmp_path / "d.toml"
    cfg.write_text(FAST)
    rc = eeec_main(["boards", "--config", str(cfg)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "serial ports seen: 3 (2 look like a Mega)" in out
    assert f"--thalamus {thal.path} --motor {motor.path}" in out
    blocks = out.split("\n" + motor.path)
    assert "role            thalamus" in out and "role            motor" in out
    assert "schema          0x" in out and "matches" in out
    # each board's own settings, as it reports them (ConfigGet)
    assert "command_timeout_ms" in blocks[1] and "sonar_max_range_mm" not in blocks[1]
    assert "sonar_max_range_mm" in out
    # nothing was set and no motor command went out (the motor board stays braked)
    got = [f.message for f in motor.received]
    assert not any(isinstance(m, (proto.ConfigSet, proto.MotorCommand)) for m in got)
    assert any(isinstance(m, proto.ConfigGet) for m in got)


def test_run_check_without_ports_uses_the_boards_found(emulated, ports, tmp_path, capsys):
    thal, motor = emulated("thalamus"), emulated("motor")
    ports(info(thal.path, *MEGA), info(motor.path, *MEGA))
    cfg = tmp_path / "d.toml"
    cfg.write_text(FAST)
    rc = eeec_main(["run", "--check", "--config", str(cfg)])
    cap = capsys.readouterr()
    assert rc == 0, cap.out + cap.err
    assert f"thalamus board on {thal.path}" in cap.out and f"motor board on {motor.path}" in cap.out
    assert f"thalamus board found on {thal.path}" in cap.err


def test_one_port_given_the_other_found(emulated, ports, tmp_path, capsys):
    thal, motor = emulated("thalamus"), emulated("motor")
    ports(info(thal.path, *MEGA), info(motor.path, *MEGA))
    found, probes = D.resolve_ports({"thalamus": thal.path, "motor": None}, fast_cfg())
    assert found == {"thalamus": thal.path, "motor": motor.path}
    assert [p.device for p in probes] == [motor.path]     # the given port is not opened twice


def test_two_boards_of_one_role_name_both_ports(pty_boards, ports, capsys, tmp_path):
    a, b = pty_boards(proto.BoardRole.THALAMUS), pty_boards(proto.BoardRole.THALAMUS)
    m = pty_boards(proto.BoardRole.MOTOR)
    ports(info(a.path, *MEGA), info(b.path, *MEGA), info(m.path, *MEGA))
    cfg = tmp_path / "d.toml"
    cfg.write_text(FAST)
    assert eeec_main(["run", "--config", str(cfg)]) == 2
    err = capsys.readouterr().err
    first, second = sorted([a.path, b.path])
    assert f"two thalamus boards: {first} and {second}" in err


def test_a_board_of_another_schema_is_named(pty_boards, ports, capsys, tmp_path):
    t = pty_boards(proto.BoardRole.THALAMUS)
    m = pty_boards(proto.BoardRole.MOTOR, schema_hash=0x12345678)
    ports(info(t.path, *MEGA), info(m.path, *MEGA))
    cfg = tmp_path / "d.toml"
    cfg.write_text(FAST)
    assert eeec_main(["boards", "--config", str(cfg)]) == 1
    out = capsys.readouterr().out
    assert f"{m.path}: the motor board speaks protocol schema 0x12345678" in out
    assert "DIFFERS" in out


def test_a_board_whose_frames_carry_another_schema_is_named(pty_boards, ports, capsys, tmp_path):
    # older firmware: every frame's header says another schema, so even its Identify cannot be read
    t, m = pty_boards(proto.BoardRole.THALAMUS), pty_boards(proto.BoardRole.MOTOR)
    old = pty_boards(proto.BoardRole.MOTOR)
    old.send = lambda msg: os.write(old.master, proto.encode_raw(msg.ID, msg.pack(), 0, proto.BoardRole.MOTOR,
                                                                 schema_hash16=0xBEEF))
    ports(info(t.path, *MEGA), info(m.path, *MEGA), info(old.path, *MEGA))
    cfg = tmp_path / "d.toml"
    cfg.write_text(FAST)
    assert eeec_main(["run", "--config", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert f"{old.path}: unidentified board on {old.path} speaks another protocol schema (its hash16 0xbeef" in err


def test_a_silent_port_and_a_missing_role(pty_boards, ports, capsys, tmp_path):
    t = pty_boards(proto.BoardRole.THALAMUS)
    master, slave = os.openpty()        # a port nobody answers on
    try:
        silent = os.ttyname(slave)
        ports(info(t.path, *MEGA), info(silent, 0x1A86, 0x7523))
        cfg = tmp_path / "d.toml"
        cfg.write_text(FAST)
        assert eeec_main(["run", "--config", str(cfg)]) == 2
    finally:
        os.close(master)
        os.close(slave)
    err = capsys.readouterr().err
    assert "no motor board found (give --motor PORT)" in err
    assert f"{silent}: no Identify answer" in err and f"{t.path}: thalamus board" in err


def test_boards_json(emulated, ports, tmp_path, capsys):
    import json

    motor = emulated("motor")
    ports(info(motor.path, *MEGA))
    cfg = tmp_path / "d.toml"
    cfg.write_text(FAST)
    assert eeec_main(["boards", "--json", "--config", str(cfg)]) == 1    # no thalamus
    doc = json.loads(capsys.readouterr().out)
    board = doc["boards"][0]
    assert board["device"] == motor.path and board["identity"]["role"] == "motor"
    assert board["identity"]["schema_ok"] is True
    assert board["settings"]["command_timeout_ms"]["status"] == "ok"
    assert "no thalamus board found" in doc["error"] and doc["seen"][0]["usb_id"] == "2341:0042"
