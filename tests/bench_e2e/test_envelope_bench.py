"""The motor board's envelope in whole bench runs (emulated boards, the real daemon, virtual
time): it does not brake where the agent would not, and the host-only switch turns it off."""
from __future__ import annotations

import pytest

from sim_bench.bench import run_bench

from sim_bench.bench_options import BenchOptions

from sim_bench.scenario import DEFAULT_SCENARIO

pytestmark = pytest.mark.slow

BRAKE_RULES = ("front_stale", "stopping_distance", "object_vanished")


def _run(tmp_path, scenario, seed, envelope):
    out = tmp_path / f"{scenario}-{seed}-{'on' if envelope else 'off'}"
    r = run_bench(BenchOptions(scenario, seed=seed, out_dir=out, plots=False, truth_csv=False, envelope=envelope))
    return r.summary


@pytest.mark.parametrize("scenario,seed", [(DEFAULT_SCENARIO, 1), (DEFAULT_SCENARIO, 2), ("stationary_hazard", 2)])
def test_the_envelope_does_not_brake_where_the_agent_would_not(tmp_path, scenario, seed):
    on = _run(tmp_path, scenario, seed, True)
    off = _run(tmp_path, scenario, seed, False)
    clips = on["board_counters"]["motor"]["envelope_clips"]
    print(f"{scenario} seed {seed}: envelope clips {clips}; collision on/off {on['collision']}/{off['collision']}, "
          f"min gap on/off {on['min_gap_m']}/{off['min_gap_m']}")
    assert not any(clips.get(rule) for rule in BRAKE_RULES), clips
    assert on["collision"] == off["collision"] is False
    # the motor board heard the thalamus over the inter-board link all along
    assert on["board_counters"]["motor"]["fronts_heard"] > 25 * on["duration_s"]
    assert off["board_counters"]["motor"]["envelope_clips"] == {}
