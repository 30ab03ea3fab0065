"""Helpers for the bench tests: a hand-driven clock and a host-side link to a board."""
from __future__ import annotations

import time

import pytest

from eeec.link import Link


class FakeClock:
    """A clock the test moves by hand, so board timing is exact and repeatable."""

    def __init__(self, t: float = 100.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> float:
        self.t += dt
        return self.t


@pytest.fixture
def clock() -> FakeClock:
    return FakeClock()


@pytest.fixture
def open_link():
    """Opens eeec.link Links to board ptys and closes them after the test."""
    links: list[Link] = []

    def _open(path: str) -> Link:
        link = Link.open(path)
        links.append(link)
        time.sleep(0.05)   # let the open's flush settle before the test talks
        return link

    yield _open
    for link in links:
        link.close()


@pytest.fixture
def drain():
    """drain(link, timeout): every message the link received until `timeout` passes with nothing new."""

    def _drain(link: Link, timeout: float = 0.2, max_s: float = 2.0) -> list:
        # max_s: a board that sends periodically is never quiet for `timeout`
        out = []
        end = time.monotonic() + max_s
        while True:
            # past max_s only what is already queued is taken
            frame = link.recv(timeout=timeout if time.monotonic() < end else 0.0)
            if frame is None:
                return out
            out.append(frame.message)

    return _drain
