"""The outcome of a solve (spec section 3): :class:`Status`, shared by backends, results and strategies.

It has a module of its own so that what reads a status (a result, a
verifier, a strategy) need not import the backend interface; it is
re-exported by :mod:`modcore.backend` and :mod:`modcore`, where it always was.
"""

from __future__ import annotations

import enum

__all__ = ["Status"]


class Status(str, enum.Enum):
    """Outcome of a solve (spec section 3)."""

    OPTIMAL = "optimal"
    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    NO_SOLUTION = "no_solution"
    ERROR = "error"

    @property
    def has_solution(self) -> bool:
        """True for optimal and feasible."""
        return self in (Status.OPTIMAL, Status.FEASIBLE)
