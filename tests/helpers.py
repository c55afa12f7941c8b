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


def one_line_error(proc: subprocess.CompletedProcess) -> str:
    """The one ``error: ...`` line a refused command printed (exit status 2, no traceback)."""
    assert proc.returncode == 2, (proc.returncode, proc.stdout[-500:], proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and len(lines[0]) < 400, lines
    return lines[0]
