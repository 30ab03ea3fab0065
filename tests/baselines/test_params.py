"""Parameter files, the registry and the actuator mapping: errors name the key; the numbers
that describe the platform agree with the bench's vehicle model."""
from __future__ import annotations

import dataclasses
import subprocess
import sys

import pytest

from eeec.baselines.actuator import coast_decel, load_actuator, to_command
from eeec.baselines.params import ParamsError, load_params, param
from eeec.controller_registry import ControllerError, controllers, make_controller
from sim_bench.vehicle import SURFACES, G, VehicleParams


def test_actuator_numbers_are_the_bench_vehicles():
    a, v = load_actuator(), VehicleParams()
    assert a.brake_full_mps2 == pytest.approx(min(v.brake_decel_max_mps2, SURFACES["dry"] * G), abs=1e-3)
    assert a.coast_mps2_per_mps == pytest.approx(v.stall_force_n / (v.mass_kg * v.no_load_speed_mps))
    assert a.rolling_mps2 == pytest.approx(v.rolling_resistance * G, abs=1e-3)


def test_a_deceleration_beyond_coasting_goes_to_the_brake():
    a = load_actuator()
    assert to_command(0.5, 2.0, a).brake == 0.0
    assert to_command(-coast_decel(2.0, a) + 0.01, 2.0, a).brake == 0.0
    c = to_command(-5.0, 2.0, a)
    assert c.brake == pytest.approx((5.0 - coast_decel(2.0, a)) / a.brake_full_mps2)
    assert to_command(-50.0, 2.0, a).brake == 1.0


@pytest.mark.parametrize("text, words", [
    ("min_gap_m = 'x'\n", ["min_gap_m", "'x'", "finite number"]),
    ("min_gap_m = -1.0\n", ["min_gap_m", "-1.0", ">= 0"]),
    ("tailgate = 1\n", ["unknown key", "tailgate"]),
])
def test_a_bad_params_file_names_the_key_and_value(tmp_path, text, words):
    f = tmp_path / "p.toml"
    f.write_text(text)
    with pytest.raises(ControllerError) as exc:
        make_controller(f"idm:{f}")
    for w in words:
        assert w in str(exc.value)


def test_unknown_controller_and_eeec_only_options_are_refused():
    with pytest.raises(ControllerError, match="'pid'"):
        make_controller("pid")
    with pytest.raises(ControllerError, match="--model"):
        make_controller("acc", model="whatever.toml")


def test_aeb_stages_must_nest(tmp_path):
    f = tmp_path / "aeb.toml"
    f.write_text("partial_ttc_s = 3.0\n")
    with pytest.raises(ControllerError, match="nest"):
        make_controller(f"aeb:{f}")


def test_every_registered_controller_builds():
    for name in controllers():
        c = make_controller(name)
        assert c.name == name


def test_cli_refuses_a_bad_params_file_before_any_run(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("headway_s = 99\n")
    p = subprocess.run([sys.executable, "-m", "eeec.cli", "bench", "comparison/ccrs", "--controller", f"acc:{f}"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "headway_s = 99" in p.stderr and "<= 10" in p.stderr
    p = subprocess.run([sys.executable, "-m", "eeec.cli", "run", "--thalamus", "x", "--motor", "y",
                        "--controller", "nope"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "'nope'" in p.stderr


def test_params_error_is_a_value_error():
    assert issubclass(ParamsError, ValueError)


def test_eeec_declares_exactly_the_run_logs_eeec_columns():
    from eeec.amygdala import EEECAgent
    from eeec.runlog import EEEC_COLUMNS

    assert list(EEECAgent.log_columns) == EEEC_COLUMNS


@dataclasses.dataclass(frozen=True)
class _Kinds:
    gain: float = param(0.0, 5.0)
    steps: int = param(1, 10, kind=int)
    vsafe: bool = param(kind=bool)
    mode: str = param(kind=str)


def test_params_are_checked_by_tomlfile_kind_by_kind(tmp_path):
    """Every kind comes back as tomlfile.value gives it: an integer for a float key is a float, an
    int key stays an int; a bad value is refused with the file, the key, the value and the reason."""
    f = tmp_path / "kinds.toml"
    f.write_text('gain = 2\nsteps = 3\nvsafe = true\nmode = "x"\n')
    p = load_params(_Kinds, str(f))
    assert (p.gain, p.steps, p.vsafe, p.mode) == (2.0, 3, True, "x")
    assert type(p.gain) is float and type(p.steps) is int
    assert load_params(_Kinds, str(f), {"gain": 1.5}).gain == 1.5
    for override, reason in [({"gain": 6}, "gain = 6: must be <= 5.0"), ({"gain": "1"}, "gain = '1': must be a finite number"),
                             ({"gain": True}, "gain = True: must be a finite number"),
                             ({"steps": 2.0}, "steps = 2.0: must be an integer"),
                             ({"steps": 0}, "steps = 0: must be >= 1"),
                             ({"vsafe": 1}, "vsafe = 1: must be true or false"),
                             ({"mode": 3}, "mode = 3: must be a string")]:
        with pytest.raises(ParamsError) as exc:
            load_params(_Kinds, str(f), override)
        assert str(exc.value) == f"{f} parameters: {reason}"
    f.write_text('gain = 2\nsteps = 3.0\nvsafe = true\nmode = "x"\n')      # in a file: the file named
    with pytest.raises(ParamsError, match=r"kinds.toml: steps = 3.0: must be an integer$"):
        load_params(_Kinds, str(f))
