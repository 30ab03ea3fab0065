"""The controller comparison: every controller x scenario x sonar condition x envelope side x seed, in
virtual time.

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

The motor board's safety envelope (issue 21) is a dimension like the sonar condition: "on" (the
shipped system, the default) or "off" (`BenchOptions.envelope = False`: the host alone decides
what reaches the motor); each row says which (`envelope`), with the envelope clips its motor
board reported (`envelope_clips`, `envelope_brakes`).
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
from sim_bench.campaign import CampaignError, Task, read_header, read_outcomes, run_tasks, sessions
from sim_bench.campaign import provenance as prov_mod
from sim_bench.campaign.stats import mean as _mean, median as _median, wilson
from sim_bench.domains import DOMAINS
from sim_bench.metrics import METRIC_FIELDS, run_metrics
from sim_bench.scenario import ScenarioError, load_scenario
from sim_bench.sonar import SonarParams
from sim_bench.studies.sweep import SweepError, parse_seeds

SUITE_DIR = pathlib.Path(__file__).resolve().parents[1] / "suites"   # sim_bench/suites
KEY_FIELDS = ["scenario", "sonar", "controller", "seed"]
# the motor board's envelope: "on" (the shipped system) or "off" (the host alone), in this order
ENVELOPE_SIDES = ("on", "off")
# what the motor board reported of its envelope: Event envelope_clip episodes, every rule and the
# braking ones (fwlogic.ENV_BRAKING); None: the rig reported no envelope counts
ENVELOPE_FIELDS = ["envelope_clips", "envelope_brakes"]
ROW_FIELDS = ["scenario", "sonar", "envelope", "controller", "seed", "status"] + METRIC_FIELDS + ENVELOPE_FIELDS \
    + ["error"]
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
    # the motor board's safety envelope (issue 21), the sides to run (ENVELOPE_SIDES): on, the shipped
    # system, unless the suite or --envelope says otherwise; "off" shows the controllers' own decisions
    envelope: tuple[str, ...] = ("on",)
    title: str = "Controller comparison"    # the page's title: what the suite is
    # the seeds of the envelope-off side (None: the same as `seeds`): fewer make the host-alone side cheaper
    envelope_off_seeds: tuple[int, ...] | None = None

    def seeds_of(self, side: str) -> tuple[int, ...]:
        """The seeds one envelope side runs."""
        return self.envelope_off_seeds if side == "off" and self.envelope_off_seeds is not None else self.seeds

    def narrowed(self, controllers: Iterable[str] | None = None, seeds: Iterable[int] | None = None,
                 scenarios: Iterable[str] | None = None, sonar: Iterable[str] | None = None,
                 envelope: Iterable[str] | None = None, envelope_off_seeds: Iterable[int] | None = None) -> "Suite":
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
        sides = self.envelope if envelope is None else envelope_sides(envelope, "--envelope")
        off_seeds = self.envelope_off_seeds
        if envelope_off_seeds is not None:
            off_seeds = tuple(envelope_off_seeds)
            if "off" not in sides:
                raise CompareError(f"--envelope-off-seeds: the envelope-off side does not run (--envelope "
                                   f"{','.join(sides)}); give --envelope on,off or off")
            if not off_seeds:
                raise CompareError("--envelope-off-seeds: no seeds: the envelope-off side would be empty")
        return Suite(self.name, self.description, ctrls,
                     tuple(seeds) if seeds is not None else self.seeds,
                     {k: self.sonar[k] for k in pick(list(self.sonar), sonar, "sonar condition")},
                     pick(self.scenarios, scenarios, "scenario"), self.source, self.target, sides, self.title,
                     off_seeds)


def envelope_sides(names: Iterable[str], where: str) -> tuple[str, ...]:
    """The envelope sides named (on, off), in ENVELOPE_SIDES order; a bad one is refused by name."""
    names = list(names)
    if not names:
        raise CompareError(f"{where}: no envelope side (give on, off or on,off): the comparison would be empty")
    for n in names:
        if n not in ENVELOPE_SIDES:
            raise CompareError(f"{where} {n!r}: must be on or off (on,off runs both)")
    if len(set(names)) != len(names):
        raise CompareError(f"{where} {','.join(names)!r}: a side given twice")
    return tuple(s for s in ENVELOPE_SIDES if s in names)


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
    envelope = raw.get("envelope", ["on"])
    if isinstance(envelope, bool):      # the suite key's first form: one side, true = on
        envelope = ["on" if envelope else "off"]
    if not isinstance(envelope, list) or not all(isinstance(e, str) for e in envelope):
        raise CompareError(f"{where}: envelope = {envelope!r}: must be a list of sides, [\"on\"], [\"off\"] or "
                           f"[\"on\", \"off\"]")
    envelope = envelope_sides(envelope, f"{where}: envelope")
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


def task_key(scenario_id: str, cond: str, controller: str, seed: int, envelope: str = "on",
             plain: str = "on") -> str:
    """A run's key in the journal. Keys of the journal's plain side (`plain`: the side its header's
    meta "envelope" names) do not name the envelope: a journal written before the envelope was a
    dimension ran one side, and its rows resume as that side, neither run again nor relabelled. The
    other side's keys name it."""
    key = f"{scenario_id}|{cond}|{controller}|{seed}"
    return key if envelope == plain else f"{key}|envelope={envelope}"


def journal_envelope(journal: pathlib.Path) -> tuple[str, bool]:
    """The envelope side of the journal's keys that name none, and whether its header's meta says so
    ("envelope", a bool, as every compare journal has written it). A new journal: on, said. A journal
    that says nothing ran on (before the suite key, the bench ran every comparison with the envelope on)."""
    try:
        meta = read_header(journal).get("meta") or {}
    except CampaignError:
        return "on", True      # none yet (or not a journal: run_tasks refuses it, naming it)
    if "envelope" not in meta:
        return "on", False
    if not isinstance(meta["envelope"], bool):
        raise CompareError(f"{journal}: its header's meta envelope = {meta['envelope']!r}: must be true or false "
                           f"(the side of its keys that name none)")
    return ("on" if meta["envelope"] else "off"), True


def plan(suite: Suite, journal: pathlib.Path) -> tuple[list[tuple], list[Task], dict[str, Any]]:
    """The runs of `suite` against `journal`: their specs (run_one's argument), their tasks (keyed as
    task_key, with the journal's plain side) and the journal's meta."""
    first_side = suite.envelope[0]
    first_seed = suite.seeds_of(first_side)[0]
    first_cond = next(iter(suite.sonar))
    # the example time series: the first seed, sonar condition and envelope side (on, when it runs)
    specs = [(item, cond, suite.sonar[cond], c, seed, seed == first_seed and cond == first_cond and side == first_side,
              side)
             for item in suite.scenarios for cond in suite.sonar for side in suite.envelope
             for c in suite.controllers for seed in suite.seeds_of(side)]
    plain, said = journal_envelope(journal)
    tasks = [Task(task_key(s[0].id, s[1], s[3], s[4], s[6], plain), run_one, (s,)) for s in specs]
    # the same comparison: the same suite (its files are in the code's fingerprint); controllers,
    # scenarios, seeds and envelope sides may be added between runs. Meta "envelope" is the side of
    # the keys that name none, as the journal's header has it
    meta = {"suite": suite.name, "eeec_version": __version__, "clock": "virtual"}
    return specs, tasks, ({**meta, "envelope": plain == "on"} if said else meta)


def _envelope_counts(summary: dict[str, Any]) -> dict[str, int | None]:
    """The motor board's Event envelope_clip episodes of a run, every rule and the braking ones."""
    clips = ((summary.get("board_counters") or {}).get("motor") or {}).get("envelope_clips")
    if clips is None:
        return {"envelope_clips": None, "envelope_brakes": None}
    braking = {fwlogic.ENV_NAMES[r] for r in fwlogic.ENV_BRAKING}
    return {"envelope_clips": int(sum(clips.values())),
            "envelope_brakes": int(sum(n for name, n in clips.items() if name in braking))}


def run_one(task: tuple[SuiteScenario, str, dict[str, Any], str, int, bool, str]) -> dict[str, Any]:
    """One run -> its row (+ "_trace" for an example run). A run that raises is the campaign
    runner's error row (sim_bench.campaign), with its traceback in the journal."""
    item, cond, sonar, controller, seed, keep_trace, side = task
    if side not in ENVELOPE_SIDES:
        raise CompareError(f"envelope {side!r}: must be one of {', '.join(ENVELOPE_SIDES)}")
    row: dict[str, Any] = {"scenario": item.id, "sonar": cond, "envelope": side, "controller": controller,
                           "seed": seed}
    ck = (item, cond, tuple(sorted(sonar.items())))
    if ck not in _SCENARIO_CACHE:
        _SCENARIO_CACHE[ck] = scenario_for(item, sonar)
    sc = _SCENARIO_CACHE[ck]
    # a folder of the worker's own: on a Dask worker the campaign's machine's folders do not exist
    with tempfile.TemporaryDirectory(prefix="eeec-compare-") as work:
        res = run_bench(BenchOptions(sc, seed=seed, out_dir=pathlib.Path(work) / "run", plots=False,
                                     truth_csv=False, controller=controller, envelope=side == "on"))
    row.update(run_metrics(res.truth, res.summary), **_envelope_counts(res.summary), status="ok", error=None)
    if keep_trace:
        step = max(1, int(round(EXAMPLE_STEP_S / 0.001)))
        row["_trace"] = [(round(s.t_s, 3), None if s.gap_m is None else round(s.gap_m, 4),
                          round(s.ego_speed_mps, 4)) for s in res.truth[::step]]
    return row


def error_row(item_id: str, cond: str, controller: str, seed: int, error: str | None,
              envelope: str) -> dict[str, Any]:
    """The row of a run that raised: no metrics, the exception on one line."""
    return {"scenario": item_id, "sonar": cond, "envelope": envelope, "controller": controller, "seed": seed,
            **{k: None for k in METRIC_FIELDS + ENVELOPE_FIELDS}, "status": "error",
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
    if any(r["envelope"] is None for r in rows):
        # before the envelope was a dimension, the suite chose one side and runs.csv did not say which
        raise CompareError(f"{path}: rows without an envelope column: which side of the motor board's envelope "
                           f"they ran is not known; make them again (eeec compare --out {out_dir})")
    try:
        provenance = prov_mod.from_meta(meta, path)
    except prov_mod.ProvenanceError as exc:
        raise CompareError(str(exc)) from None
    suite = load_suite(meta["suite"])
    seeds = tuple(sorted({int(r["seed"]) for r in rows}))
    controllers = tuple(c for c in suite.controllers if any(r["controller"] == c for r in rows))
    sides = tuple(s for s in ENVELOPE_SIDES if any(r["envelope"] == s for r in rows))
    on_seeds = tuple(sorted({int(r["seed"]) for r in rows if r["envelope"] == "on"}))
    off_seeds = tuple(sorted({int(r["seed"]) for r in rows if r["envelope"] == "off"}))
    if on_seeds:
        seeds = on_seeds
    import dataclasses

    return CompareResult(dataclasses.replace(suite, seeds=seeds or suite.seeds, controllers=controllers,
                                             envelope=sides or suite.envelope,
                                             envelope_off_seeds=off_seeds if on_seeds and off_seeds != on_seeds
                                             else None), path, rows, provenance=provenance)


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
    if key in ("scenario", "sonar", "envelope", "controller", "status", "error", "impact_object"):
        return text
    v = float(text)
    return int(v) if key in ("seed", "collision", "hard_brakes", "emergency_stops", *ENVELOPE_FIELDS) else v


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
    if csv_path.exists() and not journal.exists():
        raise CompareError(f"{csv_path}: rows of an older eeec compare without a journal ({JOURNAL}): they cannot "
                           f"be resumed; use another --out or remove it")
    specs, tasks, journal_meta = plan(suite, journal)
    meta = {k: journal_meta[k] for k in ("suite", "eeec_version", "clock")}     # runs.csv's head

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
        item, cond, _, c, seed, _, side = by_key[o.key]
        if o.ok:
            # the key says the side: a row of a journal from before the envelope was a dimension has
            # none of its own (nor its motor board's clip counts: those read as unknown)
            if o.row.get("envelope", side) != side:
                raise CompareError(f"{journal}: key {o.key!r} is a run with the envelope {side}, its row says "
                                   f"{o.row['envelope']!r}: the journal is not this code's; use another --out")
            row = {k: None for k in ENVELOPE_FIELDS} | dict(o.row) | {"envelope": side}
            trace = row.pop("_trace", None)
            if trace is not None:
                traces[(row["scenario"], row["controller"])] = [tuple(p) for p in trace]
        else:
            row = error_row(item.id, cond, c, seed, o.error, side)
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


__all__ = ["CompareError", "CompareResult", "ENVELOPE_SIDES", "Suite", "SuiteScenario", "ROW_FIELDS", "cell_stats",
           "envelope_sides", "load_suite", "domain_of", "journal_envelope", "plan", "run_compare", "run_one", "scenario_for",
           "table", "task_key"]
