"""Controllers: the template a user's ``.py`` file fills in, its checks, and the registry that
finds and loads it (``nxtsim.tasks`` is its deprecated old name)."""
