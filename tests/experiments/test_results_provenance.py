"""results.md's provenance (issue 22 part 5): the experiments' runs are this code's (rows of other
code resumed into a journal are refused, naming both) and the page names that code."""
from __future__ import annotations

import pytest

from sim_bench.campaign import CampaignError
from sim_bench.campaign.provenance import current, parse_head
from sim_bench.studies.common import Context, Outcome
from sim_bench.studies.publish import write_index, write_report
from sim_bench.studies.runner import make_specs, run_specs

FAKE = "sha256:" + "56" * 32


def _square(spec):
    return spec.params["x"] ** 2


def test_an_experiment_resumed_over_other_codes_runs_is_refused_naming_both(tmp_path, monkeypatch):
    journal = tmp_path / "t.runs.jsonl"
    specs = make_specs("t", 1, [{"x": x} for x in range(3)])
    with monkeypatch.context() as m:
        m.setattr("sim_bench.campaign.runner.code_fingerprint", lambda: FAKE)
        assert run_specs(_square, specs[:2], jobs=1, label="t", progress=False, journal=journal) == [0, 1]
    # the journal is gone once every run finished; keep one of other code to resume
    with monkeypatch.context() as m:
        m.setattr("sim_bench.campaign.runner.code_fingerprint", lambda: FAKE)
        with pytest.raises(KeyboardInterrupt):
            run_specs(_interrupt_at_2, specs, jobs=1, label="t", progress=False, journal=journal)
    with pytest.raises(CampaignError, match=r"experiment t .*rows of different code on one page: 2 rows at commit "
                                            r".*sha256:5656565656565656.* and 1 rows"):
        run_specs(_square, specs, jobs=1, label="t", progress=False, journal=journal, code_change="resume")
    assert journal.exists()          # the rows are kept, not deleted with the refusal


def _interrupt_at_2(spec):
    if spec.params["x"] == 2:
        raise KeyboardInterrupt
    return spec.params["x"] ** 2


def test_the_results_page_names_this_code(tmp_path):
    out = tmp_path / "docs" / "results"
    o = Outcome("type1", "Type 1", lambda prefix: "text", headline={}, wall_s=1.0, highlights=[])
    write_report(o, Context(out=out / o.name, jobs=1))
    _, page = write_index([o], out, "eeec experiment all --out docs/results --seed 1", 1.0, 1)
    named = parse_head(page.read_text())
    here = current()
    assert named is not None and named.commit == here.commit and here.fingerprint.startswith(named.fingerprint)
