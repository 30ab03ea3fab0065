"""Prints the -D flag with the git commit for Identify.build_id (PlatformIO dynamic build flag)."""
import re
import subprocess

try:
    rev = subprocess.run(["git", "rev-parse", "--short=8", "HEAD"], capture_output=True, text=True,
                         check=False).stdout.strip()
except OSError:
    rev = ""
print(f"-DEEEC_BUILD_ID=0x{rev}UL" if re.fullmatch(r"[0-9a-f]{8}", rev) else "-DEEEC_BUILD_ID=0")
