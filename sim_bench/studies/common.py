"""What every experiment gets (a Context) and gives back (an Outcome)."""
from __future__ import annotations

import pathlib
from dataclasses import dataclass, field
from typing import Any, Callable


@dataclass(frozen=True)
class Context:
    out: pathlib.Path          # this experiment's own directory, <out>/<name>
    seed: int = 1
    jobs: int = 1
    dask: str | None = None    # the runs on Dask distributed (local:N, tcp://HOST:PORT) instead of --jobs
    code_change: str = "refuse"   # "resume": resume a runs journal written by other code (--resume-other-code)
    reps: int | None = None    # None = the paper's repetitions
    hil: bool = False
    realtime: bool = False     # type3: wall-clock bench runs (default: virtual time, lockstep)
    controller: str = "eeec"   # type3: --controller NAME[:FILE] on the bench (type1/type2 are EEEC's own)
    progress: bool = True
    keep_runs: bool = False    # type3: keep each bench run's folder (run log, truth) under <out>/<name>/runs
    daemon_config: str | None = None   # type3: a daemon config for the bench runs (board settings; sensitivity)
    scenario_overrides: dict = field(default_factory=dict)   # type3: merged into every scenario (sensitivity)
    wide_seeds: int = 1000     # type3c: seeds 1..N of the agent and both oracles, collisions by class (0: none)
    command: str = ""          # the command line that produced the results

    def reps_or(self, paper_reps: int) -> int:
        return paper_reps if self.reps is None else max(1, int(self.reps))


@dataclass
class Outcome:
    """An experiment's results: its files, its headline numbers and its report body.

    `render(prefix)` returns the report's Markdown body with every link to a
    file of this experiment prefixed by `prefix`, so the same text serves
    `<name>/report.md` (prefix "") and `docs/results.md` (prefix "results/<name>/").
    """

    name: str
    title: str
    render: Callable[[str], str]
    headline: dict[str, Any] = field(default_factory=dict)
    files: list[pathlib.Path] = field(default_factory=list)
    wall_s: float = 0.0
    # (statistic, ours, the paper's) for the summary table of the results page
    highlights: list[tuple[str, str, str]] = field(default_factory=list)
