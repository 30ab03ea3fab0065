"""LinkSupervisor's rules, one at a time (tests written to kill its surviving mutants,
docs/safety-mutation.md): a drop counts once and backs off, a dropped or closed port is really
closed, a read error is reported with its connection, reads never block, and an Identify is
"unasked" only past 0.5 s after our request. Lockstep: no inbox, no reader thread."""
from __future__ import annotations

import pytest

from eeec.daemon.config import DaemonConfig
from eeec.daemon.ports import LinkCounts
from eeec.daemon.supervisor import DOWN, LinkSupervisor


class FakePort:
    name = "fake"
    resets_on_open = False

    def __init__(self, recv_error: Exception | None = None) -> None:
        self.closed = False
        self.recv_error = recv_error
        self.recv_timeouts: list = []
        self.sent: list = []

    def open(self) -> None:
        pass

    def close(self) -> None:
        self.closed = True

    def recv(self, timeout):
        self.recv_timeouts.append(timeout)
        if self.recv_error is not None:
            raise self.recv_error
        return None

    def send(self, msg) -> None:
        self.sent.append(msg)

    def counters(self) -> LinkCounts:
        return LinkCounts()


def opened(port: FakePort, now: float = 0.0, clock=lambda: 0.0) -> LinkSupervisor:
    sup = LinkSupervisor("motor", "/dev/fake", lambda: port, None, DaemonConfig(), clock)
    notes = sup.maintain(now)
    assert [n.name for n in notes] == ["connect"] and sup.port is port
    return sup


def test_a_drop_counts_once_and_the_backoff_doubles_up_to_its_cap():
    cfg = DaemonConfig().reconnect
    sup = opened(FakePort())
    notes = sup.drop(1.0, "test")
    assert sup.state == DOWN and sup.disconnects == 1
    assert [(n.name, n.role) for n in notes] == [("disconnect", "motor")]
    assert sup.next_attempt == 1.0 + cfg.backoff_initial_s
    assert sup.backoff == min(cfg.backoff_initial_s * 2, cfg.backoff_max_s)
    assert sup.drop(1.5, "again") == [] and sup.disconnects == 1    # already down: no second count
    backoffs = []
    for i in range(8):
        sup.state, sup.port = "up", FakePort()
        sup.drop(2.0 + i, "test")
        backoffs.append(sup.backoff)
    assert backoffs[-1] == cfg.backoff_max_s and backoffs == sorted(backoffs)
    assert sup.disconnects == 9


def test_a_dropped_port_is_closed_by_reap_and_a_closed_supervisor_closes_its_port():
    port = FakePort()
    sup = opened(port)
    sup.drop(1.0, "test")
    assert not port.closed           # the caller reacts first
    sup.reap()
    assert port.closed
    other = FakePort()
    sup2 = opened(other)
    sup2.close()
    assert other.closed and sup2.state == DOWN


def test_poll_reads_without_blocking_and_reports_a_read_error_with_its_connection():
    port = FakePort()
    sup = opened(port)
    assert sup.poll(3.0) == [] and port.recv_timeouts == [0.0]
    port.recv_error = OSError("device vanished")
    (item,) = sup.poll(4.0)
    assert (item.role, item.generation, item.t_rx, item.error) == ("motor", sup.generation, 4.0, "device vanished")
    port.recv_error = EOFError()
    (item,) = sup.poll(5.0)
    assert item.error == "EOFError"      # an empty message still names the error


def test_an_identify_is_unasked_only_past_half_a_second_after_our_request():
    t = [10.0]
    sup = opened(FakePort(), now=10.0, clock=lambda: t[0])   # no boot wait: Identify requested now
    assert sup.last_identify_request == 10.0
    assert not sup.unsolicited(10.5)
    assert sup.unsolicited(10.5001)


class FakeReader:
    """Stands in for a reader thread that is slow to end (a read blocked on a dying port)."""

    def __init__(self) -> None:
        self.joins: list = []
        self.stopped = False

    def stop(self) -> None:
        self.stopped = True

    def is_alive(self) -> bool:
        return True

    def join(self, timeout=None) -> None:
        self.joins.append(timeout)


def test_a_close_waits_for_the_reader_thread_but_never_for_ever():
    from eeec.daemon.supervisor import _close

    port, reader = FakePort(), FakeReader()
    _close(port, reader)
    assert port.closed and len(reader.joins) == 1
    (timeout,) = reader.joins
    assert timeout is not None and 0.0 < timeout <= 0.5     # shutdown must not hang on a stuck read


def test_close_stops_and_joins_the_reader_of_the_open_connection():
    port = FakePort()
    sup = opened(port)
    reader = FakeReader()
    sup.reader = reader
    sup.close()
    assert port.closed and reader.stopped and len(reader.joins) == 1


def test_the_link_counters_add_up_over_every_connection():
    class CountingPort(FakePort):
        def __init__(self, ok: int) -> None:
            super().__init__()
            self.ok = ok

        def counters(self) -> LinkCounts:
            return LinkCounts(ok=self.ok, crc_errors=1)

    ports = iter([CountingPort(5), CountingPort(7)])
    sup = LinkSupervisor("motor", "/dev/fake", lambda: next(ports), None, DaemonConfig(), lambda: 0.0)
    sup.maintain(0.0)
    assert sup.counters().ok == 5
    sup.drop(1.0, "test")
    assert (sup.counters().ok, sup.counters().crc_errors) == (5, 1)    # the closed connection's totals stay
    sup.maintain(100.0)
    assert (sup.counters().ok, sup.counters().crc_errors) == (12, 2)


def test_a_disconnect_note_names_the_board_the_port_and_why():
    sup = opened(FakePort())
    (note,) = sup.drop(1.0, "write failed: cable pulled")
    assert note.detail == "motor /dev/fake: write failed: cable pulled"


def test_poll_hands_on_the_message_inside_a_stamped_frame():
    from eeec.daemon.ports import Stamped

    class StampingPort(FakePort):
        def __init__(self) -> None:
            super().__init__()
            self.queue = [Stamped("frame-1", 2.5), "frame-2"]

        def recv(self, timeout):
            return self.queue.pop(0) if self.queue else None

    sup = opened(StampingPort())
    items = sup.poll(3.0)
    assert [(i.msg, i.t_rx) for i in items] == [("frame-1", 3.0), ("frame-2", 3.0)]


# ---------------------------------------------------------------- the state machine on a virtual clock
# (what test_link_hazards.py checks on the wall clock, which the mutation run leaves out)
from eeec.daemon import wire                                     # noqa: E402
from eeec.daemon.supervisor import IDENTIFYING, UP, IdentityMismatch   # noqa: E402

TO = DaemonConfig().timeouts


class MegaPort(FakePort):
    """A Mega: opening the port resets it into its boot loader."""

    resets_on_open = True

    def __init__(self, t) -> None:
        super().__init__()
        self.t = t
        self.writes: list[float] = []
        self.flushes: list[float] = []

    def send(self, msg) -> None:
        self.writes.append(self.t[0])
        super().send(msg)

    def flush(self) -> None:
        self.flushes.append(self.t[0])


def ident(role: str = "motor", schema: int = wire.SCHEMA_HASH) -> wire.Identity:
    return wire.Identity(role, "0.1.0", 1, schema, "power_on")


def test_nothing_is_written_during_the_boot_wait_then_it_flushes_and_identifies():
    t = [5.0]
    port = MegaPort(t)
    sup = LinkSupervisor("motor", "/dev/fake", lambda: port, None, DaemonConfig(), lambda: t[0])
    sup.maintain(5.0)
    assert sup.state == IDENTIFYING and not sup.writable
    assert sup.send("a command", 5.1) == [] and port.sent == []
    t[0] = 5.0 + TO.boot_wait_s - 0.01
    sup.maintain(t[0])
    assert port.writes == [] and port.flushes == []
    t[0] = 5.0 + TO.boot_wait_s
    sup.maintain(t[0])
    assert port.flushes == [t[0]] and port.sent == [wire.request_identify()] and sup.writable
    assert sup.identify_deadline == t[0] + TO.identify_s


def test_identify_is_asked_again_every_250_ms_and_a_board_that_never_answers_is_dropped():
    t = [0.0]
    port = MegaPort(t)
    port.resets_on_open = False
    sup = LinkSupervisor("motor", "/dev/fake", lambda: port, None, DaemonConfig(), lambda: t[0])
    sup.maintain(0.0)
    assert port.sent == [wire.request_identify()]
    for now in (0.1, 0.25, 0.3, 0.5):
        t[0] = now
        sup.maintain(now)
    assert len(port.sent) == 3                     # at 0, 0.25, 0.5
    t[0] = TO.identify_s - 0.01
    sup.maintain(t[0])
    assert sup.state == IDENTIFYING
    t[0] = TO.identify_s
    notes = sup.maintain(t[0])
    assert sup.state == DOWN and [n.name for n in notes] == ["disconnect"]
    assert "no Identify answer within" in notes[0].detail


def test_an_identified_link_that_goes_silent_is_dropped_naming_how_long():
    port = FakePort()
    sup = opened(port)
    assert sup.on_identity(ident(), 0.1)[0].name == "identified" and sup.state == UP
    sup.last_rx = 1.0
    assert sup.maintain(1.0 + TO.link_silence_s) == [] and sup.state == UP
    notes = sup.maintain(1.0 + TO.link_silence_s + 0.01)
    assert sup.state == DOWN and notes[0].name == "disconnect"
    assert notes[0].detail.startswith("motor /dev/fake: silent for 510 ms")


def test_a_board_of_another_role_or_schema_is_refused():
    sup = opened(FakePort())
    with pytest.raises(IdentityMismatch, match="it says it is the thalamus board"):
        sup.on_identity(ident("thalamus"), 0.1)
    with pytest.raises(IdentityMismatch, match="its schema hash is 0x"):
        sup.on_identity(ident(schema=wire.SCHEMA_HASH ^ 1), 0.1)
    assert sup.state != UP


def test_frames_of_another_schema_and_no_answer_are_a_fatal_mismatch():
    class ForeignPort(FakePort):
        def counters(self) -> LinkCounts:
            return LinkCounts(schema_mismatches=3, last_foreign_schema=0x1234)

    sup = opened(ForeignPort())
    with pytest.raises(IdentityMismatch, match="speaks another protocol schema .*0x1234"):
        sup.maintain(TO.identify_s)


def test_an_open_that_fails_backs_off_and_is_reported_once_per_error():
    class Unplugged(FakePort):
        def open(self) -> None:
            raise OSError("no such device")

    sup = LinkSupervisor("motor", "/dev/fake", Unplugged, None, DaemonConfig(), lambda: 0.0)
    first = sup.maintain(0.0)
    assert [(n.name, n.detail) for n in first] == [("open_failed", "motor /dev/fake: no such device")]
    cfg = DaemonConfig().reconnect
    assert sup.next_attempt == cfg.backoff_initial_s and sup.state == DOWN
    assert sup.maintain(cfg.backoff_initial_s) == []   # the same error again: not reported again
    assert sup.backoff == min(cfg.backoff_initial_s * 4, cfg.backoff_max_s)


def test_a_reconnect_is_named_so_and_an_unasked_identify_on_a_live_link_is_a_reset():
    t = [0.0]
    sup = LinkSupervisor("motor", "/dev/fake", FakePort, None, DaemonConfig(), lambda: t[0])
    assert [n.name for n in sup.maintain(0.0)] == ["connect"]
    sup.on_identity(ident(), 0.1)
    sup.drop(1.0, "test")
    t[0] = 1.0 + DaemonConfig().reconnect.backoff_initial_s
    notes = sup.maintain(t[0])                                  # no boot wait: Identify asked now
    assert [n.name for n in notes] == ["reconnect"] and "attempt 2" in notes[0].detail
    sup.on_identity(ident(), 1.3)
    assert sup.state == UP
    assert sup.on_identity(ident(), 1.5) == []                 # the answer to our own request
    assert [n.name for n in sup.on_identity(ident(), 2.0)] == ["board_reset"]


def test_a_write_that_fails_drops_the_link_says_why_and_backs_off():
    class RefusingPort(FakePort):
        def send(self, msg) -> None:
            raise OSError("[Errno 5] Input/output error")

    cfg = DaemonConfig().reconnect
    sup = opened(RefusingPort())
    assert sup.writable
    (note,) = sup.send(b"x", 2.0)
    assert sup.state == DOWN and sup.disconnects == 1
    assert (note.name, note.detail) == ("disconnect", "motor /dev/fake: write failed: [Errno 5] Input/output error")
    assert sup.next_attempt == 2.0 + cfg.backoff_initial_s


def test_the_real_time_daemon_closes_a_dropped_port_on_a_daemon_thread_of_its_own():
    # a close that hangs on a pulled cable must stall neither the loop nor the exit
    import threading

    entered, release = threading.Event(), threading.Event()
    seen = {}

    class HangingPort(FakePort):
        def close(self) -> None:
            t = threading.current_thread()
            seen["thread"] = (t.name, t.daemon, t is threading.main_thread())
            entered.set()
            release.wait(5.0)
            super().close()

    port = HangingPort()
    sup = opened(port)
    sup.close_in_thread = True
    sup.drop(1.0, "test")
    sup.reap()                        # returns while the close still hangs
    assert entered.wait(5.0), "the port was never closed"
    assert seen["thread"] == ("eeec-close-motor", True, False)
    assert not port.closed
    release.set()
    closer = next(t for t in threading.enumerate() if t.name == "eeec-close-motor")
    closer.join(5.0)
    assert port.closed


# ---------------------------------------------------------------- before the first open, older connections, the boot wait
def test_a_supervisor_before_its_first_open_has_no_port_to_write_read_or_count():
    sup = LinkSupervisor("motor", "/dev/fake", FakePort, None, DaemonConfig(), lambda: 0.0)
    assert sup.state == DOWN and sup.port is None
    assert not sup.writable
    assert sup.send("a command", 0.0) == []
    assert sup.poll(0.0) == []
    assert sup.counters() == LinkCounts()


def test_an_item_of_an_earlier_connection_is_dropped_after_a_reconnect():
    from eeec.daemon.ports import Inbound

    sup = LinkSupervisor("motor", "/dev/fake", FakePort, None, DaemonConfig(), lambda: 0.0)
    sup.maintain(0.0)
    first = sup.generation
    assert sup.accept(Inbound("motor", first, 0.1, "frame"))
    sup.drop(1.0, "test")
    assert not sup.accept(Inbound("motor", first, 1.1, "frame"))       # nothing is open
    sup.maintain(1.0 + DaemonConfig().reconnect.backoff_initial_s)
    assert sup.port is not None and sup.generation == first + 1
    # what the old connection's reader still hands in is stale: the new board has not said it
    assert not sup.accept(Inbound("motor", first, 2.0, "frame"))
    assert sup.accept(Inbound("motor", sup.generation, 2.0, "frame"))


def test_a_port_that_does_not_say_whether_it_resets_gets_the_boot_wait():
    class Plain:
        name = "plain"

        def __init__(self, t) -> None:
            self.t, self.writes, self.sent = t, [], []

        def open(self) -> None:
            pass

        def close(self) -> None:
            pass

        def recv(self, timeout):
            return None

        def send(self, msg) -> None:
            self.writes.append(self.t[0])
            self.sent.append(msg)

        def counters(self) -> LinkCounts:
            return LinkCounts()

    t = [0.0]
    port = Plain(t)
    assert not hasattr(port, "resets_on_open")
    sup = LinkSupervisor("motor", "/dev/fake", lambda: port, None, DaemonConfig(), lambda: t[0])
    notes = sup.maintain(0.0)
    assert f"{TO.boot_wait_s:g} s boot wait" in notes[0].detail
    for now in (0.0, 0.5, TO.boot_wait_s - 0.01):
        t[0] = now
        sup.maintain(now)
        assert not sup.writable and sup.send("a command", now) == []
    assert port.writes == []                      # the boot loader got nothing
    t[0] = TO.boot_wait_s
    sup.maintain(t[0])
    assert port.sent == [wire.request_identify()] and port.writes == [TO.boot_wait_s]


@pytest.mark.parametrize("wait_s", [0.3, 1.0])
def test_a_short_boot_wait_is_waited_too(wait_s):
    import dataclasses

    cfg = DaemonConfig()
    cfg = dataclasses.replace(cfg, timeouts=dataclasses.replace(cfg.timeouts, boot_wait_s=wait_s))
    t = [0.0]
    port = MegaPort(t)
    sup = LinkSupervisor("motor", "/dev/fake", lambda: port, None, cfg, lambda: t[0])
    sup.maintain(0.0)
    assert not sup.writable and port.writes == []
    t[0] = wait_s - 0.01
    sup.maintain(t[0])
    assert port.writes == [] and port.flushes == []
    t[0] = wait_s
    sup.maintain(t[0])
    assert port.writes == [wait_s] and port.sent == [wire.request_identify()]


def test_identify_requests_go_out_every_250_ms_and_each_is_an_identify_request():
    t = [0.0]
    port = MegaPort(t)
    port.resets_on_open = False
    sup = LinkSupervisor("motor", "/dev/fake", lambda: port, None, DaemonConfig(), lambda: t[0])
    sup.maintain(0.0)
    for now in (0.1, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6):
        t[0] = now
        sup.maintain(now)
    assert port.writes == [0.0, 0.25, 0.5]
    assert port.sent == [wire.request_identify()] * 3


def test_an_identify_during_the_boot_wait_brings_the_link_up_and_a_later_one_is_a_board_reset():
    # the board answered by itself while we waited (a Mega whose auto-reset is cut, a board that
    # booted anyway): no request was ever made, so a later Identify on the live link is unasked
    t = [0.0]
    port = MegaPort(t)
    sup = LinkSupervisor("motor", "/dev/fake", lambda: port, None, DaemonConfig(), lambda: t[0])
    sup.maintain(0.0)
    assert sup.state == IDENTIFYING and not sup.writable
    t[0] = 0.2
    assert [n.name for n in sup.on_identity(ident(), 0.2)] == ["identified"]
    assert sup.state == UP and sup.writable and port.writes == []
    t[0] = 3.0
    assert [n.name for n in sup.on_identity(ident(), 3.0)] == ["board_reset"]


@pytest.mark.parametrize("second_foreign", [0x5678, 0])
def test_every_link_counter_adds_up_over_reconnects_and_the_last_foreign_schema_is_kept(second_foreign):
    # what the run log and the live view show for a link: the totals of every connection of the
    # run; the last foreign schema heard is the newest connection's, else the one before
    class CountingPort(FakePort):
        def __init__(self, counts: LinkCounts) -> None:
            super().__init__()
            self.counts = counts

        def counters(self) -> LinkCounts:
            return self.counts

    ports = iter([CountingPort(LinkCounts(5, 1, 2, 3, 4, 0x1234)),
                  CountingPort(LinkCounts(7, 10, 20, 30, 40, second_foreign))])
    sup = LinkSupervisor("motor", "/dev/fake", lambda: next(ports), None, DaemonConfig(), lambda: 0.0)
    sup.maintain(0.0)
    sup.drop(1.0, "test")
    assert sup.counters() == LinkCounts(5, 1, 2, 3, 4, 0x1234)
    sup.maintain(100.0)
    assert sup.counters() == LinkCounts(12, 11, 22, 33, 44, second_foreign or 0x1234)
