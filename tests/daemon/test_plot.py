"""`eeec plot`: a run log becomes the paper's figure kinds as PNG files."""
from __future__ import annotations

import struct

from eeec.cli import main as eeec_main
from eeec.runlog import RunLogWriter

NAMES = {"fear.png", "distance.png", "speed.png", "accel.png", "rule.png", "overview.png"}


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def make_log(path, n=120):
    with RunLogWriter(path, meta={"level_boundaries": "0.17,0.375,0.62,0.83"}) as log:
        for i in range(n):
            gap = 10.0 - 0.07 * i
            fear = min(0.95, max(0.0, (10.0 - gap) / 8.0))
            level = sum(fear >= b for b in (0.17, 0.375, 0.62, 0.83))
            log.tick({"host_time_s": i * 0.06, "tick": i, "front_m": gap, "front_status": "ok",
                      "ego_speed_mps": max(0.0, 2.0 - 0.02 * i), "target_speed_mps": 2.0,
                      "target_accel_mps2": 0.05 if level < 2 else -3.0, "brake_permille": 1000 if level >= 3 else 0,
                      "fear_intensity": fear, "level": level, "rule": 3 if level >= 3 else (2 if level == 2 else 1),
                      "learned_mode": 1 if 60 <= i < 80 else 0, "mode": "drive"})
            if i == 50:
                log.event(i * 0.06, "reconnect", "thalamus")


def test_plot_writes_every_figure(tmp_path, capsys):
    log = tmp_path / "run.csv"
    make_log(log)
    assert eeec_main(["plot", str(log), "--out", str(tmp_path / "figs")]) == 0
    written = {p.name for p in (tmp_path / "figs").iterdir()}
    assert written == NAMES
    for name in NAMES:
        w, h = png_size(tmp_path / "figs" / name)
        assert w > 400 and h > 200
    assert len(capsys.readouterr().out.splitlines()) == len(NAMES)


def test_plot_refuses_a_file_that_is_not_a_run_log(tmp_path, capsys):
    bad = tmp_path / "x.csv"
    bad.write_text("a,b\n")
    assert eeec_main(["plot", str(bad)]) == 2
    assert "not an eeec-runlog" in capsys.readouterr().err
