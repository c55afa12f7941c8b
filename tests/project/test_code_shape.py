"""The code keeps issue 20's shape: no function with more than 12 parameters, at most 5 functions
over 60 lines (each with a ``# long: why`` comment right above its ``def`` or its decorators), no
module over 400 lines.

An AST scan of ``nxtsim/``: a function's length runs from its ``def`` line to its last line (its
decorators and the comments above it not counted); its parameters are every name it takes, ``*args``
and ``**kwargs`` counted once each, ``self`` and ``cls`` not. A reason is a comment line among the
comment lines directly above the function that starts with ``# long:`` and says something after
it. The packages in ``KEPT`` have no long function at all; the whole package keeps the issue's
limits.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import nxtsim

PACKAGE = Path(nxtsim.__file__).parent
KEPT = ("learning", "analysis", "sim", "ui", "runner", "vm")  # no long function at all
MAX_PARAMETERS, MAX_LINES, MAX_LONG, MAX_MODULE_LINES = 12, 60, 5, 400
REASON = "# long:"  # the comment above a function over MAX_LINES that says why


def _modules(*parts: str) -> list[Path]:
    roots = [PACKAGE / p for p in parts] if parts else [PACKAGE]
    return sorted(p for root in roots for p in root.rglob("*.py"))


def _functions(path: Path):
    """(name, line, parameters, lines, has a reason) of every function of a module."""
    source = path.read_text(encoding="utf-8")
    lines = source.splitlines()
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        args = node.args
        names = [a.arg for a in args.posonlyargs + args.args + args.kwonlyargs]
        n_params = len([n for n in names if n not in ("self", "cls")])
        n_params += (args.vararg is not None) + (args.kwarg is not None)
        first = min([node.lineno] + [d.lineno for d in node.decorator_list])
        above = []
        k = first - 2
        while k >= 0 and lines[k].strip().startswith("#"):
            above.append(lines[k].strip())
            k -= 1
        reason = any(line.startswith(REASON) and line[len(REASON) :].strip() for line in above)
        yield node.name, node.lineno, n_params, node.end_lineno - node.lineno + 1, reason


def _where(path: Path, line: int, name: str) -> str:
    return f"{path.relative_to(PACKAGE.parent)}:{line} {name}"


def _offenders(paths: list[Path]) -> dict[str, list[str]]:
    found: dict[str, list[str]] = {"parameters": [], "long": [], "unexplained": [], "modules": []}
    for path in paths:
        n_lines = len(path.read_text(encoding="utf-8").splitlines())
        if n_lines > MAX_MODULE_LINES:
            found["modules"].append(f"{path.relative_to(PACKAGE.parent)}: {n_lines} lines")
        for name, line, n_params, length, reason in _functions(path):
            if n_params > MAX_PARAMETERS:
                found["parameters"].append(f"{_where(path, line, name)}: {n_params} parameters")
            if length > MAX_LINES:
                found["long"].append(f"{_where(path, line, name)}: {length} lines")
                if not reason:
                    found["unexplained"].append(f"{_where(path, line, name)}: {length} lines")
    return found


def test_the_scan_sees_what_it_counts(tmp_path):
    module = tmp_path / "m.py"
    body = "\n".join(f"    x{i} = {i}" for i in range(61))
    module.write_text(
        "def few(a, b, *args, **kw):\n    pass\n\n\n"
        "class C:\n    def many(self, " + ", ".join(f"p{i}" for i in range(13)) + "):\n"
        "        pass\n\n\n"
        "# long: a table\n# (of the opcodes)\n@staticmethod\ndef table():\n" + body + "\n\n\n"
        "# long:\ndef unsaid():\n" + body + "\n\n\n"
        "# long: not right above it\n\ndef apart():\n" + body + "\n",
        encoding="utf-8",
    )
    got = {name: (n_params, length, reason) for name, _, n_params, length, reason in
           _functions(module)}  # fmt: skip
    assert got == {"few": (4, 2, False), "many": (13, 2, False), "table": (0, 62, True),
                   "unsaid": (0, 62, False), "apart": (0, 62, False)}  # fmt: skip


@pytest.mark.parametrize("package", KEPT)
def test_kept_packages_take_at_most_12_parameters(package):
    assert _offenders(_modules(package))["parameters"] == []


@pytest.mark.parametrize("package", KEPT)
def test_kept_packages_have_no_function_over_60_lines(package):
    assert _offenders(_modules(package))["long"] == []


@pytest.mark.parametrize("package", KEPT)
def test_kept_packages_have_no_module_over_400_lines(package):
    assert _offenders(_modules(package))["modules"] == []


@pytest.mark.slow
def test_the_whole_package_keeps_the_limits():
    found = _offenders(_modules())
    assert found["parameters"] == [], found["parameters"]
    assert found["unexplained"] == [], found["unexplained"]
    assert len(found["long"]) <= MAX_LONG, found["long"]
    assert found["modules"] == [], found["modules"]
