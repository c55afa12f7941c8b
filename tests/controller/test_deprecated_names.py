"""The names of nxtsim 0.1 (a controller was a "task") work for one release and warn (issue 20)."""

from __future__ import annotations

import importlib
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import nxtsim.controller.checks as checks
import nxtsim.controller.recorded as recorded
import nxtsim.controller.registry as registry
import nxtsim.controller.template as template
import nxtsim.controller.wander as wander
import nxtsim.learning.step as step
import nxtsim.runner.run as run

OLD_MODULES = {
    "nxtsim.tasks.controller": template,
    "nxtsim.tasks.registry": registry,
    "nxtsim.tasks.checks": checks,
    "nxtsim.tasks.recorded": recorded,
    "nxtsim.tasks.wander": wander,
}

OLD_NAMES = [
    (registry, "load_task", "load_controller"),
    (registry, "find_task", "find_controller"),
    (registry, "task_info", "controller_info"),
    (registry, "TaskInfo", "ControllerInfo"),
    (registry, "builtin_tasks", "builtin_controllers"),
    (recorded, "RecordedTask", "RecordedController"),
    (recorded, "task_of_run", "controller_of_run"),
    (recorded, "recorded_task_fields", "recorded_controller_fields"),
    (checks, "check_task_class", "check_controller_class"),
    (run, "run_task", "run_controller"),
    (step, "call_task", "call_controller"),
    (step, "new_task", "new_controller"),
    (step, "task_error", "controller_error"),
]


@pytest.fixture
def fresh_alias_package(monkeypatch):
    """Forget any earlier import of ``nxtsim.tasks`` so that its warning is given again."""
    for name in [n for n in sys.modules if n == "nxtsim.tasks" or n.startswith("nxtsim.tasks.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.delattr(sys.modules["nxtsim"], "tasks", raising=False)


@pytest.mark.parametrize("old", sorted(OLD_MODULES))
def test_an_old_module_path_imports_warns_and_is_the_new_module(old, fresh_alias_package):
    new = OLD_MODULES[old]
    with pytest.warns(DeprecationWarning) as caught:
        module = importlib.import_module(old)
    said = [str(w.message) for w in caught]
    assert f"{old} is deprecated: use {new.__name__} (the old name goes after one release)" in said
    assert any(m.startswith("nxtsim.tasks is deprecated: use nxtsim.controller ") for m in said)
    assert module is new
    assert sys.modules[old] is new


def test_the_old_package_warns_naming_the_new_one(fresh_alias_package):
    with pytest.warns(
        DeprecationWarning, match=r"nxtsim\.tasks is deprecated: use nxtsim\.controller"
    ):
        importlib.import_module("nxtsim.tasks")


def test_a_class_imported_the_old_way_is_the_same_class(fresh_alias_package):
    with pytest.warns(DeprecationWarning):
        from nxtsim.tasks.controller import QLearningController
        from nxtsim.tasks.registry import load_task
    assert QLearningController is template.QLearningController
    assert issubclass(load_task("wander-1"), template.QLearningController)


@pytest.mark.parametrize(("module", "old", "new"), OLD_NAMES)
def test_an_old_name_works_warns_and_is_the_new_object(module, old, new):
    with pytest.warns(
        DeprecationWarning, match=rf"{module.__name__}\.{old} is deprecated: use .*\.{new}\b"
    ):
        value = getattr(module, old)
    assert value is getattr(module, new)


def test_the_old_loader_still_loads_and_describes_a_controller():
    with pytest.warns(DeprecationWarning):
        info = registry.task_info("wander-1")
    assert (info.name, info.n_states, info.n_actions) == ("wander-1", 4, 4)
    assert isinstance(info, registry.ControllerInfo)


def test_an_unknown_name_is_still_an_attribute_error():
    with pytest.raises(AttributeError, match="load_tusk"):
        registry.load_tusk  # noqa: B018


@pytest.mark.slow  # ~1.5 s: a subprocess runs the CLI
def test_a_run_never_imports_the_alias_package(tmp_path):
    """The CLI's start-up and a short run load nxtsim.controller only (no alias, no warning)."""
    code = (
        "import sys, warnings\n"
        "warnings.simplefilter('error', DeprecationWarning)\n"
        "from nxtsim.cli import main\n"
        f"main(['run', 'wander-1', '--steps', '3', '--out', {str(tmp_path / 'run')!r}])\n"
        "assert 'nxtsim.controller.registry' in sys.modules\n"
        "print(sorted(n for n in sys.modules if n.startswith('nxtsim.tasks')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"


OLD_CONTROLLER = """
from nxtsim.tasks.controller import QLearningController
from nxtsim.tasks.wander import turn_or_go


class OldStyle(QLearningController):
    N_STATES = 2
    N_ACTIONS = 2

    def observe_state(self, brick):
        return 1

    def execute_action(self, brick, a):
        turn_or_go(brick, a, 50)

    def obtain_reward(self, brick, s, a, sp):
        return 0.0
"""


def test_an_old_controller_file_loads_and_its_user_is_told(tmp_path, fresh_alias_package):
    """A teacher's file of nxtsim 0.1 still loads; the warning is shown even where Python hides
    DeprecationWarnings (outside ``__main__``), naming the file, the line and the new module."""
    path = tmp_path / "old_style.py"
    path.write_text(OLD_CONTROLLER, encoding="utf-8")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("ignore")  # Python's default for a library's DeprecationWarning
        cls = registry.load_controller(path)
    assert issubclass(cls, template.QLearningController) and cls.NAME == "old_style"
    said = {(Path(w.filename).name, w.lineno, str(w.message).split(" (")[0]) for w in caught}
    assert (
        "old_style.py",
        2,
        "nxtsim.tasks.controller is deprecated: use nxtsim.controller.template",
    ) in said
    assert (
        "old_style.py",
        3,
        "nxtsim.tasks.wander is deprecated: use nxtsim.controller.wander",
    ) in said
