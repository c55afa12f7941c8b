"""Deprecated: ``nxtsim.tasks.wander`` is now :mod:`nxtsim.controller.wander` (issue 20)."""

from nxtsim.controller import wander
from nxtsim.controller.deprecation import moved_module

moved_module(__name__, wander)
