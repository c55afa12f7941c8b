"""The course's NXC wander-1 on the virtual NXT learns with the brick's arithmetic: its own
(s, a, s', R) sequence replayed through the Python fixed-point learner gives the same Q-table,
bit for bit (issue 11). Runs where the repository holds ``nxc/wander1.rxe``."""

import re
from pathlib import Path

import pytest

from nxtsim.learning.fixedpoint import q_update_fixed, to_fixed
from nxtsim.runner.vm_run import run_program

WANDER1 = Path(__file__).resolve().parents[2] / "nxc" / "wander1.rxe"


def _octave_scalar(log: str, name: str) -> float:
    return float(re.search(rf"^{name} = ([-0-9.]+);", log, re.M).group(1))


@pytest.mark.slow
@pytest.mark.skipif(not WANDER1.is_file(), reason="nxc/wander1.rxe is not in this checkout")
def test_nxc_wander1_q_table_equals_the_python_replay(tmp_path):
    r = run_program(WANDER1, out=tmp_path, seed=4, time_limit_s=900, plots=False)
    assert r.summary["status"] == "stopped", r.summary["stopped_because"]
    log = r.files["wander1.log"].decode()
    fp = int(_octave_scalar(log, "FP"))
    alpha = to_fixed(_octave_scalar(log, "ALPHA"), fp)
    gamma = to_fixed(_octave_scalar(log, "GAMMA"), fp)
    text = re.search(r"Q_FP = \[(.*?)\];", log, re.S).group(1)
    q_brick = [[int(v) for v in row.split()] for row in text.split(";")]
    steps = [[int(v) for v in line.split()[:4]]
             for line in r.files["wander1.txt"].decode().splitlines()
             if line.strip() and not line.startswith("%")]  # fmt: skip
    assert len(steps) == 2000
    q = [[0] * len(q_brick[0]) for _ in q_brick]
    for s, a, sp, reward in steps:
        q[s - 1][a - 1], _ = q_update_fixed(
            q[s - 1][a - 1], reward, max(q[sp - 1]), alpha, gamma, fp
        )
    assert q == q_brick
    assert any(v for row in q for v in row)  # it learned something
