"""The compiled copies of the bench's hot modules (sim_bench.compiled): one definition, the .py
file, runs compiled or interpreted with the same bytes, and an edited source never runs as its
old copy. Two small modules are compiled here (into a temporary folder) to test the mechanism
whatever the tree's own build holds; perf/digests.py compares whole runs of every copy."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from sim_bench import compiled

SMALL = ["sim_bench.vehicle", "sim_bench.road_users"]
PROBE = ("import sys, sim_bench, sim_bench.vehicle as v, sim_bench.road_users as r\n"
         "from sim_bench import compiled\n"
         "print(v.__file__.endswith('.py'), r.__file__.endswith('.py'), compiled._finder and compiled._finder.stale)\n")


@pytest.fixture(scope="module")
def small_build(tmp_path_factory):
    where = tmp_path_factory.mktemp("compiled")
    assert compiled.build(where, SMALL, jobs=2) == sorted(SMALL)
    return where


def _env(where, interpreted: bool) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != compiled.OFF_ENV}
    env[compiled.DIR_ENV] = str(where)
    if interpreted:
        env[compiled.OFF_ENV] = "1"
    return env


def _run(code: str, where, interpreted: bool = False, *args: str) -> str:
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=600,
                         env=_env(where, interpreted), check=True)
    return out.stdout.strip()


def test_the_finder_loads_the_copies_of_unchanged_sources(small_build):
    assert _run(PROBE, small_build) == "False False []"
    # EEEC_INTERPRETED=1: the .py files, whatever is built
    assert _run(PROBE, small_build, True) == "True True None"


def test_an_edited_source_runs_interpreted_not_as_its_old_copy(small_build, tmp_path):
    where = tmp_path / "c"
    shutil.copytree(small_build, where)
    manifest = json.loads((where / compiled.MANIFEST).read_text())
    manifest["modules"]["sim_bench.vehicle"] = "0" * 64       # as if vehicle.py changed after the build
    (where / compiled.MANIFEST).write_text(json.dumps(manifest))
    assert _run(PROBE, where) == "True False ['sim_bench.vehicle']"


def test_a_copy_built_for_another_interpreter_is_not_loaded(small_build, tmp_path):
    where = tmp_path / "c"
    shutil.copytree(small_build, where)
    manifest = json.loads((where / compiled.MANIFEST).read_text())
    manifest["ext_suffix"] = ".cpython-39-x86_64-linux-gnu.so"
    (where / compiled.MANIFEST).write_text(json.dumps(manifest))
    assert _run(PROBE, where) == "True True []"


def test_a_bench_run_gives_the_same_bytes_compiled_and_interpreted(small_build, tmp_path):
    code = ("import sys, hashlib, pathlib\n"
            "from sim_bench.bench import run_bench\nfrom sim_bench.bench_options import BenchOptions\n"
            "import sim_bench.vehicle as v\n"
            "out = pathlib.Path(sys.argv[1])\n"
            "run_bench(BenchOptions('stationary_hazard_10m', seed=2, out_dir=out, plots=False, duration_s=4.0))\n"
            "print(v.__file__.endswith('.py'), *(hashlib.md5((out / f).read_bytes()).hexdigest()\n"
            "      for f in ('run.csv', 'truth.csv', 'summary.json')))\n")
    runs = {mode: _run(code, small_build, mode == "interpreted", str(tmp_path / mode)).split()
            for mode in ("compiled", "interpreted")}
    assert runs["compiled"][0] == "False" and runs["interpreted"][0] == "True"
    assert runs["compiled"][1:] == runs["interpreted"][1:]


def test_without_cython_the_build_says_so(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "Cython.Build", None)     # an import of it fails
    with pytest.raises(compiled.CompileError, match="not installed"):
        compiled.build(tmp_path, SMALL)
    assert not (tmp_path / compiled.MANIFEST).exists()
