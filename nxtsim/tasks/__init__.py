"""Deprecated: ``nxtsim.tasks`` is now :mod:`nxtsim.controller` (issue 20).

Its modules still import under their old names for one release, each the very module of the new
package: ``nxtsim.tasks.controller`` is :mod:`nxtsim.controller.template`, and
``nxtsim.tasks.registry``, ``.checks``, ``.recorded`` and ``.wander`` keep their names.
"""

import warnings

from nxtsim.controller.deprecation import REMOVAL

warnings.warn(
    f"nxtsim.tasks is deprecated: use nxtsim.controller ({REMOVAL})",
    DeprecationWarning,
    stacklevel=2,
)
