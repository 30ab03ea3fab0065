"""Run log: versioned header, units in names, one flushed row per tick, a reader."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from eeec.runlog import COLUMNS, FORMAT_VERSION, RunLogError, RunLogWriter, read_log


def test_rows_round_trip_with_types_and_events(tmp_path):
    path = tmp_path / "run.csv"
    with RunLogWriter(path, meta={"controller": "eeec", "level_boundaries": "0.17,0.375,0.62,0.83"}) as log:
        log.tick({"host_time_s": 0.0, "front_m": 4.2, "front_status": "ok", "ego_speed_mps": 1.5,
                  "fear_intensity": 0.3, "level": 1, "level_name": "Low", "rule": 1, "learned_mode": True, "mode": "drive",
                  "thalamus_crc_errors": 0})
        log.event(0.05, "reconnect", "thalamus /dev/pts/3")
        log.tick({"host_time_s": 0.06, "front_m": None, "front_status": "out_of_range", "controller": "idm"})
    text = path.read_text().splitlines()
    assert text[0] == f"# eeec-runlog v{FORMAT_VERSION}"
    run = read_log(path)
    assert run.meta["controller"] == "eeec"
    assert len(run.ticks) == 2 and run.ticks[0]["front_m"] == 4.2 and run.ticks[0]["rule"] == 1 and run.ticks[0]["learned_mode"] == 1
    assert run.ticks[1]["front_m"] is None and run.ticks[1]["fear_intensity"] is None   # other controller
    assert [e.name for e in run.events] == ["reconnect"] and run.events[0].detail == "thalamus /dev/pts/3"
    fm = run.column("front_m")
    assert fm[0] == 4.2 and fm[1] != fm[1]   # NaN for missing


def test_column_names_carry_units():
    for name in ("front_m", "ego_speed_mps", "closing_speed_mps", "target_accel_mps2",
                 "throttle_permille", "host_time_s", "latency_ms"):
        assert name in COLUMNS


def test_unknown_column_is_refused(tmp_path):
    with RunLogWriter(tmp_path / "r.csv") as log:
        with pytest.raises(KeyError, match="gap_ft"):
            log.tick({"gap_ft": 3})


def test_a_killed_writer_keeps_every_row_it_wrote(tmp_path):
    path = tmp_path / "killed.csv"
    code = textwrap.dedent(f"""
        import os, signal
        from eeec.runlog import RunLogWriter
        log = RunLogWriter({str(path)!r})
        for i in range(50):
            log.tick({{"host_time_s": i * 0.06, "tick": i, "front_m": 5 - i * 0.01}})
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    proc = subprocess.run([sys.executable, "-c", code])
    assert proc.returncode == -9
    run = read_log(path)
    assert len(run.ticks) == 50 and run.ticks[-1]["tick"] == 49


def test_a_torn_last_line_is_dropped(tmp_path):
    path = tmp_path / "torn.csv"
    with RunLogWriter(path) as log:
        log.tick({"host_time_s": 0.0, "tick": 1})
    with open(path, "a") as fh:
        fh.write("0.06,,2,4.1")   # cut mid-row, no newline
    assert len(read_log(path).ticks) == 1


def test_not_a_run_log_is_a_clear_error(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("a,b\n1,2\n")
    with pytest.raises(RunLogError, match="not an eeec-runlog"):
        read_log(p)
    p.write_text("# eeec-runlog v99\n")
    with pytest.raises(RunLogError, match="newer"):
        read_log(p)


def test_a_cell_that_is_not_a_number_is_refused_naming_its_column(tmp_path):
    import pytest

    from eeec.runlog import RunLogError, RunLogWriter, read_log

    path = tmp_path / "run.csv"
    with RunLogWriter(path) as log:
        log.tick({"host_time_s": 0.1, "front_m": 2.5, "mode": "drive"})
    text = path.read_text().replace(",2.5,", ",2.5x,")
    path.write_text(text)
    with pytest.raises(RunLogError, match="front_m"):
        read_log(path)


def test_the_envelope_and_guard_columns_round_trip_and_old_logs_still_read(tmp_path):
    path = tmp_path / "run.csv"
    with RunLogWriter(path) as log:
        log.tick({"host_time_s": 0.0, "envelope_rule": "stopping_distance", "envelope_gap_mm": 1234,
                  "guard": "creep", "creep": "no echo heard for 1200 ms", "speed_unknown": 1,
                  "permanence_gap_m": 0.8})
    row = read_log(path).ticks[0]
    assert row["envelope_rule"] == "stopping_distance" and row["envelope_gap_mm"] == 1234
    assert row["guard"] == "creep" and row["creep"] == "no echo heard for 1200 ms"
    assert row["speed_unknown"] == 1 and row["permanence_gap_m"] == 0.8
    # a log written before these columns existed (same format version: the reader takes the header)
    old = tmp_path / "old.csv"
    old.write_text("# eeec-runlog v1\nhost_time_s,front_m,daemon_state,event,event_detail\n0.1,2.5,running,,\n")
    run = read_log(old)
    assert run.ticks[0]["front_m"] == 2.5 and "envelope_rule" not in run.header
