"""`eeec compare --dask local:2` gives the rows of `eeec compare --jobs 2`, row for row (issue 24), the
envelope's two sides included."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from sim_bench.campaign import read_header, read_outcomes

pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]

SMALL = ["--controllers", "eeec,idm", "--scenarios", "ccrs", "--sonar", "nominal", "--seeds", "1-2",
         "--envelope", "on,off", "--quiet"]


def compare(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "eeec.cli", "compare", *SMALL, *args], capture_output=True,
                          text=True, timeout=600, env=None if env is None else {**os.environ, **env})


def test_a_comparison_on_a_dask_local_cluster_has_the_rows_of_local_processes(tmp_path):
    local, dask = tmp_path / "jobs", tmp_path / "dask"
    p = compare("--jobs", "2", "--out", str(local))
    assert p.returncode == 0, p.stderr
    q = compare("--dask", "local:2", "--out", str(dask))
    assert q.returncode == 0, q.stderr
    assert "dask local:2" in q.stdout and "8 run now, 0 resumed, 0 errors" in q.stdout
    # the page's data, byte for byte: every row, in suite order, and the example time series
    rows = (local / "runs.csv").read_text()
    # 5 meta lines (suite, version, clock, and the rows' commit and fingerprint), the header, 8 rows:
    # 2 controllers x 2 seeds x the envelope on and off
    assert len(rows.splitlines()) == 5 + 1 + 8 and ",ok," in rows
    assert rows.count(",on,") == 4 and rows.count(",off,") == 4
    assert (dask / "runs.csv").read_text() == rows
    assert (dask / "examples.json").read_text() == (local / "examples.json").read_text()
    # and the journals: the same keys with the same rows, whatever order they finished in
    a, b = read_outcomes(local / "runs.jsonl"), read_outcomes(dask / "runs.jsonl")
    assert sorted(a) == sorted(b) and len(a) == 8
    assert all(a[k].row == b[k].row and a[k].status == "ok" for k in a)
    assert read_header(dask / "runs.jsonl")["fingerprint"] == read_header(local / "runs.jsonl")["fingerprint"]
    # the two pages differ only in where the runs ran (and the wall time they took)
    again = compare("--dask", "local:2", "--out", str(local))
    assert again.returncode == 0 and "0 run now, 8 resumed" in again.stdout


def test_a_dask_address_without_a_scheduler_is_a_clear_error(tmp_path):
    # dask's own connect timeout (30 s by default), short here
    p = compare("--dask", "tcp://127.0.0.1:9", "--out", str(tmp_path / "x"),
                env={"DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"})
    assert p.returncode == 2 and "tcp://127.0.0.1:9: no scheduler answers there" in p.stderr, p.stderr
    assert not (tmp_path / "x" / "runs.csv").exists()
    p = compare("--dask", "nowhere")
    assert p.returncode == 2 and "--dask 'nowhere': must be local:N or tcp://HOST:PORT" in p.stderr
    p = compare("--dask", "local:2", "--jobs", "2")
    assert p.returncode == 2 and "not allowed with argument" in p.stderr
