"""A virtual-time bench run's daemon: the daemon's core (`eeec.daemon.core.DaemonCore`, the code
`eeec run` wraps) stepped in lockstep on the bench's clock, its bytes on virtual cables."""
from __future__ import annotations

import io
import pathlib
import signal
from typing import Any

from eeec import paths
from eeec.controller_registry import make_controller
from eeec.daemon.config import load_config
from eeec.daemon.core import DaemonCore
from eeec.daemon.run_log import open_run_log
from eeec.daemon.supervisor import IdentityMismatch
from sim_bench.bench_options import BenchOptions
from sim_bench.world import World


# ------------------------------------------------------------------ the daemon in lockstep

class VirtualClock:
    """The bench's clock in virtual time: whoever is given it reads the bench's `t`."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class LockstepDaemon:
    """THE daemon core (`DaemonCore`, as `eeec run` runs it) on the bench's virtual clock."""

    def __init__(self, opts: BenchOptions, cables: Any, clock: VirtualClock, log_path: pathlib.Path,
                 world: World | None = None) -> None:
        cfg = load_config(opts.daemon_config)
        controller = make_controller(opts.controller, str(opts.model) if opts.model else None, opts.agent_config)
        if getattr(controller, "needs_world", False):
            controller.world = world   # an oracle: the ground truth only the lockstep bench has
        paths = {role: cables.path(role) for role in ("thalamus", "motor")}
        log = open_run_log(log_path, cfg, controller, model=str(opts.model) if opts.model else None,
                           thalamus=paths["thalamus"], motor=paths["motor"], origin_s=0.0, virtual=True,
                           mcap=log_path.with_suffix(".mcap") if opts.mcap else None)
        self.err = io.StringIO()
        self.core = DaemonCore(controller, cfg, {r: (paths[r], cables.factory(r)) for r in paths}, log=log,
                               clock=clock, err=self.err, started=0.0)
        self.alive = True
        self.returncode: int | None = None
        self.cables = cables
        self.next_step = max(0.0, float(opts.daemon_start_s))
        self.running = False      # stepped at least once: from then on, bytes for the host wake it

    IDLE_STEP_S = 0.01    # as `eeec run`: the loop runs when bytes come in, else every 10 ms

    paused_until = float("-inf")

    def pause(self, seconds: float) -> None:
        """As SIGSTOP then SIGCONT `seconds` later: the core does nothing meanwhile, then goes on
        (its clock has jumped; bytes that came in wait for it)."""
        self.paused_until = self.core.now + seconds if self.running else seconds

    def step(self, now: float) -> None:
        """One step of the core (the bench calls it when bytes wait for the host or at next_step)."""
        if not self.alive:
            return
        if now < self.paused_until:
            self.next_step = self.paused_until
            return
        self.running = True
        self.next_step = now + self.IDLE_STEP_S
        try:
            self.core.step(now)
        except IdentityMismatch as exc:
            self.core.refuse(exc)
            self.stop(now)

    def kill(self) -> None:
        """As SIGKILL: nothing more is sent, no brake on the way out; the log keeps its rows."""
        if self.alive:
            self.alive = False
            if self.core.log:
                self.core.log.close()
            self.returncode = -signal.SIGKILL

    def stop(self, now: float) -> int | None:
        if self.alive:
            self.alive = False
            self.core.shutdown(now)
            self.returncode = self.core.exit_code
        return self.returncode

    def stderr_text(self) -> str:
        return self.err.getvalue()
