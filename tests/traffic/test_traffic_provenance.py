"""traffic.md's provenance (issue 22 part 5): its runs and its kept Type 2 study name one code."""
from __future__ import annotations

import json

import pytest

from sim_bench.campaign import Task as CampaignTask, run_tasks
from sim_bench.campaign.provenance import ProvenanceError, current, meta, parse_head
from sim_bench.traffic import type2
from sim_bench.traffic.report import write_report
from sim_bench.traffic.suite import Task, rows_provenance

FAKE = "sha256:" + "ef" * 32


def _journal(out, tasks):
    run_tasks([CampaignTask(t.key, dict, ([("key", t.key)],)) for t in tasks], out / "runs.jsonl", "traffic",
              {}, jobs=1)


def test_the_runs_and_type2_of_one_code_name_it_and_other_code_is_refused(tmp_path):
    tasks = [Task("ring", "eeec", 0.0, 1), Task("ring", "eeec", 1.0, 1)]
    _journal(tmp_path, tasks)
    here = current()
    assert rows_provenance(tmp_path, tasks) == here
    assert rows_provenance(tmp_path, tasks, {"compare": [], **meta(here)}) == here
    with pytest.raises(ProvenanceError, match=r"rows of different code on one page: 2 rows at commit .* and 1 rows "
                                              r"at commit old \(code fingerprint sha256:efefefefefefefef\)"):
        rows_provenance(tmp_path, tasks, {"compare": [], "commit": "old", "fingerprint": FAKE})
    with pytest.raises(ProvenanceError, match="type2.json: names no commit"):
        rows_provenance(tmp_path, tasks, {"compare": []})


def test_type2_kept_from_other_code_is_run_again(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(type2, "study", lambda *a, **k: calls.append(a) or {"compare": [], "closed_loop": []})
    path = tmp_path / "type2.json"
    path.write_text(json.dumps({"compare": ["old"], "closed_loop": [], "commit": "old", "fingerprint": FAKE}))
    t2 = type2.study_kept(path, 1, 1)
    assert len(calls) == 1 and t2["compare"] == [] and t2["fingerprint"] == current().fingerprint
    assert type2.study_kept(path, 1, 1) == t2 and len(calls) == 1        # this code's study is kept


def test_the_page_head_names_the_code(tmp_path):
    md = tmp_path / "traffic.md"
    write_report([], {}, md, tmp_path / "traffic", "eeec sumo --test", 1.0)
    named = parse_head(md.read_text())
    assert named is not None and current().fingerprint.startswith(named.fingerprint)
