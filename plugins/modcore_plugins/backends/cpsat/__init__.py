"""The ``cpsat`` backend plugin (OR-Tools CP-SAT on an integer grid, then the QP polish).

- :mod:`.backend`: :class:`CpsatBackend`, the grid solves, the bound and the outcome;
- :mod:`.writer`: the grid model written as a CP-SAT ``CpModel``;
- :mod:`.pool_polish`: CP-SAT's best grid solutions polished, the best kept.
"""

from .backend import CpsatBackend, modcore_register_backends

__all__ = ["CpsatBackend", "modcore_register_backends"]
