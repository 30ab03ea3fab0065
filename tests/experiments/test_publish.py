"""The index and the results page: every experiment, relative links, the discrepancies."""
from __future__ import annotations

from eeec.experiments.common import Context, Outcome
from eeec.experiments.publish import COMMIT_LIMIT_BYTES, write_index, write_report
from eeec.experiments.report import image


def _outcome(name: str) -> Outcome:
    return Outcome(name, f"Title of {name}", lambda prefix: image(prefix, "plot.png", "a plot"),
                   headline={"answer": 42.0}, wall_s=1.5,
                   highlights=[(f"statistic of {name}", "1.00", "2.00")])


def test_results_page_links_into_the_results_folder(tmp_path):
    out = tmp_path / "docs" / "results"
    outcomes = [_outcome("type1"), _outcome("type2")]
    for o in outcomes:
        write_report(o, Context(out=out / o.name, jobs=2))
    (out / "type2" / "ticks.csv").write_bytes(b"x" * (COMMIT_LIMIT_BYTES + 1))
    index, page = write_index(outcomes, out, "eeec experiment all --out docs/results --seed 1", 3.0, 2)
    assert page == tmp_path / "docs" / "results.md"
    text = page.read_text()
    assert "![a plot](results/type1/plot.png)" in text and "![a plot](results/type2/plot.png)" in text
    assert "eeec experiment all --out docs/results --seed 1" in text
    for needle in ("Table 1 vs Table 2", "\"ms\" timelines", "Tables 11-13 vs the NetLogo world",
                   "Under-specified parameters"):
        assert needle in text
    assert "[type1/report.md](type1/report.md)" in index.read_text()
    assert (out / "type1" / "report.md").read_text().count("![a plot](plot.png)") == 1
    assert (out / ".gitignore").read_text().splitlines()[1:] == ["type2/ticks.csv"]
    assert "`results/type2/ticks.csv`" in text
    assert "| type2 | statistic of type2 | 1.00 | 2.00 |" in text
