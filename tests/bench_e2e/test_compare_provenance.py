"""The comparison pages' provenance (issue 22 part 5): runs.csv and the page name the commit and the
code fingerprint of their rows; rows of two versions of the code never make one page."""
from __future__ import annotations

import dataclasses

import pytest

from sim_bench.campaign import code_fingerprint, commit
from sim_bench.campaign.provenance import Provenance, ProvenanceError, parse_head
from sim_bench.studies.compare import CompareError, load_result, load_suite, run_compare
from sim_bench.studies.compare_report import write_report

pytestmark = pytest.mark.timeout(300)

FAKE = "sha256:" + "ab" * 32


def _suite(seeds):
    return load_suite().narrowed(controllers=["idm"], scenarios=["ccrs"], sonar=["nominal"], seeds=seeds)


def test_the_rows_and_the_page_name_the_commit_and_fingerprint_they_come_from(tmp_path):
    res = run_compare(_suite([1]), tmp_path / "a", jobs=1)
    here = Provenance(commit(), code_fingerprint())
    assert res.provenance == here
    csv_head = (tmp_path / "a" / "runs.csv").read_text().splitlines()[:6]
    assert f"# commit={here.commit}" in csv_head and f"# fingerprint={here.fingerprint}" in csv_head
    assert load_result(tmp_path / "a").provenance == here
    page = write_report(res, tmp_path / "a.md").read_text()
    named = parse_head(page)
    assert named is not None and named.commit == here.commit and here.fingerprint.startswith(named.fingerprint)


def test_a_page_refuses_an_also_of_other_code_naming_both(tmp_path):
    res = run_compare(_suite([1]), tmp_path / "a", jobs=1)
    other = dataclasses.replace(res, provenance=Provenance("0123456789ab", FAKE))
    with pytest.raises(ProvenanceError) as err:
        write_report(res, tmp_path / "a.md", also=[other])
    msg = str(err.value)
    assert "rows of different code on one page" in msg and "commit 0123456789ab" in msg
    assert f"commit {res.provenance.commit}" in msg


def test_rows_of_a_journal_resumed_with_other_code_are_refused_before_runs_csv(tmp_path, monkeypatch):
    run_compare(_suite([1]), tmp_path, jobs=1)
    monkeypatch.setattr("sim_bench.campaign.runner.code_fingerprint", lambda: FAKE)
    before = (tmp_path / "runs.csv").read_text()
    with pytest.raises(CompareError, match=r"runs.csv: rows of different code on one page: 1 rows at commit .* "
                                           r"and 1 rows at commit .*sha256:abababababababab"):
        run_compare(_suite([1, 2]), tmp_path, jobs=1, code_change="resume")
    assert (tmp_path / "runs.csv").read_text() == before


def test_rows_that_name_no_code_are_refused_as_an_also(tmp_path):
    (tmp_path / "runs.csv").write_text("# suite=comparison\nscenario,seed\n")
    with pytest.raises(CompareError, match="names no commit and code fingerprint"):
        load_result(tmp_path)


def test_the_page_is_titled_by_its_suite_and_shows_standing_collisions_apart(tmp_path):
    res = run_compare(_suite([1]), tmp_path / "a", jobs=1)
    standing = [dict(r, collision=1, impact_speed_mps=0.01) for r in res.rows]
    page = write_report(dataclasses.replace(res, rows=standing), tmp_path / "a.md").read_text()
    assert page.startswith(f"# {res.suite.title}\n")
    assert "## Collisions with the ego standing still" in page and "| `idm` | nominal | 1 | 1 | 0 |" in page
    assert "## Collisions with the ego standing still" not in write_report(res, tmp_path / "b.md").read_text()
