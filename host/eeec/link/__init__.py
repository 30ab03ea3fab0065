"""Serial transport for the eeec protocol: `Link.open(url)` (a device path, a pty, or loop://)."""
from .serial_link import Link, LinkCounters, LinkError, wait_connected

__all__ = ["Link", "LinkCounters", "LinkError", "wait_connected"]
