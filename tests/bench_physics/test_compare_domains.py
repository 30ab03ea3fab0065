"""docs/comparison.md judges each design domain on its own (issue 22): hand-built rows, no bench
runs. A domain's tables count its own scenarios' rows only, each has its own Pareto plot, and
"where EEEC loses" is computed against the baselines present in that domain's rows."""
from __future__ import annotations

import re

import pytest

from sim_bench.campaign.provenance import Provenance
from sim_bench.metrics import METRIC_FIELDS
from sim_bench.scenario import ScenarioError, load_scenario
from sim_bench.studies.compare import (CompareError, CompareResult, Suite, SuiteScenario, domain_of, load_suite,
                                     scenario_for)
from sim_bench.studies.compare_report import write_report

REAR, CROSS = SuiteScenario("ccrs", "comparison/ccrs"), SuiteScenario("cpna_25", "comparison/cpna_25")


def duration(scenario):
    return {"ccrs": scenario_for(REAR, {}), "cpna_25": scenario_for(CROSS, {})}[scenario].duration_s


def row(scenario, controller, seed, collision=0, speed=1.0, impact=None, obj=None, hard=0, brake=None, own=None):
    """`speed`: the run's progress (distance over the scenario's duration); `own`: its own mean speed
    (distance over the run's own time), `speed` unless the run ended early."""
    r = {k: None for k in METRIC_FIELDS}
    r.update(scenario=scenario, sonar="nominal", envelope="on", controller=controller, seed=seed, status="ok", error=None,
             collision=collision, impact_speed_mps=impact, impact_object=obj, mean_speed_mps=speed if own is None else own,
             approach_speed_mps=2.0, hard_brakes=hard, first_brake_t_s=brake, emergency_stops=0,
             distance_m=speed * duration(scenario), comfort_violation_s=0.0, min_gap_m=None if collision else 0.5)
    return r


def result(tmp_path, controllers, rows):
    suite = Suite("hand", "hand-built", tuple(controllers), (1, 2), {"nominal": {}}, (REAR, CROSS))
    return CompareResult(suite, tmp_path / "runs.csv", rows, provenance=Provenance("0123456789ab", "sha256:" + "ab" * 32))


def section(page: str, title_start: str) -> str:
    i = page.index(f"## {title_start}")
    j = page.find("\n## ", i + 3)
    return page[i:j]


def test_every_shipped_suite_scenario_has_its_domain_from_its_file():
    assert domain_of(REAR) == "rear-end" and domain_of(CROSS) == "crossing-pedestrian"
    by = {i.id: domain_of(i) for i in load_suite("comparison").scenarios}
    assert by["cut_out"] == "cut-in-out" and by["6c_pedestrian"] == "crossing-pedestrian"
    assert by["stop_and_go"] == "rear-end" and by["6b_calm"] == "rear-end"


def test_a_scenario_without_a_domain_is_refused_by_a_suite_and_a_bad_one_by_the_loader(tmp_path):
    with pytest.raises(ScenarioError, match=r"domain = 'highway': must be one of rear-end, cut-in-out"):
        load_scenario("pedestrian").with_changes({"domain": "highway"})
    plain = tmp_path / "plain.toml"
    plain.write_text('description = "no domain"\nduration_s = 2.0\n')
    suite = tmp_path / "s.toml"
    suite.write_text(f'controllers = ["idm"]\n[[scenarios]]\nid = "a"\nscenario = "{plain}"\n')
    with pytest.raises(CompareError, match=r"scenarios\[0\]: scenario .*plain.toml' declares no domain"):
        load_suite(suite)


def test_each_domain_counts_its_own_rows_and_has_its_own_pareto_plot(tmp_path):
    # idm hits the pedestrian twice; nothing collides in the rear-end scenario
    rows = [row("ccrs", c, s) for c in ("eeec", "idm") for s in (1, 2)]
    rows += [row("cpna_25", "eeec", s) for s in (1, 2)]
    rows += [row("cpna_25", "idm", s, collision=1, impact=1.0, obj="pedestrian") for s in (1, 2)]
    page = write_report(result(tmp_path, ("eeec", "idm"), rows), tmp_path / "page.md").read_text()
    rear = section(page, "Rear-end")
    cross = section(page, "Crossing pedestrians")
    assert re.search(r"\| `idm` \| 0/2 \(0\.0 %", rear) and re.search(r"\| `idm` \| 2/2 \(100\.0 %", cross)
    # severity beside the count: impact quantiles, the NCAP-style score (1 - 1.0 / 2.0 = 50 %), the risk weight
    assert re.search(r"\| `idm` \| 2/2 \(100\.0 %[^|]*\| 1\.00 / 1\.00 / 1\.00 \| 50\.0 % \| \d+\.\d\d \|", cross)
    assert "pareto-rear-end.png" in rear and "pareto-crossing-pedestrian.png" in cross
    assert (tmp_path / "page-figures" / "pareto-rear-end.png").stat().st_size > 1000
    assert (tmp_path / "page-figures" / "pareto-crossing-pedestrian.png").exists()
    # no headline table over all runs: no 4/4 for anyone anywhere (each domain has 2 runs per controller)
    assert not re.search(r"\| `(eeec|idm)` \| \d/4 ", page)
    assert "## Summary per controller" not in page


def test_where_eeec_loses_is_computed_against_the_baselines_present_in_the_domain(tmp_path):
    # aeb ran only on the crossing; eeec collides in both domains
    rows = [row("ccrs", "eeec", s, collision=1, impact=0.5, obj="target") for s in (1, 2)]
    rows += [row("cpna_25", "eeec", s, collision=1, impact=0.5, obj="pedestrian") for s in (1, 2)]
    rows += [row("cpna_25", "aeb", s) for s in (1, 2)]
    page = write_report(result(tmp_path, ("eeec", "aeb"), rows), tmp_path / "page.md").read_text()
    rear, cross = section(page, "Rear-end"), section(page, "Crossing pedestrians")
    assert "No baseline ran in this domain: there is nothing to lose against." in rear
    assert "Nowhere" not in rear and "against aeb" not in rear
    assert "**cpna_25, nominal sonar, against aeb**: EEEC collides more" in cross
    # vehicle hits get no pedestrian risk weight and are counted apart
    assert "(2 vehicle hit(s) unweighted)" in rear


def test_eeec_plus_has_its_own_losses_against_the_same_baselines(tmp_path):
    # eeec-plus is slower than idm on the crossing with no more collisions; eeec is not
    rows = [row("cpna_25", "eeec", s, speed=1.0) for s in (1, 2)]
    rows += [row("cpna_25", "eeec-plus", s, speed=0.5) for s in (1, 2)]
    rows += [row("cpna_25", "idm", s, speed=1.0) for s in (1, 2)]
    page = write_report(result(tmp_path, ("eeec", "eeec-plus", "idm"), rows), tmp_path / "page.md").read_text()
    cross = section(page, "Crossing pedestrians")
    eeec = cross.split("### Where EEEC loses in this domain")[1].split("###")[0]
    plus = cross.split("### Where `eeec-plus` loses in this domain")[1].split("###")[0]
    assert "Nowhere in these runs against `idm`" in eeec
    assert "**cpna_25, nominal sonar, against idm**: `eeec-plus` is slower, progress 0.50 m/s" in plus
    # eeec-plus is ours, not a baseline: neither agent loses against it
    assert "against eeec-plus" not in cross


def test_a_car_that_stops_for_good_early_is_not_called_faster_by_its_short_run(tmp_path):
    # session 12, cpna_50: eeec-plus drove 6.65 m in an 8 s run, eeec 6.51 m and stood still, so its run
    # ended at 6.28 s: its own mean speed (1.01 against 0.83 m/s) would call eeec-plus 18 % slower
    d = duration("cpna_25")
    rows = [row("cpna_25", "eeec", s, speed=6.51 / d, own=6.51 / 6.28) for s in (1, 2)]
    rows += [row("cpna_25", "eeec-plus", s, speed=6.65 / d, own=6.65 / 8.0) for s in (1, 2)]
    rows += [row("cpna_25", "idm", s, speed=6.51 / d, own=6.51 / 6.28) for s in (1, 2)]
    page = write_report(result(tmp_path, ("eeec", "eeec-plus", "idm"), rows), tmp_path / "page.md").read_text()
    cross = section(page, "Crossing pedestrians")
    plus = cross.split("### Where `eeec-plus` loses in this domain")[1].split("###")[0]
    assert "is slower" not in plus and "Nowhere in these runs against `idm`" in plus
    comfort = cross.split("comfort and throughput")[1].split("###")[0]
    assert "| progress m/s |" in comfort.splitlines()[2]
    assert "| `eeec-plus` |" in comfort and f" {6.65 / d:.2f} |" in comfort


def test_nuisance_brakes_in_a_domain_are_counted_against_the_physical_oracle(tmp_path):
    rows = [row(sc, "oracle-physical", s) for sc in ("ccrs", "cpna_25") for s in (1, 2)]     # never braked
    rows += [row("ccrs", "aeb", 1, hard=1), row("ccrs", "aeb", 2), row("cpna_25", "aeb", 1), row("cpna_25", "aeb", 2)]
    page = write_report(result(tmp_path, ("aeb", "oracle-physical"), rows), tmp_path / "page.md").read_text()
    comfort_rear = section(page, "Rear-end").split("comfort and throughput")[1]
    comfort_cross = section(page, "Crossing pedestrians").split("comfort and throughput")[1]
    assert "| `aeb` | 1/2 |" in comfort_rear and "| `aeb` | 0/2 |" in comfort_cross


def test_collisions_are_classed_against_the_sensor_bound_not_the_old_oracle():
    from sim_bench.studies import collision_attribution as ca

    rows = [row("cpna_25", "oracle-physical", 1), row("cpna_25", "oracle-sensor-bound", 1, collision=1, impact=0.3),
            row("cpna_25", "oracle-sensor", 1), row("cpna_25", "eeec", 1, collision=1, impact=1.0),
            row("cpna_25", "oracle-physical", 2), row("cpna_25", "oracle-sensor-bound", 2),
            row("cpna_25", "oracle-sensor", 2, collision=1), row("cpna_25", "eeec", 2, collision=1, impact=1.0),
            row("cpna_25", "oracle-physical", 3, collision=1, impact=0.2), row("cpna_25", "oracle-sensor-bound", 3)]
    cls = ca.classify(rows)
    assert cls[("cpna_25", "nominal", 1, "eeec")] == "sensor-limited"      # the bound hit it too
    assert cls[("cpna_25", "nominal", 2, "eeec")] == "decision-limited"    # the bound avoided it
    assert cls[("cpna_25", "nominal", 3, "oracle-physical")] == "unavoidable"
    # where the bound avoided what the physical oracle hit, the page says so
    assert ca.bound_beats_physical(rows) == [("cpna_25", "nominal", 3)]


def test_contacts_at_a_standstill_are_shown_apart_beside_the_impact_quantiles(tmp_path):
    rows = [row("cpna_25", "eeec", 1, collision=1, impact=0.02, obj="pedestrian"),
            row("cpna_25", "eeec", 2, collision=1, impact=1.5, obj="pedestrian")]
    page = write_report(result(tmp_path, ("eeec",), rows), tmp_path / "page.md").read_text()
    assert "| 0.02 / 1.50 / 1.50 (1 below 0.1 m/s) |" in section(page, "Crossing pedestrians")
