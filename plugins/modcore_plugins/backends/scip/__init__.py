"""The ``scip`` backend plugin (pyscipopt): the backend, its lazy-row handler and its event handlers.

- :mod:`.backend`: :class:`ScipBackend`, the model written for SCIP and the result read back;
- :mod:`.lazy_rows`: the constraint handler that adds the rows an encoding marked lazy;
- :mod:`.events`: the event handlers (root bound, incumbent trace).
"""

from .backend import ScipBackend, modcore_register_backends

__all__ = ["ScipBackend", "modcore_register_backends"]
