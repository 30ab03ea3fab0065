"""The live view in a real browser, on a real-time bench run: the daemon a process on ptys
serving the page, the bench approaching a stationary hazard, the thalamus cable pulled and
replugged on the way (`--fault close_thalamus@S=V`)."""
from __future__ import annotations

import json

import pytest

from .ui_util import eeec, free_port, screenshot, stop, wait_http

pytestmark = pytest.mark.slow


def test_live_view_follows_the_approach_and_shows_the_reconnect(page, tmp_path):
    port = free_port()
    out = tmp_path / "run"
    bench = eeec("bench", "stationary_hazard_10m", "--realtime", "--duration", "14", "--ui", f"127.0.0.1:{port}",
                 "--fault", "close_thalamus@7=0.5", "--out", str(out), "--no-plots", "--json", "--quiet")
    try:
        url = f"http://127.0.0.1:{port}/"
        wait_http(url + "api/info", timeout=90, proc=bench)
        page.goto(url)
        page.wait_for_function("document.body.dataset.ready === 'live'")
        page.wait_for_function("document.getElementById('conn-status').dataset.state === 'live'")
        # far from the hazard: Very Low
        page.wait_for_function("document.getElementById('fear-tile').dataset.level === '0'", timeout=90_000)
        assert page.text_content("#fear-level") == "Very Low"
        # closing in: the level rises to Medium or more, and the tile's colour changes with it
        colour_far = page.eval_on_selector("#fear-tile", "e => getComputedStyle(e).backgroundColor")
        page.wait_for_function("Number(document.getElementById('fear-tile').dataset.level) >= 2", timeout=90_000)
        assert page.text_content("#fear-level") in ("Medium", "High", "Very High")
        assert page.eval_on_selector("#fear-tile", "e => getComputedStyle(e).backgroundColor") != colour_far
        assert page.text_content("#fear-intensity") not in ("–", "0.000")
        assert page.text_content("#rule").startswith("rule ")
        # the six inputs and three outputs are filled in
        for key in ("imp_goal", "ach_goal", "distance_in", "speed_in", "sor", "proximity",
                    "undesirability", "likelihood", "ig"):
            assert page.text_content(f"#fis-{key}") != "–", key
        screenshot(page, "live-approach")
        # the cable is pulled: the link goes down, then the reconnect shows in the link-health panel
        page.wait_for_function("document.getElementById('link-thalamus-reconnects').textContent === '1'",
                               timeout=90_000)
        assert "thalamus" in page.text_content("#last-reconnect")
        page.wait_for_function("document.getElementById('link-thalamus-state').textContent === 'up'", timeout=90_000)
        assert float(page.text_content("#link-thalamus-fps")) > 5      # frames flow again
        events = page.text_content("#events")
        assert "disconnect" in events and "reconnect" in events
        assert page.text_content("#link-thalamus-crc") == "0"
        screenshot(page, "live-after-reconnect")
        o, e = bench.communicate(timeout=120)
    except BaseException:
        o, e = stop(bench)
        print(e)
        raise
    assert bench.returncode == 0, e
    summary = json.loads(o.strip().splitlines()[-1])
    assert not summary["collision"]
    daemon_log = (out / "daemon.stderr").read_text()
    # the operator log said what happened, on stderr
    for what in ("live view at http://127.0.0.1", "connect:", "identified:", "disconnect:", "reconnect:"):
        assert what in daemon_log, what
