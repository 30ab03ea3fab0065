"""Helpers for the amygdala tests: the shipped model, agents, a fear probe, scripted approaches."""
from __future__ import annotations

from typing import Any, Callable

import pytest

from eeec.amygdala import EEECAgent, appraise, config_from_dict, load_config
from eeec.amygdala.fear import FearComputer
from eeec.controller import Percept
from eeec.fuzzy import load_model, make_engine

# The shipped Mamdani systems (min/max/centroid) are not exactly monotone: a
# centroid of clipped triangles moves by up to ~0.03 the "wrong" way (e.g.
# Likelihood 0.723 -> 0.755 as Distance grows 0.375 -> 0.5 at Speed 0.71), and
# fear inherits that. Measured on dense grids (docs/appraisal.md): at most 0.033
# for speeds up to 4 m/s (the platform's range plus margin), 0.079 up to 12 m/s.
RIPPLE_PLATFORM = 0.04   # v <= 4 m/s; also the bound the level hysteresis (0.05) must exceed
RIPPLE_ANY = 0.09        # v <= 12 m/s (= v_ref, where the Speed input saturates)

HZ = 30.0                # the platform's tick rate


@pytest.fixture(scope="session")
def model():
    return load_model()


@pytest.fixture(scope="session")
def default_config():
    return load_config()


@pytest.fixture(scope="session")
def fear_of(model, default_config) -> Callable[..., float]:
    """fear_of(gap, speed, confidence=1, closing=None) -> Fear-Intensity (default config)."""
    computer = FearComputer(make_engine(model, "fast"), default_config.fear)
    acfg = default_config.appraisal

    def probe(gap, speed, confidence=1.0, closing=None):
        p = Percept(front_m=gap, ego_speed_mps=speed,
                    closing_speed_mps=speed if closing is None else closing, confidence=confidence)
        return computer.compute(appraise(p, acfg)).fear_intensity

    return probe


@pytest.fixture(scope="session")
def make_agent(model) -> Callable[..., EEECAgent]:
    """make_agent(**sections) -> EEECAgent with those config overrides, e.g. learning={"hold_s": 2}."""
    def factory(backend: str = "fast", **sections: dict[str, Any]) -> EEECAgent:
        return EEECAgent(config_from_dict(sections), model=model, backend=backend)
    return factory


class Ripple:
    platform = RIPPLE_PLATFORM
    any = RIPPLE_ANY


@pytest.fixture(scope="session")
def ripple() -> type[Ripple]:
    """Tolerances for the FIS's own non-monotonicity: ripple.platform, ripple.any."""
    return Ripple


@pytest.fixture(scope="session")
def approach():
    """approach(agent, speed, start=12, stop=0.3, hz=30) -> [(gap, details)] (see scripted_approach)."""
    return scripted_approach


@pytest.fixture(scope="session")
def entries():
    """entries(trace) -> {level: gap of first entry} (see first_entries)."""
    return first_entries


def scripted_approach(agent: EEECAgent, speed: float, start: float = 12.0, stop: float = 0.3,
                      hz: float = HZ) -> list[tuple[float, dict]]:
    """Constant-speed approach to a stationary hazard (commands not applied): [(gap, details)]."""
    agent.reset()
    out, gap, t = [], start, 0.0
    while gap > stop:
        d = agent.step(Percept(front_m=gap, ego_speed_mps=speed, closing_speed_mps=speed), t)
        out.append((gap, dict(d.details)))
        gap -= speed / hz
        t += 1.0 / hz
    return out


def first_entries(trace: list[tuple[float, dict]]) -> dict[int, float]:
    """Level -> gap at which the level (or a higher one) was first reached."""
    first: dict[int, float] = {}
    for gap, d in trace:
        for level in range(1, d["level"] + 1):
            first.setdefault(level, gap)
    return first
