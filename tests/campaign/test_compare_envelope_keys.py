"""`eeec compare --envelope on,off`: the motor board's envelope is a dimension of the comparison's
keys and rows like the sonar condition. Instant fake runs in place of the bench (run_one is
replaced; --jobs 1 runs them in this process): which runs run, which resume, and what each row
says. A journal written before the envelope was a dimension resumes as the side it ran."""
from __future__ import annotations

import pytest

from eeec import __version__
from sim_bench.campaign import code_fingerprint, commit, read_outcomes
from sim_bench.campaign.journal import Journal
from sim_bench.metrics import METRIC_FIELDS
from sim_bench.studies import compare
from sim_bench.studies.compare import CompareError, envelope_sides, load_result, load_suite, run_compare, task_key

pytestmark = pytest.mark.timeout(120)


def fake_run(task) -> dict:
    """A row as run_one makes it, from the task alone: the envelope-off runs of seed 1 collide."""
    item, cond, _, controller, seed, _, side = task
    row = {k: None for k in METRIC_FIELDS}
    row.update(scenario=item.id, sonar=cond, envelope=side, controller=controller, seed=seed, status="ok",
               error=None, collision=int(side == "off" and seed == 1), mean_speed_mps=1.0 + 0.1 * seed,
               envelope_clips=0 if side == "off" else 2, envelope_brakes=0 if side == "off" else 1)
    return row


@pytest.fixture
def ran(monkeypatch):
    """The keys of the runs that ran (not resumed), in order."""
    log: list[tuple] = []

    def run_one(task):
        item, cond, _, controller, seed, _, side = task
        log.append((controller, seed, side))
        return fake_run(task)

    monkeypatch.setattr(compare, "run_one", run_one)
    monkeypatch.setattr(compare.fwlogic, "build", lambda: None)
    return log


def suite(envelope=None, seeds=(1, 2)):
    return load_suite().narrowed(controllers=["idm"], scenarios=["ccrs"], sonar=["nominal"], seeds=seeds,
                                 envelope=envelope)


def old_journal(path, meta_envelope, seeds=(1, 2)):
    """A journal as eeec compare wrote it before the envelope was a dimension: keys without a side,
    rows without one, its header's meta naming the one side the suite ran (or, older, nothing)."""
    meta = {"suite": "comparison", "eeec_version": __version__, "clock": "virtual"}
    if meta_envelope is not None:
        meta["envelope"] = meta_envelope
    j = Journal.open(path, "compare", meta, commit(), code_fingerprint())
    for seed in seeds:
        row = fake_run((compare.SuiteScenario("ccrs", "comparison/ccrs"), "nominal", {}, "idm", seed, False, "x"))
        del row["envelope"], row["envelope_clips"], row["envelope_brakes"]
        row["mean_speed_mps"] = 9.0       # tells an old row from a fresh one
        j.write({"key": f"ccrs|nominal|idm|{seed}", "status": "ok", "row": row})
    j.close()


def test_the_default_is_the_shipped_system_and_a_second_side_runs_only_its_own_runs(tmp_path, ran):
    assert load_suite().envelope == ("on",) and suite().envelope == ("on",)
    res = run_compare(suite(), tmp_path, jobs=1)
    assert ran == [("idm", 1, "on"), ("idm", 2, "on")]
    assert [r["envelope"] for r in res.rows] == ["on", "on"]
    res = run_compare(suite(["on", "off"]), tmp_path, jobs=1)
    assert ran[2:] == [("idm", 1, "off"), ("idm", 2, "off")] and res.ran == 2 and res.resumed == 2
    assert [(r["envelope"], r["seed"], r["collision"]) for r in res.rows] == [
        ("on", 1, 0), ("on", 2, 0), ("off", 1, 1), ("off", 2, 0)]
    # the journal: the shipped side's keys as they always were, the other side's name it
    keys = set(read_outcomes(tmp_path / "runs.jsonl"))
    assert keys == {"ccrs|nominal|idm|1", "ccrs|nominal|idm|2", "ccrs|nominal|idm|1|envelope=off",
                    "ccrs|nominal|idm|2|envelope=off"}
    # runs.csv says each row's side and its clips; read back, the suite has both sides
    back = load_result(tmp_path)
    assert back.suite.envelope == ("on", "off")
    assert [(r["envelope"], r["envelope_clips"], r["envelope_brakes"]) for r in back.rows] == [
        ("on", 2, 1), ("on", 2, 1), ("off", 0, 0), ("off", 0, 0)]
    again = run_compare(suite(["off"]), tmp_path, jobs=1)
    assert len(ran) == 4 and again.resumed == 2 and {r["envelope"] for r in again.rows} == {"off"}


@pytest.mark.parametrize("meta_envelope, side", [(True, "on"), (None, "on"), (False, "off")])
def test_an_old_journal_resumes_as_the_side_it_ran_and_the_other_side_runs_beside_it(tmp_path, ran, meta_envelope,
                                                                                     side):
    old_journal(tmp_path / "runs.jsonl", meta_envelope)
    res = run_compare(suite([side]), tmp_path, jobs=1)
    assert ran == [] and res.resumed == 2
    assert [(r["envelope"], r["mean_speed_mps"], r["envelope_clips"]) for r in res.rows] == [(side, 9.0, None)] * 2
    other = "off" if side == "on" else "on"
    res = run_compare(suite(["on", "off"]), tmp_path, jobs=1)
    assert ran == [("idm", 1, other), ("idm", 2, other)] and res.resumed == 2
    by = {(r["envelope"], r["seed"]): r["mean_speed_mps"] for r in res.rows}
    assert by[(side, 1)] == 9.0 and by[(other, 1)] == pytest.approx(1.1)
    keys = set(read_outcomes(tmp_path / "runs.jsonl"))
    assert f"ccrs|nominal|idm|1|envelope={other}" in keys and "ccrs|nominal|idm|1" in keys
    assert f"ccrs|nominal|idm|1|envelope={side}" not in keys


def test_a_row_whose_side_is_not_its_keys_is_refused(tmp_path, ran):
    j = Journal.open(tmp_path / "runs.jsonl", "compare",
                     {"suite": "comparison", "eeec_version": __version__, "clock": "virtual", "envelope": True},
                     commit(), code_fingerprint())
    row = fake_run((compare.SuiteScenario("ccrs", "comparison/ccrs"), "nominal", {}, "idm", 1, False, "off"))
    j.write({"key": "ccrs|nominal|idm|1", "status": "ok", "row": row})      # a plain key: the on side here
    j.close()
    with pytest.raises(CompareError, match=r"key 'ccrs\|nominal\|idm\|1' is a run with the envelope on, its row says "
                                           r"'off'"):
        run_compare(suite(["on"], seeds=(1,)), tmp_path, jobs=1)


def test_an_error_row_keeps_its_side(tmp_path, monkeypatch):
    def boom(task):
        if task[6] == "off":
            raise RuntimeError("off side exploded")
        return fake_run(task)

    monkeypatch.setattr(compare, "run_one", boom)
    monkeypatch.setattr(compare.fwlogic, "build", lambda: None)
    res = run_compare(suite(["on", "off"], seeds=(1,)), tmp_path, jobs=1)
    assert [(r["envelope"], r["status"]) for r in res.rows] == [("on", "ok"), ("off", "error")]
    assert "off side exploded" in res.rows[1]["error"]


def test_keys_name_the_side_only_off_the_journals_plain_side():
    assert task_key("ccrs", "nominal", "idm", 3) == "ccrs|nominal|idm|3"
    assert task_key("ccrs", "nominal", "idm", 3, "off") == "ccrs|nominal|idm|3|envelope=off"
    assert task_key("ccrs", "nominal", "idm", 3, "off", plain="off") == "ccrs|nominal|idm|3"
    assert task_key("ccrs", "nominal", "idm", 3, "on", plain="off") == "ccrs|nominal|idm|3|envelope=on"


def test_bad_envelope_sides_are_refused_by_name(tmp_path):
    assert envelope_sides(["off", "on"], "--envelope") == ("on", "off")
    with pytest.raises(CompareError, match=r"--envelope 'maybe': must be on or off"):
        suite(["maybe"])
    with pytest.raises(CompareError, match=r"--envelope: no envelope side"):
        suite([])
    with pytest.raises(CompareError, match=r"--envelope 'on,on': a side given twice"):
        suite(["on", "on"])
    s = tmp_path / "s.toml"
    for value, want in (("true", ("on",)), ("false", ("off",)), ('["on", "off"]', ("on", "off"))):
        s.write_text(f'controllers = ["idm"]\nenvelope = {value}\n[[scenarios]]\nid = "a"\nscenario = "comparison/ccrs"\n')
        assert load_suite(s).envelope == want
    s.write_text('controllers = ["idm"]\nenvelope = "both"\n[[scenarios]]\nid = "a"\nscenario = "comparison/ccrs"\n')
    with pytest.raises(CompareError, match=r"s.toml: envelope = 'both': must be a list of sides"):
        load_suite(s)


def test_rows_that_do_not_say_their_side_are_not_read_as_either(tmp_path, ran):
    run_compare(suite(), tmp_path, jobs=1)
    csv = tmp_path / "runs.csv"
    lines = csv.read_text().splitlines()
    head = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    col = lines[head].split(",").index("envelope")
    # runs.csv as it was before the column: the same rows without it
    cut = [ln if ln.startswith("#") else ",".join(c for i, c in enumerate(ln.split(",")) if i != col) for ln in lines]
    csv.write_text("\n".join(cut) + "\n")
    with pytest.raises(CompareError, match="rows without an envelope column: which side of the motor board's envelope"):
        load_result(tmp_path)


def test_the_envelope_off_side_may_run_fewer_seeds(tmp_path, ran):
    s = load_suite().narrowed(controllers=["idm"], scenarios=["ccrs"], sonar=["nominal"], seeds=[1, 2, 3],
                              envelope=["on", "off"], envelope_off_seeds=[2])
    res = run_compare(s, tmp_path, jobs=1)
    assert ran == [("idm", 1, "on"), ("idm", 2, "on"), ("idm", 3, "on"), ("idm", 2, "off")]
    back = load_result(tmp_path)
    assert back.suite.seeds == (1, 2, 3) and back.suite.envelope_off_seeds == (2,)
    assert [(r["envelope"], r["seed"]) for r in res.rows] == [("on", 1), ("on", 2), ("on", 3), ("off", 2)]
    with pytest.raises(CompareError, match=r"--envelope-off-seeds: the envelope-off side does not run \(--envelope on\)"):
        suite(["on"]).narrowed(envelope_off_seeds=[1])
