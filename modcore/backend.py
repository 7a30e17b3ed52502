"""The backend interface: a solver that takes a neutral MIQP model and returns a solution.

A backend declares what it can take as :class:`Capabilities` (data, checked by
:func:`check_capabilities` before dispatch) and returns a
:class:`BackendResult` with its own status, incumbent, bound and gap.  The
planner never trusts that status alone: it re-checks every incumbent.
:class:`~modcore.status.Status` lives in :mod:`modcore.status` and is
re-exported here.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping

import numpy as np

from modcore.errors import CapabilityError
from modcore.model import MIQPModel
from modcore.options import COMMON_SOLVE_OPTIONS, Configurable, Option
from modcore.progress import ProgressCallback
from modcore.status import Status

__all__ = [
    "Backend",
    "BackendResult",
    "Capabilities",
    "SolveOptions",
    "Status",
    "check_capabilities",
    "relative_gap",
]


@dataclass(frozen=True)
class Capabilities:
    """What a backend accepts and how exact it is.

    Attributes
    ----------
    binary
        Takes binary variables.
    quadratic_objective
        Takes a non-zero ``P``.
    warm_start
        Uses a starting solution (MIP start).
    exact
        Solves the model as given; False for a discretised approximation.
    indicator
        Takes indicator rows (``model.row_indicator``; for encodings that need them).
    lazy
        Adds lazy rows on demand (a constraint handler); others add them up front.
    cuts
        Reads the model's cuts (cone and objective rows, :mod:`modcore.model`);
        others ignore them and solve the same problem with a weaker relaxation.
    tolerance
        Relative objective tolerance it promises against the true optimum.
    mip_gap
        Honours ``SolveOptions.mip_gap``: stops, as ``feasible`` with the gap
        reported, once the gap to its own proven bound is at most the one
        asked for (on the objective with the model's constant).  A backend
        without a bound of its own model (e.g. one that solves a
        discretisation) declares False; the option is then passed on or
        ignored, and not checked.
    progress
        Fires ``SolveOptions.on_progress`` (:mod:`modcore.progress`): at least
        ``start`` and ``end``, and ``incumbent``/``bound`` events when the
        solver reports them, every value the model's own objective (checked by
        the suite's ``check_progress_events``).  A backend without it may
        still fire events; the Planner's own window events come regardless.
    """

    binary: bool = True
    quadratic_objective: bool = True
    warm_start: bool = False
    exact: bool = True
    indicator: bool = False
    lazy: bool = False
    cuts: bool = False
    tolerance: float = 1e-4
    mip_gap: bool = True
    progress: bool = False

    def features(self) -> frozenset[str]:
        """Names of the supported features, as encodings' ``requires`` name them."""
        return frozenset(
            name
            for name in ("binary", "quadratic_objective", "warm_start", "indicator", "lazy", "cuts")
            if getattr(self, name)
        )


@dataclass(frozen=True)
class SolveOptions:
    """Options every backend honours; ``None`` means the solver's default."""

    time_limit: float | None = None
    mip_gap: float | None = None
    threads: int | None = None
    seed: int | None = None
    verbose: bool = False
    warm_start: np.ndarray | None = None
    stop_at_objective: float | None = None
    """A hint: stop once an incumbent this good is found (a strategy re-caps the model then); may be ignored."""
    on_progress: ProgressCallback | None = None
    """Called with a :class:`~modcore.progress.Progress` as the solve moves (``Capabilities.progress``: at least
    ``start`` and ``end``); use :class:`~modcore.progress.ProgressReporter` to fire it. None: nobody listens."""


@dataclass
class BackendResult:
    """What a backend found.

    ``x`` is the incumbent (None without one), ``objective`` its value as the
    backend saw it, ``best_bound`` the proven lower bound, ``gap`` the relative
    gap ``(objective - bound) / |objective|``.

    The anytime fields, filled by a backend that knows them (empty/None
    otherwise, never guessed): ``incumbents`` is the trace of improving
    incumbents as ``(seconds since the backend's solve started, objective)``,
    in time order, the last one ``objective``; ``root_bound`` is the lower
    bound proven at the root node.  :attr:`first_incumbent_seconds` and
    :attr:`first_incumbent_objective` are read off the trace.  ``details``
    holds backend-specific extras only (JSON-serialisable).
    """

    status: Status
    x: np.ndarray | None = None
    objective: float | None = None
    best_bound: float | None = None
    gap: float | None = None
    wall_seconds: float = 0.0
    message: str = ""
    nodes: int | None = None
    incumbents: list[tuple[float, float]] = field(default_factory=list)
    root_bound: float | None = None
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def first_incumbent_seconds(self) -> float | None:
        """Seconds from the start of the solve to the first incumbent of the trace; None without a trace."""
        return self.incumbents[0][0] if self.incumbents else None

    @property
    def first_incumbent_objective(self) -> float | None:
        """Objective of the first incumbent of the trace; None without a trace."""
        return self.incumbents[0][1] if self.incumbents else None

    def anytime(self) -> dict[str, Any]:
        """The anytime fields as JSON data (``Result.extra["anytime"]``): trace, root bound, first incumbent."""
        return {
            "incumbents": [[float(t), float(v)] for t, v in self.incumbents],
            "root_bound": self.root_bound,
            "first_incumbent_seconds": self.first_incumbent_seconds,
            "first_incumbent_objective": self.first_incumbent_objective,
        }


class Backend(Configurable, abc.ABC):
    """Base class of backend plugins.

    Subclasses set ``name``, ``capabilities``, ``requires_modules`` (the
    modules that must be importable; checked without importing them) and
    implement :meth:`solve`.  Backend-specific options are ``option_defaults``.
    """

    description: ClassVar[str] = ""
    capabilities: ClassVar[Capabilities]
    requires_modules: ClassVar[tuple[str, ...]] = ()
    solve_option_spec: ClassVar[Mapping[str, Option]] = COMMON_SOLVE_OPTIONS
    """Domains of the :class:`SolveOptions` this backend's solver accepts (``threads``, ``seed``, ``time_limit``,
    ``mip_gap``); a backend narrows the common ones (e.g. SCIP's 64 threads). The Planner checks the config
    against them before anything is built (:func:`modcore.options.check_solve_options`)."""

    @classmethod
    def kind(cls) -> str:
        return "backend"

    @abc.abstractmethod
    def solve(self, model: MIQPModel, options: SolveOptions) -> BackendResult:
        """Solve ``model``; never raise for an infeasible or unfinished solve."""


def relative_gap(objective: float | None, bound: float | None) -> float | None:
    """``(objective - bound) / max(|objective|, 1e-9)``, None when either is unknown."""
    if objective is None or bound is None or not np.isfinite(objective) or not np.isfinite(bound):
        return None
    return max(0.0, (objective - bound) / max(abs(objective), 1e-9))


def check_capabilities(
    backend: type[Backend] | Backend, model: MIQPModel, options: SolveOptions, needs: frozenset[str] = frozenset()
) -> None:
    """Refuse, with a clear message, a model or option the backend cannot take."""
    caps = backend.capabilities
    wanted: list[str] = []
    reported: set[str] = set()
    if model.n_binaries and not caps.binary:
        wanted.append(f"binary variables ({model.n_binaries} in this model)")
        reported.add("binary")
    if model.has_quadratic_objective and not caps.quadratic_objective:
        wanted.append("a quadratic objective")
        reported.add("quadratic_objective")
    if model.has_indicators and not caps.indicator:
        wanted.append("indicator constraints")
        reported.add("indicator")
    if options.warm_start is not None and not caps.warm_start:
        wanted.append("a warm start")
        reported.add("warm_start")
    for feature in sorted(needs - caps.features() - reported):
        wanted.append(f"{feature.replace('_', ' ')} (needed by the encoding)")
    if wanted:
        raise CapabilityError(
            f"backend {backend.name!r} cannot take {', '.join(wanted)}; choose a backend that declares it"
        )
