"""MISRA-style static analysis of firmware/lib: Debian's cppcheck with its misra addon.

Every finding in firmware/lib must be a documented deviation (firmware/misra-deviations.txt:
rule, path, reason); a new one fails. A planted violation shows the check can fail.
"""
from __future__ import annotations

import fnmatch
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
LIB = REPO / "firmware" / "lib"
DEVIATIONS = REPO / "firmware" / "misra-deviations.txt"
BUILD_DIR = REPO / "firmware" / "build" / "cppcheck"   # cppcheck's cache: reruns check only what changed
INCLUDES = [LIB / "eeec_logic" / "src", LIB / "eeec_logic", LIB / "eeec_board" / "src",
            REPO / "protocol" / "generated", REPO / "protocol" / "cpp"]
TEMPLATE = "{file}\t{line}\t{id}\t{message}"


def cppcheck(paths: list[Path], build_dir: Path | None) -> list[tuple[str, int, str, str]]:
    """(repo-relative file, line, id, message) of every finding."""
    exe = shutil.which("cppcheck")
    assert exe, "cppcheck is missing: scripts/setup installs Debian's cppcheck"
    cmd = [exe, "--addon=misra", "--std=c++11", "--language=c++", "--quiet", "--enable=warning,portability",
           "--error-exitcode=0", f"--template={TEMPLATE}", *(f"-I{p}" for p in INCLUDES)]
    if build_dir is not None:
        build_dir.mkdir(parents=True, exist_ok=True)
        cmd.append(f"--cppcheck-build-dir={build_dir}")
    proc = subprocess.run(cmd + [str(p) for p in paths], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = []
    for line in proc.stderr.splitlines():
        parts = line.split("\t")
        if len(parts) != 4:
            continue
        f, ln, rule, msg = parts
        p = (REPO / f).resolve()
        rel = p.relative_to(REPO).as_posix() if p.is_relative_to(REPO) else f
        out.append((rel, int(ln) if ln.isdigit() else 0, rule, msg))
    return out


def deviations() -> list[tuple[str, str, str]]:
    out = []
    for n, line in enumerate(DEVIATIONS.read_text().splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        parts = line.split(None, 2)
        assert len(parts) == 3, f"{DEVIATIONS.name}:{n}: want '<rule> <path glob> <reason>', got {line!r}"
        out.append((parts[0], parts[1], parts[2]))
    return out


def test_every_finding_in_firmware_lib_is_a_documented_deviation():
    sources = sorted(LIB.glob("*/src/*.cpp")) + sorted(LIB.glob("*/capi/*.cpp"))
    assert sources
    devs = deviations()
    new = [f for f in cppcheck(sources, BUILD_DIR) if f[0].startswith("firmware/lib/")
           and not any(rule == f[2] and fnmatch.fnmatch(f[0], glob) for rule, glob, _ in devs)]
    assert not new, "new static-analysis findings (fix them, or document a deviation in " \
                    f"{DEVIATIONS.relative_to(REPO)}):\n" + "\n".join(f"{f}:{ln}: {rule} {msg}" for f, ln, rule, msg in new)


def test_the_check_finds_a_planted_violation(tmp_path):
    # an octal constant (rule 7.1) and a side effect in the right operand of && (13.5), two of the
    # ten rules the addon checks in C++ sources (those with a MISRA C++:2008 twin; misra.py)
    src = tmp_path / "planted.cpp"
    src.write_text("int f(int x, int y) {\n  int z = 010;\n  if (x && y++) { z = 1; }\n  return z + y;\n}\n")
    rules = {f[2] for f in cppcheck([src], None)}
    assert {"misra-c2012-7.1", "misra-c2012-13.5"} <= rules, rules


def test_deviation_lines_name_a_rule_a_path_and_a_reason():
    devs = deviations()
    assert devs
    for rule, glob, reason in devs:
        assert rule.replace("-", "").replace(".", "").isalnum(), rule
        assert glob.startswith("firmware/lib"), glob
        assert len(reason.split()) >= 5, f"{rule}: say why in a sentence, not {reason!r}"
