"""The files of one `eeec sumo` run: summary.json, the trajectories (CSV, gzip) and, on a ring,
its time-space plot."""
from __future__ import annotations

import csv
import gzip
import json
from pathlib import Path

import numpy as np

from .report import _timespace

__all__ = ["write_run"]


def write_run(out: Path, res, plots: bool) -> None:
    """Writes run `res` (a cosim.RunResult) under `out`; `plots`: the time-space plot too."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(res.summary, indent=1, default=float) + "\n")
    tr = res.traj
    if tr:
        with gzip.open(out / "trajectories.csv.gz", "wt", newline="") as fh:
            wr = csv.writer(fh)
            wr.writerow(["t_s", "vehicle", "pos_m", "speed_mps", "fear_intensity", "fear_level"])
            for k in range(len(tr["t"])):
                f = tr["fear"][k]
                wr.writerow([f"{tr['t'][k]:.2f}", res.names[int(tr["vid"][k])], f"{tr['pos_m'][k]:.3f}",
                             f"{tr['speed'][k]:.3f}", "" if f != f else f"{f:.4f}",
                             "" if tr["level"][k] < 0 else int(tr["level"][k])])
        if plots and res.summary.get("ring_length_m"):
            npz = out / "traj.npz"
            np.savez_compressed(npz, **tr)
            _timespace(npz, f"{res.summary['scenario']}: {res.summary['controller']} "
                       f"{100 * res.summary['penetration']:.0f} %", out / "timespace.png",
                       res.summary["ring_length_m"], max(float(np.max(tr["speed"])), 0.1))
            npz.unlink()
