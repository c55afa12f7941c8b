"""Deprecated: ``nxtsim.tasks.checks`` is now :mod:`nxtsim.controller.checks` (issue 20)."""

from nxtsim.controller import checks
from nxtsim.controller.deprecation import moved_module

moved_module(__name__, checks)
