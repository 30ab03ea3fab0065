"""eeec-plus on the HIL: both firmware ELFs (firmware/build, made by the fixture) in simavr, stepped in
lockstep with the bench, the daemon driving eeec-plus (`eeec bench stationary_hazard_10m --controller
eeec-plus --hil`): the motor board is armed, the car drives, and it stops short of the hazard."""
import pytest

from eeec.runlog import read_log
from sim_bench.bench import run_bench
from sim_bench.bench_options import BenchOptions

pytestmark = [pytest.mark.hil, pytest.mark.slow]


def test_hil_eeec_plus_arms_drives_and_stops_short_of_the_hazard(tmp_path, firmware_elves, avr_harness):
    res = run_bench(BenchOptions("stationary_hazard_10m", seed=1, duration_s=14.0, hil=True, out_dir=tmp_path,
                                 plots=False, controller="eeec-plus", elves=firmware_elves, harness=avr_harness))
    s = res.summary
    assert s["mode"].startswith("hil"), s["mode"]
    log = read_log(res.log_path)
    assert log.meta["controller"] == "eeec-plus"
    events = [e.name for e in log.events]
    assert "armed" in events, events                               # the daemon armed the motor ELF ...
    assert any(t.armed for t in res.truth)                         # ... and the ELF says so on its pins' side
    top = max(t.ego_speed_mps for t in res.truth)
    assert top > 1.0, top                                          # it drove, not crept
    moved = res.truth[-1].ego_x_m - res.truth[0].ego_x_m
    assert moved > 5.0, moved
    assert not s["collision"], s
    assert s["final_speed_mps"] < 0.05 and s["final_gap_m"] is not None and s["final_gap_m"] > 0.3, s
    states = {r.get("ctrl_state") for r in log.ticks}
    assert {"cruise", "follow"} & states and log.has("desired_gap_m"), states   # its gap law drove
