"""Collision-encoding plugins, one module per encoding (module = entry point = registered name, ``-`` as ``_``)."""
