"""Per-run seeds, run ordering and the progress output."""
from __future__ import annotations

import io

from sim_bench.campaign.progress import Progress
from sim_bench.studies.runner import derive_seed, make_specs, run_specs


def _square(spec):
    return spec.index, spec.seed, spec.params["x"] ** 2


def test_seeds_depend_on_base_name_and_index_only():
    assert derive_seed(1, "type2", 3) == derive_seed(1, "type2", 3)
    seeds = {derive_seed(1, "type2", i) for i in range(200)}
    assert len(seeds) == 200
    assert derive_seed(2, "type2", 0) != derive_seed(1, "type2", 0)
    assert derive_seed(1, "type3a", 0) != derive_seed(1, "type2", 0)


def test_results_come_back_in_run_order_whatever_the_jobs():
    specs = make_specs("t", 7, [{"x": x} for x in range(9)])
    serial = run_specs(_square, specs, jobs=1, label="t", progress=False)
    parallel = run_specs(_square, specs, jobs=2, label="t", progress=False)
    assert serial == parallel
    assert [r[0] for r in serial] == list(range(9))
    assert [r[2] for r in serial] == [x * x for x in range(9)]


def test_progress_prints_plain_lines_when_not_a_terminal():
    buf = io.StringIO()
    bar = Progress("demo", 20, stream=buf)
    for _ in range(20):
        bar.update()
    bar.close()
    lines = buf.getvalue().splitlines()
    assert lines[0] == "demo: 20 runs"
    assert lines[-1].startswith("demo: 20/20 runs")
    assert "\r" not in buf.getvalue()
    assert len(lines) <= 12   # a line per tenth, not per run


def test_progress_redraws_one_line_on_a_terminal():
    class Tty(io.StringIO):
        def isatty(self):
            return True
    buf = Tty()
    bar = Progress("demo", 3, stream=buf)
    for _ in range(3):
        bar.update()
    bar.close()
    text = buf.getvalue()
    assert text.count("\r") >= 3 and text.endswith("\n")
    assert "[" + "#" * 28 + "]" in text


def _flaky(spec):
    if spec.params.get("fail") and not spec.params.get("fixed"):
        raise RuntimeError(f"run {spec.index} broke")
    return spec.index * 10


def test_a_failed_run_loses_no_finished_run_and_a_rerun_resumes(tmp_path):
    import pytest

    from sim_bench.studies.runner import RunsFailed

    journal = tmp_path / "x.runs.journal"
    specs = make_specs("t", 1, [{"fail": i == 2} for i in range(5)])
    with pytest.raises(RunsFailed, match=r"1 run\(s\) failed \(run 2: RuntimeError: run 2 broke\).*journal"):
        run_specs(_flaky, specs, jobs=1, label="t", progress=False, journal=journal)
    assert journal.exists() and journal.stat().st_size > 0
    calls = []

    def counting(spec):
        calls.append(spec.index)
        return spec.index * 10

    # the rerun computes only the run that failed; the other four come from the journal
    got = run_specs(counting, specs, jobs=1, label="t", progress=False, journal=journal)
    assert got == [0, 10, 20, 30, 40] and calls == [2]
    assert not journal.exists()      # complete: nothing left to resume


def _tuple(spec):
    return spec.index, [spec.seed]


def test_the_runs_journal_is_the_campaign_journal_with_the_code_in_its_header(tmp_path):
    from sim_bench.campaign import code_fingerprint, read_header, read_outcomes
    from sim_bench.studies.runner import RunsFailed, task_key

    journal = tmp_path / "t.runs.jsonl"
    specs = make_specs("t", 1, [{"fail": i == 1} for i in range(3)])
    try:
        run_specs(_flaky, specs, jobs=2, label="t", progress=False, journal=journal)
    except RunsFailed as exc:
        assert exc.failures == {1: "RuntimeError: run 1 broke"}
    else:
        raise AssertionError("a run that raises must fail the experiment")
    head = read_header(journal)
    assert head["campaign"] == "t" and head["fingerprint"] == code_fingerprint() and head["commit"]
    rows = read_outcomes(journal)
    # the failed run is an error row with its traceback; the others are ok rows, on 2 processes too
    assert rows[task_key(specs[1])].status == "error"
    assert "RuntimeError: run 1 broke" in rows[task_key(specs[1])].traceback
    assert [rows[task_key(s)].row for s in (specs[0], specs[2])] == [0, 20]


def test_a_runs_journal_of_other_code_is_refused_unless_asked(tmp_path):
    import json

    import pytest

    from sim_bench.campaign import CampaignError
    from sim_bench.studies.runner import RunsFailed

    journal = tmp_path / "t.runs.jsonl"
    specs = make_specs("t", 1, [{"fail": i == 0} for i in range(2)])
    with pytest.raises(RunsFailed):
        run_specs(_flaky, specs, jobs=1, label="t", progress=False, journal=journal)
    lines = journal.read_text().splitlines()
    head = json.loads(lines[0])
    head["fingerprint"] = "sha256:" + "0" * 64
    # as if another version of the code had written it (its session's start record too)
    text = "\n".join([json.dumps(head)] + [ln.replace(json.loads(lines[0])["fingerprint"], head["fingerprint"])
                                           for ln in lines[1:]]) + "\n"
    journal.write_text(text)
    fixed = [type(s)(s.index, s.seed, s.params) for s in specs]
    with pytest.raises(CampaignError, match="other code"):
        run_specs(_flaky, fixed, jobs=1, label="t", progress=False, journal=journal)
    with pytest.raises(RunsFailed):       # resumed as asked: run 0 is run again (and fails again)
        run_specs(_flaky, fixed, jobs=1, label="t", progress=False, journal=journal, code_change="resume")


def test_results_come_back_as_the_journal_stores_them_with_or_without_a_journal(tmp_path):
    specs = make_specs("t", 3, [{} for _ in range(3)])
    fresh = run_specs(_tuple, specs, jobs=1, label="t", progress=False)
    kept = run_specs(_tuple, specs, jobs=2, label="t", progress=False, journal=tmp_path / "t.runs.jsonl")
    assert fresh == kept == [[i, [s.seed]] for i, s in enumerate(specs)]
    assert not (tmp_path / "t.runs.jsonl").exists()


def test_a_real_time_experiment_is_refused_on_dask():
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "eeec.cli", "experiment", "type3a", "--realtime", "--dask", "local:2"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "--realtime --dask" in p.stderr, p.stderr
