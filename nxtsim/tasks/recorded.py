"""Deprecated: ``nxtsim.tasks.recorded`` is now :mod:`nxtsim.controller.recorded` (issue 20)."""

from nxtsim.controller import recorded
from nxtsim.controller.deprecation import moved_module

moved_module(__name__, recorded)
