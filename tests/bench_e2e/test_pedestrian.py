"""Paper 6 C: a pedestrian steps out in front of the prototype (emulated boards, virtual time)."""
from __future__ import annotations

import pytest

pytestmark = pytest.mark.slow
BRAKE_MODES = ("brake", "emergency_stop")


def sonar_cycle_s(rows) -> float:
    """One sonar cycle: the median time between fresh front pings (front, left, right in turn)."""
    ts = [r["t_s"] for r in rows if r.get("front_fresh")]
    gaps = sorted(b - a for a, b in zip(ts, ts[1:]))
    assert gaps, "no fresh front pings logged"
    return gaps[len(gaps) // 2]


def check_pedestrian_run(run) -> None:
    assert not run.summary["collision"], run.describe()
    from sim_bench.world import PRE_DRIVE_CHECK_M

    # the operator's pre-drive check board (sim_bench/world.py) can still be the front's last
    # reading in the first rows: it is not the pedestrian
    rows = [r for r in run.rows
            if not (r["front_status"] == "ok" and abs(r["front_m"] - PRE_DRIVE_CHECK_M) < 0.015)]
    # the first frame that sees the pedestrian: nothing ahead before it
    first = next((i for i, r in enumerate(rows) if r["front_status"] == "ok"), None)
    assert first is not None and first > 0, "the pedestrian was never seen\n" + run.describe()
    assert all(r["front_status"] != "ok" for r in rows[:first])
    brake = next((i for i in range(first, len(rows)) if rows[i]["mode"] in BRAKE_MODES), None)
    assert brake is not None, "no brake command after the pedestrian appeared\n" + run.describe()
    cycle = sonar_cycle_s(rows)
    assert rows[brake]["t_s"] - rows[first]["t_s"] <= cycle + 0.02, \
        (rows[first]["t_s"], rows[brake]["t_s"], cycle, run.describe())
    # and the vehicle stops short of it
    end = run.truth[-1]
    assert end.ego_speed_mps < 0.05 and end.gap_m is not None and end.gap_m > 0.1, run.describe()


def test_brake_within_one_sonar_cycle_and_stop_short(bench_run):
    check_pedestrian_run(bench_run("pedestrian", seed=1, duration=12.0))
