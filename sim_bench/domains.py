"""The design domains a scenario belongs to: each scenario file says its own (`domain = ...`),
and the comparison is judged one domain at a time (issue 22: no headline mixes them).

An ISO 15622 ACC is not required to handle stationary objects or pedestrians and an AEB is
tested per Euro NCAP protocol family, so a result on crossing pedestrians says nothing about
car following, and the reverse.
"""
from __future__ import annotations

# name -> title, in the order the pages show them
DOMAINS: dict[str, str] = {
    "rear-end": "Rear-end: stationary, slower and braking vehicles ahead, car following, stop-and-go "
                "(the paper's 6A and 6B, Euro NCAP CCRs/CCRm/CCRb)",
    "cut-in-out": "Cut-in and cut-out: a leader leaving the lane in front of a stopped car, neighbours in "
                  "the next lanes",
    "crossing-pedestrian": "Crossing pedestrians: the paper's 6C, Euro NCAP CPNA and CPFA",
}


def check_domain(value: object) -> str | None:
    """None, or the reason `value` is not a domain."""
    if value in DOMAINS:
        return None
    return f"must be one of {', '.join(DOMAINS)}"


__all__ = ["DOMAINS", "check_domain"]
