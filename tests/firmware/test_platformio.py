"""platformio.ini (what users flash with) and firmware/Makefile (what CI builds) must agree.

The first tests compare the two descriptions of one build; the rest run PlatformIO
itself offline (firmware/tools/pio-offline: the same platformio.ini with local
platforms on Debian's toolchain) and compare its ELFs with the Makefile's.
"""
from __future__ import annotations

import configparser
import json
import os
import pathlib
import re
import subprocess
import sys

import pytest


@pytest.fixture(scope="module")
def ini(repo_root):
    cfg = configparser.ConfigParser(interpolation=None, inline_comment_prefixes=(";",))
    cfg.read(repo_root / "firmware" / "platformio.ini", encoding="utf-8")
    return cfg


@pytest.fixture(scope="module")
def make_vars(repo_root):
    text = (repo_root / "firmware" / "Makefile").read_text(encoding="utf-8")
    return dict(re.findall(r"^(\w+) :?= (.*)$", text, flags=re.M))


def _env(ini, name):
    """An environment's options with `extends` applied (one level, as used here)."""
    sec = dict(ini[f"env:{name}"])
    base = sec.pop("extends", None)
    return {**(dict(ini[base]) if base else {}), **sec}


def _flags(value: str) -> list[str]:
    return [line.strip() for line in value.strip().splitlines() if line.strip()]


@pytest.mark.parametrize("board", ["thalamus", "motor"])
def test_each_board_env_targets_the_mega_with_the_makefiles_mcu_and_clock(ini, make_vars, board):
    env = _env(ini, board)
    assert env["platform"] == "atmelavr" and env["framework"] == "arduino"
    assert env["board"] == "megaatmega2560"
    mcu = make_vars["MCU_FLAGS"].split()
    assert f"-mmcu={env['board_build.mcu']}" in mcu
    assert f"-DF_CPU={env['board_build.f_cpu']}" in mcu
    # the Makefile defines what the megaatmega2560 board definition gives PlatformIO builds
    assert {"-DARDUINO_AVR_MEGA2560", "-DARDUINO_ARCH_AVR"} <= set(mcu)


@pytest.mark.parametrize("board", ["thalamus", "motor"])
def test_board_defines_are_the_same_in_both_builds(ini, make_vars, board):
    env = _env(ini, board)
    pio_defs = {f for f in _flags(env["build_flags"]) if f.startswith("-D")}
    make_defs = set(make_vars["BOARD_DEFS"].split())
    assert pio_defs == make_defs


@pytest.mark.parametrize("board", ["thalamus", "motor"])
def test_each_board_env_compiles_its_own_sketch_and_finds_the_protocol_header(ini, repo_root, board):
    env = _env(ini, board)
    assert env["build_src_filter"].split() == ["-<*>", f"+<{board}/>"]
    assert any((repo_root / "firmware" / board).glob("*.cpp")), board
    includes = [f[2:].replace("$PROJECT_DIR", str(repo_root / "firmware")) for f in _flags(env["build_flags"])
                if f.startswith("-I")]
    assert any((pathlib.Path(inc) / "eeec_protocol.h").exists() for inc in includes), includes


def test_the_build_id_script_prints_one_define(repo_root):
    out = subprocess.run([sys.executable, str(repo_root / "firmware" / "tools" / "pio_build_id.py")],
                         capture_output=True, text=True, check=True, cwd=repo_root).stdout.strip()
    assert re.fullmatch(r"-DEEEC_BUILD_ID=(0x[0-9a-f]{8}UL|0)", out), out


def test_native_env_tests_the_logic_library_with_doctest(ini, repo_root):
    env = _env(ini, "native")
    assert env["platform"] == "native" and env["test_framework"] == "doctest"
    assert env["lib_ignore"] == "eeec_board"        # the AVR glue does not build natively
    for flag in _flags(env["build_flags"]):
        if flag.startswith("-I"):
            assert (repo_root / "firmware" / flag[2:].replace("$PROJECT_DIR/", "")).resolve().is_dir(), flag
    assert any((repo_root / "firmware" / ini["platformio"]["test_dir"]).rglob("test_*.cpp"))


# ---- PlatformIO itself, offline: firmware/tools/pio-offline with the local platforms

# Allocated sections may differ by alignment padding between objects, which PlatformIO
# links in another order (archives per library) than the Makefile; measured: 0 bytes.
SECTION_SLACK_BYTES = 8
ALLOC_SECTIONS = (".text", ".data", ".bss", ".noinit", ".eeprom")
PIO_TIMEOUT_S = 600


@pytest.fixture(scope="module")
def pio_dirs(tmp_path_factory):
    """A core dir and build dirs of this test session only (nothing of the user's)."""
    root = tmp_path_factory.mktemp("pio")
    return {"core": root / "core", "build": root / "build", "libdeps": root / "libdeps", "root": root}


def _pio_offline(repo_root, pio_dirs, *args, **env_extra):
    env = {**os.environ, "EEEC_PIO_PYTHON": sys.executable, "EEEC_PIO_CORE_DIR": str(pio_dirs["core"]),
           "PLATFORMIO_BUILD_DIR": str(pio_dirs["build"]), "PLATFORMIO_LIBDEPS_DIR": str(pio_dirs["libdeps"]),
           **env_extra}
    return subprocess.run([str(repo_root / "firmware" / "tools" / "pio-offline"), *args], capture_output=True,
                          text=True, env=env, timeout=PIO_TIMEOUT_S, check=False)


@pytest.fixture(scope="module")
def pio_run(repo_root, pio_dirs):
    """`pio-offline run -e thalamus -e motor`, once per session: its output and ELFs."""
    proc = _pio_offline(repo_root, pio_dirs, "run", "-e", "thalamus", "-e", "motor")
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    return proc.stdout, {b: pio_dirs["build"] / b / "firmware.elf" for b in ("thalamus", "motor")}


@pytest.fixture(scope="module")
def pio_test(repo_root, pio_dirs):
    proc = _pio_offline(repo_root, pio_dirs, "test", "-e", "native")
    return proc


def _sections(elf: pathlib.Path) -> dict[str, int]:
    out = subprocess.run(["avr-size", "-A", str(elf)], capture_output=True, text=True, check=True).stdout
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.\S+)\s+(\d+)\s+\d+\s*$", out, flags=re.M)}


def _symbols(elf: pathlib.Path) -> set[tuple[str, str, str]]:
    """(name, type, size) of every symbol; addresses differ with the link order."""
    out = subprocess.run(["avr-nm", "-S", str(elf)], capture_output=True, text=True, check=True).stdout
    syms = set()
    for line in out.splitlines():
        parts = line.split()
        size = parts[1] if len(parts) == 4 else "-"
        syms.add((parts[-1], parts[-2], size))
    return syms


@pytest.mark.slow
@pytest.mark.parametrize("board", ["thalamus", "motor"])
def test_pio_builds_each_board_with_its_libraries_found_by_the_library_finder(pio_run, board):
    out, elves = pio_run
    assert elves[board].is_file()
    section = out.split(f"Processing {board} ")[1].split("Processing ")[0]
    assert "platform: symlink://" in section and "avr-debian" in section
    graph = section.split("Dependency Graph")[1].split("Building in")[0]
    assert "eeec_board" in graph and "eeec_logic" in graph, graph
    assert f"{board}  " in out.split("Environment")[-1] and "SUCCESS" in out.split("Environment")[-1]


@pytest.mark.slow
@pytest.mark.parametrize("board", ["thalamus", "motor"])
def test_pio_elf_has_the_makefiles_sections_and_sizes(pio_run, firmware_elves, board):
    make_sections, pio_sections = _sections(firmware_elves[board]), _sections(pio_run[1][board])
    assert set(pio_sections) == set(make_sections)
    for name in ALLOC_SECTIONS:
        assert abs(pio_sections.get(name, 0) - make_sections.get(name, 0)) <= SECTION_SLACK_BYTES, \
            (name, pio_sections.get(name), make_sections.get(name))
    assert pio_sections[".text"] > 4096      # a whole firmware, not an empty program


@pytest.mark.slow
@pytest.mark.parametrize("board", ["thalamus", "motor"])
def test_pio_elf_has_the_makefiles_symbols(pio_run, firmware_elves, board):
    make_syms, pio_syms = _symbols(firmware_elves[board]), _symbols(pio_run[1][board])
    assert pio_syms == make_syms, {"only make": sorted(make_syms - pio_syms)[:20],
                                   "only pio": sorted(pio_syms - make_syms)[:20]}
    assert any(name == "setup" for name, _, _ in pio_syms)


@pytest.mark.slow
def test_pio_test_native_passes_every_case_of_the_doctest_suite(pio_test, pio_dirs):
    assert pio_test.returncode == 0, pio_test.stdout[-4000:] + pio_test.stderr[-4000:]
    # the program PlatformIO built counts its cases itself: each one must be reported passed
    program = pio_dirs["build"] / "native" / "program"
    count = subprocess.run([str(program), "--count"], capture_output=True, text=True, check=True,
                           timeout=60).stdout
    cases = int(re.search(r"passing the current filters: (\d+)", count).group(1))
    assert cases > 50
    assert len(re.findall(r"\[PASSED\]\s*$", pio_test.stdout, flags=re.M)) == cases
    assert re.search(rf"{cases} test cases: {cases} succeeded", pio_test.stdout), pio_test.stdout[-2000:]


@pytest.mark.slow
def test_pio_test_reports_a_failing_case_among_many_passing_assertions(repo_root, pio_dirs):
    """The suite's own reporter keeps PlatformIO's runner fast; it must still pass failures on."""
    tests = pio_dirs["root"] / "planted" / "test_planted"
    tests.mkdir(parents=True)
    for name in ("test_main.cpp", "doctest_include.h"):
        (tests / name).symlink_to(repo_root / "firmware" / "test" / "test_logic" / name)
    (tests / "test_planted.cpp").write_text(
        '#include "doctest_include.h"\n'
        'TEST_CASE("planted pass") { for (int i = 0; i < 5000; ++i) CHECK(i >= 0); }\n'
        'TEST_CASE("planted failure") { for (int i = 0; i < 5000; ++i) CHECK(i >= 0); CHECK(1 + 1 == 3); }\n')
    dirs = {**pio_dirs, "build": pio_dirs["root"] / "planted-build"}
    proc = _pio_offline(repo_root, dirs, "test", "-e", "native", PLATFORMIO_TEST_DIR=str(tests.parent))
    assert proc.returncode != 0, proc.stdout[-3000:]
    assert re.search(r"planted pass\s+\[PASSED\]", proc.stdout), proc.stdout[-3000:]
    assert re.search(r"planted failure: CHECK\( 1 \+ 1 == 3 \) is NOT correct!\s+\[FAILED\]", proc.stdout), proc.stdout[-3000:]
    assert re.search(r"2 test cases: 1 failed, 1 succeeded", proc.stdout + proc.stderr), proc.stderr[-3000:]


def test_pio_offline_names_an_env_whose_platform_has_no_local_stand_in(repo_root, pio_dirs, tmp_path):
    (tmp_path / "platformio.ini").write_text("[env:blue]\nplatform = ststm32\nboard = bluepill_f103c8\n")
    proc = _pio_offline(repo_root, pio_dirs, "run", EEEC_PIO_PROJECT_DIR=str(tmp_path))
    assert proc.returncode != 0
    assert "env:blue" in proc.stderr and "'ststm32'" in proc.stderr, proc.stderr


def test_prepare_lays_out_tool_scons_once(repo_root, tmp_path):
    dirs = {"core": tmp_path / "core", "build": tmp_path / "b", "libdeps": tmp_path / "l"}
    first = _pio_offline(repo_root, dirs, "--prepare")
    assert first.returncode == 0, first.stderr
    pkg = dirs["core"] / "packages" / "tool-scons"
    meta = json.loads((pkg / ".piopm").read_text())
    assert meta["name"] == "tool-scons" and meta["spec"]["owner"] == "platformio"
    assert meta["version"] == "4.41101.0"
    mtime = (pkg / "scons.py").stat().st_mtime_ns
    assert _pio_offline(repo_root, dirs, "--prepare").returncode == 0
    assert (pkg / "scons.py").stat().st_mtime_ns == mtime
    version = subprocess.run([sys.executable, str(pkg / "scons.py"), "--version"], capture_output=True,
                             text=True, check=True).stdout
    assert "4.11.1" in version
