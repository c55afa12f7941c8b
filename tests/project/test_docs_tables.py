"""The docs' generated figures are the commands' output, and stay so.

``python tools/docs_tables.py`` runs the documented commands and writes their figures between
marker comments in README.md, docs/offline-study.md and docs/physics.md, with the data in
docs/generated.json and the same commands' results on a small configuration. Here: the docs show
exactly what that data renders to (a figure edited by hand fails), and the small configuration,
rerun now, still gives the stored results (when it does not, the code changed the figures: rerun
the script)."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))

from docs_tables import (  # noqa: E402
    COMMAND,
    DATA_FILE,
    DOCS,
    FULL,
    REDUCED,
    RENDERERS,
    compute,
    generated_blocks,
    render,
    rendered_docs,
)

RERUN = f"rerun: {COMMAND}"
#: the generated blocks each doc holds
EXPECTED = {
    "README.md": {"sweep-table", "optimal-policies", "contact-study"},
    "docs/offline-study.md": {"sweep-table", "precision", "illustrative-sweep"},
    "docs/physics.md": {"physics-optimal", "physics-contacts"},
}


def stored() -> dict:
    return json.loads((ROOT / DATA_FILE).read_text(encoding="utf-8"))


def test_the_docs_show_what_the_commands_gave():
    data = stored()
    assert data["config"] == json.loads(json.dumps(asdict(FULL))), RERUN
    blocks = {name: generated_blocks((ROOT / name).read_text(encoding="utf-8")) for name in DOCS}
    assert {name: set(found) for name, found in blocks.items()} == EXPECTED
    assert set().union(*EXPECTED.values()) == set(RENDERERS)  # no renderer left unused
    for name, found in blocks.items():
        for block, bodies in found.items():
            for body in bodies:
                assert body == render(block, data), f"{name}: {block} was edited by hand; {RERUN}"
    for path, text in rendered_docs(ROOT, data).items():  # what the script would write
        assert text == path.read_text(encoding="utf-8"), f"{path.name}: {RERUN}"


def test_a_figure_edited_by_hand_is_caught():
    data = stored()
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    body = generated_blocks(text)["optimal-policies"][0]
    q = f"{data['solve']['wander-1']['q'][1][2]:.2f}"  # Q*(s2, a3) of wander-1, as quoted
    assert q in body
    edited = text.replace(body, body.replace(q, "9.99", 1))
    assert generated_blocks(edited)["optimal-policies"][0] != render("optimal-policies", data)


@pytest.mark.slow
def test_the_commands_still_give_the_stored_figures(tmp_path):
    again = json.loads(json.dumps(compute(REDUCED, tmp_path)))
    assert again == stored()["reduced"], f"the commands' figures changed; {RERUN}"
    for name in RENDERERS:  # every block renders from a fresh run of the commands
        assert render(name, again).strip(), name
    rows = [
        line for line in render("sweep-table", again).splitlines() if line.startswith("| wander")
    ]
    assert len(rows) == 2 * len(REDUCED.alphas)


def test_the_script_is_not_shipped_and_runs_from_the_repository():
    shipped = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert '"nxtsim.benchmarks" = "benchmarks"' in shipped and '"tools' not in shipped
    assert not (ROOT / "benchmarks" / "docs_tables.py").exists()  # benchmarks/ is installed
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "docs_tables.py"), "--help"],
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert COMMAND in proc.stdout
