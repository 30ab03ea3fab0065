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
