"""The live-view server without a browser: where it binds and what it refuses (a port in use,
another interface without the flag, requests without the token), that it is read-only and
offline, and that it pushes at 10 Hz or more while a stalled client is connected."""
from __future__ import annotations

import json
import pathlib
import re
import socket
import threading
import time
import urllib.error
import urllib.request

import pytest

from eeec.ui.hub import TelemetryHub
from eeec.ui.server import UIError, parse_address, start_ui

from .test_resume import feed
from .ui_util import eeec, free_port

STATIC = pathlib.Path(__file__).resolve().parents[2] / "host" / "eeec" / "ui" / "static"


def _get(url: str, method: str = "GET", headers: dict | None = None) -> tuple[int, str, dict]:
    req = urllib.request.Request(url, method=method, headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, r.read().decode(), dict(r.headers)
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read().decode(), dict(exc.headers)


@pytest.fixture
def live_server():
    hub = TelemetryHub(meta={"controller": "eeec"})
    stop = threading.Event()
    threading.Thread(target=feed, args=(hub, stop), daemon=True).start()
    servers = []

    def make(address: str | None = None, **kw):
        s = start_ui(address or f"127.0.0.1:{free_port()}", hub=hub, **kw)
        servers.append(s)
        return s
    yield make
    stop.set()
    for s in servers:
        s.stop()


def test_default_address_is_the_loopback():
    assert parse_address(None) == ("127.0.0.1", 8765)
    assert parse_address(":9000") == ("127.0.0.1", 9000)
    assert parse_address("0.0.0.0:80") == ("0.0.0.0", 80)
    assert parse_address("[::1]:9000") == ("::1", 9000)
    for bad, why in (("host:abc", "not a number"), ("127.0.0.1:70000", "out of range"), ("tablet:80", "not an IP")):
        with pytest.raises(UIError, match=why):
            parse_address(bad)


def test_port_in_use_is_a_clear_error_and_the_daemon_does_not_start(tmp_path):
    with socket.socket() as other:
        other.bind(("127.0.0.1", 0))
        other.listen(1)
        port = other.getsockname()[1]
        with pytest.raises(UIError, match="already in use"):
            start_ui(f"127.0.0.1:{port}", hub=TelemetryHub())
        log = tmp_path / "run.csv"
        proc = eeec("run", "--thalamus", "/dev/null", "--motor", "/dev/null", "--log", str(log),
                    "--ui", f"127.0.0.1:{port}")
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 2
        assert f"--ui 127.0.0.1:{port}: the port is already in use" in err and "Traceback" not in err
        assert not log.exists()            # nothing started half-way: no run log, no port opened
        assert "opened" not in err
        # the bench refuses before it starts anything, too
        proc = eeec("bench", "--realtime", "--ui", f"127.0.0.1:{port}", "--out", str(tmp_path / "b"))
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 2 and "already in use" in err and not (tmp_path / "b").exists()


def test_other_interfaces_need_the_flag_and_then_a_token(live_server):
    with pytest.raises(UIError, match="--ui-allow-remote"):
        live_server("0.0.0.0:0")
    server = live_server(f"0.0.0.0:{free_port()}", allow_remote=True)
    assert server.token and len(server.token) >= 20
    port = server.address[1]
    base = f"http://127.0.0.1:{port}"
    status, body, _ = _get(base + "/")
    assert status == 403 and "token" in body
    assert _get(base + "/api/snapshot")[0] == 403
    assert _get(base + "/static/app.js")[0] == 403
    assert _get(base + f"/api/info?token=wrong")[0] == 403
    status, body, headers = _get(base + f"/?token={server.token}")
    assert status == 200 and "<canvas" in body
    cookie = headers["set-cookie"].split(";")[0]
    assert _get(base + "/static/app.js", headers={"Cookie": cookie})[0] == 200   # the page's own assets
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    with pytest.raises((InvalidStatus, OSError, Exception)):
        with connect(f"ws://127.0.0.1:{port}/ws", open_timeout=10) as ws:
            ws.recv(timeout=10)     # refused: closed before any data
    with connect(f"ws://127.0.0.1:{port}/ws?token={server.token}", open_timeout=10) as ws:
        assert "snap" in json.loads(ws.recv(timeout=10))


def test_the_page_is_read_only(live_server):
    server = live_server()
    base = server.url.rstrip("/")
    for path in ("/", "/api/info", "/api/snapshot", "/api/replay"):
        for method in ("POST", "PUT", "DELETE", "PATCH"):
            assert _get(base + path, method=method)[0] == 405, (method, path)
    # what the page sends on its WebSocket is never acted on: the hub has no way back to the core
    from websockets.sync.client import connect

    with connect(server.url.replace("http", "ws") + "ws", open_timeout=10) as ws:
        ws.send(json.dumps({"command": "drive", "throttle_permille": 1000}))
        assert "snap" in json.loads(ws.recv(timeout=10))
    assert not [n for n in vars(TelemetryHub) if n.startswith(("send", "command", "set_"))]


def test_every_asset_is_local():
    html = (STATIC / "index.html").read_text()
    refs = re.findall(r'(?:src|href)="([^"]+)"', html)
    assert refs and all(r.startswith("static/") or r.startswith("data:") for r in refs), refs
    for f in STATIC.iterdir():
        text = f.read_text()
        assert not re.search(r"https?://|//cdn|@import", text), f"{f.name} loads something from outside"
    for name in ("app.js", "style.css"):
        assert (STATIC / name).exists()


def test_updates_at_10_hz_or_more_while_a_client_is_stalled(live_server):
    from websockets.sync.client import connect

    server = live_server()
    url = server.url.replace("http", "ws") + "ws"
    # one client never reads: its buffers fill, then its TCP connection stalls
    with connect(url, open_timeout=10, max_size=None) as _stalled:
        time.sleep(1.0)
        with connect(url, open_timeout=10) as ws:
            ws.recv(timeout=10)
            t0, n, last_tick = time.monotonic(), 0, -1
            ticks_advance = 0
            while time.monotonic() - t0 < 3.0:
                msg = json.loads(ws.recv(timeout=10))
                n += 1
                tick = (msg["snap"]["row"] or {}).get("tick", -1)
                ticks_advance += tick > last_tick
                last_tick = tick
            rate = n / (time.monotonic() - t0)
    assert rate >= 10.0, f"{rate:.1f} updates/s"
    assert ticks_advance >= 0.9 * n          # each update carries newer data
