"""A broken dynamics model: ``step`` disagrees with ``matrices``."""

from __future__ import annotations

import numpy as np

from modcore_plugins.standard_dynamics import SingleIntegrator


class StepMismatchDynamics(SingleIntegrator):
    """A single integrator whose ``step`` forgets ``tau`` (``x + u``).

    Must fail ``check_step_matches_matrices``.
    """

    name = "broken_step_mismatch"
    description = "broken on purpose: step() ignores tau"

    def step(self, state: np.ndarray, control: np.ndarray, tau: float) -> np.ndarray:
        return np.asarray(state, float) + np.asarray(control, float)
