"""`eeec view RUN.csv` in a real browser: a bench run's log replayed with its truth, the time
slider, and logs that are damaged (truncated, another format version): the page says what is
wrong and shows what it can read."""
from __future__ import annotations

import shutil

import pytest

from .ui_util import eeec, free_port, screenshot, stop, wait_http

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def bench_run(tmp_path_factory):
    """A virtual-time run approaching a stationary hazard: run.csv, truth.csv, summary.json."""
    from sim_bench.bench import run_bench
    from sim_bench.bench_options import BenchOptions

    out = tmp_path_factory.mktemp("bench")
    run_bench(BenchOptions("stationary_hazard_10m", seed=1, duration_s=12.0, out_dir=out, plots=False))
    return out


def _serve(path, *extra):
    port = free_port()
    proc = eeec("view", str(path), "--ui", f"127.0.0.1:{port}", *extra)
    url = f"http://127.0.0.1:{port}/"
    wait_http(url + "api/info", proc=proc)
    return proc, url


def _slide_to(page, fraction: float) -> None:
    page.eval_on_selector("#slider", "(s, v) => { s.value = String(v); s.dispatchEvent(new Event('input')); }",
                          int(round(fraction * 1000)))


def test_replay_with_slider_and_truth(page, bench_run):
    from eeec.runlog import read_log

    log = read_log(bench_run / "run.csv")
    proc, url = _serve(bench_run / "run.csv")
    try:
        page.goto(url)
        page.wait_for_function("document.body.dataset.ready === 'replay'")
        assert page.is_hidden("#problems")          # a clean log: nothing to complain about
        assert page.is_visible("#truth-panel")
        # at the start: far from the hazard, Very Low; at the end, stopped before it with fear up
        _slide_to(page, 0.0)
        page.wait_for_function("document.getElementById('fear-tile').dataset.level !== '4'")
        levels = {}
        for frac in (0.0, 0.2, 0.4, 0.6, 0.8, 1.0):
            _slide_to(page, frac)
            levels[frac] = page.eval_on_selector("#fear-tile", "e => e.dataset.level")
        seen = {int(v) for v in levels.values() if v != ""}
        assert 0 in seen and max(seen) >= 2, levels        # the level changes along the approach
        # the slider's time and the panels agree with the log at that time
        _slide_to(page, 0.5)
        t = float(page.text_content("#slider-time").split("/")[0])
        ticks = [r for r in log.ticks if r["host_time_s"] <= t + 1e-9]
        expected = ticks[-1]
        assert page.text_content("#fear-level") == expected["level_name"]
        assert page.text_content("#fear-intensity") == f"{expected['fear_intensity']:.3f}"
        assert page.text_content("#daemon-state") == expected["daemon_state"]
        assert page.text_content("#link-thalamus-state") == "up"
        truth_gap = page.text_content("#truth-gap")
        assert truth_gap.endswith(" m") and float(truth_gap.split()[0]) > 0
        assert page.text_content("#truth-collided") == "no"
        screenshot(page, "replay")
    finally:
        stop(proc)


def test_truncated_log_is_shown_with_what_is_wrong(page, bench_run, tmp_path):
    text = (bench_run / "run.csv").read_text()
    cut = tmp_path / "run.csv"
    cut.write_text(text[: int(len(text) * 0.6) - 7])      # killed mid-row
    shutil.copy(bench_run / "truth.csv", tmp_path / "truth.csv")
    shutil.copy(bench_run / "summary.json", tmp_path / "summary.json")
    proc, url = _serve(cut)
    try:
        page.goto(url)
        page.wait_for_function("document.body.dataset.ready === 'replay'")
        assert page.is_visible("#problems")
        assert "cut off" in page.text_content("#problems")
        assert page.text_content("#fear-level") not in ("–", "")     # what it could read is shown
        screenshot(page, "replay-truncated")
    finally:
        _out, err = stop(proc)
    assert "cut off" in err          # ... and said on the command line too


def test_log_of_another_version_is_read_by_its_header(page, bench_run, tmp_path):
    lines = (bench_run / "run.csv").read_text().splitlines(keepends=True)
    lines[0] = "# eeec-runlog v2\n"
    header_i = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    lines[header_i] = lines[header_i].rstrip("\n") + ",future_column\n"
    for i in range(header_i + 1, len(lines)):
        lines[i] = lines[i].rstrip("\n") + ",42\n"
    newer = tmp_path / "run.csv"
    newer.write_text("".join(lines))
    proc, url = _serve(newer)
    try:
        page.goto(url)
        page.wait_for_function("document.body.dataset.ready === 'replay'")
        problems = page.text_content("#problems")
        assert "version 2" in problems and "newer" in problems and "future_column" in problems
        assert page.text_content("#fear-level") not in ("–", "")
    finally:
        _out, err = stop(proc)
    assert "version 2" in err


def test_a_file_that_is_not_a_run_log_is_refused_clearly(tmp_path):
    bad = tmp_path / "notes.csv"
    bad.write_text("a,b,c\n1,2,3\n")
    proc = eeec("view", str(bad), "--ui", f"127.0.0.1:{free_port()}")
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert "not an eeec-runlog file" in err and "host_time_s" in err and "Traceback" not in err
    proc = eeec("view", str(tmp_path / "missing.csv"))
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "no such file" in err


def _canvas_pixels(page) -> tuple[int, str]:
    """(pixels drawn on the situation canvas, a fingerprint of them)."""
    return tuple(page.evaluate("""() => {
        const c = document.getElementById('situation');
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let n = 0, h = 0;
        for (let i = 0; i < d.length; i += 4) {
            if (d[i + 3] > 0) { n++; h = (h * 31 + d[i] * 7 + d[i + 1] * 3 + d[i + 2]) % 1000000007; }
        }
        return [n, String(h)];
    }"""))


def test_the_situation_picture_is_drawn_and_moves_with_the_slider(page, bench_run, tmp_path):
    """The top-down picture (ego, sonar cones, object, stopping distance) fills its panel in the
    replay and follows the slider: another time, another picture, with the front gap of the log."""
    from eeec.runlog import read_log

    log = read_log(bench_run / "run.csv")
    proc, url = _serve(bench_run / "run.csv")
    try:
        page.goto(url)
        page.wait_for_function("document.body.dataset.ready === 'replay'")
        shots, pixels = {}, {}
        for frac in (0.25, 1.0):
            _slide_to(page, frac)
            t = float(page.text_content("#slider-time").split("/")[0])
            expected = [r for r in log.ticks if r["host_time_s"] <= t + 1e-9][-1]
            drawn = page.eval_on_selector("#situation", "c => c.dataset.front")
            assert drawn == ("" if expected["front_m"] is None else f"{expected['front_m']:.3f}"), (frac, drawn)
            shots[frac] = page.locator("#situation").screenshot(path=str(tmp_path / f"situation-{frac}.png"))
            pixels[frac] = _canvas_pixels(page)
            assert "stopping distance" in page.text_content("#situation-text")
        canvas_area = page.evaluate("() => { const c = document.getElementById('situation'); return c.width * c.height; }")
        assert all(n > canvas_area * 0.05 for n, _ in pixels.values()), pixels     # something is drawn
        assert pixels[0.25] != pixels[1.0] and shots[0.25] != shots[1.0]           # and it moved
        # the panel sits in the first row, beside the failsafe panel (the empty top-right before)
        box = page.locator(".situation-panel").bounding_box()
        fail = page.locator(".failsafe-panel").bounding_box()
        assert abs(box["y"] - fail["y"]) < 2 and box["x"] > fail["x"]
        screenshot(page, "situation")
    finally:
        stop(proc)


def test_replay_of_eeec_plus_shows_its_gap_law(page, tmp_path):
    """eeec-plus's run: the view names the term that governs, fear's T and b, the desired and guard gaps."""
    from sim_bench.bench import run_bench
    from sim_bench.bench_options import BenchOptions

    run_bench(BenchOptions("stationary_hazard_10m", seed=1, duration_s=12.0, out_dir=tmp_path, plots=False,
                           controller="eeec-plus"))
    proc, url = _serve(tmp_path / "run.csv")
    try:
        page.goto(url)
        page.wait_for_function("document.body.dataset.ready === 'replay'")
        seen = set()
        for frac in (0.05, 0.3, 0.5, 0.7, 0.95):
            _slide_to(page, frac)
            page.wait_for_function("document.getElementById('gap-law').textContent !== '–'")
            text = page.text_content("#gap-law")
            seen.add(text.split(" ")[0])
            assert "T " in text and "b " in text, text
        assert seen <= {"cruise", "follow", "brake", "guard"} and "follow" in seen | {"brake"}, seen
        _slide_to(page, 0.95)      # stopped before the hazard: both gaps are numbers
        gaps = page.text_content("#gap-law-gaps")
        assert gaps.count(" m") == 2, gaps
    finally:
        stop(proc)
