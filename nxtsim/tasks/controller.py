"""Deprecated: ``nxtsim.tasks.controller`` is now :mod:`nxtsim.controller.template` (issue 20)."""

from nxtsim.controller import template
from nxtsim.controller.deprecation import moved_module

moved_module(__name__, template)
