"""Runs an experiment's independent runs as tasks of the campaign runner (sim_bench.campaign).

Every run gets its own seed derived from (base seed, experiment name, run index), never from
the worker that happens to execute it, and results come back in run-index order, so the output
does not depend on `--jobs` (or `--dask`). A run's result goes to the experiment's journal, the
campaign runner's JSONL with the commit and code fingerprint in its header, as it finishes: a
killed or failed experiment keeps what it had and the same command resumes from it (a journal
written by other code is refused). A run that raises is its error row; the others go on.
"""
from __future__ import annotations

import json
import pathlib
import tempfile
import zlib
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from sim_bench.campaign import CampaignError, Task, provenance, run_tasks


def derive_seed(base_seed: int, name: str, index: int) -> int:
    """A 32-bit seed for run `index` of experiment `name`; stable across platforms."""
    seq = np.random.SeedSequence([int(base_seed) & 0xFFFFFFFF,
                                  zlib.crc32(name.encode("utf-8")), int(index)])
    return int(seq.generate_state(1, dtype=np.uint32)[0])


@dataclass(frozen=True)
class RunSpec:
    """One run: its index within the experiment, its seed and its parameters."""

    index: int
    seed: int
    params: dict[str, Any]


def make_specs(name: str, base_seed: int, params: Sequence[dict[str, Any]]) -> list[RunSpec]:
    return [RunSpec(i, derive_seed(base_seed, name, i), dict(p)) for i, p in enumerate(params)]


class RunsFailed(RuntimeError):
    """Some runs raised; the others finished and are kept in the journal (a rerun resumes)."""

    def __init__(self, label: str, failures: dict[int, str], journal: pathlib.Path | None) -> None:
        self.failures = failures
        first = next(iter(failures.items()))
        kept = f"; the finished runs are kept in {journal}, a rerun resumes from them" if journal else ""
        super().__init__(f"{label}: {len(failures)} run(s) failed (run {first[0]}: {first[1]}){kept}")


def task_key(spec: RunSpec) -> str:
    """The run's key in the journal: its index, seed and parameters (changed parameters: another run)."""
    return json.dumps([spec.index, spec.seed, spec.params], sort_keys=True, default=str)


def run_specs(func: Callable[[RunSpec], Any], specs: Sequence[RunSpec], jobs: int,
              label: str, progress: bool = True, journal: pathlib.Path | None = None,
              dask: str | None = None, code_change: str = "refuse") -> list[Any]:
    """Calls `func(spec)` for every spec on `jobs` local processes (or the Dask cluster `dask`);
    returns the results in spec order, each as the journal stores it (JSON: a tuple reads back as
    a list, a numpy array as a list).

    `func` must be a module-level function (it is pickled to the workers). With a `journal`
    (a .jsonl campaign journal), a rerun with the same specs takes the finished runs from it and
    runs only the rest; the journal is deleted once every run has finished, as the results are
    then in the experiment's outputs. Without one, the runs go through a journal in a temporary
    folder. Once all are done, RunsFailed names the runs that raised (the finished ones stay in
    the journal; the rerun runs the failed ones again).
    """
    tasks = [Task(task_key(s), func, (s,)) for s in specs]
    if journal is None:
        with tempfile.TemporaryDirectory(prefix="eeec-runs-") as tmp:
            return _run(tasks, pathlib.Path(tmp) / "runs.jsonl", None, jobs, label, progress, dask, code_change)
    return _run(tasks, journal, journal, jobs, label, progress, dask, code_change)


def _run(tasks: list[Task], path: pathlib.Path, shown: pathlib.Path | None, jobs: int, label: str,
         progress: bool, dask: str | None, code_change: str) -> list[Any]:
    res = run_tasks(tasks, path, label, {"experiment": label}, jobs=max(1, jobs), dask=dask,
                    progress=label if progress else None, code_change=code_change)
    if res.interrupted:
        raise KeyboardInterrupt
    index = {t.key: i for i, t in enumerate(tasks)}
    failures = {index[o.key]: o.error or "?" for o in res.errors}
    if failures:
        raise RunsFailed(label, dict(sorted(failures.items())), shown)
    if res.missing:      # cannot happen without an interruption; never hand back a short list
        raise CampaignError(f"{label}: {res.missing} run(s) have no result in {path}")
    if res.code_changed:
        # resumed over other code's rows (--resume-other-code): this code's results only, so the results
        # page can name one commit (provenance.current()); rows of two versions are refused, naming both
        of_row = provenance.row_provenance(path)
        try:
            provenance.single([of_row[o.key] for o in res.outcomes], f"experiment {label} ({shown or path})")
        except provenance.ProvenanceError as exc:
            raise CampaignError(str(exc)) from None
    path.unlink(missing_ok=True)
    return res.rows
