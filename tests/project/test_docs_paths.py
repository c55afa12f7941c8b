"""Every brick program a doc tells the reader to run exists where the command names it.

A command such as ``nxtsim run nxc/wander1.rxe`` or ``nxtsim view tests/nxc/devices.nxc`` in
README.md or docs/*.md, run from the repository's folder, must find its file. Names written in
capitals (``PROG.rxe``) are placeholders and are not checked."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
#: ``nxtsim run|view PATH`` of a brick program (a compiled .rxe or a source nbc compiles first)
COMMAND = re.compile(r"nxtsim (?:run|view) ((?:[\w.-]+/)*[\w.-]+\.(?:rxe|nxc|nbc))(?![\w.])")


def program_paths(text: str) -> list[str]:
    """The brick programs that ``nxtsim run`` and ``nxtsim view`` commands of ``text`` name."""
    return [p for p in COMMAND.findall(text) if not Path(p).stem.isupper()]


def missing_programs(root: Path, docs: list[Path]) -> list[str]:
    """``doc: path`` for every program a doc's commands name that is not under ``root``."""
    return [
        f"{doc.name}: {path}"
        for doc in docs
        for path in program_paths(doc.read_text(encoding="utf-8"))
        if not (root / path).is_file()
    ]


def test_the_commands_find_programs_and_skip_placeholders():
    text = (
        "`nxtsim run PROG.rxe` runs it.\n"
        "nxtsim run nxc/wander1.rxe --arena A\n"
        'nxtsim run menu.nxc --buttons "2:right"\n'
        "`nxtsim view tests/nxc/devices.nxc`, nbc -O=wander1.rxe wander1.nxc\n"
    )
    assert program_paths(text) == ["nxc/wander1.rxe", "menu.nxc", "tests/nxc/devices.nxc"]


def test_a_missing_program_is_reported(tmp_path):
    doc = tmp_path / "doc.md"
    doc.write_text(
        "nxtsim run wander1.rxe --seed 3\nnxtsim view nxc/wander1.rxe\n", encoding="utf-8"
    )
    (tmp_path / "nxc").mkdir()
    (tmp_path / "nxc" / "wander1.rxe").write_bytes(b"MindstormsNXT")
    assert missing_programs(tmp_path, [doc]) == ["doc.md: wander1.rxe"]


def test_every_program_the_docs_run_exists():
    named = [p for doc in DOCS for p in program_paths(doc.read_text(encoding="utf-8"))]
    assert len(named) >= 3, named  # the docs do run programs: the check is not empty
    assert missing_programs(ROOT, DOCS) == []
