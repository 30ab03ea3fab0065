"""Compiled copies of the bench's hot modules (issue 26): the same .py files built with Cython,
used only while each copy is of the source as it is now.

One definition: the .py file. `build()` compiles the modules of MODULES unchanged (Cython's
pure-Python mode: no .pyx, no annotations it needs) into `compiled_dir()`, outside the source
tree, with a manifest of each source's SHA-256. `install()` (run by `import sim_bench`) puts a
finder first on sys.meta_path that loads a module's compiled copy when the manifest's hash is
the source file's hash now, and otherwise lets the .py load as always: an edited module runs
interpreted until the next build, never a stale copy. EEEC_INTERPRETED=1 turns the copies off.

Modules of `eeec` (the daemon's core at the bench's side) are compiled too, but the product never
imports this: `eeec run` alone runs interpreted, and the bench uses their copies once
`sim_bench` is imported first (it is, by every bench entry point).

The arithmetic is CPython's either way (untyped code compiled calls the same float and int
operations), so a run's bytes are the same compiled or interpreted (tests/bench_physics/test_compiled.py).
"""
from __future__ import annotations

import hashlib
import importlib.abc
import importlib.machinery
import importlib.util
import json
import os
import pathlib
import sys
import sysconfig
from typing import Any, Sequence

# the 1 kHz step and the events it runs (perf/breakdown.py): the plant, the boards' glue, the bench
# loop, and the daemon core's per-frame path
MODULES = (
    "sim_bench.vehicle", "sim_bench.world", "sim_bench.road_users", "sim_bench.sonar",
    "sim_bench.physics_loop", "sim_bench.bench", "sim_bench.boards", "sim_bench.emulated_rig",
    "sim_bench.fwlogic", "sim_bench.vlink", "sim_bench.driven_blind", "sim_bench.safety_watch",
    "sim_bench.summary", "sim_bench.lockstep_daemon",
    "eeec.daemon.core", "eeec.daemon.supervisor", "eeec.runlog", "eeec.protocol.codec",
    "eeec.protocol.framing", "eeec.protocol._base", "eeec.amygdala.agent", "eeec.fuzzy.fast",
)
OFF_ENV = "EEEC_INTERPRETED"        # "1": every module interpreted
DIR_ENV = "EEEC_COMPILED_DIR"       # where the copies are (default: build/compiled/<ABI> of the tree)
MANIFEST = "manifest.json"
REPO = pathlib.Path(__file__).resolve().parents[1]
_EXT = importlib.machinery.EXTENSION_SUFFIXES[0]     # ".cpython-311-x86_64-linux-gnu.so"


class CompileError(Exception):
    """The copies could not be built (no Cython, no C compiler, a module Cython refuses)."""


def compiled_dir() -> pathlib.Path:
    """Where this interpreter's copies live: EEEC_COMPILED_DIR, else build/compiled/<ABI> of the tree."""
    env = os.environ.get(DIR_ENV)
    abi = sysconfig.get_config_var("SOABI") or sys.implementation.cache_tag
    return pathlib.Path(env) if env else REPO / "build" / "compiled" / abi


def source_path(name: str) -> pathlib.Path:
    """The .py file module `name` loads from when interpreted (its parent package is imported)."""
    parent, _, last = name.rpartition(".")
    pkg = importlib.import_module(parent)
    spec = importlib.machinery.PathFinder.find_spec(name, list(pkg.__path__))
    if spec is None or spec.origin is None or not spec.origin.endswith(".py"):
        raise CompileError(f"module {name!r}: no .py source found")
    return pathlib.Path(spec.origin)


def _digest(path: pathlib.Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


class CompiledFinder(importlib.abc.MetaPathFinder):
    """Finds the compiled copy of a module of the manifest whose source is unchanged since the build."""

    def __init__(self, where: pathlib.Path) -> None:
        self.where = where
        self._manifest: dict[str, str] | None = None
        self.loaded: list[str] = []          # the modules this process runs compiled
        self.stale: list[str] = []           # in the manifest, but the source changed since: interpreted

    def manifest(self) -> dict[str, str]:
        if self._manifest is None:
            try:
                data = json.loads((self.where / MANIFEST).read_text())
                self._manifest = dict(data.get("modules", {})) if data.get("ext_suffix") == _EXT else {}
            except (OSError, ValueError):
                self._manifest = {}
        return self._manifest

    def find_spec(self, fullname: str, path: Sequence[str] | None = None, target: Any = None) -> Any:
        if fullname not in _WANTED:
            return None                      # every other import: one set look-up
        want = self.manifest().get(fullname)
        lib = self.where / (fullname.replace(".", "/") + _EXT)
        if want is None or not lib.exists():
            return None
        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is None or spec.origin is None or _digest(pathlib.Path(spec.origin)) != want:
            self.stale.append(fullname)
            return None                      # the source changed since the build: interpreted
        self.loaded.append(fullname)
        loader = importlib.machinery.ExtensionFileLoader(fullname, str(lib))
        return importlib.util.spec_from_file_location(fullname, lib, loader=loader)


_WANTED = frozenset(MODULES)
_finder: CompiledFinder | None = None


def install() -> CompiledFinder | None:
    """Put the finder first on sys.meta_path (once); None when EEEC_INTERPRETED=1."""
    global _finder
    if os.environ.get(OFF_ENV) == "1":
        return None
    if _finder is None:
        _finder = CompiledFinder(compiled_dir())
        sys.meta_path.insert(0, _finder)
    return _finder


def status() -> dict[str, str]:
    """Each module of MODULES: "compiled" (its copy matches its source), "stale" (the source changed
    since the build), "not built"; without importing any of them."""
    where = compiled_dir()
    finder = CompiledFinder(where)
    out = {}
    for name in MODULES:
        want = finder.manifest().get(name)
        if want is None or not (where / (name.replace(".", "/") + _EXT)).exists():
            out[name] = "not built"
        else:
            out[name] = "compiled" if _digest(source_path(name)) == want else "stale"
    return out


def build(where: pathlib.Path | None = None, modules: Sequence[str] = MODULES, jobs: int = 2) -> list[str]:
    """Compile `modules` into `where` (default `compiled_dir()`) and write the manifest: the modules
    built. Raises CompileError when Cython or the C compiler is missing or fails."""
    where = compiled_dir() if where is None else where
    try:
        from Cython.Build import cythonize       # the `fast` extra: absent, the bench runs interpreted
        from setuptools import Distribution, Extension
        from setuptools.command.build_ext import build_ext
    except ImportError as exc:
        raise CompileError(f"{exc.name or exc} is not installed (pip install cython)") from None
    where = where.resolve()
    where.mkdir(parents=True, exist_ok=True)
    (where / MANIFEST).unlink(missing_ok=True)   # a half-built folder is never taken as built
    # the sources are copied in and compiled there: the copy's digest is the manifest's, exactly,
    # and the C files and objects get short paths of their own (src/, c/, tmp/ under `where`)
    digests = {}
    for name in modules:
        rel = pathlib.Path("src", *name.split(".")).with_suffix(".py")
        (where / rel).parent.mkdir(parents=True, exist_ok=True)
        data = source_path(name).read_bytes()
        (where / rel).write_bytes(data)
        digests[name] = hashlib.sha256(data).hexdigest()
        # distutils' parallel compiles race to make the object folders: made here first
        (where / "tmp" / "c" / rel).parent.mkdir(parents=True, exist_ok=True)
    exts = [Extension(name, [str(pathlib.Path("src", *name.split(".")).with_suffix(".py"))],
                      extra_compile_args=["-O2", "-g0"]) for name in modules]
    cwd = os.getcwd()
    try:
        os.chdir(where)      # cythonize and build_ext name their outputs by the sources' relative paths
        # annotation_typing off: Cython would make a `float` argument a C double (an int passed in
        # would come out as 5.0, a None would raise); untyped, every value stays the Python object
        exts = cythonize(exts, language_level=3, quiet=True, build_dir="c",
                         compiler_directives={"binding": True, "annotation_typing": False})
        dist = Distribution({"ext_modules": exts, "script_name": "sim_bench.compiled"})
        cmd = build_ext(dist)
        cmd.build_lib, cmd.build_temp, cmd.parallel = ".", "tmp", max(1, jobs)
        cmd.ensure_finalized()
        cmd.run()
    except Exception as exc:    # Cython's and distutils' errors have no common base: say what failed
        raise CompileError(f"{type(exc).__name__}: {exc}") from None
    finally:
        os.chdir(cwd)
    built = {n: digests[n] for n in modules if (where / (n.replace(".", "/") + _EXT)).exists()}
    (where / MANIFEST).write_text(json.dumps({"ext_suffix": _EXT, "modules": built}, indent=1) + "\n")
    return sorted(built)
