"""The ``cplex`` backend plugin (IBM's ``cplex`` package): the backend and its progress callback.

- :mod:`.backend`: :class:`CplexBackend`, the model written for CPLEX, its licence limit, the answer read back;
- :mod:`.callbacks`: the generic callback that records the incumbent trace and the root bound.
"""

from .backend import CplexBackend, modcore_register_backends

__all__ = ["CplexBackend", "modcore_register_backends"]
