"""The pool polish of the ``cpsat`` backend: CP-SAT's best grid solutions, each polished, the best kept.

Each distinct side choice of the pool (best first) is polished by
:func:`modcore.polish.polish` (binaries fixed, the continuous QP solved by the
QP backend handed in) until the deadline; :func:`until` cuts a solve's time
limit to what is left (each polish at least :data:`POLISH_FLOOR` seconds, so
the first one runs however late: it is what makes a grid solution good).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from modcore.backend import Backend, BackendResult, SolveOptions
from modcore.model import MIQPModel
from modcore.polish import polish

__all__ = ["POLISH_FLOOR", "polish_pool", "until"]

POLISH_FLOOR = 0.1
"""Shortest time limit of one polish QP: past the deadline it stops there with what it has (issue 16.2)."""


def polish_pool(
    model: MIQPModel,
    pool: list[np.ndarray],
    qp_backend: Backend,
    options: SolveOptions,
    deadline: float | None,
    details: dict[str, Any],
) -> BackendResult | None:
    """Polish the pool's solutions (best first, one per side choice); the best polished result."""
    seen: set[bytes] = set()
    best = None
    for candidate in pool:
        key = np.round(candidate[model.binary]).astype(np.int8).tobytes()
        if key in seen:
            continue
        if seen and deadline is not None and time.perf_counter() > deadline:
            break
        seen.add(key)
        polished = polish(model, candidate, qp_backend, until(options, deadline, POLISH_FLOOR))
        if len(seen) == 1:
            details["polish_status"], details["polish_message"] = polished.status.value, polished.message
        if polished.status.has_solution and polished.objective is not None:
            if best is None or polished.objective < best.objective:  # type: ignore[operator]
                best = polished
    details["polished_side_choices"] = len(seen)
    return best


def until(options: SolveOptions, deadline: float | None, floor: float = 1.0) -> SolveOptions:
    """``options`` with the time limit cut to what is left before ``deadline`` (at least ``floor`` seconds)."""
    if deadline is None:
        return options
    return dataclasses.replace(options, time_limit=max(floor, deadline - time.perf_counter()))
