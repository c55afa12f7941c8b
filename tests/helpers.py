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


def core_params(**fields):
    """The learner core's LearnerParams with the paper's defaults (4 x 4, fixed point, FP 10000,
    32 bits, gamma 0.9, epsilon 0.3), ``fields`` replaced; ``fp_magic`` follows ``fp`` and
    ``bits`` unless given."""
    import numpy as np

    from nxtsim.learning.core import LearnerParams, division_magic, field_threshold

    base = dict(n_states=4, n_actions=4, fixed=True, sarsa=False, inverse_visits=False, fp=10000,
                bits=32, checked=True, gamma_fp=9000, gamma=0.9,
                explore_below=field_threshold(0.3), least_below=0)  # fmt: skip
    base.update(fields)
    magic = division_magic(base["fp"]) if base["bits"] <= 32 else 0
    base.setdefault("fp_magic", magic)
    base["fp_magic"] = np.uint64(base["fp_magic"])
    return LearnerParams(**{k: base[k] for k in LearnerParams._fields})
