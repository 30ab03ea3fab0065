"""reliability.md's provenance (issue 22 part 5): the page and runs.csv.gz name the commit and code
fingerprint of the campaign's rows and HIL probes; rows or probes of other code never join them."""
from __future__ import annotations

import gzip

import pytest

from sim_bench.campaign.provenance import ProvenanceError, current, parse_head
from sim_bench.studies import faults as F
from sim_bench.studies.faults_report import write_page

pytestmark = pytest.mark.timeout(300)

FAKE = "sha256:" + "cd" * 32


def _tasks(seeds):
    spec = next(s for s in F.CAMPAIGN if s.kind == "close_thalamus")
    return F.tasks_for(seeds, ["stationary_hazard_10m"], [spec])


def test_the_page_and_its_data_name_the_rows_code_and_other_code_is_refused(tmp_path, monkeypatch):
    out = tmp_path / "runs"
    rows = F.run_campaign(_tasks([1]), out, jobs=1)
    page = tmp_path / "docs" / "reliability.md"
    write_page(rows, [], "eeec faults --test", [1], page, out / "runs.jsonl")
    here = current()
    named = parse_head(page.read_text())
    assert named is not None and named.commit == here.commit and here.fingerprint.startswith(named.fingerprint)
    data = gzip.open(tmp_path / "docs" / "reliability" / "runs.csv.gz", "rt").read().splitlines()
    assert data[:2] == [f"# commit={here.commit}", f"# fingerprint={here.fingerprint}"]
    # seed 2 by other code, resumed into the same journal: the page of both is refused, naming both
    monkeypatch.setattr("sim_bench.campaign.runner.code_fingerprint", lambda: FAKE)
    rows = F.run_campaign(_tasks([1, 2]), out, jobs=1, code_change="resume")
    with pytest.raises(ProvenanceError, match=r"reliability.md: rows of different code on one page: .*"
                                              r"sha256:cdcdcdcdcdcdcdcd"):
        write_page(rows, [], "eeec faults --test", [1, 2], page, out / "runs.jsonl")


def test_a_hil_probe_kept_from_other_code_is_run_again(tmp_path, monkeypatch):
    ran = []

    def probe(role, seed):
        ran.append((role, seed))
        return {"role": role, "seed": seed, "ok": True}

    monkeypatch.setattr(F, "hil_garbage_probe", probe)
    (tmp_path / "hil_probes.json").write_text('[{"role": "motor", "seed": 1, "ok": false, "commit": "old", '
                                             f'"fingerprint": "{FAKE}"}}]')
    probes = F.hil_probes(tmp_path, 1)
    assert ran == [("motor", 1), ("thalamus", 1)]
    assert all(p["ok"] and p["fingerprint"] == current().fingerprint for p in probes)
    ran.clear()
    assert F.hil_probes(tmp_path, 1) == probes and ran == []      # this code's probes are kept
