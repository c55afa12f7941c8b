"""What several test files share."""

import subprocess
import sys


def cli(*args: str, input: str | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``python -m nxtsim ARGS`` as a user would; returns the finished process (text output)."""
    return subprocess.run(
        [sys.executable, "-m", "nxtsim", *args],
        input=input,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
