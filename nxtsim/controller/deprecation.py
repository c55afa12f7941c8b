"""The old names of the controller package, kept for one release with a ``DeprecationWarning``.

Until nxtsim 0.1 a controller (a ``.py`` file with ``observe_state``, ``execute_action`` and
``obtain_reward``) was also called a "task": the package was ``nxtsim.tasks`` and its loader
``load_task``. Issue 20 settles one name, "controller", the word of the project's design. The old
module paths (``nxtsim.tasks.registry``, ...) and names (``load_task``, ``TaskInfo``, ...) still
work for one release and warn, naming the new one; nothing inside nxtsim uses them, so a run
never imports them.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Callable
from types import ModuleType
from typing import Any

__all__ = ["renamed_names", "moved_module"]

#: when the old names go (said in every warning)
REMOVAL = "the old name goes after one release"


def renamed_names(module: str, renames: dict[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` that hands out each old name of ``renames`` (old -> new) as the
    new object, with a ``DeprecationWarning`` naming the new one; other names raise the usual
    ``AttributeError``."""

    def __getattr__(name: str) -> Any:
        new = renames.get(name)
        if new is None:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        warnings.warn(
            f"{module}.{name} is deprecated: use {module}.{new} ({REMOVAL})",
            DeprecationWarning,
            stacklevel=2,
        )
        return getattr(sys.modules[module], new)

    return __getattr__


def moved_module(old: str, new: ModuleType) -> ModuleType:
    """Warn that module ``old`` is now ``new``, and make ``old`` the very same module object (so
    ``import old`` gives ``new``, and a class imported either way is one class)."""
    warnings.warn(
        f"{old} is deprecated: use {new.__name__} ({REMOVAL})", DeprecationWarning, stacklevel=3
    )
    sys.modules[old] = new
    return new
