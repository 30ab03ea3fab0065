"""platformio.ini (what users flash with) and firmware/Makefile (what CI builds) must agree.

PlatformIO cannot download its AVR toolchain on the CI machine, so the boards are
built there by the Makefile; this keeps the two descriptions of one build in step.
"""
from __future__ import annotations

import configparser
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
