"""The telemetry hub between the daemon's core and the server: what the core publishes, and
that the UI changes nothing the vehicle does (a virtual-time run with the hub, the server and a
stalled client attached writes the same run log, byte for byte, as one without)."""
from __future__ import annotations

import pytest

from eeec.ui.hub import Ring, TelemetryHub


def test_ring_keeps_the_newest_and_a_reader_resumes_where_it_was():
    r = Ring(256)
    for i in range(100):
        r.append(i)
    items, nxt = r.since(0)
    assert items == list(range(100)) and nxt == 100
    for i in range(100, 400):
        r.append(i)
    items, nxt = r.since(90)        # fell behind: only what is still held, the newest last
    assert items == list(range(400 - 256 + Ring.MARGIN, 400)) and nxt == 400
    assert r.since(nxt) == ([], 400)


def _run(tmp_path, name, on_start=None, faults=()):
    from sim_bench.bench import run_bench
    from sim_bench.bench_options import BenchOptions, Fault

    return run_bench(BenchOptions("stationary_hazard_10m", seed=2, duration_s=6.0, out_dir=tmp_path / name,
                                  plots=False, faults=[Fault(*f) for f in faults]), on_start=on_start)


@pytest.mark.slow
def test_the_core_publishes_ticks_events_and_link_health(tmp_path):
    hub = TelemetryHub()
    _run(tmp_path, "a", on_start=lambda loop, daemon: setattr(daemon.core, "telemetry", hub),
         faults=[("close_thalamus", 2.0, 0.5)])
    assert hub.row is not None and hub.row["fear_intensity"] is not None and "level_name" in hub.row
    st = hub.status
    assert st["links"]["thalamus"]["reconnects"] == 1 and st["links"]["motor"]["reconnects"] == 0
    assert st["links"]["thalamus"]["state"] == "up" and st["links"]["thalamus"]["firmware"]
    assert hub.last_reconnect is not None and hub.last_reconnect["detail"].startswith("thalamus")
    names = [e[1] for e in hub.events.since(0)[0]]
    assert "disconnect" in names and "reconnect" in names and "identified" in names
    snap = hub.snapshot()
    assert snap["fps"] > 20        # ~30 sonar frames a second
    assert hub.trace.count > 100


@pytest.mark.slow
def test_a_ui_with_a_stalled_client_changes_nothing_the_daemon_does(tmp_path):
    import json

    from websockets.sync.client import connect

    from eeec.ui.server import start_ui

    from .ui_util import free_port

    plain = _run(tmp_path, "plain")
    hub = TelemetryHub()
    server = start_ui(f"127.0.0.1:{free_port()}", hub=hub)
    url = server.url.replace("http", "ws") + "ws"
    try:
        with connect(url, open_timeout=10) as _stalled, connect(url, open_timeout=10) as reader:   # one never reads
            watched = _run(tmp_path, "watched",
                           on_start=lambda loop, daemon: setattr(daemon.core, "telemetry", hub))
            msg = json.loads(reader.recv(timeout=10))
            assert "snap" in msg
    finally:
        server.stop()
    assert hub.trace.count > 100
    assert watched.log_path.read_bytes() == plain.log_path.read_bytes()
    assert watched.summary["min_gap_m"] == plain.summary["min_gap_m"]
