"""Metadata is in pyproject.toml. This only ships the firmware and harness sources.

A wheel gets a copy of what `eeec.paths.SOURCE_DIRS`/`SOURCE_FILES` name (the firmware's
Makefile and lib/, the sketches, the generated protocol headers, the simavr harness) as
package data under eeec/_sources, with a digest of them (SOURCES.sha256): an installed
eeec builds its native logic library and the harness from it into the user's cache
(eeec/paths.py). An editable install uses the checkout itself.
"""
import importlib.util
import pathlib
import shutil

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = pathlib.Path(__file__).resolve().parent


def _paths_module():
    spec = importlib.util.spec_from_file_location("_eeec_paths", HERE / "host" / "eeec" / "paths.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class BuildPyWithSources(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        paths = _paths_module()
        dest = pathlib.Path(self.build_lib) / "eeec" / "_sources"
        shutil.rmtree(dest, ignore_errors=True)
        for rel in paths.source_files(HERE):
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(HERE / rel, dest / rel)
        (dest / paths.MANIFEST).write_text(paths.digest(HERE) + "\n")


setup(cmdclass={"build_py": BuildPyWithSources})
