"""The bench's and the studies' sub-commands of `eeec`, as eeec.cli finds them: entry points of
the group `eeec.commands` (pyproject.toml) naming these. Each gives its one-line help and the
module whose `add_parser` defines it, so `eeec --help` lists them without importing the bench
(on a Windows tablet the bench's POSIX-only modules cannot be imported)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Command:
    help: str
    module: str


BENCH = Command("run a scenario on the virtual bench with the real daemon", "sim_bench.cli")
EXPERIMENT = Command("reproduce the paper's experiments (data, plots, reports)", "sim_bench.studies.experiment_cli")
COMPARE = Command("compare controllers on a scenario suite (virtual time)", "sim_bench.studies.compare_cli")
FAULTS = Command("the fault campaign: every fault kind x scenarios x seeds, with counts", "sim_bench.studies.faults_cli")
SUMO = Command("run our controllers inside SUMO traffic (ring, highway, platoon, Type 2)", "sim_bench.traffic.cli")
PAGES = Command("the generated pages of docs/: their commit and whether their code has changed since",
                "sim_bench.studies.pages_cli")
