"""The traffic study behind docs/traffic.md: every scenario x penetration x V2V x seed, on N workers.

The runs are tasks of the campaign runner (sim_bench.campaign): rows go to its journal
`runs.jsonl` as they finish (an interrupted study resumes: finished rows are kept and not run
again; a failed run is a row with its error, run again on resume), ring trajectories of seed 1
to `traj/*.npz` for the time-space diagrams, and the Type 2 comparison to `type2.json`. The
trajectories are written by the worker into the study's folder, so the study runs on local
processes (--jobs), not on remote Dask workers.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
from sim_bench.campaign import Processes, Task as CampaignTask, provenance, run_tasks

from .cosim import RunOptions, run
from .expression import ChannelParams
from .scenarios import load_scenario

__all__ = ["Task", "plan", "run_suite", "TRAFFIC_SCENARIOS", "PLATOON_CONTROLLERS"]

TRAFFIC_SCENARIOS = ("ring", "ring_idm", "highway", "ring_proto")
PLATOON_CONTROLLERS = ("eeec", "eeec+v2v", "idm", "acc", "sumo:ACC", "sumo:CACC")


@dataclass(frozen=True)
class Task:
    scenario: str
    controller: str          # "eeec+v2v" = EEEC with fear expression on
    penetration: float
    seed: int
    record: bool = False

    @property
    def key(self) -> str:
        return f"{self.scenario}|{self.controller}|{self.penetration:g}|{self.seed}"


def plan(seeds: int | None = None, scenarios: tuple[str, ...] = TRAFFIC_SCENARIOS + ("platoon",)) -> list[Task]:
    tasks: list[Task] = []
    for name in scenarios:
        sc = load_scenario(name)
        n = seeds or sc.seeds
        if sc.kind == "platoon":
            for c in PLATOON_CONTROLLERS:
                tasks += [Task(name, c, 1.0, s) for s in range(1, n + 1)]
            continue
        for p in sc.penetrations:
            for ctl in (("eeec", "eeec+v2v") if p > 0 else ("eeec",)):
                # time-space diagrams: seed 1 of the ring at 0, 50 and 100 %, and 50 % with expression
                shown = sc.kind == "ring" and (p in (0.0, 1.0) and ctl == "eeec" or p == 0.5)
                tasks += [Task(name, ctl, p, s, record=shown and s == 1) for s in range(1, n + 1)]
    return tasks


def _one(args: tuple[Task, float | None, str]) -> dict[str, Any]:
    task, duration, traj_dir = args
    sc = load_scenario(task.scenario)
    ctl, v2v = task.controller, False
    if ctl.endswith("+v2v"):
        ctl, v2v = ctl[:-4], True
    t0 = time.perf_counter()
    # a run that raises is the campaign runner's error row, not the end of the study
    r = run(sc, RunOptions(controller=ctl, penetration=task.penetration, seed=task.seed,
                           v2v=ChannelParams.from_dict({**sc.v2v, "enabled": v2v}),
                           duration_s=duration, record=task.record, record_every=5))
    row = dict(r.summary)
    row.update(key=task.key, scenario=task.scenario, controller=task.controller, wall_s=time.perf_counter() - t0)
    if task.record and r.traj:
        path = Path(traj_dir) / f"{task.scenario}_{task.controller}_p{task.penetration:g}.npz"
        kinds = np.array([1 if n.startswith("e") else 0 for n in r.names])
        np.savez_compressed(path, kind=kinds, **{k: v.astype(np.float32) for k, v in r.traj.items()})
        row["traj"] = path.name
    return row


def run_suite(out: Path, tasks: list[Task], jobs: int = 1, duration: float | None = None,
              progress: Callable[[int, int], None] | None = None, progress_label: str | None = None,
              code_change: str = "refuse") -> list[dict[str, Any]]:
    """Runs the tasks the journal `out/runs.jsonl` does not hold yet on `jobs` local processes; returns
    every task's row in task order (a failed run: its key, its task's fields and "error")."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "traj").mkdir(exist_ok=True)
    jobs_list = [CampaignTask(t.key, _one, ((t, duration, str(out / "traj")),)) for t in tasks]

    def each(outcome, done: int, todo: int) -> None:
        if progress is not None:
            progress(done, todo)

    # workers from a fork server, as before the campaign runner: the parent may hold SUMO's libraries
    pool = Processes(jobs, start="forkserver" if os.name == "posix" else "spawn") if jobs > 1 else None
    res = run_tasks(jobs_list, out / "runs.jsonl", "traffic", {"duration_s": duration}, jobs=jobs, executor=pool,
                    on_outcome=each, progress=progress_label, code_change=code_change)
    by_key = {t.key: t for t in tasks}
    rows = [o.row if o.ok else {"key": o.key, "error": o.error, **by_key[o.key].__dict__} for o in res.outcomes]
    if res.interrupted:
        raise KeyboardInterrupt
    return rows


def rows_provenance(out: Path, tasks: list[Task], t2: dict[str, Any] | None = None) -> provenance.Provenance:
    """The one code the tasks' rows (each from its session of the journal `out/runs.jsonl`) and the
    kept Type 2 study come from; ProvenanceError naming both versions when they differ."""
    of_row = provenance.row_provenance(out / "runs.jsonl")
    where = str(out / "runs.jsonl")
    provs = [of_row[t.key] for t in tasks if t.key in of_row]
    if t2:
        provs.append(provenance.from_meta(t2, out / "type2.json"))
    return provenance.single(provs, where)
