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
