"""Deprecated: ``nxtsim.tasks.registry`` is now :mod:`nxtsim.controller.registry` (issue 20)."""

from nxtsim.controller import registry
from nxtsim.controller.deprecation import moved_module

moved_module(__name__, registry)
