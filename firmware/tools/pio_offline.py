"""Runs PlatformIO offline on firmware/platformio.ini with the local platforms.

Nothing in platformio.ini changes: a generated configuration reads it and then
overrides each environment's `platform` with its local stand-in (stock platform
name -> tools/pio-platforms/<dir>). PlatformIO's own parts that it would download
are laid out from what is installed here:

* tool-scons (PlatformIO's build engine) from the SCons that pip installed beside
  platformio (both pinned in pyproject.toml's `pio` extra);
* the doctest library of `test_framework = doctest` from Debian's doctest-dev.

State lives in a core dir of its own ($EEEC_PIO_CORE_DIR, default
~/.cache/eeec/platformio), never in the user's ~/.platformio; builds go to
firmware/.pio/offline (PLATFORMIO_BUILD_DIR / PLATFORMIO_LIBDEPS_DIR override it), beside
the generated configuration (.pio/offline/config).
"""
from __future__ import annotations

import json
import os
import pathlib
import re
import shutil
import sys

HERE = pathlib.Path(__file__).resolve().parent
PROJECT_DIR = HERE.parent
PLATFORMS_DIR = HERE / "pio-platforms"

# stock platform (as platformio.ini names it) -> local stand-in
STAND_INS = {"atmelavr": "avr-debian", "native": "native-local"}

# PlatformIO 6.2 asks for tool-scons ~4.41101.0: SCons 4.11.1 in its version scheme
SCONS_PACKAGE_VERSION = "4.41101.0"
DEBIAN_DOCTEST_HEADER = pathlib.Path("/usr/include/doctest/doctest.h")


def default_core_dir() -> pathlib.Path:
    if os.environ.get("EEEC_PIO_CORE_DIR"):
        return pathlib.Path(os.environ["EEEC_PIO_CORE_DIR"])
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(cache) / "eeec" / "platformio"


def _write_if_changed(path: pathlib.Path, text: str) -> None:
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)


def _piopm(kind: str, owner: str, name: str, version: str) -> str:
    return json.dumps({"type": kind, "name": name, "version": version,
                       "spec": {"owner": owner, "id": None, "name": name, "requirements": None,
                                "uri": None}})


def prepare_tool_scons(core_dir: pathlib.Path) -> pathlib.Path:
    """core_dir/packages/tool-scons from the installed SCons (idempotent)."""
    try:
        import SCons  # noqa: F401  (the PyPI package `scons`)
    except ImportError:
        sys.exit("pio-offline: SCons is not installed in %s (scripts/setup installs it)" % sys.executable)
    scons_src = pathlib.Path(SCons.__file__).resolve().parent
    scons_version = SCons.__version__
    pkg = core_dir / "packages" / "tool-scons"
    local = pkg / ("scons-local-%s" % scons_version)
    meta = _piopm("tool", "platformio", "tool-scons", SCONS_PACKAGE_VERSION)
    if (pkg / ".piopm").is_file() and (pkg / ".piopm").read_text(encoding="utf-8") == meta \
            and (local / "SCons" / "__init__.py").is_file():
        return pkg
    if pkg.exists():
        shutil.rmtree(pkg)
    staging = pkg.with_name("tool-scons.staging")
    if staging.exists():
        shutil.rmtree(staging)
    shutil.copytree(scons_src, staging / local.name / "SCons",
                    ignore=shutil.ignore_patterns("__pycache__"))
    (staging / "scons.py").write_text(
        "# Launcher PlatformIO runs (python scons.py ...): the SCons copied beside it.\n"
        "import os, sys\n"
        "sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), %r))\n"
        "from SCons.Script import main\n"
        "main()\n" % local.name, encoding="utf-8")
    (staging / "package.json").write_text(json.dumps(
        {"name": "tool-scons", "version": SCONS_PACKAGE_VERSION,
         "description": "SCons %s (from PyPI), laid out by firmware/tools/pio-offline" % scons_version},
        indent=2), encoding="utf-8")
    (staging / ".piopm").write_text(meta, encoding="utf-8")   # written last: marks it complete
    staging.replace(pkg)
    return pkg


def doctest_version(header: pathlib.Path) -> str:
    text = header.read_text(encoding="utf-8", errors="replace")
    parts = [re.search(r"#define DOCTEST_VERSION_%s (\d+)" % p, text) for p in ("MAJOR", "MINOR", "PATCH")]
    if not all(parts):
        sys.exit("pio-offline: no DOCTEST_VERSION_* in %s" % header)
    return ".".join(m.group(1) for m in parts)


def prepare_doctest(libdeps_env_dir: pathlib.Path) -> str:
    """libdeps/<env>/doctest: Debian's doctest.h as the library PlatformIO's doctest runner wants."""
    if not DEBIAN_DOCTEST_HEADER.is_file():
        sys.exit("pio-offline: %s is missing (install Debian's doctest-dev)" % DEBIAN_DOCTEST_HEADER)
    version = doctest_version(DEBIAN_DOCTEST_HEADER)
    pkg = libdeps_env_dir / "doctest"
    (pkg / "doctest").mkdir(parents=True, exist_ok=True)
    link = pkg / "doctest" / "doctest.h"
    if not link.is_symlink() or os.readlink(link) != str(DEBIAN_DOCTEST_HEADER):
        if link.exists() or link.is_symlink():
            link.unlink()
        link.symlink_to(DEBIAN_DOCTEST_HEADER)
    _write_if_changed(pkg / "library.json", json.dumps(
        {"name": "doctest", "version": version, "description": "Debian's doctest-dev",
         "build": {"includeDir": "."}}, indent=2))
    _write_if_changed(pkg / ".piopm", _piopm("library", "doctest", "doctest", version))
    return version


def write_configs(work_dir: pathlib.Path, project_ini: pathlib.Path) -> tuple[pathlib.Path, list[str]]:
    """The configuration PlatformIO is given (platformio.ini, then the platform overrides)
    and the environments that test with doctest."""
    from platformio.project.config import ProjectConfig

    config = ProjectConfig(str(project_ini))
    lines = ["; generated by firmware/tools/pio-offline: local stand-ins of the stock platforms"]
    doctest_envs = [env for env in config.envs()
                    if config.get("env:" + env, "test_framework", None) == "doctest"]
    for env in config.envs():
        stock = config.get("env:" + env, "platform", None) or ""
        name = stock.split("@")[0].strip().rsplit("/", 1)[-1]
        if name not in STAND_INS:
            sys.exit("pio-offline: env:%s uses platform %r, which has no local stand-in (known: %s)"
                     % (env, stock, ", ".join(sorted(STAND_INS))))
        lines += ["[env:%s]" % env, "platform = symlink://%s" % (PLATFORMS_DIR / STAND_INS[name]), ""]
    overrides = work_dir / "offline-platforms.ini"
    _write_if_changed(overrides, "\n".join(lines))
    main = work_dir / "platformio-offline.ini"
    _write_if_changed(main, "; generated by firmware/tools/pio-offline\n[platformio]\n"
                            "extra_configs =\n    %s\n    %s\n" % (project_ini, overrides))
    return main, doctest_envs


def _use_local_test_frameworks(building_only: bool, doctest_envs: list[str],
                               libdeps_dir: pathlib.Path) -> None:
    """What PlatformIO installs from the registry for unit testing, made local.

    Whenever the project has tests, PlatformIO installs each environment's test framework
    library first, even for `pio run`. Here doctest is Debian's: PlatformIO 6.2 asks for
    doctest ^2.4.12 and Debian 12 has 2.4.9, which the suite needs no more than (the
    Makefile builds it with the same header). For `run`, Unity and GoogleTest (the
    frameworks of envs without test_framework) are not installed: building needs neither.
    """
    from platformio.test.runners.doctest import DoctestTestRunner
    from platformio.test.runners.googletest import GoogletestTestRunner
    from platformio.test.runners.unity import UnityTestRunner

    for env in doctest_envs:
        DoctestTestRunner.EXTRA_LIB_DEPS = ["doctest/doctest@%s" % prepare_doctest(libdeps_dir / env)]
    if building_only:
        UnityTestRunner.EXTRA_LIB_DEPS = None
        GoogletestTestRunner.EXTRA_LIB_DEPS = None


def main(argv: list[str]) -> int:
    core_dir = default_core_dir()
    if argv == ["--prepare"]:
        print("pio-offline: tool-scons ready in %s" % prepare_tool_scons(core_dir))
        return 0
    project_dir = pathlib.Path(os.environ.get("EEEC_PIO_PROJECT_DIR", PROJECT_DIR)).resolve()
    offline_dir = project_dir / ".pio" / "offline"
    build_dir = pathlib.Path(os.environ.get("PLATFORMIO_BUILD_DIR", offline_dir / "build"))
    libdeps_dir = pathlib.Path(os.environ.get("PLATFORMIO_LIBDEPS_DIR", offline_dir / "libdeps"))
    os.environ.update({
        "PLATFORMIO_CORE_DIR": str(core_dir),
        "PLATFORMIO_BUILD_DIR": str(build_dir),
        "PLATFORMIO_LIBDEPS_DIR": str(libdeps_dir),
        # nothing that would reach for the internet
        "PLATFORMIO_SETTING_ENABLE_TELEMETRY": "no",
        "PLATFORMIO_SETTING_CHECK_PLATFORMIO_INTERVAL": "3650",
        "PLATFORMIO_SETTING_CHECK_PRUNE_SYSTEM_THRESHOLD": "0",
        "PLATFORMIO_DISABLE_UPGRADE_CHECK": "true",
        "PLATFORMIO_DISABLE_PROGRESSBAR": "true",
    })
    try:
        import platformio  # noqa: F401
    except ImportError:
        sys.exit("pio-offline: PlatformIO is not installed in %s (scripts/setup installs it: "
                 "pip install -e '.[pio]')" % sys.executable)
    prepare_tool_scons(core_dir)
    config, doctest_envs = write_configs(offline_dir / "config", project_dir / "platformio.ini")

    _use_local_test_frameworks(argv[:1] == ["run"], doctest_envs, libdeps_dir)

    from platformio.__main__ import main as pio_main
    if argv[:1] in (["run"], ["test"]):
        argv = argv[:1] + ["-d", str(project_dir), "-c", str(config)] + argv[1:]
    sys.argv = ["pio"] + argv
    return pio_main()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
