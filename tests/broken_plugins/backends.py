"""Two broken backends, each SCIP with one fault a real backend could have."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from modcore.backend import BackendResult, SolveOptions
from modcore.model import MIQPModel
from modcore_plugins.scip import ScipBackend


class _RelaxedModel:
    """A view of a model with every variable continuous (the fault: integrality dropped)."""

    def __init__(self, model: MIQPModel) -> None:
        self._model = model

    @property
    def binary(self) -> np.ndarray:
        return np.zeros(self._model.n_variables, bool)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._model, name)


class DropsIntegralityBackend(ScipBackend):
    """Declares binaries but solves the continuous relaxation.

    Must fail ``check_solutions_pass_verify`` (and ``check_reaches_optimum``):
    a relaxed side choice lets the robot overlap obstacles.
    """

    name = "broken_drops_integrality"
    description = "broken on purpose: solves the continuous relaxation"

    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        return super().solve(_RelaxedModel(model), options)  # type: ignore[arg-type]


class IgnoresTimeLimitBackend(ScipBackend):
    """Treats the time limit as advice: runs three times as long plus five seconds.

    Must fail ``check_respects_time_limit``.
    """

    name = "broken_ignores_time_limit"
    description = "broken on purpose: overruns the time limit"

    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        if options.time_limit is not None:
            options = dataclasses.replace(options, time_limit=3 * options.time_limit + 5)
        return super().solve(model, options)
