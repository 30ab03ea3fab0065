"""`eeec run`: the amygdala daemon driving the vehicle through its two boards.

    eeec run --thalamus /dev/ttyACM0 --motor /dev/ttyACM1 [--model FILE]
             [--agent-config FILE] [--config FILE] [--log FILE] [--controller eeec]

Exit codes: 0 after SIGINT/SIGTERM (the motor board is told to brake first),
2 for a refused board (wrong role or protocol schema) or a bad option/config,
1 for an unexpected error.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import os
import signal
import sys
import time
from typing import Any, Callable

from eeec.controller import Controller

from .config import ConfigError, DaemonConfig, load_config
from .core import Daemon
from .ports import PortFactory
from .status import StatusLine

EXIT_OK, EXIT_ERROR, EXIT_REFUSED = 0, 1, 2


def make_eeec(args: argparse.Namespace) -> Controller:
    from eeec.amygdala import EEECAgent
    from eeec.amygdala.config import load_config as load_agent_config
    from eeec.fuzzy import load_model

    model = load_model(args.model) if args.model else load_model()
    agent_cfg = load_agent_config(args.agent_config) if args.agent_config else load_agent_config()
    return EEECAgent(model=model, config=agent_cfg)


# --controller NAME -> factory; IDM/ACC/TTC controllers register here later
CONTROLLERS: dict[str, Callable[[argparse.Namespace], Controller]] = {"eeec": make_eeec}


def serial_factory(device: str, role: str) -> PortFactory:
    """A Port on a serial device (a real board or a bench pty: opened the same way)."""
    from .serial_port import SerialPort

    return lambda: SerialPort(device, role)


def controller_meta(controller: Any) -> dict[str, str]:
    """What a reader of the log needs to know about the controller's settings (EEEC only)."""
    cfg = getattr(controller, "config", None)
    out: dict[str, str] = {}
    bounds = getattr(getattr(cfg, "levels", None), "boundaries", None)
    if bounds:
        out["level_boundaries"] = ",".join(f"{b:g}" for b in bounds)
    learning = getattr(cfg, "learning", None)
    for key in ("window_s", "switch_threshold", "hold_s"):
        if hasattr(learning, key):
            out[f"learning_{key}"] = f"{getattr(learning, key):g}"
    return out


def run(args: argparse.Namespace) -> int:
    try:
        cfg: DaemonConfig = load_config(args.config)
    except ConfigError as exc:
        print(f"eeec run: {exc}", file=sys.stderr)
        return EXIT_REFUSED
    try:
        controller = CONTROLLERS[args.controller](args)
    except (ValueError, OSError) as exc:  # ModelError/ConfigError are ValueErrors
        print(f"eeec run: cannot set up controller {args.controller!r}: {exc}", file=sys.stderr)
        return EXIT_REFUSED
    started = time.monotonic()   # host_time_s = 0 in the log (its meta says so, for alignment)
    log_path = args.log or cfg.log.path or None
    log = None
    if log_path:
        from eeec import __version__
        from eeec.runlog import RunLogWriter

        log = RunLogWriter(log_path, fsync=cfg.log.fsync, meta={
            "eeec_version": __version__,
            "started": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "controller": getattr(controller, "name", args.controller),
            "model": args.model or "default",
            "thalamus": args.thalamus, "motor": args.motor,
            **controller_meta(controller),
            "sonar_loss_s": cfg.timeouts.sonar_loss_s,
            "pid": os.getpid(),
            "monotonic_origin_s": f"{started:.6f}",
        })
    ports = {"thalamus": (args.thalamus, serial_factory(args.thalamus, "thalamus")),
             "motor": (args.motor, serial_factory(args.motor, "motor"))}
    status = StatusLine(sys.stdout, cfg.log.status_period_s)
    daemon = Daemon(controller, cfg, ports, log=log, status=status, started=started)

    def stop(signum: int, _frame: Any) -> None:
        daemon.request_stop()

    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        return daemon.run()
    except Exception as exc:  # noqa: BLE001 - the daemon has braked and flushed in its finally
        print(f"eeec run: stopped by an internal error (the motor board was told to brake): {exc!r}",
              file=sys.stderr)
        return EXIT_ERROR
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("run", help="run the EEEC daemon on the thalamus and motor boards",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--thalamus", required=True, metavar="PORT", help="serial device of the sensor board")
    p.add_argument("--motor", required=True, metavar="PORT", help="serial device of the motor board")
    p.add_argument("--controller", default="eeec", choices=sorted(CONTROLLERS),
                   help="longitudinal controller (default: eeec)")
    p.add_argument("--model", metavar="FILE", help="fuzzy model TOML (default: the shipped model)")
    p.add_argument("--agent-config", metavar="FILE", help="amygdala config TOML (default: shipped)")
    p.add_argument("--config", metavar="FILE", help="daemon config TOML (timeouts, speed loop, log)")
    p.add_argument("--log", metavar="FILE", help="run-log CSV (see docs/runlog.md)")
    p.set_defaults(func=run)
