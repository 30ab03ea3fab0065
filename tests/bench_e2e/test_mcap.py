"""Runs open in Foxglove: the MCAP file carries every run-log cell, event and truth row, typed.

The file is read back with the mcap package's own reader and compared with the CSVs it came
from, cell by cell; the shipped Foxglove layout only names topics and fields the file has.
"""
from __future__ import annotations

import csv
import json
import math
import pathlib
import subprocess
import sys

import pytest

from eeec import mcap_log
from eeec.runlog import COLUMNS, RunLogWriter, read_log
from sim_bench.bench import run_bench
from sim_bench.bench_options import BenchOptions

from mcap.reader import make_reader  # the foxglove extra, installed by scripts/setup


def _messages(path: pathlib.Path) -> dict[str, list[tuple[int, dict]]]:
    out: dict[str, list[tuple[int, dict]]] = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            out.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
    return out


def _schemas(path: pathlib.Path) -> dict[str, dict]:
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    return {ch.topic: json.loads(summary.schemas[ch.schema_id].data) for ch in summary.channels.values()}


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


@pytest.fixture(scope="module")
def mcap_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mcap") / "run"
    result = run_bench(BenchOptions(scenario="stationary_hazard", seed=1, duration_s=8.0, out_dir=out,
                                    plots=False, mcap=True))
    return result, out / "run.mcap"


def test_every_run_log_cell_is_in_the_mcap_file_on_its_typed_channel(mcap_run):
    result, path = mcap_run
    log = read_log(result.log_path)
    msgs = _messages(path)
    assert len(log.ticks) > 100
    routed: set[str] = set()
    for topic, _title, cols in mcap_log.CHANNELS:
        present = [c for c in cols if c in log.header]
        if not present:
            continue
        routed.update(present)
        got = msgs[topic]
        assert len(got) == len(log.ticks), topic
        for (t_ns, payload), row in zip(got, log.ticks):
            assert t_ns == round(row["host_time_s"] * 1e9)
            for c in present:
                assert _same(payload[c], row.get(c)), (topic, c, payload[c], row.get(c))
    # nothing of the CSV is lost: the columns no channel names are on /eeec/controller
    rest = [c for c in log.header if c not in routed and c not in ("host_time_s", "event", "event_detail")]
    if rest:
        assert all(set(rest) <= set(p) for _, p in msgs[mcap_log.CONTROLLER_TOPIC])
    schemas = _schemas(path)
    assert schemas["/eeec/sonar"]["properties"]["front_status"]["type"] == ["string", "null"]
    assert schemas["/eeec/ego"]["properties"]["ego_speed_mps"]["type"] == ["number", "null"]


def test_events_are_foxglove_log_messages_and_truth_rows_are_all_there(mcap_run):
    result, path = mcap_run
    log = read_log(result.log_path)
    msgs = _messages(path)
    events = msgs[mcap_log.EVENTS_TOPIC]
    assert [(p["name"], p["message"]) for _, p in events] == [(e.name, e.detail) for e in log.events]
    assert all(p["timestamp"]["sec"] * 10**9 + p["timestamp"]["nsec"] == t for t, p in events)
    assert _schemas(path)[mcap_log.EVENTS_TOPIC]["title"] == "foxglove.Log"
    with open(result.truth_path, newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    truth = msgs[mcap_log.TRUTH_TOPIC]
    assert len(truth) == len(body) > 1000
    offset = result.summary["log_offset_s"]   # host_time_s + offset = scenario time
    assert offset != 0   # the daemon's clock starts before the scenario's: the test checks the alignment
    for (t_ns, payload), cells in zip(truth, body):
        assert t_ns == round((float(cells[0]) - offset) * 1e9)
        for h, v in zip(header, cells):
            assert payload[h] == (None if v == "" else float(v)), h


def test_eeec_export_rebuilds_the_same_file_from_the_csvs(mcap_run, tmp_path):
    result, path = mcap_run
    again = tmp_path / "again.mcap"
    proc = subprocess.run([sys.executable, "-m", "eeec.cli", "export", str(result.out_dir), "--mcap", str(again)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "/bench/truth" in proc.stdout
    assert again.read_bytes() == path.read_bytes()


def test_export_refuses_what_is_not_a_run_log(tmp_path):
    bad = tmp_path / "x.csv"
    bad.write_text("a,b\n1,2\n")
    proc = subprocess.run([sys.executable, "-m", "eeec.cli", "export", str(bad), "--mcap", str(tmp_path / "o.mcap")],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "not an eeec-runlog file" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "eeec.cli", "export", str(tmp_path / "none.csv"), "--mcap",
                           str(tmp_path / "o.mcap")], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "no such file" in proc.stderr


def test_the_mirror_writes_rows_as_they_come(tmp_path):
    """`eeec run --mcap`: each row goes to the MCAP file as the CSV gets it; the two agree."""
    mirror = mcap_log.McapRunLog(tmp_path / "m.mcap", COLUMNS, meta={"clock": "virtual"}, chunk_size=256)
    with RunLogWriter(tmp_path / "m.csv", controller_columns=None, mirror=mirror) as w:
        for i in range(50):
            w.tick({"host_time_s": i * 0.033, "tick": i, "front_m": 2.0 - i * 0.01, "front_status": "ok",
                    "front_fresh": True, "ego_speed_mps": 1.5, "daemon_state": "running", "fear_intensity": 0.1})
        w.event(1.0, "sonar_lost", "front silent 300 ms")
        # small chunks: the data is on disk before the file is finished (a killed run keeps it)
        assert (tmp_path / "m.mcap").stat().st_size > 2000
    msgs = _messages(tmp_path / "m.mcap")
    assert [p["front_m"] for _, p in msgs["/eeec/sonar"]] == [2.0 - i * 0.01 for i in range(50)]
    assert [p["front_fresh"] for _, p in msgs["/eeec/sonar"]] == [1] * 50     # as the CSV writes a bool
    assert msgs["/eeec/events"][0][1]["level"] == 3   # a lost sonar is a warning in Foxglove's Log panel


def test_the_shipped_layout_names_only_topics_and_fields_the_file_has(mcap_run):
    _, path = mcap_run
    layout = json.loads(mcap_log.layout_path().read_text())
    schemas = _schemas(path)
    refs: list[str] = []
    for panel in layout["configById"].values():
        refs += [p["value"] for p in panel.get("paths", [])]
        for key in ("topicPath", "topicToRender"):
            if panel.get(key):
                refs.append(panel[key])
    assert len(refs) > 10
    for ref in refs:
        topic, _, fieldname = ref.partition(".")
        assert topic in schemas, ref
        if fieldname:
            assert fieldname in schemas[topic]["properties"], ref
    # every panel the layout tree places is configured
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(layout["layout"])) == sorted(layout["configById"])
