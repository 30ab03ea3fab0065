"""argparse value types shared by the commands (each names its flag and the value in the error).
Every command's number options use these: one place for what a bad number says."""
from __future__ import annotations

import argparse
import math
from typing import Callable


def whole_number(flag: str, minimum: int, why: str = "") -> Callable[[str], int]:
    """An integer >= minimum; the error names the flag, the value and, if given, why."""
    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} {text!r}: must be a whole number >= {minimum}") from None
        if n < minimum:
            raise argparse.ArgumentTypeError(f"{flag} {n}: must be >= {minimum}" + (f" ({why})" if why else ""))
        return n
    return parse


def number(flag: str, lo: float, hi: float | None = None, lo_open: bool = False) -> Callable[[str], float]:
    """A finite number in [lo, hi] (or > lo when lo_open; no upper bound when hi is None); the
    error names the flag, the value and the range."""
    rng = f"{'>' if lo_open else '>='} {lo:g}" if hi is None else f"in [{lo:g}, {hi:g}]"

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} {text!r}: must be a number {rng}") from None
        if not math.isfinite(v) or not (v > lo if lo_open else v >= lo) or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"{flag} {v:g}: must be {rng}")
        return v
    return parse
