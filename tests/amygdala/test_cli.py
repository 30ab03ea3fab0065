"""`eeec approach`: the built-in approach scenario from the command line."""
from __future__ import annotations

import re

import pytest

from eeec.cli import main


def _rows(out: str):
    return [line.split() for line in out.splitlines() if re.match(r"^\s*\d+\.\d\d\s", line)]


def _level_and_rule(row):
    words = [w for w in row[4:] if w != "brake"]
    return " ".join(words[:-1]), int(words[-1])


def test_default_approach_prints_the_table_and_stops(capsys):
    assert main(["approach"]) == 0
    out = capsys.readouterr().out
    assert "from 12 m at 2 m/s" in out
    assert out.splitlines()[1].split() == ["t_s", "gap_m", "v_mps", "fear", "level", "rule"]
    rows = _rows(out)
    assert rows[0][:3] == ["0.00", "12.00", "2.00"]
    order = list(dict.fromkeys(_level_and_rule(r) for r in rows))
    assert order[:4] == [("Very Low", 1), ("Low", 1), ("Medium", 2), ("High", 3)]
    assert any(r[-1] == "brake" for r in rows)
    assert re.search(r"# stopped \d+\.\d\d m before the hazard", out)


def test_speed_and_start_options(capsys):
    assert main(["approach", "--speed", "3", "--from", "8", "--every", "0"]) == 0
    out = capsys.readouterr().out
    rows = _rows(out)
    assert rows[0][:3] == ["0.00", "8.00", "3.00"]
    assert len(rows) > 60   # every tick printed


def test_collision_exits_1(capsys):
    assert main(["approach", "--speed", "3", "--from", "0.5", "--brake-decel", "0.5"]) == 1
    assert "COLLISION" in capsys.readouterr().out


def test_bad_config_is_a_clear_error_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[levels]\nboundaries = [0.2, 0.6, 0.5, 0.9]\n")
    assert main(["approach", "--config", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "invalid config" in err and "levels.boundaries[2] = 0.5: boundaries must increase" in err
    assert main(["approach", "--config", str(tmp_path / "nope.toml")]) == 2
    assert "nope.toml: no such file" in capsys.readouterr().err


def test_bad_model_is_a_clear_error_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "model.toml"
    bad.write_text("format_version = 1\n")
    assert main(["approach", "--model", str(bad)]) == 2
    assert "invalid fuzzy model" in capsys.readouterr().err


def _stop_gap(capsys, argv):
    assert main(["approach", *argv]) == 0
    return float(re.search(r"# stopped (\d+\.\d\d) m", capsys.readouterr().out).group(1))


def test_config_file_is_used(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[levels]\nboundaries = [0.1, 0.2, 0.3, 0.9]\n")   # High fear much earlier
    assert _stop_gap(capsys, ["--config", str(cfg)]) > _stop_gap(capsys, []) + 0.3


@pytest.mark.parametrize("argv", [["--speed", "-1"], ["--from", "0"], ["--backend", "matlab"], ["--hz", "x"]])
def test_bad_options_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["approach", *argv])
    assert exc.value.code == 2
