"""How often a working front sonar reads the same millimetre ping after ping (issue 21: the frozen
reading rule, EEEC_FROZEN_PINGS / safety.frozen_reckon_pings).

The bench's sonar noise model (sim_bench.sonar.SonarParams: Gaussian, a constant part plus a part
proportional to the range, quantised to its resolution) feeds the thalamus's median of
`median_window` readings; the output is what the motor board and the daemon see. For a scene whose
true gap changes by `step_mm` per front ping (0: a leader at our speed, the worst case), this
counts runs of identical outputs.

    .venv/bin/python -m sim_bench.studies.repeated_readings [--pings 200000]
"""
from __future__ import annotations

import argparse

import numpy as np

from sim_bench.sonar import SonarParams


def run_lengths(gap_m: float, step_mm: float, pings: int, window: int, rng: np.random.Generator,
                p: SonarParams = SonarParams()) -> np.ndarray:
    """Lengths of the runs of identical filtered readings (mm)."""
    true = gap_m + step_mm / 1000.0 * np.arange(pings)
    raw = true + rng.standard_normal(pings) * (p.noise_sd_m + p.noise_rel * true)
    mm = np.round(raw / p.resolution_m) * p.resolution_m * 1000.0 if p.resolution_m > 0 else raw * 1000.0
    if window > 1:
        mm = np.median(np.lib.stride_tricks.sliding_window_view(mm, window), axis=1)
    change = np.flatnonzero(np.diff(mm) != 0)
    edges = np.concatenate(([-1], change, [len(mm) - 1]))
    return np.diff(edges)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pings", type=int, default=200_000)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    rng = np.random.default_rng(a.seed)
    print("| median window | true gap | gap change per ping | outputs repeating the one before | "
          "runs >= 3 | >= 4 | >= 6 | >= 8 | longest |")
    print("|---|---|---|---|---|---|---|---|---|")
    for window in (1, 3):
        for gap, step in ((1.0, 0.0), (3.0, 0.0), (1.0, -1.0), (2.0, -10.0)):
            r = run_lengths(gap, step, a.pings, window, rng)
            rep = float((r - 1).sum()) / a.pings
            print(f"| {window} | {gap:g} m | {step:g} mm | {rep:.1%} | {(r >= 3).sum()} | {(r >= 4).sum()} | "
                  f"{(r >= 6).sum()} | {(r >= 8).sum()} | {r.max()} |")
    print(f"(counts per {a.pings:,} pings)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
