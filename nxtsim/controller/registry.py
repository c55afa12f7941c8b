"""The controller registry: the one place that knows every controller nxtsim can run, study or
wrap.

A controller is a :class:`~nxtsim.controller.template.Controller` subclass (a Q-learning
controller is a :class:`~nxtsim.controller.template.QLearningController`). It is named in one of
three ways:

* a built-in name: the modules of ``nxtsim.controllers`` (``wander-1`` for ``wander1.py``,
  ``bumper_demo``, ``random_walk``), imported as ordinary package modules;
* the path of a ``.py`` file anywhere (a teacher's ``wander4.py``);
* the path of a folder that is a Python package (``__init__.py`` defines or imports the
  controller), so that a controller of several files imports its neighbours relatively
  (``from .helpers import x``).

A module names its controller with ``CONTROLLER = TheClass`` or by defining exactly one subclass.
Loading changes nothing in the class (``SOURCE`` and ``NAME`` are set when the class is created)
and does not touch ``sys.path``. Every command (``run``, ``view``, ``collect``, ``model``,
``solve --task``, ``sweep --physics``, ``reproduce``, ``calibrate``) and :mod:`nxtsim.gym` resolve
controllers here. The paper's tasks are learned by wander-1 (Table 1, Table 5), wander-2 (section
5.2.3, Table 6) and wander-3 (section 5.2.4).
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from nxtsim.controller.checks import check_controller_class
from nxtsim.controller.deprecation import renamed_names
from nxtsim.controller.template import Controller, QLearningController
from nxtsim.errors import ControllerError, exception_text
from nxtsim.files import looks_like_path
from nxtsim.learning.policy import ExpectedPolicy

__all__ = [
    "PAPER_TASKS",
    "ControllerInfo",
    "builtin_controllers",
    "controllers_dir",
    "load_controller",
    "controller_info",
    "find_controller",
]

#: the controllers of the paper's three tasks, by built-in name
PAPER_TASKS: tuple[str, ...] = ("wander-1", "wander-2", "wander-3")
BUILTIN_PACKAGE = "nxtsim.controllers"


@dataclass(frozen=True)
class ControllerInfo:
    """Sizes, names and the expected policy (None when it gives none) of a Q-learning controller."""

    name: str
    n_states: int
    n_actions: int
    expected: ExpectedPolicy | None
    state_names: tuple[str, ...]
    action_names: tuple[str, ...]


def controllers_dir() -> Path:
    """The folder of the controllers shipped with nxtsim (the package ``nxtsim.controllers``)."""
    pkg = importlib.import_module(BUILTIN_PACKAGE)
    return Path(pkg.__file__).parent


def _builtin_name(stem: str) -> str:
    return f"wander-{stem[6:]}" if stem.startswith("wander") and stem[6:].isdigit() else stem


def builtin_controllers() -> dict[str, Path]:
    """Built-in controllers by name (``wander-1`` for ``wander1.py``, ``bumper_demo``, ...) and
    file."""
    return {
        _builtin_name(p.stem): p
        for p in sorted(controllers_dir().glob("*.py"))
        if not p.name.startswith("_")
    }


def _normalised(text: str) -> str:
    key = text.strip().lower().replace("_", "-")
    if key.startswith("wander") and key[6:].isdigit():
        key = "wander-" + key[6:]
    return key


def _builtin_lookup(text: str) -> Path | None:
    names = builtin_controllers()
    by_key = {_normalised(n): p for n, p in names.items()}
    return names.get(text) or by_key.get(_normalised(text))


def _where_it_failed(exc: BaseException, path: Path) -> str:
    tb, line = exc.__traceback__, None
    while tb is not None:
        if Path(tb.tb_frame.f_code.co_filename) == path:
            line = tb.tb_lineno
        tb = tb.tb_next
    if isinstance(exc, SyntaxError):
        line = exc.lineno
    return f"{path}" + (f", line {line}" if line else "")


def _import_path(path: Path) -> ModuleType:
    """Import a controller file or package folder under a name of its own (cached by resolved
    path)."""
    package = path.is_dir()
    init = path / "__init__.py" if package else path
    mod_name = f"nxtsim_controller_{path.stem}_{abs(hash(str(path.resolve())))}"
    if mod_name in sys.modules:
        return sys.modules[mod_name]
    spec = importlib.util.spec_from_file_location(
        mod_name, init, submodule_search_locations=[str(path)] if package else None
    )
    if spec is None or spec.loader is None:
        raise ControllerError(f"{path}: not a Python file nxtsim can import")
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module
    try:
        with warnings.catch_warnings():
            # an old file's nxtsim.tasks imports are said even where Python hides a
            # DeprecationWarning (outside __main__): its author must hear before the names go
            warnings.filterwarnings("default", r"nxtsim\.", DeprecationWarning)
            spec.loader.exec_module(module)
    except KeyboardInterrupt:
        del sys.modules[mod_name]
        raise
    except BaseException as exc:  # a broken controller file (or one calling sys.exit): say where
        del sys.modules[mod_name]
        raise ControllerError(
            f"{_where_it_failed(exc, init)}: the controller file failed to load: "
            f"{exception_text(exc)}"
            + (
                " (a controller file must not end the program)"
                if isinstance(exc, SystemExit)
                else ""
            )
        ) from None
    return module


def _import_builtin(path: Path) -> ModuleType:
    try:
        return importlib.import_module(f"{BUILTIN_PACKAGE}.{path.stem}")
    except Exception as exc:  # pragma: no cover - a shipped controller always imports
        raise ControllerError(
            f"{_where_it_failed(exc, path)}: the built-in controller failed to load: {exc}"
        ) from exc


def _controller_class(module: ModuleType, where: Path) -> type[Controller]:
    cls = getattr(module, "CONTROLLER", None)
    if cls is None:
        found = [
            v
            for v in vars(module).values()
            if inspect.isclass(v) and issubclass(v, Controller) and v.__module__ == module.__name__
        ]
        if len(found) != 1:
            raise ControllerError(
                f"{where}: expected exactly one Controller subclass (or CONTROLLER = TheClass), "
                f"found {len(found)}: {', '.join(c.__name__ for c in found) or 'none'}"
            )
        cls = found[0]
    if not (inspect.isclass(cls) and issubclass(cls, Controller)):
        raise ControllerError(f"{where}: CONTROLLER = {cls!r} is not a Controller subclass")
    return cls


def load_controller(name_or_path: str | Path | type) -> type[Controller]:
    """A controller class from a built-in name, a ``.py`` path, a package folder, or the class
    itself."""
    if inspect.isclass(name_or_path):
        if not issubclass(name_or_path, Controller):
            raise ControllerError(f"{name_or_path!r} is not a nxtsim Controller subclass")
        cls = name_or_path
    else:
        text = str(name_or_path)
        path = Path(text)
        is_path = path.is_file() or (path.is_dir() and (path / "__init__.py").is_file())
        # a built-in name wins over a same-named file in the working folder (write ./NAME for it)
        builtin = None if looks_like_path(text, ".py") else _builtin_lookup(text)
        if builtin is not None:
            cls = _controller_class(_import_builtin(builtin), builtin)
        elif is_path:
            cls = _controller_class(_import_path(path), path)
        else:
            raise ControllerError(
                f"unknown controller {text!r}: give a built-in name "
                f"({', '.join(builtin_controllers())}), "
                "the path of a .py file, or a package folder, that defines a Controller subclass"
            )
    check_controller_class(cls)
    return cls


def controller_info(name_or_path: str | Path | type) -> ControllerInfo:
    """The :class:`ControllerInfo` of a Q-learning controller (``wander-1``, ``wander1``, a path,
    a class)."""
    cls = load_controller(name_or_path)
    if not issubclass(cls, QLearningController):
        raise ControllerError(
            f"{cls.SOURCE}: {cls.__name__} is a reflex controller, not a Q-learning controller "
            "(it has no states and actions)"
        )
    return ControllerInfo(
        cls.NAME,
        cls.N_STATES,
        cls.N_ACTIONS,
        cls.EXPECTED_POLICY,
        tuple(cls.STATE_NAMES),
        tuple(cls.ACTION_NAMES),
    )


def find_controller(name_or_path: str | Path | None) -> ControllerInfo | None:
    """Like :func:`controller_info`, but None for a name that is no Q-learning controller (provenance
    hints)."""
    if not name_or_path:
        return None
    try:
        return controller_info(name_or_path)
    except ControllerError:
        return None


#: the names of nxtsim 0.1 (a controller was a "task"), deprecated for one release
__getattr__ = renamed_names(
    __name__,
    {
        "TaskInfo": "ControllerInfo",
        "builtin_tasks": "builtin_controllers",
        "load_task": "load_controller",
        "task_info": "controller_info",
        "find_task": "find_controller",
    },
)
