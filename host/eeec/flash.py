"""Flashing the boards: build both ELFs, find which port is which board, upload each ELF to the
board of its role with avrdude through the Mega's stk500v2 boot loader, then check that each
board answers Identify with its role and this host's protocol schema.

A board that already runs eeec firmware of this schema says its role when asked (the same search
as `eeec boards`); one of another schema still says its role in its Identify, as long as its
frame headers can be read. A blank board, or one whose frames carry another schema, cannot say
what it is: then the user names its port (--thalamus PORT / --motor PORT).

The brown-out fuse (4.3 V, issue 21) can only be written by an ISP programmer, never through the
boot loader: `fuse_command` asks firmware/Makefile's `fuses` target for its avrdude line, so the
fuse value has one home.
"""
from __future__ import annotations

import os
import pathlib
import subprocess
from dataclasses import dataclass
from typing import Callable, Sequence

from eeec import paths

from .daemon import discovery as D
from .daemon.config import DaemonConfig

ROLES = D.ROLES


class FlashError(RuntimeError):
    """A step of flashing failed; the message names the board or the port."""


def upload_command(port: str, image: str | os.PathLike, *, avrdude: str = "avrdude", verify: bool = True) -> list[str]:
    """The Arduino IDE's upload to a Mega: stk500v2 to its boot loader (`-c wiring`, which
    pulses DTR to reset the board into it), no chip erase (the boot loader erases each page it
    writes: -D), then a read-back verify unless verify=False. ELF or Intel HEX by suffix."""
    path = pathlib.Path(image)
    fmt = "i" if path.suffix.lower() in (".hex", ".ihex") else "e"
    return [avrdude, "-c", "wiring", "-p", "atmega2560", "-P", port, "-b", "115200", "-D",
            *([] if verify else ["-V"]), "-U", f"flash:w:{path}:{fmt}"]


def upload(port: str, image: str | os.PathLike, *, timeout: float = 120.0, avrdude: str = "avrdude",
           verify: bool = True) -> subprocess.CompletedProcess:
    """Runs upload_command; returns the finished process (0: written and verified)."""
    path = pathlib.Path(image)
    if not path.exists():
        raise FileNotFoundError(f"image {path} does not exist")
    return subprocess.run(upload_command(port, path, avrdude=avrdude, verify=verify),
                          capture_output=True, text=True, timeout=timeout)


def build(tool: str = "make") -> dict[str, pathlib.Path]:
    """Builds both boards; role -> ELF. tool: make (firmware/Makefile, Debian's gcc-avr) or
    pio (firmware/tools/pio-offline: PlatformIO with the local platforms)."""
    if tool == "make":
        out = paths.make("firmware")
        elves = {r: paths.firmware_build_dir() / f"{r}.elf" for r in ROLES}
    elif tool == "pio":
        root = paths.source_root() / "firmware"
        proc = subprocess.run([str(root / "tools" / "pio-offline"), "run", "-e", "thalamus", "-e", "motor"],
                              capture_output=True, text=True, cwd=str(root))
        if proc.returncode != 0:
            raise FlashError(f"PlatformIO build failed:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
        # where pio-offline builds (firmware/README.md, PlatformIO offline)
        elves = {r: root / ".pio" / "offline" / "build" / r / "firmware.elf" for r in ROLES}
        out = root
    else:
        raise FlashError(f"--build {tool!r}: must be make or pio")
    missing = [str(p) for p in elves.values() if not p.exists()]
    if missing:
        raise FlashError(f"the build in {out} made no {', '.join(missing)}")
    return elves


@dataclass
class Flashed:
    role: str
    port: str
    image: pathlib.Path
    avrdude: subprocess.CompletedProcess
    answer: D.Probe | None = None      # what the board said after the upload

    @property
    def ok(self) -> bool:
        return (self.avrdude.returncode == 0 and self.answer is not None and self.answer.role == self.role
                and self.answer.schema_ok)


def find_ports(given: dict[str, str | None], cfg: DaemonConfig, seen: Sequence[D.SeenPort] | None = None,
               **kw) -> dict[str, str]:
    """role -> port: the ones named (checked to exist), the others found by asking the Mega-like
    ports who they are. Unlike a run, a board of another schema is fine here (it is what gets
    flashed) as long as its Identify can be read."""
    if seen is None:
        seen = D.seen_ports()
    named = {role: D.require_port(f"--{role}", name, seen) for role, name in given.items() if name}
    missing = [r for r in ROLES if r not in named]
    if not missing:
        return named
    taken = {os.path.realpath(n) for n in named.values()}
    devices = [p.name for p in seen if D.looks_like_mega(p) and os.path.realpath(p.device) not in taken]
    probes = D.probe(devices, cfg, seen=seen, **kw)
    out = dict(named)
    problems = []
    for role in missing:
        have = [p for p in probes if p.role == role]
        if len(have) == 1:
            out[role] = have[0].device
        elif have:
            problems.append(f"two {role} boards: {' and '.join(p.device for p in have)} (name one with --{role} PORT)")
        else:
            problems.append(f"no board says it is the {role} (a blank board or one of another schema cannot: "
                            f"name its port with --{role} PORT)")
    if problems:
        tried = ", ".join(f"{p.device}: {p.summary()}" for p in probes) or "no serial port looks like a Mega"
        raise FlashError("; ".join(problems) + f"; ports tried: {tried}")
    return out


def flash(ports: dict[str, str], elves: dict[str, pathlib.Path], cfg: DaemonConfig, *,
          avrdude: str = "avrdude", check: bool = True, progress: Callable[[str], None] = lambda s: None,
          **probe_kw) -> list[Flashed]:
    """Uploads each ELF to the port of its role, then asks each board who it is now."""
    if len(set(map(os.path.realpath, ports.values()))) != len(ports):
        raise FlashError(f"one port for two boards: {ports}")
    done: list[Flashed] = []
    for role in ROLES:
        if role not in ports:
            continue
        progress(f"{role}: avrdude -> {ports[role]} ({elves[role]})")
        proc = upload(ports[role], elves[role], avrdude=avrdude)
        done.append(Flashed(role, ports[role], elves[role], proc))
        if proc.returncode != 0:
            tail = "\n".join(proc.stderr.strip().splitlines()[-6:])
            raise FlashError(f"{role} board on {ports[role]}: avrdude failed ({proc.returncode}):\n{tail}")
    if check:
        answers = D.probe([f.port for f in done], cfg, **probe_kw)
        for f, a in zip(done, answers):
            f.answer = a
        wrong = [f"{f.port}: expected the {f.role} board of schema 0x{D.wire.SCHEMA_HASH:08x}, "
                 f"it says: {f.answer.summary() if f.answer else 'nothing'}" for f in done if not f.ok]
        if wrong:
            raise FlashError("after the upload: " + "; ".join(wrong))
    return done


def fuse_command(programmer: str, port: str | None = None, baud: int | None = None) -> list[str]:
    """The avrdude line that sets the brown-out level to 4.3 V through an ISP programmer,
    as firmware/Makefile's `fuses` target states it (PRINT=1 only prints it)."""
    args = ["make", "-s", "-C", str(paths.prepare() / "firmware"), "fuses", f"PROGRAMMER={programmer}", "PRINT=1"]
    if port:
        args.append(f"PORT={port}")
    if baud:
        args.append(f"ISP_BAUD={baud}")
    proc = subprocess.run(args, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FlashError(f"make fuses: {proc.stderr.strip() or proc.stdout.strip()}")
    line = [ln for ln in proc.stdout.splitlines() if "efuse" in ln]
    if not line:
        raise FlashError(f"make fuses printed no avrdude line: {proc.stdout!r}")
    return line[-1].split()


def set_fuses(command: list[str]) -> bool:
    """Runs the avrdude line of `fuse_command` (its output goes to the terminal); True if it worked."""
    return subprocess.run(command).returncode == 0
