"""The mutation page: scores per module, equivalent survivors left out of the second score,
unclassified survivors flagged."""
from __future__ import annotations

from sim_bench.mutation import report


def _rec(path, status, line_text="x", original="<", replacement="<="):
    return {"path": path, "status": status, "line": 1, "operator": "rel_boundary", "original": original,
            "replacement": replacement, "mutated_line": line_text}


def test_scores_and_survivor_reasons():
    ramp = "firmware/lib/eeec_logic/src/ramp.cpp"
    other = "firmware/lib/eeec_logic/src/failsafe.cpp"
    recs = [_rec(ramp, "killed")] * 8 + [_rec(ramp, "timeout"), _rec(ramp, "invalid"),
                                         _rec(ramp, "survived", "if (tmag >= mag) {", ">", ">="),
                                         _rec(other, "survived", "streak_ = 1;", "0", "1")]
    assert report.score(recs) == (9, 2, 1, 9 / 11)
    res = {"commit": "abc", "when": "now", "seconds": 1.0, "jobs": 1, "tool": "t", "tests": "s", "mutants": recs}
    page = report.render(res, None)
    assert "| `firmware/lib/eeec_logic/src/ramp.cpp` | 9 | 1 | 1 | 1 | 90.0% | 100.0% |" in page
    assert "equivalent: at tmag == mag both branches give tmag" in page      # from survivors.toml
    assert "**not classified: a missing test?**" in page                      # failsafe's survivor
    assert "## Daemon (Python, mutmut)\n\nNot run." in page


def test_cpp_survivors_rerun_keeps_the_killed_and_takes_only_matching_survivors(tmp_path, monkeypatch):
    from sim_bench.mutation import cpp_run, runs
    src = cpp_run.LOGIC_SRC / "ramp.cpp"
    ms = cpp_run.list_mutants([src])
    text = src.read_text()
    rec = lambda m, status: {"id": m.id, "path": m.path, "status": status, "mutated_line": m.mutated_line(text)}
    old = {"commit": "abc", "when": "w", "tool": "t", "tests": "s", "jobs": 1, "seconds": 1.0,
           "mutants": [rec(ms[0], "killed"), rec(ms[1], "survived"), dict(rec(ms[2], "survived"), mutated_line="x")]}
    monkeypatch.setattr(runs, "load", lambda name: old)
    ran = []

    def fake_run(selected, jobs=1, progress=None):
        ran.extend(selected)
        return [cpp_run.Result(m, "killed", m.mutated_line(text), 0.1) for m in selected]

    monkeypatch.setattr(cpp_run, "run", fake_run)
    res = runs.rerun_cpp_survivors(1)
    assert [m.id for m in ran] == [ms[1].id]             # the changed one (mutated_line) is not re-run
    assert [m["status"] for m in res["mutants"]] == ["killed", "killed", "survived"]
    assert res["commit"].startswith("abc (its survivors re-run at ")


def test_the_headline_score_leaves_out_only_the_equivalent_survivors():
    ramp = "firmware/lib/eeec_logic/src/ramp.cpp"
    recs = ([_rec(ramp, "killed")] * 8 + [_rec(ramp, "survived", "if (tmag >= mag) {", ">", ">="),
                                          _rec(ramp, "survived", "unexplained", ">", ">="),
                                          _rec(ramp, "not_checked")])
    line = report.headline(recs, "cpp", report._reasons())
    assert line.startswith("**Score 88.9%** = 8 killed / (10 run - 1 equivalent) (**misses** the 90% goal)")
    assert "raw 80.0% = 8 / 10" in line and "1 mutants not run" in line


def test_the_page_names_the_one_code_of_its_results_and_refuses_two(tmp_path, monkeypatch):
    """Issue 22 part 5: the page's head names the commit and fingerprint (the safety code and the
    tests) of both runs; results of two versions, or a partial run at other code, make no page."""
    import pytest

    from sim_bench.campaign.provenance import ProvenanceError, parse_head
    from sim_bench.mutation import runs

    fp = "sha256:" + "12" * 32
    res = lambda commit, fingerprint: {"commit": commit, "when": "now", "seconds": 1.0, "jobs": 1, "tool": "t",
                                       "tests": "s", "mutants": [], "fingerprint": fingerprint}
    store = {"cpp": res("abc", fp), "py": res("abc", fp)}
    monkeypatch.setattr(runs, "load", lambda name: store[name])
    doc = tmp_path / "safety-mutation.md"
    runs.write_report(doc)
    named = parse_head(doc.read_text())
    assert named is not None and named.commit == "abc" and fp.startswith(named.fingerprint)
    store["py"] = res("def", "sha256:" + "34" * 32)
    with pytest.raises(ProvenanceError, match=r"rows of different code on one page \(build/mutation/cpp.json: "
                                              r"commit abc .* build/mutation/py.json: commit def"):
        runs.write_report(doc)
    # a survivors' re-run at other code mixes two versions in one file
    assert runs._joined(store["cpp"], "sha256:" + "34" * 32) == runs.MIXED
    assert runs._joined(store["cpp"], fp) == fp
    store["py"] = res("abc (its survivors re-run at def)", runs.MIXED)
    with pytest.raises(ProvenanceError, match="py.json mixes results of two versions of the code"):
        runs.write_report(doc)
    store["py"] = {k: v for k, v in res("abc", fp).items() if k != "fingerprint"}
    with pytest.raises(ProvenanceError, match="py.json names no code fingerprint"):
        runs.write_report(doc)
