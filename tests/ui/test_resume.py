"""A browser that loses the server and gets it back: the page resumes on its own. The server
is the real one (starlette on uvicorn in its thread); a feeder thread publishes into the hub as
the daemon's core does."""
from __future__ import annotations

import threading
import time

import pytest

from eeec.ui.hub import TelemetryHub
from eeec.ui.server import start_ui

from .ui_util import free_port, screenshot

pytestmark = pytest.mark.slow


class FakeCore:
    """What TelemetryHub.periodic reads off DaemonCore."""

    def __init__(self) -> None:
        from types import SimpleNamespace

        from eeec.daemon.ports import LinkCounts

        sup = lambda role: SimpleNamespace(state="up", device=f"/dev/{role}", connects=1, disconnects=0,  # noqa: E731
                                           identity=None, counters=lambda: LinkCounts(ok=10))
        self.sups = {"thalamus": sup("thalamus"), "motor": sup("motor")}
        self.motor_status = None
        self.last_act = None
        self.state, self.tick, self.started = "running", 0, 0.0
        self.emergency_latched = self.encoder_fault = False
        self.fear_level = 0


def feed(hub: TelemetryHub, stop: threading.Event) -> None:
    core = FakeCore()
    t0 = time.monotonic()
    while not stop.is_set():
        t = time.monotonic() - t0
        core.tick += 1
        hub.tick({"host_time_s": t, "front_m": 5.0 - (t % 4), "ego_speed_mps": 1.0, "fear_intensity": 0.5,
                  "level": 2, "level_name": "Medium", "tick": core.tick})
        hub.periodic(t, core)
        time.sleep(1 / 30)


def test_page_resumes_after_the_server_goes_away_and_comes_back(page):
    hub = TelemetryHub(meta={"controller": "eeec"})
    stop = threading.Event()
    feeder = threading.Thread(target=feed, args=(hub, stop), daemon=True)
    feeder.start()
    port = free_port()
    server = start_ui(f"127.0.0.1:{port}", hub=hub)
    try:
        page.goto(server.url)
        page.wait_for_function("document.getElementById('conn-status').dataset.state === 'live'")
        page.wait_for_function("document.getElementById('fear-level').textContent === 'Medium'")
        server.stop()                                   # the daemon's UI goes away (or the Wi-Fi)
        page.wait_for_function("document.getElementById('conn-status').dataset.state === 'disconnected'")
        t_lost = float(page.text_content("#clock").split()[2])
        server = start_ui(f"127.0.0.1:{port}", hub=hub)   # back on the same address
        page.wait_for_function("document.getElementById('conn-status').dataset.state === 'live'")
        # and updates flow again: the clock moves past where it stopped
        page.wait_for_function(f"parseFloat(document.getElementById('clock').textContent.split(' ')[2]) > {t_lost + 1}")
        screenshot(page, "resumed")
    finally:
        stop.set()
        server.stop()
