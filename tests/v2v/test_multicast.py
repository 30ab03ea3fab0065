"""UDP multicast on the loopback (IP_MULTICAST_IF and the membership on 127.0.0.1,
IP_MULTICAST_LOOP on): what one vehicle sends, its neighbours' listeners accept; the
sender's own echo is dropped; network errors are counted, never raised."""
from __future__ import annotations

import socket
import time

import pytest

from eeec.v2v import DEFAULT_GROUP, FearMessage, MulticastListener, MulticastSender, Receiver
from eeec.v2v.net import REOPEN_S

LO = "127.0.0.1"


def _msg(vid: int, seq: int, level: int = 2) -> FearMessage:
    return FearMessage(vehicle_id=vid, seq=seq, t_s=seq * 0.1, level=level, intensity=level / 4, speed_mps=1.25,
                       braking=level >= 3)


def _drain(listeners, want: int, timeout: float = 2.0) -> list[list[FearMessage]]:
    got: list[list[FearMessage]] = [[] for _ in listeners]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and sum(map(len, got)) < want:
        for i, lst in enumerate(listeners):
            got[i] += lst.poll(time.monotonic())
        time.sleep(0.002)
    return got


def test_neighbours_hear_each_other_and_drop_their_own_echo():
    # two vehicles on one host (one port, SO_REUSEPORT): each listens and each sends
    with MulticastListener(DEFAULT_GROUP, 0, LO, Receiver(known={1, 2}, own_id=1)) as a:
        with MulticastListener(DEFAULT_GROUP, a.port, LO, Receiver(known={1, 2}, own_id=2)) as b, \
                MulticastSender(DEFAULT_GROUP, a.port, ttl=1, interface=LO) as tx1, \
                MulticastSender(DEFAULT_GROUP, a.port, ttl=1, interface=LO) as tx2, \
                MulticastSender(DEFAULT_GROUP, a.port, ttl=1, interface=LO) as stranger:
            for seq in range(10):
                assert tx1.send(_msg(1, seq, level=seq % 5))
                assert tx2.send(_msg(2, seq))
            assert stranger.send(_msg(66, 0))
            assert tx1.send_bytes(b"\x00not a frame\x00")
            tx2.send(_msg(2, 5))                      # a duplicate
            got_a, got_b = _drain([a, b], want=20)
            time.sleep(0.05)
            got_a += a.poll(time.monotonic())
            got_b += b.poll(time.monotonic())
    assert [m.seq for m in got_a] == list(range(10)) and {m.vehicle_id for m in got_a} == {2}
    assert [m.level for m in got_b] == [s % 5 for s in range(10)] and {m.vehicle_id for m in got_b} == {1}
    for lst in (a, b):
        c = lst.counters
        assert c["received"] == 23 and c["accepted"] == 10 and c["unknown_sender"] == 1
        assert c["malformed"] == 1 and c["errors"] == 0
    assert (a.counters["own"], a.counters["duplicate"]) == (10, 1)
    assert (b.counters["own"], b.counters["duplicate"]) == (11, 0)     # the duplicate was b's own
    assert a.receiver.latest(2).seq == 9 and b.receiver.latest(1).level == 4
    assert tx1.counters == {"sent": 11, "errors": 0}


def test_ttl_and_loop_are_set_on_the_socket():
    with MulticastSender(port=47070, ttl=1, interface=LO) as tx:
        s = tx._sock
        assert s is not None and not s.getblocking()
        assert s.getsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL) == 1
        assert s.getsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP) == 1
    with MulticastSender(port=47070, interface="lo") as tx:      # an interface by name
        assert tx._sock is not None and tx.last_error == ""


def test_network_errors_are_counted_never_raised():
    # an interface that does not exist: the socket cannot be set up; sends fail and count,
    # and the sender tries to open it again at most once a second
    now = [0.0]
    tx = MulticastSender(port=47070, interface="no-such-if0", clock=lambda: now[0])
    assert tx._sock is None and "open" in tx.last_error
    for _ in range(5):
        assert tx.send(_msg(1, 0)) is False
    assert tx.counters == {"sent": 0, "errors": 5}
    now[0] += REOPEN_S
    assert tx.send(_msg(1, 1)) is False and tx.errors == 6
    # an address the datagram cannot be sent from
    tx2 = MulticastSender(port=47070, interface="192.0.2.254")
    ok = tx2.send(_msg(1, 0))
    assert ok is False and tx2.errors == 1 and tx2.last_error
    # a message that cannot be encoded is an error too, not an exception
    assert tx2.send(FearMessage(1, 0, 0.0, 9, 0.0, 0.0, False)) is False and "encode" in tx2.last_error
    tx.close()
    tx2.close()


def test_a_closed_socket_counts_a_receive_error():
    lst = MulticastListener(DEFAULT_GROUP, 0, LO)
    lst._sock.close()
    assert lst.poll(0.0) == [] and lst.counters["errors"] == 1
    with pytest.raises(OSError):
        MulticastListener(DEFAULT_GROUP, 0, "no-such-if0")
