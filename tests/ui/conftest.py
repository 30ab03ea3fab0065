"""Fixtures of the live-view tests: a headless Debian chromium driven by playwright and a
tablet-sized page whose JavaScript errors fail the test."""
from __future__ import annotations

import os

import pytest

from .ui_util import CHROMIUM


@pytest.fixture(scope="session")
def browser():
    """Headless chromium (Debian's) under playwright, one per session."""
    from playwright.sync_api import sync_playwright

    assert os.path.exists(CHROMIUM), f"{CHROMIUM} missing: scripts/setup installs the Debian package chromium"
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                              args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
        yield b
        b.close()


@pytest.fixture
def page(browser):
    """A tablet-sized page (a 10" tablet in landscape: 1280 x 800 CSS pixels); JS errors fail the test."""
    ctx = browser.new_context(viewport={"width": 1280, "height": 800}, device_scale_factor=1)
    pg = ctx.new_page()
    pg.set_default_timeout(60_000)
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    yield pg
    ctx.close()
    assert not errors, f"JavaScript errors on the page: {errors}"
