"""Starting SUMO: libsumo in-process (fast), TraCI to a SUMO process as the fallback, sumo-gui.

libsumo crashes the whole process (a segmentation fault) on a network it cannot load, so
every network is first loaded by the `sumo` binary in a child process with a timeout: a
broken file gives SUMO's own error message and nothing hangs. Over TraCI, SUMO dying
mid-run becomes `SumoFailed` with its exit status.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
from pathlib import Path
from typing import Any

__all__ = ["SumoMissing", "SumoFailed", "sumo_home", "binary", "check_network", "Sumo", "BACKENDS"]

BACKENDS = ("auto", "libsumo", "traci")
INSTALL_HINT = "install it with: pip install 'eeec[sumo]' (eclipse-sumo and libsumo from PyPI), or set SUMO_HOME"


class SumoMissing(RuntimeError):
    """SUMO is not installed; the message says how to install it."""


class SumoFailed(RuntimeError):
    """SUMO refused the input or died; the message carries SUMO's reason."""


def sumo_home() -> str:
    try:
        from sumo import SUMO_HOME   # the eclipse-sumo wheel
        return SUMO_HOME
    except ImportError:
        pass
    home = os.environ.get("SUMO_HOME")
    if home and Path(home, "bin").is_dir():
        return home
    raise SumoMissing(f"SUMO is not installed: {INSTALL_HINT}")


def binary(name: str = "sumo") -> str:
    path = Path(sumo_home(), "bin", name)
    if path.exists():
        return str(path)
    found = shutil.which(name)
    if found:
        return found
    raise SumoMissing(f"SUMO's {name} binary is missing under {sumo_home()}: {INSTALL_HINT}")


def check_network(net: Path, timeout_s: float = 60.0) -> None:
    """Load `net` in a SUMO child process; SumoFailed with SUMO's error when it cannot."""
    if not net.exists():
        raise SumoFailed(f"network {net}: no such file")
    env = dict(os.environ, SUMO_HOME=sumo_home())      # SUMO validates the XML only where it finds its home
    try:
        r = subprocess.run([binary(), "-n", str(net), "--end", "0", "--no-step-log", "true", "--duration-log.disable",
                            "true"], capture_output=True, text=True, timeout=timeout_s, env=env)
    except subprocess.TimeoutExpired:
        raise SumoFailed(f"network {net}: SUMO did not load it within {timeout_s:g} s") from None
    lines = [ln for ln in (r.stderr + r.stdout).splitlines()
             if ln.strip() and "Quitting" not in ln and not ln.startswith("Warning")]
    if r.returncode < 0:
        # SUMO 1.28 dies with a segmentation fault on some truncated files, saying nothing
        raise SumoFailed(f"network {net}: SUMO crashed loading it ({_signal_name(-r.returncode)})"
                         + (": " + " | ".join(lines[-4:]) if lines else ", without an error message: the file is "
                            "probably truncated or not a SUMO network"))
    if r.returncode != 0 or any(ln.startswith("Error") for ln in lines):
        raise SumoFailed(f"network {net}: SUMO cannot load it: " + " | ".join(lines[-4:] or [f"exit {r.returncode}"]))


def _signal_name(num: int) -> str:
    try:
        return signal.Signals(num).name
    except ValueError:
        return f"signal {num}"


def _exit_reason(proc: Any) -> str:
    if proc is None:
        return "the connection closed"
    try:
        rc = proc.wait(timeout=2.0)
    except Exception:
        return "the connection closed (SUMO still running)"
    if rc is not None and rc < 0:
        return f"SUMO was killed by {_signal_name(-rc)}"
    return f"SUMO exited with status {rc}"


class Sumo:
    """One simulation. `backend`: auto (libsumo, else TraCI), libsumo or traci; `gui`: sumo-gui
    over TraCI (needs a display)."""

    def __init__(self, backend: str = "auto", gui: bool = False) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"--backend {backend!r}: must be one of {', '.join(BACKENDS)}")
        sumo_home()
        self.gui = gui
        if gui:
            if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
                raise SumoFailed("--gui needs a display (DISPLAY is not set); run without --gui")
            backend = "traci"
        self.mod: Any = None
        if backend in ("auto", "libsumo"):
            try:
                import libsumo
                self.mod, self.backend = libsumo, "libsumo"
            except ImportError:
                if backend == "libsumo":
                    raise SumoMissing(f"libsumo is not installed: {INSTALL_HINT}") from None
        if self.mod is None:
            try:
                import traci
            except ImportError:
                tools = Path(sumo_home(), "tools")
                raise SumoMissing(f"TraCI is not importable (looked for the traci package and {tools}): "
                                  f"{INSTALL_HINT}") from None
            self.mod, self.backend = traci, "traci"
        self._proc = None
        self.open = False

    def start(self, args: list[str], net: Path, checked: bool = False) -> None:
        if not checked:
            check_network(net)
        cmd = [binary("sumo-gui" if self.gui else "sumo"), "-n", str(net), *args]
        try:
            if self.backend == "libsumo":
                self.mod.start(cmd)
            else:
                self.mod.start(cmd, stdout=subprocess.DEVNULL)
                self._proc = getattr(self.mod.getConnection(), "_process", None)
        except self.fatal_errors() as exc:
            raise SumoFailed(f"SUMO did not start: {exc}") from None
        self.open = True

    def failure(self, exc: BaseException, t: float) -> SumoFailed:
        """The SumoFailed for an exception out of a TraCI call at simulation time t."""
        reason = _exit_reason(self._proc) if self.backend == "traci" else str(exc)
        self.open = False
        return SumoFailed(f"SUMO stopped at t = {t:.1f} s: {reason} ({type(exc).__name__}: {exc})")

    def fatal_errors(self) -> tuple[type, ...]:
        if self.backend == "traci":
            from traci.exceptions import FatalTraCIError, TraCIException
            return (FatalTraCIError, TraCIException, ConnectionError, OSError)
        return (self.mod.TraCIException,) if hasattr(self.mod, "TraCIException") else (RuntimeError,)

    def close(self) -> None:
        if self.open:
            try:
                self.mod.close()
            except Exception:
                pass
            self.open = False
