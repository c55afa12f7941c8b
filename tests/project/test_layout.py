"""The layout shows the layers: imports go down the layer table only, and the README's Layout
section names the tree as it is (docs/design.md, "Layers")."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "nxtsim"
#: the layers of docs/design.md, lowest first; a layer may import itself and the ones before it
LAYERS = ["errors", "files", "atomic", "robot", "arena", "sim", "vm", "link", "learning", "controller", "runner",
          "analysis", "ui", "gym", "commands", "cli"]  # fmt: skip
TOP = {"__init__", "__main__", "controllers", "arenas", "benchmarks"}  # the entry points and data
#: deprecated alias packages (one release) and the layer they stand for
ALIASES = {"tasks": "controller"}


def _layer(path: Path) -> str:
    parts = path.relative_to(PACKAGE).parts
    layer = parts[0] if len(parts) > 1 else parts[0].removesuffix(".py")
    return ALIASES.get(layer, layer)


def _top_level_names() -> dict[str, str]:
    """What ``from nxtsim import NAME`` (or ``nxtsim.NAME``) reaches: NAME -> the layer that
    defines it, read from the package's ``__init__.py`` (its imports and its lazy table)."""
    tree = ast.parse((PACKAGE / "__init__.py").read_text(encoding="utf-8"))
    names: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("nxtsim."):
            names |= {a.asname or a.name: node.module.split(".")[1] for a in node.names}
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "_LAZY" for t in node.targets
        ):
            table = ast.literal_eval(node.value)
            names |= {name: module.split(".")[1] for name, module in table.items()}
    return names


TOP_NAMES = _top_level_names()


def _layer_of_top_name(name: str) -> str:
    """The layer of ``nxtsim.NAME``: a subpackage or module is its own layer, a re-exported
    name the layer it comes from; ``__version__``, ``__file__`` and the like are the top."""
    if name in TOP_NAMES:
        return TOP_NAMES[name]
    if (PACKAGE / name / "__init__.py").is_file() or (PACKAGE / f"{name}.py").is_file():
        return name
    return "__init__"


def _imported_layers(path: Path) -> set[str]:
    """Every layer a module reaches: ``import nxtsim.X``, ``from nxtsim.X import ...``,
    ``from nxtsim import X`` and ``nxtsim.X`` after ``import nxtsim``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = set()
    imports_top = False
    for node in ast.walk(tree):
        names = [node.module] if isinstance(node, ast.ImportFrom) and node.module else []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
            imports_top |= any(a.name == "nxtsim" and a.asname is None for a in node.names)
        if isinstance(node, ast.ImportFrom) and node.module == "nxtsim":
            found |= {_layer_of_top_name(a.name) for a in node.names}
        found |= {
            ALIASES.get(n.split(".")[1], n.split(".")[1]) for n in names if n.startswith("nxtsim.")
        }
    if imports_top:
        found |= {
            _layer_of_top_name(node.attr)
            for node in ast.walk(tree)
            if isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id == "nxtsim"
        }
    return found - {"__init__"}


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


def test_top_level_imports_count_as_the_layer_they_reach(tmp_path):
    """``from nxtsim import X`` and ``nxtsim.X`` are no way around the layer table."""
    module = tmp_path / "probe.py"
    module.write_text(
        "import nxtsim\nfrom nxtsim import commands, Simulation\n"
        "x = nxtsim.QLearningController\ny = nxtsim.__version__\n"
    )
    assert _imported_layers(module) == {"commands", "sim", "controller"}
    assert _layer_of_top_name("OUT_BC") == "robot"


def _imported_modules(path: Path) -> set[str]:
    """The module names ``path`` imports (``from nxtsim import tasks`` gives ``nxtsim.tasks``)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            found |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
    return found


@pytest.mark.slow
def test_nothing_shipped_imports_the_deprecated_alias_package():
    """``nxtsim.tasks`` is for old user code only: no module of nxtsim, no shipped controller,
    benchmark or tool imports it (so a run never loads it, nor its warning)."""
    users = [
        f"{path.relative_to(ROOT)} imports {name}"
        for folder in ("nxtsim", "controllers", "benchmarks", "tools")
        for path in sorted((ROOT / folder).rglob("*.py"))
        if not path.is_relative_to(PACKAGE / "tasks")
        for name in _imported_modules(path)
        if name == "nxtsim.tasks" or name.startswith("nxtsim.tasks.")
    ]
    assert not users, users


@pytest.mark.slow
def test_no_module_imports_relatively():
    """Absolute imports only, so that the layer check above sees every one."""
    relative = [
        f"{path.relative_to(ROOT)}:{node.lineno}"
        for path in sorted(PACKAGE.rglob("*.py"))
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if isinstance(node, ast.ImportFrom) and node.level
    ]
    assert not relative, relative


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
