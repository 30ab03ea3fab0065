"""Definitions every page uses alike (issue 22 part 6): one place, so two pages cannot count one
thing two ways.

Collisions with the ego standing still. A collision counts as one on every page, whatever the
ego's speed; those where the ego stood still (the World's impact speed, the ego's speed towards
the object at first contact, below STANDSTILL_MPS: a walker walked into it, or it was run into)
are shown apart beside the count, never dropped from it.

The pedestrian setups. "6 C over 1,000 seeds" is run two ways: the comparison suites run the
shipped `pedestrian` scenario (the ego starts from rest), Type 3 C runs its variant (the ego
already near cruise speed, as the paper's AV "keeps its maximum speed"). `setup_of` names a
setup by what it is, from the scenario file and the run length, so each page says which it shows.
"""
from __future__ import annotations

from typing import Any, Iterable, Sequence

from sim_bench.campaign.markdown import table
from sim_bench.scenario import load_scenario

# Below this impact speed the ego stood still (m/s): 5 cm/s is 0.18 km/h, under any creep a
# controller commands and above the World's residual speed after a stop (a stop ends at 0)
STANDSTILL_MPS = 0.05


def struck_standing(row: dict[str, Any]) -> bool:
    """Whether a run's collision came with the ego standing still (a row without a collision: False)."""
    if not row.get("collision"):
        return False
    v = row.get("impact_speed_mps")
    return v is not None and v != "" and float(v) < STANDSTILL_MPS


def split(rows: Iterable[dict[str, Any]]) -> tuple[int, int]:
    """(collisions, of them with the ego standing still) of these rows' ok runs."""
    hit = [r for r in rows if r.get("status", "ok") == "ok" and r.get("collision")]
    return len(hit), sum(1 for r in hit if struck_standing(r))


def standing_section(rows: Sequence[dict[str, Any]], controllers: Sequence[str], conditions: Sequence[str]) -> list[str]:
    """The pages' section of collisions with the ego standing still, per controller and sonar
    condition: counted in the collisions above, shown apart here. Empty when there are none."""
    body = []
    for c in controllers:
        for cond in conditions:
            n, standing = split(r for r in rows if r.get("controller") == c and r.get("sonar") == cond)
            if standing:
                body.append([f"`{c}`", cond, n, standing, n - standing])
    if not body:
        return []
    return ["## Collisions with the ego standing still\n",
            f"Counted in every collision count above, and shown apart here: a collision with an impact speed "
            f"below {STANDSTILL_MPS:g} m/s (the ego's speed towards the object at first contact) came with the ego "
            "standing still: the object walked or drove into it. The same definition on every page "
            "(`sim_bench/studies/definitions.py`).\n",
            table(["controller", "sonar", "collisions", "ego standing still", "ego moving"], body), ""]


def setup_of(scenario: str, duration_s: float | None) -> str:
    """A pedestrian setup named by what it is: how the ego starts and how long a run lasts."""
    sc = load_scenario(scenario)
    speeds = {round(float(sc.draw(seed)["ego_speed_mps"]), 3) for seed in (1, 2, 3)}
    if speeds == {0.0}:
        start = "the ego from rest"
    elif len(speeds) == 1:
        start = f"the ego from {speeds.pop():.2f} m/s"
    else:
        start = "the ego's start speed drawn per seed"
    length = duration_s if duration_s is not None else sc.duration_s
    return f"`{sc.name}`, {start}, {length:g} s runs"
