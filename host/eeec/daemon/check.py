"""`eeec run --check`: identify both boards, print what they are and the settings in force, exit.

For each board: the role it claims, its firmware version and build, its reset
cause, the protocol schema (its hash against ours), then every setting as the
board reports it (ConfigGet) after the daemon's own settings (the daemon
config's [boards.*] tables) have been sent to it as a run would send them, with
where each value comes from. Nothing else is sent: no motor command, so the
motor board stays in its boot failsafe (braked).

Exit codes: 0 both boards identified and answered; 1 a board did not answer
in time; 2 a refused board (wrong role, other schema).
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Callable, Mapping, TextIO

from eeec import protocol as proto

from . import board_rules, wire
from .config import DaemonConfig
from .ports import PortFactory
from .supervisor import UP, IdentityMismatch, LinkSupervisor

_log = logging.getLogger("eeec.daemon")


@dataclass
class BoardReport:
    role: str
    device: str
    identity: wire.Identity | None = None
    sent: dict[str, int] = field(default_factory=dict)
    values: dict[str, tuple[int, str]] = field(default_factory=dict)   # key -> (value, status)
    asked: set[str] = field(default_factory=set)
    refused: str = ""

    @property
    def complete(self) -> bool:
        return self.identity is not None and self.asked and all(k in self.values for k in self.asked)


def check_boards(cfg: DaemonConfig, ports: Mapping[str, tuple[str, PortFactory]], out: TextIO,
                 clock: Callable[[], float] = time.monotonic, timeout_s: float | None = None) -> int:
    sups = {role: LinkSupervisor(role, device, factory, None, cfg, clock) for role, (device, factory) in ports.items()}
    reports = {role: BoardReport(role, device) for role, (device, _f) in ports.items()}
    to = cfg.timeouts
    wait = timeout_s if timeout_s is not None else to.boot_wait_s + to.identify_s + 3.0
    deadline = clock() + wait
    next_beat = 0.0
    try:
        while clock() < deadline and not all(r.complete for r in reports.values()):
            now = clock()
            for role, sup in sups.items():
                for n in sup.maintain(now):
                    _log.info(n.detail, extra={"fields": {"event": n.name}})
                    if n.name == "disconnect":
                        sup.reap()
                items = sup.poll(now)
                for item in items:
                    if item.msg is None:
                        for n in sup.drop(now, item.error or "closed"):
                            _log.warning(n.detail, extra={"fields": {"event": n.name}})
                        sup.reap()
                        break
                    sup.last_rx = now
                    msg = wire.decode(item.msg)
                    rep = reports[role]
                    if isinstance(msg, wire.Identity):
                        was_up = sup.up
                        for n in sup.on_identity(msg, now):
                            _log.info(n.detail, extra={"fields": {"event": n.name}})
                        rep.identity = sup.identity
                        if sup.up and not was_up:
                            _configure(sup, rep, cfg, now)
                    elif isinstance(msg, wire.ConfigAck) and sup.state == UP:
                        if msg.key in rep.asked:
                            rep.values[msg.key] = (msg.value, msg.status)
            if now >= next_beat:
                next_beat = now + to.heartbeat_period_s
                beat = wire.heartbeat(0, 0, 0, 0)
                for sup in sups.values():
                    if sup.up:
                        sup.send(beat, now)
            time.sleep(0.005)
    except IdentityMismatch as exc:
        print(f"eeec run --check: refused: {exc}", file=out)
        return 2
    finally:
        for sup in sups.values():
            sup.close()
    print_reports(reports, cfg, out)
    missing = [r for r in reports.values() if not r.complete]
    for r in missing:
        what = "no Identify answer" if r.identity is None else \
            f"no answer for {', '.join(sorted(set(r.asked) - set(r.values)))}"
        print(f"eeec run --check: {r.role} board on {r.device}: {what} within {wait:g} s", file=out)
    return 1 if missing else 0


def _configure(sup: LinkSupervisor, rep: BoardReport, cfg: DaemonConfig, now: float) -> None:
    """What a run sends after a connect (the daemon's settings), then a ConfigGet of every key."""
    for key, value in board_rules.send_order(rep.role, getattr(cfg.boards, rep.role)):
        rep.sent[key] = value
        sup.send(wire.config_set(key, value), now)
    rep.asked = set()
    for key in proto.CONFIG_KEYS:
        name = key.name.lower()
        rep.asked.add(name)
        sup.send(proto.ConfigGet(key=key), now)


def print_reports(reports: Mapping[str, BoardReport], cfg: DaemonConfig | None, out: TextIO) -> None:
    for rep in reports.values():
        print(f"{rep.role} board on {rep.device}", file=out)
        ident = rep.identity
        if ident is None:
            print("  not identified", file=out)
            continue
        schema = "matches" if ident.schema_hash == wire.SCHEMA_HASH else "DIFFERS"
        print(f"  role            {ident.role}", file=out)
        print(f"  firmware        {ident.version}, build {ident.build_id:08x}", file=out)
        print(f"  reset cause     {ident.reset_cause}", file=out)
        print(f"  schema          0x{ident.schema_hash:08x} ({schema} the host's 0x{wire.SCHEMA_HASH:08x})", file=out)
        print("  board config (as the board reports it)", file=out)
        for key in proto.CONFIG_KEYS:
            name = key.name.lower()
            got = rep.values.get(name)
            if got is None or got[1] == "unknown_key":
                continue   # the other board's setting
            info = proto.CONFIG_KEYS[key]
            if name in rep.sent:
                src = "daemon config [boards." + rep.role + "]"
                if got[0] != rep.sent[name]:
                    src += f" (sent {rep.sent[name]}, refused)"
            elif got[0] == info.default:
                src = "board default"
            else:
                src = f"board (default {info.default})"
            print(f"    {name:<26} {got[0]:>6} {info.unit:<11} {src}", file=out)
