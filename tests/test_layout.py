"""The layout shows the layers: imports go down the layer table only, and the README's Layout
section names the tree as it is (docs/design.md, "Layers")."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "nxtsim"
#: the layers of docs/design.md, lowest first; a layer may import itself and the ones before it
LAYERS = ["errors", "files", "atomic", "robot", "arena", "sim", "vm", "link", "learning", "tasks", "runner",
          "analysis", "ui", "gym", "commands", "cli"]  # fmt: skip
TOP = {"__init__", "__main__", "controllers", "arenas", "benchmarks"}  # the entry points and data


def _layer(path: Path) -> str:
    parts = path.relative_to(PACKAGE).parts
    return parts[0] if len(parts) > 1 else parts[0].removesuffix(".py")


def _imported_layers(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names = [node.module] if isinstance(node, ast.ImportFrom) and node.module else []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        found |= {n.split(".")[1] for n in names if n.startswith("nxtsim.")}
    return found


@pytest.mark.slow
def test_no_import_climbs_back_up_a_layer():
    wrong = []
    for path in sorted(PACKAGE.rglob("*.py")):
        layer = _layer(path)
        if layer in TOP:
            continue
        assert layer in LAYERS, f"{path}: layer {layer!r} is not in docs/design.md's layer table"
        allowed = set(LAYERS[: LAYERS.index(layer) + 1])
        wrong += [
            f"{path.relative_to(ROOT)} imports {d}" for d in _imported_layers(path) - allowed - TOP
        ]
    assert not wrong, wrong


def test_readme_layout_names_the_tree():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text.split("## Layout", 1)[1].split("```", 2)[1]
    subpackages = sorted(p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file())
    for name in subpackages:
        assert re.search(rf"^  {name}/", block, re.M), f"README Layout misses nxtsim/{name}/"
    named = set(re.findall(r"([a-z_0-9]+\.py)", block))
    existing = {p.name for p in ROOT.rglob("*.py") if ".git" not in p.parts}
    assert named <= existing, f"README Layout names missing files: {sorted(named - existing)}"
    for sub in subpackages:
        for module in (PACKAGE / sub).glob("*.py"):
            if module.name != "__init__.py" and sub != "commands":
                assert module.name in named, f"README Layout misses nxtsim/{sub}/{module.name}"
