"""The bench summary: ground-truth safety figures + the daemon log's fear/rule/link figures."""
from __future__ import annotations

import json

from eeec.runlog import RunLogWriter, read_log
from sim_bench.cli import JSON_KEYS, _fault
from sim_bench.summary import TruthSample, format_summary, summarise


def truth(n=200, dt=0.01, v0=2.0, decel_at=1.0):
    out, x, v = [], 0.0, v0
    for i in range(n):
        t = i * dt
        a = -4.0 if t >= decel_at and v > 0 else 0.0
        v = max(0.0, v + a * dt)
        x += v * dt
        gap = 5.0 - x
        out.append(TruthSample(t, x, v, a, gap, 0.0, gap / v if v > 0 else None, False, 0, 1.0 if a else 0.0, True))
    return out


def test_summary_has_the_json_keys_and_true_figures(tmp_path):
    path = tmp_path / "run.csv"
    with RunLogWriter(path) as log:
        # daemon clock starts 0.5 s before the scenario
        for i, (lv, rule, learned) in enumerate([(0, 1, 0)] * 10 + [(2, 2, 0), (3, 3, 0), (2, 2, 1), (3, 3, 1)] * 3
                                                 + [(1, 2, 1)] * 5):
            log.tick({"host_time_s": 0.1 * i, "level": lv, "rule": rule, "learned_mode": learned,
                      "thalamus_ok": 10 + i, "thalamus_crc_errors": 1, "motor_ok": 5 + i, "motor_seq_gaps": 2})
        log.event(0.3, "reconnect", "thalamus")
    tr = truth()
    s = summarise(tr, read_log(path), scenario="x", seed=1, log_offset_s=-0.5)
    for key in JSON_KEYS:
        assert key in s
    assert s["collision"] is False
    assert abs(s["min_gap_m"] - min(t.gap_m for t in tr)) < 1e-3
    assert 3.5 < s["max_decel_mps2"] < 4.5                 # the true 4 m/s^2, not one-step noise
    assert s["min_ttc_s"] is not None and s["min_ttc_s"] > 0
    # only ticks inside the scenario count: 5 of the 10 VL ticks are before its start
    assert abs(s["time_at_level_s"]["very_low"] - 0.5) < 0.11
    assert s["rule_switches"] == 13            # 1->2, eleven inside the 2/3 alternation, 3->2
    assert s["aggressive_periods"] and s["aggressive_periods"][0][0] > 0
    assert s["link"]["thalamus"] == {"ok": 10 + 26, "crc_errors": 1, "seq_gaps": 0}
    assert s["link"]["events"] == {"reconnect": 1}
    json.dumps(s)
    assert "collision     no" in format_summary(s)


def test_fault_option_parsing():
    f = _fault("corrupt@2.5=0.01")
    assert (f.kind, f.at_s, f.value, f.when_driving) == ("corrupt", 2.5, 0.01, False)
    f = _fault("sigkill_daemon@1.5+driving")
    assert (f.kind, f.at_s, f.when_driving) == ("sigkill_daemon", 1.5, True)
    import argparse
    import pytest

    with pytest.raises(argparse.ArgumentTypeError, match="close_thalamus"):
        _fault("unplug@3")


def test_a_killed_run_keeps_its_truth_and_says_it_did_not_finish(tmp_path):
    # a run that dies mid-way (here: the scenario stepping raises at 3 s) leaves truth.csv with
    # the samples it had and a summary.json that says it did not finish
    import pytest

    from sim_bench.bench import run_bench

    from sim_bench.bench_options import BenchOptions

    from sim_bench.physics_loop import BenchLoop

    real_tick = BenchLoop.tick

    def dying_tick(self, now, dt):
        if self.started is not None and now - self.started > 3.0:
            raise KeyboardInterrupt
        real_tick(self, now, dt)

    BenchLoop.tick = dying_tick
    try:
        with pytest.raises(KeyboardInterrupt):
            run_bench(BenchOptions("stationary_hazard_10m", seed=1, duration_s=6.0, out_dir=tmp_path, plots=False))
    finally:
        BenchLoop.tick = real_tick
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "running" and summary["scenario"] == "stationary_hazard_10m"
    rows = (tmp_path / "truth.csv").read_text().splitlines()
    assert len(rows) > 2500, len(rows)           # ~3 s at 1 kHz, all but the last second's flush
    assert (tmp_path / "run.csv").stat().st_size > 0
