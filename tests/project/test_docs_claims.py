"""What the README and the docs promise, checked against the commands."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest
from helpers import cli

from nxtsim.commands.bench import FIGURES

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_the_set_up_is_two_commands_that_make_a_venv_and_ci_runs_the_second():
    blocks = re.findall(r"```sh\n(.*?)```", README.split("## Set-up", 1)[1].split("\n## ", 1)[0],
                        re.S)  # fmt: skip
    venv = "python3 -m venv .venv && . .venv/bin/activate && "
    assert [b.strip() for b in blocks] == [
        venv + "pip install . && nxtsim run",
        venv + 'pip install -e ".[test]" && python -m pytest -q',
    ]
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert blocks[1].strip() in ci  # CI runs the README's test command as printed


@pytest.mark.slow
def test_the_readme_table_6_command_learns_table_6(tmp_path):
    line = next(
        x for x in README.splitlines() if x.startswith("nxtsim run wander-2") and "Table 6" in x
    )
    argv = shlex.split(line.split("#", 1)[0])[1:]
    proc = cli(*argv, "--no-plots", "--out", str(tmp_path / "run"))
    assert proc.returncode == 0, proc.stderr
    assert "expected policy: matched" in proc.stdout, proc.stdout


def test_every_bench_key_the_docs_name_exists():
    named = set()
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        named |= set(re.findall(r"nxtsim bench --only ([a-z0-9_]+)", doc.read_text()))
    assert named and named <= set(FIGURES), named - set(FIGURES)


def test_the_readme_says_that_a_controller_file_is_code_that_runs():
    assert "A controller file (`nxtsim run my_controller.py`) is Python code, and it runs" in README


@pytest.mark.slow
def test_the_seed_the_first_session_names_learns_table_5(tmp_path):
    match = re.search(r"learns Table 5 on the course robot as built \(`nxtsim run --seed (\d+)`\s+does\)",
                      README)  # fmt: skip
    assert match, "the README's first session names a seed that learns Table 5"
    proc = cli("run", "--seed", match.group(1), "--no-plots", "--out", str(tmp_path / "run"))
    assert proc.returncode == 0, proc.stderr
    assert "expected policy: matched" in proc.stdout, proc.stdout
