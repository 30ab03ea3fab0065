"""`eeec v2v listen` prints what it accepts and the counters; `eeec v2v send` sends."""
from __future__ import annotations

import json
import subprocess
import sys
import time

from eeec.cli import main
from eeec.v2v import FearMessage, MulticastListener, MulticastSender


def test_listen_prints_messages_and_counters():
    with MulticastListener(port=0, interface="127.0.0.1") as probe:
        port = probe.port        # a free port for this test (closed again before the listener starts)
    proc = subprocess.Popen([sys.executable, "-m", "eeec.cli", "v2v", "listen", "--port", str(port),
                             "--interface", "127.0.0.1", "--count", "2", "--known", "7,8", "--own-id", "8",
                             "--timeout", "20", "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with MulticastSender(port=port, interface="127.0.0.1") as tx:
            deadline = time.monotonic() + 15
            seq = 0
            while proc.poll() is None and time.monotonic() < deadline:
                tx.send(FearMessage(8, seq, 0.0, 1, 0.1, 0.0, False))        # its own echo
                tx.send(FearMessage(99, seq, 0.0, 1, 0.1, 0.0, False))       # a stranger
                tx.send_bytes(b"\x00garbage\x00")
                tx.send(FearMessage(7, seq, seq * 0.1, 3, 0.64, 1.5, True))
                seq += 1
                time.sleep(0.2)
        out, err = proc.communicate(timeout=10)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    lines = [json.loads(x) for x in out.splitlines()]
    msgs, tail = lines[:-1], lines[-1]
    assert len(msgs) == 2 and all(m["vehicle_id"] == 7 and m["level"] == 3 and m["braking"] for m in msgs)
    c = tail["counters"]
    assert c["accepted"] == 2 and c["own"] >= 2 and c["unknown_sender"] >= 2 and c["malformed"] >= 2


def test_send_reports_what_went_out(capsys):
    assert main(["v2v", "send", "--port", "47071", "--interface", "127.0.0.1", "--vehicle-id", "3",
                 "--level", "2", "--count", "2", "--rate-hz", "50"]) == 0
    assert "sent 2, errors 0" in capsys.readouterr().out


def test_listen_on_an_interface_that_does_not_exist_exits_2(capsys):
    assert main(["v2v", "listen", "--interface", "no-such-if0", "--timeout", "0.1"]) == 2
    assert "cannot join" in capsys.readouterr().err
