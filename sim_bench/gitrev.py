"""The commit a generated page names: `git rev-parse --short=8 HEAD`, or "unknown" outside a checkout."""
from __future__ import annotations

import subprocess


def commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short=8", "HEAD"], capture_output=True, text=True, timeout=5)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"
