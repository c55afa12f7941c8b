"""Sub-commands of the ``nxtsim`` command line, one module each (see :mod:`nxtsim.cli`)."""
