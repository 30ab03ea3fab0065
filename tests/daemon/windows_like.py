"""Runs `eeec ARGS...` as a Windows tablet would import it: POSIX-only modules and calls gone.

    python tests/daemon/windows_like.py run --check ...

Before eeec is imported: pty, tty, termios, fcntl, resource, grp and pwd cannot be
imported by anything but pyserial (whose POSIX backend stands in for its Windows one,
serialwin32), os.fork and its kin and the POSIX-only signals are deleted. A blocked
import is reported on stderr ("BLOCKED name by importer") and fails. EEEC_FAKE_PORTS
(paths joined by os.pathsep) is what pyserial's list_ports then reports, each with a
Mega R3's USB id.
"""
from __future__ import annotations

import importlib.abc
import os
import signal
import sys
from types import SimpleNamespace

POSIX_ONLY = {"pty", "tty", "termios", "fcntl", "resource", "grp", "pwd"}
OS_CALLS = ("fork", "forkpty", "setsid", "killpg", "getuid", "geteuid", "setpgid", "getpgid", "wait3", "wait4")
SIGNALS = ("SIGHUP", "SIGKILL", "SIGUSR1", "SIGUSR2", "SIGALRM", "SIGCHLD", "SIGPIPE", "SIGQUIT", "SIGCONT",
           "SIGSTOP", "SIGTSTP", "SIGWINCH", "alarm", "setitimer", "getitimer", "pause", "siginterrupt",
           "pthread_kill", "pthread_sigmask", "sigwait")
ALLOWED_IMPORTERS = ("serial",)     # pyserial picks its platform backend itself


def _importer() -> str:
    f = sys._getframe(2)
    while f is not None:
        name = f.f_globals.get("__name__", "")
        if not (name.startswith("importlib") or name.startswith("_frozen_importlib")) and name != __name__:
            return name
        f = f.f_back
    return "?"


class Blocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] not in POSIX_ONLY:
            return None
        who = _importer()
        if who.split(".")[0] in ALLOWED_IMPORTERS:
            return None
        print(f"BLOCKED {name} by {who}", file=sys.stderr, flush=True)
        raise ImportError(f"{name} is POSIX-only (imported by {who}): not on Windows")


def install() -> None:
    for name in list(sys.modules):
        if name.split(".")[0] in POSIX_ONLY:
            del sys.modules[name]
    sys.meta_path.insert(0, Blocker())
    for name in OS_CALLS:
        if hasattr(os, name):
            delattr(os, name)
    for name in SIGNALS:
        if hasattr(signal, name):
            delattr(signal, name)
    fake = os.environ.get("EEEC_FAKE_PORTS")
    if fake is not None:
        from serial.tools import list_ports

        ports = [SimpleNamespace(device=p, vid=0x2341, pid=0x0042, description="Mega") for p in fake.split(os.pathsep) if p]
        list_ports.comports = lambda *a, **kw: list(ports)


if __name__ == "__main__":
    install()
    from eeec.cli import main

    sys.exit(main(sys.argv[1:]))
