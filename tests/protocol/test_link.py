"""The serial link on loop:// and on pseudo-terminals: frames both ways, counters, unplug and reconnect."""
from __future__ import annotations

import os
import threading
import time

import pytest

from eeec.link import Link, LinkError, wait_connected
from eeec.protocol import (BoardRole, ConfigKey, ConfigSet, ConfigStatus, ConfigValue, Decoder, Heartbeat,
                           MotorCommand, MotorMode, Request, SonarReadings, encode)


def _wait(pred, timeout=3.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.01)
    return pred()


@pytest.fixture
def pty_pair():
    """(board side fd, host side path): the test plays the board on the master end."""
    master, slave = os.openpty()
    path = os.ttyname(slave)
    yield master, path
    for fd in (master, slave):
        try:
            os.close(fd)
        except OSError:
            pass


def _read_frames(fd: int, dec: Decoder, want: int, timeout: float = 3.0):
    frames = []
    deadline = time.monotonic() + timeout
    os.set_blocking(fd, False)
    while len(frames) < want and time.monotonic() < deadline:
        try:
            frames += dec.feed(os.read(fd, 4096))
        except BlockingIOError:
            time.sleep(0.01)
    return frames


def test_loopback_send_and_receive_with_sequence_numbers():
    with Link.open("loop://") as link:
        assert link.connected
        seqs = [link.send(MotorCommand(command_seq=i, throttle_permille=10 * i)) for i in range(5)]
        assert seqs == [0, 1, 2, 3, 4]
        got = [link.recv(timeout=2) for _ in range(5)]
        assert [f.message.command_seq for f in got] == list(range(5))
        assert all(f.sender is BoardRole.HOST for f in got)
        c = link.counters
        assert c.frames_ok == 5 and c.frames_out == 5 and c.seq_gaps == 0
        assert c.bytes_out == c.bytes_in  # everything came back, the flush 0x00 included
    assert not link.connected


def test_invalid_message_is_refused_before_sending():
    with Link.open("loop://") as link:
        with pytest.raises(ValueError, match="throttle_permille"):
            link.send(MotorCommand(throttle_permille=-5000))
        assert link.counters.frames_out == 0 and link.next_seq == 0


def test_open_close_are_idempotent_and_reopen_works():
    link = Link.open("loop://")
    link.close()
    link.close()
    assert not link.connected
    with pytest.raises(LinkError, match="down"):
        link.send(Heartbeat())
    assert link.reopen() and link.connected
    link.connect()  # already connected: no-op
    link.send(Heartbeat(uptime_ms=1))
    assert link.recv(timeout=2).message.uptime_ms == 1
    assert link.counters.connects == 2
    link.close()


def test_open_missing_device_names_the_port():
    with pytest.raises(LinkError, match="/dev/does-not-exist"):
        Link.open("/dev/does-not-exist")
    link = Link("/dev/does-not-exist")
    assert link.reopen() is False
    assert "cannot open /dev/does-not-exist" in link.last_error


def test_pty_board_to_host_with_garbage_and_callback(pty_pair):
    master, path = pty_pair
    received = []
    lock = threading.Lock()

    def on_frame(frame):
        with lock:
            received.append(frame)

    with Link.open(path, on_frame=on_frame) as link:
        sonar = SonarReadings(timestamp_us=5, front_mm=321)
        noise = bytes(range(1, 60))
        wire = noise + b"\x00" + encode(sonar, 0, BoardRole.THALAMUS) + noise[:7] + encode(sonar, 2, BoardRole.THALAMUS)
        wire += b"\x00" + encode(sonar, 3, BoardRole.THALAMUS)
        os.write(master, wire)
        assert _wait(lambda: len(received) == 3)
        # every frame survives the noise before it: each starts with a delimiter
        assert [f.seq for f in received] == [0, 2, 3]
        c = link.counters
        assert c.frames_ok == 3
        assert c.rejected == 2 and c.resyncs == 2     # the two runs of noise, one chunk each
        assert c.seq_gaps == 1 and c.seq_lost == 1
        assert c.bytes_in == len(wire)


def test_pty_host_to_board_frames_arrive_intact(pty_pair):
    master, path = pty_pair
    with Link.open(path) as link:
        for i in range(20):
            link.send(MotorCommand(command_seq=i, mode=MotorMode.DRIVE, throttle_permille=i * 50 - 500))
        board = Decoder()
        frames = _read_frames(master, board, 20)
        assert [f.message.command_seq for f in frames] == list(range(20))
        assert [f.seq for f in frames] == list(range(20))
        assert board.counters.rejected == 0  # the flush 0x00 is an empty chunk, not an error


def test_request_waits_for_the_answer(pty_pair):
    master, path = pty_pair
    board = Decoder()

    def fake_board():
        frames = _read_frames(master, board, 1)
        assert isinstance(frames[0].message, ConfigSet)
        answer = ConfigValue(key=frames[0].message.key, value=frames[0].message.value, status=ConfigStatus.OK)
        os.write(master, encode(answer, 0, BoardRole.MOTOR))

    t = threading.Thread(target=fake_board)
    with Link.open(path) as link:
        t.start()
        got = link.request(ConfigValue, timeout=3, send=ConfigSet(key=ConfigKey.COMMAND_TIMEOUT_MS, value=250))
        t.join()
        assert got == ConfigValue(key=ConfigKey.COMMAND_TIMEOUT_MS, value=250, status=ConfigStatus.OK)
        assert link.request(Heartbeat, timeout=0.1) is None  # nobody answers: None, no exception


def test_unplug_is_reported_and_the_link_reconnects():
    master, slave = os.openpty()  # own pty: this test closes the master itself
    path = os.ttyname(slave)
    events = []
    link = Link.open(path, on_connection=lambda up, why: events.append((up, why)))
    try:
        os.close(master)  # the board goes away: reads on the host side fail (EIO)
        assert _wait(lambda: not link.connected)
        assert events[-1][0] is False and path in events[-1][1]
        assert link.counters.disconnects == 1
        with pytest.raises(LinkError):
            link.send(Heartbeat())
        # The device comes back (a new pty stands in for it): the daemon just reopens.
        master2, slave2 = os.openpty()
        try:
            link.url = os.ttyname(slave2)
            assert wait_connected(link, timeout=3)
            assert events[-1][0] is True
            link.send(Request(message_id=Heartbeat.ID))
            frames = _read_frames(master2, Decoder(), 1)
            assert isinstance(frames[0].message, Request)
            assert frames[0].seq == 0  # seq continues per link: the unplugged send was not counted
        finally:
            link.close()
            os.close(master2)
            os.close(slave2)
    finally:
        link.close()
        os.close(slave)


def test_queue_keeps_the_newest_frames_when_nobody_reads():
    with Link.open("loop://", queue_size=3) as link:
        for i in range(6):
            link.send(Heartbeat(uptime_ms=i))
        assert _wait(lambda: link.counters.frames_ok == 6)
        assert [link.recv(timeout=1).message.uptime_ms for _ in range(3)] == [3, 4, 5]
        assert link.counters.queue_drops == 3


def test_a_raising_callback_does_not_kill_the_reader():
    def bad(frame):
        raise RuntimeError("boom")

    with Link.open("loop://", on_frame=bad) as link:
        link.send(Heartbeat())
        link.send(Heartbeat())
        assert _wait(lambda: link.counters.frames_ok == 2)
        assert link.connected and "boom" in link.last_error
