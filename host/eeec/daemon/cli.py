"""`eeec run`: the amygdala daemon driving the vehicle through its two boards.

    eeec run --thalamus /dev/ttyACM0 --motor /dev/ttyACM1 [--model FILE]
             [--agent-config FILE] [--config FILE] [--log FILE] [--controller eeec]

Exit codes: 0 after SIGINT/SIGTERM (the motor board is told to brake first),
2 for a refused board (wrong role or protocol schema) or a bad option/config,
1 for an unexpected error.
"""
from __future__ import annotations

import argparse
import signal
import sys
import time
from typing import Any

from .assemble import CONTROLLER_HELP, controller_arg, make_controller, open_run_log
from .config import ConfigError, DaemonConfig, load_config
from .core import Daemon
from .ports import PortFactory
from .status import StatusLine

EXIT_OK, EXIT_ERROR, EXIT_REFUSED = 0, 1, 2


def serial_factory(device: str, role: str) -> PortFactory:
    """A Port on a serial device (a real board or a bench pty: opened the same way)."""
    from .serial_port import SerialPort

    return lambda: SerialPort(device, role)


def _start_v2v(cfg: DaemonConfig, daemon: Daemon) -> Any:
    """[v2v] enabled: the daemon's fear broadcasts go out by UDP multicast (docs/v2v.md)."""
    if not cfg.v2v.enabled:
        return None
    from eeec.v2v import MulticastSender

    v = cfg.v2v
    sender = MulticastSender(v.group, v.port, v.ttl, v.interface)
    daemon.v2v_sink = sender.send      # never raises: errors are counted (sender.errors)
    print(f"eeec run: V2V fear broadcasts to {v.group}:{v.port} (TTL {v.ttl}) as vehicle {v.vehicle_id}"
          + (f"; not yet: {sender.last_error}" if sender.last_error else ""), file=sys.stderr)
    return sender


def run(args: argparse.Namespace) -> int:
    try:
        cfg: DaemonConfig = load_config(args.config)
    except ConfigError as exc:
        print(f"eeec run: {exc}", file=sys.stderr)
        return EXIT_REFUSED
    try:
        controller = make_controller(args.controller, args.model, args.agent_config)
    except (ValueError, OSError) as exc:  # ModelError/ConfigError are ValueErrors
        print(f"eeec run: {exc}", file=sys.stderr)
        return EXIT_REFUSED
    started = time.monotonic()   # host_time_s = 0 in the log (its meta says so, for alignment)
    log_path = args.log or cfg.log.path or None
    log = None
    if log_path:
        log = open_run_log(log_path, cfg, controller, model=args.model, thalamus=args.thalamus, motor=args.motor,
                           origin_s=started)
    ports = {"thalamus": (args.thalamus, serial_factory(args.thalamus, "thalamus")),
             "motor": (args.motor, serial_factory(args.motor, "motor"))}
    status = StatusLine(sys.stdout, cfg.log.status_period_s)
    daemon = Daemon(controller, cfg, ports, log=log, status=status, started=started)
    v2v = _start_v2v(cfg, daemon)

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
        if v2v is not None:
            v2v.close()


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("run", help="run the EEEC daemon on the thalamus and motor boards",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--thalamus", required=True, metavar="PORT", help="serial device of the sensor board")
    p.add_argument("--motor", required=True, metavar="PORT", help="serial device of the motor board")
    p.add_argument("--controller", default="eeec", type=controller_arg, metavar="NAME[:FILE]",
                   help=CONTROLLER_HELP)
    p.add_argument("--model", metavar="FILE", help="fuzzy model TOML (default: the shipped model)")
    p.add_argument("--agent-config", metavar="FILE", help="amygdala config TOML (default: shipped)")
    p.add_argument("--config", metavar="FILE", help="daemon config TOML (timeouts, speed loop, log)")
    p.add_argument("--log", metavar="FILE", help="run-log CSV (see docs/runlog.md)")
    p.set_defaults(func=run)
