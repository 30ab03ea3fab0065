"""argparse value types shared by the commands (each names its flag in the error)."""
from __future__ import annotations

import argparse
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
