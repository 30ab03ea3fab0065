"""The controller comparison: every controller x scenario x sonar condition x seed, in virtual time.

    suite = load_suite("comparison")                       # sim_bench/suites/comparison.toml
    res = run_compare(suite, out_dir, jobs=2)               # or dask="local:2" / "tcp://HOST:8786"
    write_report(res, "docs/comparison.md")                 # tables, Pareto plot, time series

Every run is the real bench (`run_bench`: the daemon core, the board emulations, the World)
with `--controller NAME`; the metrics come from its ground truth (sim_bench.metrics). The runs
are tasks of the campaign runner (sim_bench.campaign): its journal, out_dir/runs.jsonl, gets
each row as it finishes (flushed), so an interrupted comparison keeps its rows and the same
call resumes; a run that raises is that run's error row (its traceback in the journal) and the
comparison goes on. The page's data, out_dir/runs.csv, is written from the journal in suite
order, so it is the same whatever the executor and the order the runs finished in.
"""
from __future__ import annotations

import csv
import math
import os
import pathlib
import tempfile
from dataclasses import dataclass, field
from typing import Any, Iterable

from eeec import __version__, tomlfile
from eeec.controller_registry import ControllerError, parse_controller
from sim_bench import fwlogic
from sim_bench.bench import run_bench
from sim_bench.bench_options import BenchOptions
from sim_bench.campaign import CampaignError, Task, read_outcomes, run_tasks, sessions
from sim_bench.campaign import provenance as prov_mod
from sim_bench.campaign.stats import mean as _mean, median as _median, wilson
from sim_bench.domains import DOMAINS
from sim_bench.metrics import METRIC_FIELDS, run_metrics
from sim_bench.scenario import ScenarioError, load_scenario
from sim_bench.sonar import SonarParams
from sim_bench.studies.sweep import SweepError, parse_seeds

SUITE_DIR = pathlib.Path(__file__).resolve().parents[1] / "suites"   # sim_bench/suites
KEY_FIELDS = ["scenario", "sonar", "controller", "seed"]
ROW_FIELDS = KEY_FIELDS + ["status"] + METRIC_FIELDS + ["error"]
EXAMPLE_STEP_S = 0.05     # the example time series are kept at 20 Hz


class CompareError(ValueError):
    """A bad suite or argument; the message names the key or the name."""


@dataclass(frozen=True)
class SuiteScenario:
    id: str
    scenario: str
    duration_s: float | None = None
    end_when_stopped_s: float | None = None


@dataclass(frozen=True)
class Suite:
    name: str
    description: str
    controllers: tuple[str, ...]
    seeds: tuple[int, ...]
    sonar: dict[str, dict[str, Any]]
    scenarios: tuple[SuiteScenario, ...]
    source: str = ""
    target: tuple[int, float] | None = None    # (runs, minutes): the wall-time goal the page checks
    # the motor board's safety envelope (issue 21): off unless the suite says `envelope = true`, so
    # that controllers are compared on their own decisions; the envelope would clip them all alike
    envelope: bool = False
    title: str = "Controller comparison"    # the page's title: what the suite is

    def narrowed(self, controllers: Iterable[str] | None = None, seeds: Iterable[int] | None = None,
                 scenarios: Iterable[str] | None = None, sonar: Iterable[str] | None = None) -> "Suite":
        def pick(have, want, what):
            if want is None:
                return tuple(have)
            want = list(want)
            names = [h.id if isinstance(h, SuiteScenario) else h for h in have]
            for w in want:
                if w not in names:
                    raise CompareError(f"{what} {w!r}: not in suite {self.name!r} (has: {', '.join(names)})")
            if not want:
                raise CompareError(f"no {what}s selected: the comparison would be empty")
            return tuple(h for h in have if (h.id if isinstance(h, SuiteScenario) else h) in want)

        ctrls = tuple(controllers) if controllers is not None else self.controllers
        if controllers is not None:
            _check_controllers(ctrls, "--controllers")
        return Suite(self.name, self.description, ctrls,
                     tuple(seeds) if seeds is not None else self.seeds,
                     {k: self.sonar[k] for k in pick(list(self.sonar), sonar, "sonar condition")},
                     pick(self.scenarios, scenarios, "scenario"), self.source, self.target, self.envelope, self.title)


def _check_controllers(names: Iterable[str], where: str) -> None:
    names = list(names)
    if not names:
        raise CompareError(f"{where}: no controllers: the comparison would be empty")
    for n in names:
        try:
            parse_controller(n)
        except ControllerError as exc:
            raise CompareError(f"{where}: {exc}") from None


def load_suite(name_or_path: str | os.PathLike = "comparison") -> Suite:
    path = tomlfile.resolve(name_or_path, SUITE_DIR, "suite", CompareError)
    raw = tomlfile.read_toml(path, path.name, CompareError)
    where = path.name
    tomlfile.check_keys(raw, ("title", "description", "controllers", "seeds", "sonar", "scenarios", "target",
                              "envelope"), where, CompareError)
    title = raw.get("title", Suite.title)
    if not isinstance(title, str) or not title.strip():
        raise CompareError(f"{where}: title = {title!r}: must be a non-empty string (the page's title)")
    controllers = raw.get("controllers") or []
    if not isinstance(controllers, list) or not all(isinstance(c, str) for c in controllers):
        raise CompareError(f"{where}: controllers = {controllers!r}: must be a list of controller names")
    _check_controllers(controllers, f"{where}: controllers")
    try:
        seeds = tuple(parse_seeds(str(raw.get("seeds", "1-100"))))
    except SweepError as exc:
        raise CompareError(f"{where}: seeds: {exc}") from None
    sonar = raw.get("sonar") or {"nominal": {}}
    if not isinstance(sonar, dict) or not all(isinstance(v, dict) for v in sonar.values()):
        raise CompareError(f"{where}: sonar: must be tables of SonarParams keys, one per condition")
    fields = set(SonarParams.__dataclass_fields__)
    for cond, table in sonar.items():
        for key in table:
            if key not in fields:
                raise CompareError(f"{where}: sonar.{cond}.{key}: unknown key (known: {', '.join(sorted(fields))})")
    scen_raw = raw.get("scenarios") or []
    if not scen_raw:
        raise CompareError(f"{where}: scenarios: the suite has none (an empty suite compares nothing)")
    scenarios = []
    ids: set[str] = set()
    for i, s in enumerate(scen_raw):
        w = f"{where}: scenarios[{i}]"
        if not isinstance(s, dict):
            raise CompareError(f"{w}: must be a table")
        for key in s:
            if key not in ("id", "scenario", "duration_s", "end_when_stopped_s"):
                raise CompareError(f"{w}.{key}: unknown key (known: duration_s, end_when_stopped_s, id, scenario)")
        if not isinstance(s.get("id"), str) or not isinstance(s.get("scenario"), str):
            raise CompareError(f"{w}: needs id and scenario (strings)")
        if s["id"] in ids:
            raise CompareError(f"{w}.id = {s['id']!r}: used twice")
        ids.add(s["id"])
        for key in ("duration_s", "end_when_stopped_s"):
            v = s.get(key)
            if v is not None:
                tomlfile.Bounds(0, lo_open=True).check(v, f"{w}.{key}", CompareError)
        item = SuiteScenario(s["id"], s["scenario"], s.get("duration_s"), s.get("end_when_stopped_s"))
        for cond in sonar:
            try:
                built = scenario_for(item, sonar[cond])
            except ScenarioError as exc:
                raise CompareError(f"{w} ({cond} sonar): {exc}") from None
            if built.domain is None:
                # the pages judge each design domain on its own: a scenario says which it is in
                raise CompareError(f"{w}: scenario {item.scenario!r} declares no domain (add domain = one of "
                                   f"{', '.join(DOMAINS)} to its file)")
        scenarios.append(item)
    target = raw.get("target")
    if target is not None:
        ok = (isinstance(target, dict) and set(target) == {"runs", "minutes"}
              and isinstance(target["runs"], int) and not isinstance(target["runs"], bool) and target["runs"] > 0
              and isinstance(target["minutes"], (int, float)) and not isinstance(target["minutes"], bool)
              and target["minutes"] > 0)
        if not ok:
            raise CompareError(f"{where}: target = {target!r}: must be {{ runs = N > 0, minutes = M > 0 }}")
        target = (int(target["runs"]), float(target["minutes"]))
    envelope = raw.get("envelope", False)
    if not isinstance(envelope, bool):
        raise CompareError(f"{where}: envelope = {envelope!r}: must be true or false")
    return Suite(path.stem, str(raw.get("description", "")), tuple(controllers), seeds, sonar,
                 tuple(scenarios), str(path), target, envelope, title.strip())


def domain_of(item: SuiteScenario) -> str | None:
    """The design domain of a suite entry: its scenario file's `domain` (sim_bench.domains)."""
    return scenario_for(item, {}).domain


def scenario_for(item: SuiteScenario, sonar: dict[str, Any]):
    """The Scenario a suite entry runs under one sonar condition."""
    sc = load_scenario(item.scenario)
    changes: dict[str, Any] = {"name": item.id}
    if sonar:
        changes["sonar"] = dict(sonar)
    if item.duration_s is not None:
        changes["duration_s"] = float(item.duration_s)
    if item.end_when_stopped_s is not None:
        changes["end_when_stopped_s"] = float(item.end_when_stopped_s)
    return sc.with_changes(changes)


# ------------------------------------------------------------------ running

_SCENARIO_CACHE: dict[tuple, Any] = {}   # a worker builds each (entry, sonar condition) once
JOURNAL = "runs.jsonl"


def _key(row: dict[str, Any]) -> tuple[str, str, str, int]:
    return (str(row["scenario"]), str(row["sonar"]), str(row["controller"]), int(float(row["seed"])))


def task_key(scenario_id: str, cond: str, controller: str, seed: int) -> str:
    return f"{scenario_id}|{cond}|{controller}|{seed}"


def run_one(task: tuple[SuiteScenario, str, dict[str, Any], str, int, bool, bool]) -> dict[str, Any]:
    """One run -> its row (+ "_trace" for an example run). A run that raises is the campaign
    runner's error row (sim_bench.campaign), with its traceback in the journal."""
    item, cond, sonar, controller, seed, keep_trace, envelope = task
    row: dict[str, Any] = {"scenario": item.id, "sonar": cond, "controller": controller, "seed": seed}
    ck = (item, cond, tuple(sorted(sonar.items())))
    if ck not in _SCENARIO_CACHE:
        _SCENARIO_CACHE[ck] = scenario_for(item, sonar)
    sc = _SCENARIO_CACHE[ck]
    # a folder of the worker's own: on a Dask worker the campaign's machine's folders do not exist
    with tempfile.TemporaryDirectory(prefix="eeec-compare-") as work:
        res = run_bench(BenchOptions(sc, seed=seed, out_dir=pathlib.Path(work) / "run", plots=False,
                                     truth_csv=False, controller=controller, envelope=envelope))
    row.update(run_metrics(res.truth, res.summary), status="ok", error=None)
    if keep_trace:
        step = max(1, int(round(EXAMPLE_STEP_S / 0.001)))
        row["_trace"] = [(round(s.t_s, 3), None if s.gap_m is None else round(s.gap_m, 4),
                          round(s.ego_speed_mps, 4)) for s in res.truth[::step]]
    return row


def error_row(item_id: str, cond: str, controller: str, seed: int, error: str | None) -> dict[str, Any]:
    """The row of a run that raised: no metrics, the exception on one line."""
    return {"scenario": item_id, "sonar": cond, "controller": controller, "seed": seed,
            **{k: None for k in METRIC_FIELDS}, "status": "error",
            "error": (error or "").replace("\n", " ")[:300]}


@dataclass
class CompareResult:
    suite: Suite
    csv_path: pathlib.Path
    rows: list[dict[str, Any]]
    traces: dict[tuple[str, str], list[tuple[float, float | None, float]]] = field(default_factory=dict)
    ran: int = 0
    resumed: int = 0
    wall_s: float = 0.0
    jobs: int = 1
    interrupted: bool = False
    invocations: list[dict[str, Any]] = field(default_factory=list)   # every run_compare that ran rows here
    journal: pathlib.Path | None = None
    executor: str = ""
    provenance: prov_mod.Provenance | None = None    # the one code every row comes from (None: no rows)

    @property
    def errors(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r.get("status") != "ok"]


def load_result(out_dir: str | os.PathLike) -> CompareResult:
    """An earlier comparison's rows (DIR/runs.csv) with its suite, to report beside another."""
    path = pathlib.Path(out_dir) / "runs.csv"
    if not path.is_file():
        raise CompareError(f"{out_dir}: no runs.csv (run eeec compare --out {out_dir} first)")
    meta, rows = _read_rows(path)
    if "suite" not in meta:
        raise CompareError(f"{path}: no '# suite=' line: not a comparison's rows")
    try:
        provenance = prov_mod.from_meta(meta, path)
    except prov_mod.ProvenanceError as exc:
        raise CompareError(str(exc)) from None
    suite = load_suite(meta["suite"])
    seeds = tuple(sorted({int(r["seed"]) for r in rows}))
    controllers = tuple(c for c in suite.controllers if any(r["controller"] == c for r in rows))
    import dataclasses

    return CompareResult(dataclasses.replace(suite, seeds=seeds or suite.seeds, controllers=controllers), path, rows,
                         provenance=provenance)


def _read_rows(path: pathlib.Path) -> tuple[dict[str, str], list[dict[str, Any]]]:
    meta: dict[str, str] = {}
    lines = path.read_text().splitlines()
    body = []
    for ln in lines:
        if ln.startswith("#"):
            k, _, v = ln[1:].strip().partition("=")
            meta[k.strip()] = v.strip()
        elif ln:
            body.append(ln)
    rows = []
    for r in csv.DictReader(body):
        # rows of an older comparison lack the metrics added since: those read as None
        if None not in r and all(k in r for k in KEY_FIELDS + ["status"]):
            rows.append({k: _cell(k, r.get(k)) for k in ROW_FIELDS})
    return meta, rows


def _cell(key: str, text: str | None) -> Any:
    if text is None or text == "":
        return None
    if key in ("scenario", "sonar", "controller", "status", "error", "impact_object"):
        return text
    v = float(text)
    return int(v) if key in ("seed", "collision", "hard_brakes", "emergency_stops") else v


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def write_rows_csv(rows: list[dict[str, Any]], path: pathlib.Path, meta: dict[str, str]) -> None:
    """The page's data: the rows as CSV (`# k=v` lines, then ROW_FIELDS), in suite order."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as fh:
        for k, v in meta.items():
            fh.write(f"# {k}={v}\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(ROW_FIELDS)
        for r in rows:
            w.writerow([_fmt(r.get(k)) for k in ROW_FIELDS])
    os.replace(tmp, path)


def _done_keys(journal: pathlib.Path) -> set[str]:
    try:
        return {k for k, o in read_outcomes(journal).items() if o.ok}
    except CampaignError:
        return set()       # none yet, or not a journal: run_tasks says which


def run_compare(suite: Suite, out_dir: str | os.PathLike, jobs: int = 1, progress=None, dask: str | None = None,
                code_change: str = "refuse", progress_label: str | None = None) -> CompareResult:
    """Runs what `out_dir`/runs.jsonl (the campaign journal) does not hold yet, on `jobs` local worker
    processes or on Dask (`dask="local:N"` or `"tcp://HOST:PORT"`); returns every row of the suite
    in suite order and writes the page's data: runs.csv, examples.json, invocations.json.
    `progress(done, todo, row)` after each run; `progress_label` shows the campaign's progress bar."""
    import json

    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "runs.csv"
    journal = out / JOURNAL
    meta = {"suite": suite.name, "eeec_version": __version__, "clock": "virtual"}
    if csv_path.exists() and not journal.exists():
        raise CompareError(f"{csv_path}: rows of an older eeec compare without a journal ({JOURNAL}): they cannot "
                           f"be resumed; use another --out or remove it")
    first_seed = suite.seeds[0]
    first_cond = next(iter(suite.sonar))
    specs = [(item, cond, suite.sonar[cond], c, seed, seed == first_seed and cond == first_cond, suite.envelope)
             for item in suite.scenarios for cond in suite.sonar for c in suite.controllers for seed in suite.seeds]
    tasks = [Task(task_key(s[0].id, s[1], s[3], s[4]), run_one, (s,)) for s in specs]
    # the same comparison: the same suite, run with the envelope on or off alike (the suite's files
    # are in the code's fingerprint); controllers, scenarios and seeds may be added between runs
    journal_meta = {**meta, "envelope": suite.envelope}

    def each(outcome, done: int, todo: int) -> None:
        if progress is not None:
            progress(done, todo, outcome.row)

    done = _done_keys(journal)
    if any(t.key not in done for t in tasks):
        fwlogic.build()     # once here, before the workers: they would race to build the native lib
    try:
        cres = run_tasks(tasks, journal, "compare", journal_meta, jobs=jobs, dask=dask, on_outcome=each,
                         code_change=code_change, progress=progress_label)
    except CampaignError as exc:
        raise CompareError(str(exc)) from None
    by_key = {t.key: spec for t, spec in zip(tasks, specs)}
    rows: list[dict[str, Any]] = []
    traces: dict[tuple[str, str], Any] = {}
    for o in cres.outcomes:
        item, cond, _, c, seed, _, _ = by_key[o.key]
        if o.ok:
            row = dict(o.row)
            trace = row.pop("_trace", None)
            if trace is not None:
                traces[(row["scenario"], row["controller"])] = [tuple(p) for p in trace]
        else:
            row = error_row(item.id, cond, c, seed, o.error)
        rows.append(row)
    # the page's data names the one code its rows come from; rows of two versions (a journal
    # resumed with --resume-other-code) are refused here, naming both, before runs.csv is written
    provenance = None
    if cres.outcomes:
        of_row = prov_mod.row_provenance(journal)
        try:
            provenance = prov_mod.single([of_row[o.key] for o in cres.outcomes], str(csv_path))
        except prov_mod.ProvenanceError as exc:
            raise CompareError(str(exc)) from None
        meta = {**meta, **prov_mod.meta(provenance)}
    write_rows_csv(rows, csv_path, meta)
    (out / "examples.json").write_text(json.dumps({f"{a}|{b}": v for (a, b), v in traces.items()}))
    # every session's work, so that a report made later (nothing left to run) still has the
    # wall time of the runs it shows
    invocations = [{"ran": s["ran"], "wall_s": s["wall_s"], "jobs": s["workers"], "cpus": s["cpus"],
                    "executor": s["executor"]} for s in sessions(journal)]
    (out / "invocations.json").write_text(json.dumps(invocations, indent=1) + "\n")
    return CompareResult(suite, csv_path, rows, traces, ran=cres.ran, resumed=cres.resumed, wall_s=cres.wall_s,
                         jobs=cres.workers, interrupted=cres.interrupted, invocations=invocations,
                         journal=journal, executor=cres.executor, provenance=provenance)


# ------------------------------------------------------------------ statistics

def _ok(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in rows if r.get("status") == "ok"]


def _vals(rows: list[dict[str, Any]], key: str) -> list[float]:
    return [float(r[key]) for r in rows if r.get(key) is not None and not (isinstance(r[key], float)
                                                                             and math.isnan(r[key]))]


# (statistic, how, the row's metric) of every cell of the tables
_CELL_STATS = [
    ("min_gap_median", _median, "min_gap_m"), ("min_ttc_median", _median, "min_ttc_s"),
    ("ttc15_mean", _mean, "ttc_under_1_5_s"), ("headway_mean", _mean, "mean_headway_s"),
    ("speed_mean", _mean, "mean_speed_mps"), ("distance_mean", _mean, "distance_m"),
    ("decel_median", _median, "max_decel_mps2"), ("jerk_mean", _mean, "rms_jerk_mps3"),
    ("hard_mean", _mean, "hard_brakes"), ("comfort_mean", _mean, "comfort_violation_s"),
    ("first_brake_ttc_median", _median, "first_brake_ttc_s"), ("final_gap_median", _median, "final_gap_m"),
]


def cell_stats(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The statistics of one (scenario, sonar, controller) cell."""
    ok = _ok(rows)
    n = len(ok)
    k = sum(int(r["collision"] or 0) for r in ok)
    lo, hi = wilson(k, n) if n else (None, None)
    return {
        "runs": n, "errors": len(rows) - n, "collisions": k,
        "rate": k / n if n else None, "ci_lo": lo, "ci_hi": hi,
        "impact_mean": _mean(_vals([r for r in ok if r["collision"]], "impact_speed_mps")),
        **{name: how(_vals(ok, key)) for name, how, key in _CELL_STATS},
    }


def table(res: CompareResult) -> dict[tuple[str, str, str], dict[str, Any]]:
    cells: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for r in res.rows:
        cells.setdefault((r["scenario"], r["sonar"], r["controller"]), []).append(r)
    return {k: cell_stats(v) for k, v in cells.items()}


__all__ = ["CompareError", "CompareResult", "Suite", "SuiteScenario", "ROW_FIELDS", "cell_stats", "load_suite",
           "domain_of", "run_compare", "run_one", "scenario_for", "table"]
