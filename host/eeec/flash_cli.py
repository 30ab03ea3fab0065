"""`eeec flash`: build both boards, upload each ELF to the board of its role, check they answer.

    eeec flash [--thalamus PORT] [--motor PORT] [--build make|pio] [--only ROLE]
               [--fuses --programmer NAME [--isp-port PORT] [--isp-baud N]] [--config FILE]

Without ports, the Mega-like ports are asked who they are (as `eeec boards` does); a blank
board, or one whose frames carry another schema, cannot say: name its port. Uploads go through
the Mega's stk500v2 boot loader with avrdude (`-c wiring`, as the Arduino IDE does). Afterwards
each board must answer Identify with its role and this host's protocol schema.

--fuses sets the brown-out level to 4.3 V (firmware/README.md): fuses cannot be written through
the boot loader, so it needs an ISP programmer (--programmer usbasp, avrispmkII, or stk500v1 for
an Arduino as ISP with --isp-port and --isp-baud 19200); --fuses --print only prints the line.
Exit codes: 0 flashed and checked; 1 a build, upload or check failed; 2 a bad option or port.
"""
from __future__ import annotations

import argparse
import sys

from eeec import flash as F
from eeec.daemon import discovery as D
from eeec.daemon.config import ConfigError, load_config

EXIT_OK, EXIT_FAILED, EXIT_BAD = 0, 1, 2


def run(args: argparse.Namespace) -> int:
    try:
        cfg = load_config(args.config)
    except ConfigError as exc:
        print(f"eeec flash: {exc}", file=sys.stderr)
        return EXIT_BAD
    if args.fuses:
        if not args.programmer:
            print("eeec flash: --fuses needs --programmer NAME (an ISP programmer: the boot loader cannot "
                  "write fuses; firmware/README.md, brown-out)", file=sys.stderr)
            return EXIT_BAD
        try:
            cmd = F.fuse_command(args.programmer, args.isp_port, args.isp_baud)
        except F.FlashError as exc:
            print(f"eeec flash: {exc}", file=sys.stderr)
            return EXIT_FAILED
        print(" ".join(cmd))
        if args.print:
            return EXIT_OK
        return EXIT_OK if F.set_fuses(cmd) else EXIT_FAILED
    given = {"thalamus": args.thalamus, "motor": args.motor}
    wanted = [args.only] if args.only else list(F.ROLES)
    try:
        elves = F.build(args.build)
        print("built: " + ", ".join(f"{r} {elves[r]}" for r in wanted), flush=True)
        ports = F.find_ports({r: given[r] for r in wanted}, cfg)
        ports = {r: ports[r] for r in wanted}
        print("boards: " + ", ".join(f"{r} {ports[r]}" for r in wanted), flush=True)
        done = F.flash(ports, elves, cfg, progress=lambda s: print(s, flush=True))
    except (D.DiscoveryError, F.FlashError) as exc:
        print(f"eeec flash: {exc}", file=sys.stderr)
        return EXIT_BAD if isinstance(exc, D.DiscoveryError) else EXIT_FAILED
    except (OSError, RuntimeError) as exc:   # paths.SourcesError, a missing avrdude
        print(f"eeec flash: {exc}", file=sys.stderr)
        return EXIT_FAILED
    for f in done:
        print(f"{f.role} on {f.port}: flashed and checked: {f.answer.summary() if f.answer else ''}")
    return EXIT_OK


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("flash", help="build and upload the firmware to the boards found",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--thalamus", metavar="PORT", help="the sensor board's port (default: found)")
    p.add_argument("--motor", metavar="PORT", help="the motor board's port (default: found)")
    p.add_argument("--only", choices=("thalamus", "motor"), help="flash one board only")
    p.add_argument("--build", choices=("make", "pio"), default="make",
                   help="build with firmware/Makefile (default) or PlatformIO (firmware/tools/pio-offline)")
    p.add_argument("--config", metavar="FILE", help="daemon config TOML (boot wait, identify timeout)")
    p.add_argument("--fuses", action="store_true", help="set the brown-out fuse (4.3 V) through an ISP programmer")
    p.add_argument("--programmer", metavar="NAME", help="with --fuses: avrdude's ISP programmer id")
    p.add_argument("--isp-port", metavar="PORT", help="with --fuses: the programmer's port, if it has one")
    p.add_argument("--isp-baud", type=int, metavar="N", help="with --fuses: the programmer's baud rate")
    p.add_argument("--print", action="store_true", help="with --fuses: print the avrdude line, run nothing")
    p.set_defaults(func=run)
