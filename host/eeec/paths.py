"""Where things are: the firmware and harness sources, where they are built, where outputs go.

The sources (firmware/ with its Makefile and lib/, protocol/generated/, sim_bench/harness/)
come from, in this order: $EEEC_SOURCE_ROOT; the checkout this package runs from (an
editable install, or the tree itself); the copy shipped in the package (`eeec/_sources`,
written by setup.py's build_py into a wheel). They are built (make) in place when they
are a writable checkout, else in a copy under the user's cache directory
($XDG_CACHE_HOME/eeec or ~/.cache/eeec; %LOCALAPPDATA%\\eeec on Windows), one per
version of the sources, made on first use. Nothing is written into site-packages.

Outputs of `eeec bench`, its sweeps and `eeec compare` go under ./runs of the current
directory unless told otherwise (`runs_dir`).
"""
from __future__ import annotations

import hashlib
import os
import pathlib
import shutil
import subprocess
import tempfile

PACKAGE = pathlib.Path(__file__).resolve().parent
SHIPPED = PACKAGE / "_sources"                 # package data of a wheel install
CHECKOUT = PACKAGE.parents[1]                  # host/eeec -> the repository, when run from one
MANIFEST = "SOURCES.sha256"                    # in SHIPPED: the digest of what was shipped

# what is needed to build the firmware, its native logic library and the simavr harness
# (paths relative to the source root; setup.py ships exactly these)
SOURCE_DIRS = ("firmware/lib", "firmware/thalamus", "firmware/motor", "firmware/tools", "protocol/generated",
               "protocol/cpp",
               "sim_bench/harness")
SOURCE_FILES = ("firmware/Makefile",)
SKIP_DIRS = {"build", "__pycache__", ".pio"}


class SourcesError(RuntimeError):
    """The firmware/harness sources are not to be found, or a build of them failed."""


def _is_tree(root: pathlib.Path) -> bool:
    return (root / "firmware" / "Makefile").is_file()


def source_root() -> pathlib.Path:
    """The tree holding firmware/, protocol/generated/ and sim_bench/harness/."""
    env = os.environ.get("EEEC_SOURCE_ROOT")
    if env:
        root = pathlib.Path(env).resolve()
        if not _is_tree(root):
            raise SourcesError(f"EEEC_SOURCE_ROOT={env}: no firmware/Makefile there")
        return root
    for root in (CHECKOUT, SHIPPED):
        if _is_tree(root):
            return root
    raise SourcesError(f"the firmware sources are neither in a checkout ({CHECKOUT}) nor shipped ({SHIPPED}): "
                       "reinstall eeec, or set EEEC_SOURCE_ROOT to a checkout")


def cache_dir() -> pathlib.Path:
    """The user's cache directory for eeec ($XDG_CACHE_HOME/eeec, ~/.cache/eeec, %LOCALAPPDATA%\\eeec)."""
    base = os.environ.get("XDG_CACHE_HOME") or (os.environ.get("LOCALAPPDATA") if os.name == "nt" else None)
    return pathlib.Path(base or pathlib.Path.home() / ".cache") / "eeec"


def runs_dir() -> pathlib.Path:
    """Where outputs go by default: ./runs under the current directory."""
    return pathlib.Path.cwd() / "runs"


def source_files(root: pathlib.Path) -> list[pathlib.Path]:
    """The source files to build from, relative to `root` (sorted; build outputs left out)."""
    out = [pathlib.Path(f) for f in SOURCE_FILES if (root / f).is_file()]
    for d in SOURCE_DIRS:
        for dirpath, dirnames, filenames in os.walk(root / d):
            dirnames[:] = sorted(n for n in dirnames if n not in SKIP_DIRS)
            out += [pathlib.Path(dirpath, n).relative_to(root) for n in filenames if not n.endswith((".pyc", ".d", ".o"))]
    return sorted(out)


def digest(root: pathlib.Path) -> str:
    """A digest of the sources: the shipped manifest, else computed over the files."""
    manifest = root / MANIFEST
    if manifest.is_file():
        return manifest.read_text().strip()
    h = hashlib.sha256()
    for rel in source_files(root):
        h.update(rel.as_posix().encode() + b"\0" + (root / rel).read_bytes() + b"\0")
    return h.hexdigest()[:16]


def _writable_checkout(root: pathlib.Path) -> bool:
    # the shipped copy is never built in place: nothing is written into site-packages
    return root != SHIPPED and all(os.access(root / d, os.W_OK) for d in ("firmware", "sim_bench/harness")
                                   if (root / d).is_dir())


def build_tree() -> pathlib.Path:
    """The tree make runs in (same layout as the sources): the checkout if writable, else a cache copy.

    A path only: `prepare()` makes the copy."""
    root = source_root()
    if _writable_checkout(root):
        return root
    return cache_dir() / f"build-{digest(root)}"


def prepare() -> pathlib.Path:
    """The build tree, copied from the sources first when it is a cache copy not made yet."""
    root, tree = source_root(), build_tree()
    if tree == root or (tree / ".complete").is_file():
        return tree
    tree.parent.mkdir(parents=True, exist_ok=True)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix=tree.name + ".", dir=tree.parent))
    try:
        for rel in source_files(root):
            (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(root / rel, tmp / rel)
        (tmp / ".complete").write_text(f"copied from {root}\n")
        try:
            tmp.rename(tree)
        except OSError:          # another process made it meanwhile
            if not (tree / ".complete").is_file():
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return tree


def make(folder: str, *targets: str) -> pathlib.Path:
    """`make -s -C <build tree>/<folder> targets` (incremental); returns that folder.
    SourcesError with make's output when it fails."""
    where = prepare() / folder
    try:
        proc = subprocess.run(["make", "-s", "-C", str(where), *targets], capture_output=True, text=True)
    except OSError as exc:
        raise SourcesError(f"cannot run make for {where}: {exc} (install make and a C++ compiler)") from exc
    if proc.returncode != 0:
        raise SourcesError(f"make -C {where} {' '.join(targets)} failed ({proc.returncode}):\n"
                           f"{proc.stdout}{proc.stderr}")
    return where


def firmware_build_dir() -> pathlib.Path:
    return build_tree() / "firmware" / "build"


def harness_exe() -> pathlib.Path:
    return build_tree() / "sim_bench" / "harness" / "build" / "eeec-avr"
