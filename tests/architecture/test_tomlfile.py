"""One TOML reader and one "shipped name or path" resolver (eeec.tomlfile), used by every module
that reads a TOML file: the same clear errors, naming the file, the key and the value."""
from __future__ import annotations

import ast
import pathlib

import pytest

from eeec import tomlfile
from eeec.amygdala.config import ConfigError as AgentConfigError, load_config as load_agent_config
from eeec.baselines.params import ParamsError, shipped_path
from eeec.daemon.config import ConfigError, load_config
from eeec.fuzzy.model import ModelError, load_model, model_path
from sim_bench.scenario import ScenarioError, load_scenario
from sim_bench.studies.compare import CompareError, load_suite
from sim_bench.traffic.datafiles import read_toml as traffic_toml
from sim_bench.traffic.expression import ChannelError, ChannelParams

REPO = pathlib.Path(__file__).resolve().parents[2]


class Bad(ValueError):
    pass


def test_only_the_loader_parses_toml():
    users = []
    for root in ("host/eeec", "sim_bench"):
        for path in sorted((REPO / root).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                    [node.module or ""] if isinstance(node, ast.ImportFrom) else []
                if any(n.split(".")[0] in ("tomllib", "tomli", "toml") for n in names):
                    users.append(str(path.relative_to(REPO)))
    assert users == ["host/eeec/tomlfile.py"]


def test_a_path_or_a_shipped_name(tmp_path):
    folder = tmp_path / "shipped"
    (folder / "sub").mkdir(parents=True)
    (folder / "a.toml").write_text("x = 1\n")
    (folder / "sub" / "b.toml").write_text("x = 2\n")
    assert tomlfile.shipped_names(folder) == ["a"]
    assert tomlfile.shipped_names(folder, recursive=True) == ["a", "sub/b"]
    assert tomlfile.read_toml(tomlfile.resolve("a", folder, "thing", Bad)) == {"x": 1}
    assert tomlfile.read_toml(tomlfile.resolve("sub/b", folder, "thing", Bad)) == {"x": 2}
    own = tmp_path / "own.toml"
    own.write_text("x = 3\n")
    assert tomlfile.resolve(str(own), folder, "thing", Bad) == own       # a path wins
    with pytest.raises(Bad, match=r"^thing 'c': no such file or shipped thing \(shipped: a, sub/b\)$"):
        tomlfile.resolve("c", folder, "thing", Bad, recursive=True)


def test_a_missing_unreadable_or_broken_file_is_named(tmp_path):
    with pytest.raises(Bad, match=r"gone.toml: no such file$"):
        tomlfile.read_toml(tmp_path / "gone.toml", error=Bad)
    (tmp_path / "latin.toml").write_bytes(b"x = '\xe9'\n")
    with pytest.raises(Bad, match=r"latin.toml: cannot read: "):
        tomlfile.read_toml(tmp_path / "latin.toml", error=Bad)
    (tmp_path / "broken.toml").write_text("x = [1\n")
    with pytest.raises(Bad, match=r"broken.toml: not valid TOML: "):
        tomlfile.read_toml(tmp_path / "broken.toml", error=Bad)


def test_unknown_keys_and_bad_numbers_name_the_key_and_the_value():
    with pytest.raises(Bad, match=r"^f.toml: unknown key 'sedes' \(known: seeds, target\)$"):
        tomlfile.check_keys({"seeds": 1, "sedes": 2}, ("target", "seeds"), "f.toml", Bad)
    tomlfile.check_keys({"seeds": 1}, ("target", "seeds"), "f.toml", Bad)
    assert tomlfile.number(0.5, "[a] b", Bad, 0.0, 1.0) == 0.5
    assert tomlfile.number(3.0, "n", Bad, 0, integer=True) == 3 and isinstance(tomlfile.number(3.0, "n", Bad, integer=True), int)
    assert tomlfile.number(1.0, "[a] b", Bad, 0.0, 1.0) == 1.0
    for value, message in [(1.5, r"\[a\] b = 1.5: must be <= 1"), (-1, r"\[a\] b = -1: must be >= 0"),
                           (True, r"\[a\] b = True: must be a finite number"),
                           ("1", r"\[a\] b = '1': must be a finite number"),
                           (float("nan"), r"\[a\] b = nan: must be a finite number")]:
        with pytest.raises(Bad, match=message):
            tomlfile.number(value, "[a] b", Bad, 0.0, 1.0)
    with pytest.raises(Bad, match=r"n = 0: must be > 0"):
        tomlfile.number(0, "n", Bad, 0, lo_open=True)
    with pytest.raises(Bad, match=r"n = 1.5: must be an integer"):
        tomlfile.number(1.5, "n", Bad, 0, integer=True)


@pytest.mark.parametrize("load, error", [
    (load_config, ConfigError), (load_agent_config, AgentConfigError), (load_model, ModelError),
    (load_scenario, ScenarioError), (load_suite, CompareError),
    (lambda p: traffic_toml(str(p), "profiles", "profile", Bad), Bad),
])
def test_every_loader_gives_the_same_errors_as_its_own_class(load, error, tmp_path):
    with pytest.raises(error, match=r"gone.toml'?: no such file"):
        load(tmp_path / "gone.toml")
    (tmp_path / "broken.toml").write_text("x = [1\n")
    with pytest.raises(error, match=r"broken.toml'?: not valid TOML"):
        load(tmp_path / "broken.toml")


@pytest.mark.parametrize("load, error, what", [
    (load_scenario, ScenarioError, "scenario"), (load_suite, CompareError, "suite"),
    (model_path, ModelError, "model"), (shipped_path, ParamsError, "baseline data file"),
    (lambda n: traffic_toml(n, "profiles", "profile", Bad), Bad, "profile"),
])
def test_every_shipped_name_is_resolved_alike(load, error, what):
    with pytest.raises(error, match=rf"^{what} 'no_such_name': no such file or shipped {what} \(shipped: "):
        load("no_such_name")


# ---------------------------------------------------------------- one range check (issue 24 part 4)

def test_bounds_take_their_ends_closed_unless_declared_open():
    closed, opened = tomlfile.Bounds(0.0, 1.0), tomlfile.Bounds(0.0, 1.0, lo_open=True, hi_open=True)
    assert closed.check(0.0, "k", Bad) == 0.0 and closed.check(1, "k", Bad) == 1.0
    assert opened.check(0.5, "k", Bad) == 0.5
    for value, message in [(0.0, r"^k = 0.0: must be > 0.0$"), (1.0, r"^k = 1.0: must be < 1.0$")]:
        with pytest.raises(Bad, match=message):
            opened.check(value, "k", Bad)
    for value, message in [(-0.001, r"^k = -0.001: must be >= 0.0$"), (1.001, r"^k = 1.001: must be <= 1.0$")]:
        with pytest.raises(Bad, match=message):
            closed.check(value, "k", Bad)
    with pytest.raises(Bad, match=r"^\[boards.motor\] x = 3000: must be <= 250 ms$"):
        tomlfile.Bounds(10, 250, integer=True, unit="ms").check(3000, "[boards.motor] x", Bad)
    assert str(closed) == "[0.0, 1.0]" and str(opened) == "(0.0, 1.0)" and str(tomlfile.Bounds(2)) == "[2, inf)"


def test_typed_values_say_the_same_thing_for_every_type():
    assert tomlfile.value(3, float, "k", Bad) == 3.0 and isinstance(tomlfile.value(3, float, "k", Bad), float)
    assert tomlfile.value("tracker", str, "k", Bad, choices=("regression", "tracker")) == "tracker"
    whole = tomlfile.value(3, int, "k", Bad, tomlfile.Bounds(0.0, 10.0))
    assert whole == 3 and isinstance(whole, int)
    for raw, kind, extra, message in [
        (1, bool, {}, r"^k = 1: must be true or false$"),
        (3.0, int, {}, r"^k = 3.0: must be an integer$"),
        (True, int, {}, r"^k = True: must be an integer$"),
        ("1", float, {}, r"^k = '1': must be a finite number$"),
        (float("inf"), float, {}, r"^k = inf: must be a finite number$"),
        (7, str, {}, r"^k = 7: must be a string$"),
        ("kalman", str, {"choices": ("regression", "tracker")}, r"^k = 'kalman': must be one of regression, tracker$"),
        (0, int, {"bounds": tomlfile.Bounds(1)}, r"^k = 0: must be >= 1$"),
    ]:
        with pytest.raises(Bad, match=message):
            tomlfile.value(raw, kind, "k", Bad, **extra)


def _scenario(tmp_path, text):
    (tmp_path / "bad.toml").write_text('name = "bad"\n' + text)
    return load_scenario(tmp_path / "bad.toml")


@pytest.mark.parametrize("load, error, message", [
    (lambda tmp: load_config(_write(tmp, "[v2v]\nport = 0\n")), ConfigError, r"daemon.toml: \[v2v\] port = 0: must be >= 1$"),
    (lambda tmp: load_config(_write(tmp, "[timeouts]\nsonar_loss_s = 0.31\n")), ConfigError,
     r"daemon.toml: \[timeouts\] sonar_loss_s = 0.31: must be <= 0.3$"),
    (lambda tmp: load_agent_config(_write(tmp, "[fear]\nthreshold = 1.0\n")), AgentConfigError,
     r"^fear.threshold = 1.0: must be < 1.0$"),
    (lambda tmp: _scenario(tmp, "dt_s = 0.5\n"), ScenarioError, r"^bad.toml: dt_s = 0.5: must be <= 0.1$"),
    (lambda tmp: _scenario(tmp, "[ego.vehicle]\nmass_kg = 0\n"), ScenarioError,
     r"^bad.toml: ego.vehicle.mass_kg = 0: must be > 0.0$"),
    (lambda tmp: _channel({"loss": 1.5}), ChannelError, r"^v2v.loss = 1.5: must be <= 1.0$"),
])
def test_every_loader_refuses_a_value_out_of_range_with_the_same_text(load, error, message, tmp_path):
    with pytest.raises(error, match=message):
        load(tmp_path)


def _write(tmp_path, text):
    (tmp_path / "daemon.toml").write_text(text)
    return tmp_path / "daemon.toml"


def _channel(table):
    return ChannelParams.from_dict(table)


def test_no_loader_keeps_its_own_range_metadata():
    """Ranges are declared with tomlfile.bounded/Bounds; a hand-made {"lo": ...} field metadata or a
    lo/hi comparison table of its own would be a second mechanism."""
    found = []
    for root in ("host/eeec", "sim_bench"):
        for path in sorted((REPO / root).rglob("*.py")):
            if path.name == "tomlfile.py":
                continue
            text = path.read_text()
            if '"lo_open":' in text or 'metadata={"lo"' in text or 'meta["lo"]' in text or 'meta.get("lo")' in text:
                found.append(str(path.relative_to(REPO)))
    assert not found, found
