"""The daemon on a Windows tablet (issue 25): its import graph holds no POSIX-only module or call.

Two checks: a static walk (ast) of the modules `eeec run` and `eeec boards` reach in
host/eeec, at import time and inside functions; and the real thing, `eeec run` and
`eeec boards` run with the POSIX-only modules and calls removed (windows_like.py) against
boards on ptys (which the test process, not the daemon, opens).
"""
from __future__ import annotations

import ast
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

from eeec.runlog import read_log

HOST = pathlib.Path(__file__).resolve().parents[2] / "host"
RUNNER = pathlib.Path(__file__).with_name("windows_like.py")
ENTRY = ("eeec.cli", "eeec.daemon.cli", "eeec.daemon.boards_cli")
POSIX_ONLY = {"pty", "tty", "termios", "fcntl", "resource", "grp", "pwd", "posix", "crypt", "syslog"}
POSIX_ATTRS = {"os": {"fork", "forkpty", "setsid", "killpg", "getuid", "geteuid", "setpgid", "getpgid", "uname",
                      "wait3", "wait4", "mkfifo"},
               "signal": {"SIGHUP", "SIGKILL", "SIGUSR1", "SIGUSR2", "SIGALRM", "SIGCHLD", "SIGPIPE", "SIGQUIT",
                          "SIGCONT", "SIGSTOP", "SIGTSTP", "SIGWINCH", "alarm", "setitimer", "pause",
                          "siginterrupt", "pthread_kill", "pthread_sigmask", "sigwait"}}


def _source(root: pathlib.Path, name: str) -> tuple[pathlib.Path | None, bool]:
    p = root.joinpath(*name.split("."))
    if (p / "__init__.py").is_file():
        return p / "__init__.py", True
    if p.with_suffix(".py").is_file():
        return p.with_suffix(".py"), False
    return None, False


def _imports(root: pathlib.Path, name: str, at_import_only: bool) -> tuple[list[str], list[str]]:
    """(modules imported, POSIX-only attributes used) by one module."""
    path, is_pkg = _source(root, name)
    tree = ast.parse(path.read_text(), str(path))
    pkg = name if is_pkg else name.rpartition(".")[0]
    mods: list[str] = []
    attrs: list[str] = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inside = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            counted = not (at_import_only and in_function)
            if counted and isinstance(child, ast.Import):
                mods.extend(a.name for a in child.names)
            elif counted and isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    parts = pkg.split(".")
                    base = ".".join(parts[: len(parts) - child.level + 1] + ([child.module] if child.module else []))
                mods.append(base)
                mods.extend(f"{base}.{a.name}" for a in child.names)
                if base in POSIX_ATTRS:
                    attrs.extend(f"{base}.{a.name}" for a in child.names if a.name in POSIX_ATTRS[base])
            elif counted and isinstance(child, ast.Attribute) and isinstance(child.value, ast.Name):
                if child.attr in POSIX_ATTRS.get(child.value.id, ()):
                    attrs.append(f"{child.value.id}.{child.attr}")
            visit(child, inside)

    visit(tree, False)
    return mods, attrs


def posix_uses(root: pathlib.Path, entry: tuple[str, ...], at_import_only: bool) -> dict[str, list[str]]:
    """module -> the POSIX-only imports and calls in it, over the eeec modules reachable from `entry`."""
    found: dict[str, list[str]] = {}
    seen: set[str] = set()
    todo = list(entry)
    while todo:
        name = todo.pop()
        if name in seen or _source(root, name)[0] is None:
            continue
        seen.add(name)
        parts = name.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]   # a package's __init__ runs first
        mods, attrs = _imports(root, name, at_import_only)
        bad = sorted({m for m in mods if m.split(".")[0] in POSIX_ONLY} | set(attrs))
        if bad:
            found[name] = bad
        todo += [m for m in mods if m.split(".")[0] == "eeec"]
    assert len(seen) > 10, f"the walk reached only {sorted(seen)}"
    return found


def test_the_daemon_imports_nothing_posix_only():
    assert posix_uses(HOST, ENTRY, at_import_only=True) == {}
    assert posix_uses(HOST, ENTRY, at_import_only=False) == {}    # nor in a function it may call


def test_the_walk_sees_a_posix_import(tmp_path):
    # the check above would fail on these (a guard against a walk that sees nothing)
    pkg = tmp_path / "eeec"
    (pkg / "daemon").mkdir(parents=True)
    for f in ("__init__.py", "cli.py", "daemon/__init__.py"):
        (pkg / f).write_text("")
    (pkg / "daemon" / "cli.py").write_text("from . import serial_port\nimport os\n"
                                           "def stop():\n    os.kill(1, signal.SIGKILL)\n")
    (pkg / "daemon" / "serial_port.py").write_text("import termios\nfrom os import fork\n")
    (pkg / "daemon" / "boards_cli.py").write_text("def f():\n    import tty\n")
    (pkg / "cli.py").write_text("".join(f"import eeec.m{j}\n" for j in range(10)))   # a walk of > 10 modules
    for i in range(10):
        (pkg / f"m{i}.py").write_text("")
    assert posix_uses(tmp_path, ENTRY, at_import_only=True) == {"eeec.daemon.serial_port": ["os.fork", "termios"]}
    assert posix_uses(tmp_path, ENTRY, at_import_only=False) == {
        "eeec.daemon.serial_port": ["os.fork", "termios"], "eeec.daemon.cli": ["signal.SIGKILL"],
        "eeec.daemon.boards_cli": ["tty"]}


def _windows_like(args: list[str], ports: list[str] = (), **kw) -> subprocess.Popen:
    env = dict(os.environ, EEEC_FAKE_PORTS=os.pathsep.join(ports), PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, str(RUNNER), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env, **kw)


def test_runner_blocks_what_windows_lacks():
    proc = _windows_like(["--help"])
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0 and "boards" in out and "BLOCKED" not in err, err
    check = subprocess.run([sys.executable, "-c", "import runpy, sys; sys.argv=['x']; "
                            f"m = runpy.run_path({str(RUNNER)!r}); m['install'](); import os, signal\n"
                            "assert not hasattr(os, 'fork') and not hasattr(signal, 'SIGKILL')\n"
                            "try:\n    import tty\nexcept ImportError as e:\n    print('refused', e)\n"],
                           capture_output=True, text=True, timeout=60)
    assert "refused tty is POSIX-only" in check.stdout, check.stdout + check.stderr


@pytest.mark.slow
def test_eeec_run_and_boards_without_posix_modules(emulated, tmp_path):
    thal, motor = emulated("thalamus"), emulated("motor")
    cfg = tmp_path / "d.toml"
    cfg.write_text("[timeouts]\nboot_wait_s = 0.2\n")
    # eeec boards and eeec run --check, the boards found on the (faked) port list
    boards = _windows_like(["boards", "--config", str(cfg)], [thal.path, motor.path])
    out, err = boards.communicate(timeout=60)
    assert boards.returncode == 0 and "BLOCKED" not in err, out + err
    assert f"--thalamus {thal.path} --motor {motor.path}" in out
    # a run: sonar in, commands out, stopped by SIGTERM (the brake goes out first)
    log = tmp_path / "r.csv"
    run = _windows_like(["run", "--config", str(cfg), "--log", str(log)], [thal.path, motor.path])
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and run.poll() is None:
            if log.exists() and len(read_log(log).ticks) >= 20:
                break
            time.sleep(0.1)
        run.send_signal(signal.SIGTERM)
        out, err = run.communicate(timeout=20)
    finally:
        run.kill()
    assert run.returncode == 0 and "BLOCKED" not in err, err
    ticks = read_log(log).ticks
    assert len(ticks) >= 20 and read_log(log).events[-1].name == "shutdown"
