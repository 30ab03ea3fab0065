"""`eeec v2v`: listen to (or send) fear broadcasts on the V2V multicast group.

    eeec v2v listen [--group G] [--port P] [--interface IF] [--count N] [--timeout S]
                    [--known 1,2,3] [--own-id ID] [--json]
    eeec v2v send --vehicle-id ID [--level L] [--intensity X] [--speed MPS] [--braking]
                  [--count N] [--rate-hz R] [--group G] [--port P] [--interface IF] [--ttl T]

`listen` prints one line per accepted message (JSON with --json) and, at the end (after
--count accepted messages, --timeout seconds, or Ctrl-C), the counters. Exit 0; 2 for a
bad option or a group it cannot join.
"""
from __future__ import annotations

import argparse
import json
import select
import sys
import time
from dataclasses import asdict

from . import DEFAULT_GROUP, DEFAULT_PORT, FearMessage, MulticastListener, MulticastSender, Receiver

LEVEL_NAMES = ("Very Low", "Low", "Medium", "High", "Very High")


def _ids(text: str) -> set[int]:
    try:
        ids = {int(x, 0) for x in text.split(",") if x.strip()}
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected vehicle ids like 1,2,3") from None
    if not ids or any(not 0 <= i <= 0xFFFFFFFF for i in ids):
        raise argparse.ArgumentTypeError(f"{text!r}: vehicle ids are 0..4294967295")
    return ids


def _line(m: FearMessage, as_json: bool) -> str:
    if as_json:
        return json.dumps(asdict(m))
    return (f"vehicle {m.vehicle_id} seq {m.seq} t {m.t_s:.3f} s  level {m.level} ({LEVEL_NAMES[m.level]})  "
            f"intensity {m.intensity:.3f}  speed {m.speed_mps:.2f} m/s  {'braking' if m.braking else 'not braking'}")


def listen(args: argparse.Namespace) -> int:
    try:
        lst = MulticastListener(args.group, args.port, args.interface,
                                Receiver(known=args.known, own_id=args.own_id))
    except OSError as exc:
        print(f"eeec v2v listen: cannot join {args.group}:{args.port} on {args.interface or 'default'}: {exc}",
              file=sys.stderr)
        return 2
    accepted = 0
    deadline = None if args.timeout is None else time.monotonic() + args.timeout
    try:
        with lst:
            while args.count is None or accepted < args.count:
                left = None if deadline is None else deadline - time.monotonic()
                if left is not None and left <= 0:
                    break
                select.select([lst], [], [], 0.5 if left is None else min(0.5, left))
                for m in lst.poll(time.monotonic()):
                    print(_line(m, args.json), flush=True)
                    accepted += 1
                    if args.count is not None and accepted >= args.count:
                        break
    except KeyboardInterrupt:
        pass
    counters = lst.counters
    if args.json:
        print(json.dumps({"counters": counters}), flush=True)
    else:
        print("counters: " + ", ".join(f"{k} {v}" for k, v in counters.items()), flush=True)
    return 0


def send(args: argparse.Namespace) -> int:
    tx = MulticastSender(args.group, args.port, args.ttl, args.interface)
    period = 1.0 / args.rate_hz
    t0 = time.monotonic()
    with tx:
        for i in range(args.count):
            tx.send(FearMessage(args.vehicle_id, (args.first_seq + i) & 0xFFFF, time.monotonic() - t0, args.level,
                                args.intensity, args.speed, args.braking))
            if i + 1 < args.count:
                time.sleep(max(0.0, t0 + (i + 1) * period - time.monotonic()))
    print(f"sent {tx.sent}, errors {tx.errors}" + (f" ({tx.last_error})" if tx.errors else ""), flush=True)
    return 0 if tx.errors == 0 else 1


def _net_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--group", default=DEFAULT_GROUP, help=f"multicast group (default {DEFAULT_GROUP})")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"UDP port (default {DEFAULT_PORT})")
    p.add_argument("--interface", default="", help="IPv4 address or name of the interface (default: the OS's)")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("v2v", help="listen to / send V2V fear broadcasts (UDP multicast)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="v2v_command", required=True)
    lp = sub.add_parser("listen", help="print received fear broadcasts and the counters")
    _net_args(lp)
    lp.add_argument("--count", type=int, default=None, help="stop after N accepted messages")
    lp.add_argument("--timeout", type=float, default=None, help="stop after S seconds")
    lp.add_argument("--known", type=_ids, default=None, help="accept only these vehicle ids (1,2,3)")
    lp.add_argument("--own-id", type=int, default=None, help="our own vehicle id (its echoes are dropped)")
    lp.add_argument("--json", action="store_true", help="one JSON object per line")
    lp.set_defaults(func=listen)
    sp = sub.add_parser("send", help="send fear broadcasts (field checks, tests)")
    _net_args(sp)
    sp.add_argument("--ttl", type=int, default=1)
    sp.add_argument("--vehicle-id", type=int, required=True)
    sp.add_argument("--level", type=int, default=0, choices=range(5))
    sp.add_argument("--intensity", type=float, default=0.0)
    sp.add_argument("--speed", type=float, default=0.0, help="m/s")
    sp.add_argument("--braking", action="store_true")
    sp.add_argument("--count", type=int, default=1)
    sp.add_argument("--first-seq", type=int, default=0)
    sp.add_argument("--rate-hz", type=float, default=10.0)
    sp.set_defaults(func=send)
