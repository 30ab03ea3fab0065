"""A real-time bench run's daemon: `eeec run --thalamus <pty> --motor <pty>` as a subprocess, so that
faults such as SIGKILL are real."""
from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import sys


# ------------------------------------------------------------------ the daemon process (real time)

def daemon_command(thalamus: str, motor: str, log: pathlib.Path, config: str | os.PathLike | None,
                   extra: list[str], agent_config: str | os.PathLike | None = None,
                   model: str | os.PathLike | None = None, controller: str = "eeec") -> list[str]:
    cmd = [sys.executable, "-m", "eeec.cli", "run", "--thalamus", thalamus, "--motor", motor, "--log", str(log)]
    if config:
        cmd += ["--config", str(config)]
    if agent_config:
        cmd += ["--agent-config", str(agent_config)]
    if model:
        cmd += ["--model", str(model)]
    if controller != "eeec":
        cmd += ["--controller", controller]
    return cmd + list(extra)


class DaemonProcess:
    def __init__(self, cmd: list[str], out_dir: pathlib.Path) -> None:
        self.cmd = cmd
        self.stderr_path = out_dir / "daemon.stderr"
        self._err = open(self.stderr_path, "w")
        env = dict(os.environ)
        env.setdefault("PYTHONUNBUFFERED", "1")
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=self._err, env=env)   # our cwd: relative paths mean the same

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def kill(self) -> None:
        if self.alive:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(5)

    def stop(self, timeout: float = 10.0) -> int:
        if self.alive:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        self._err.close()
        return self.proc.returncode

    def stderr_text(self) -> str:
        try:
            return self.stderr_path.read_text()
        except OSError:
            return ""
