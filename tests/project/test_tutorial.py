"""The tutorial's controller, exactly as printed in docs/tutorial.md, runs and learns."""

import json
import re
from pathlib import Path

import pytest
from helpers import cli

DOC = Path(__file__).resolve().parents[2] / "docs" / "tutorial.md"


@pytest.mark.slow
def test_tutorial_controller_runs(tmp_path):
    code = re.search(r"```python\n(.*?)```", DOC.read_text(), re.S).group(1)
    path = tmp_path / "backoff.py"
    path.write_text(code)
    out = tmp_path / "run"
    proc = cli(
        "run",
        str(path),
        "--steps",
        "600",
        "--seed",
        "1",
        "--out",
        str(out),
        "--no-plots",
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "s2 (left bumper)" in proc.stdout and "back off" in proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["task"] == "backoff" and set(summary["policy"]) == {"s1", "s2", "s3", "s4"}
    assert summary["policy"]["s1"] == "a4"  # forward pays where nothing is touched


def test_the_error_the_tutorial_shows_is_the_one_a_user_gets(tmp_path):
    """docs/tutorial.md shows the message of a task refused when it is loaded (its file, class and
    constant): make the change it describes (SPEED = 180) and get that message, exactly."""
    text = DOC.read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    shown = re.search(r"```text\n(error: /home/you/backoff\.py.*?)\n```", text, re.S).group(1)
    assert "SPEED = 80 " in code
    path = tmp_path / "backoff.py"
    path.write_text(code.replace("SPEED = 80 ", "SPEED = 180"))
    proc = cli("run", str(path), "--steps", "50", "--out", str(tmp_path / "r"), "--no-plots",
               timeout=120)  # fmt: skip
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.strip() == shown.replace("/home/you/backoff.py", str(path))
