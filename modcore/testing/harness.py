"""Running a plugin under test: the subject, a registry that holds it, and one solve with raw outputs.

A check receives a :class:`Subject` -- the plugin's kind, class and options --
whatever the author passed (a registered name, a class, or an instance).
Backends and encodings are run through :func:`solve_scene`, which builds the
model with ``modcore.formulation.build_model``, checks capabilities, calls the
backend and keeps everything (the backend's own result, the solution vector,
the trajectory and the verifier's report) instead of turning a rejected
solution into ``error`` as the planner does: a check wants to see what is
wrong.  Slicing strategies need the planner; :func:`registry_with` gives it a
registry in which the strategy under test stands under its name.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, TypeVar

import numpy as np

from modcore.backend import Backend, BackendResult, SolveOptions, check_capabilities
from modcore.dynamics import OBSTACLE_MODEL, LinearDynamics, ObstacleDynamics, RobotDynamics
from modcore.encoding import CollisionEncoding
from modcore.formulation import BuiltModel, Trajectory, build_model
from modcore.model import MIQPModel
from modcore.plugin import PluginRegistry, default_registry
from modcore.plugin.registry import KINDS
from modcore.result import Result
from modcore.scene import Scene
from modcore.slicing import SlicingStrategy
from modcore.verify import Verification, verify

REFERENCE_BACKEND = "scip"
"""The backend that solves for encoding, slicing and dynamics checks."""
REFERENCE_ENCODING = "bigm"
"""The encoding that backend, slicing and dynamics checks use."""

_BASES: dict[str, type] = {
    "backend": Backend,
    "encoding": CollisionEncoding,
    "slicing": SlicingStrategy,
    "dynamics": LinearDynamics,
}


class CheckSkipped(Exception):
    """A check could not run here (a module or the reference backend is missing); the reason says why."""


class SizeLimitSkipped(CheckSkipped):
    """The backend's licence or size limit refuses the check's model (its ``size_refusal`` says why).

    Unlike other skips it stays a skip in strict mode: the limit is the
    backend's own, declared and held to account by ``check_size_limit_declared``
    (the smallest reference must fit, and a model it refuses ``solve()`` must
    refuse too), not something missing from this machine.
    """


def size_refusal(backend: Any, model: MIQPModel) -> str | None:
    """Why ``backend``'s licence or size limit refuses ``model`` (its optional ``size_refusal(model)`` hook), or None.

    A backend whose solver is limited by a licence (CPLEX's Community
    Edition: 1000 variables and rows; Gurobi's restricted licence) defines
    ``size_refusal(model) -> str | None`` and raises the same reason as a
    :class:`~modcore.errors.PluginError` from ``solve()``.  A hook that
    returns anything but None or a non-empty string is a fault of the backend
    (``check_size_limit_declared`` reports it); here it is taken as no refusal.
    """
    hook = getattr(backend, "size_refusal", None)
    if not callable(hook):
        return None
    reason = hook(model)
    return reason if isinstance(reason, str) and reason.strip() else None


def skip_if_refused(backend: Any, model: MIQPModel) -> None:
    """Raise :class:`SizeLimitSkipped` with the backend's reason when its licence or size limit refuses ``model``."""
    reason = size_refusal(backend, model)
    if reason is not None:
        raise SizeLimitSkipped(f"licence or size limit of backend {backend.name!r}: {reason}")


@dataclass(frozen=True)
class Subject:
    """The plugin under test: its kind, its class, and the options to make it with."""

    kind: str
    cls: type
    options: Mapping[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The plugin's registered name."""
        return str(getattr(self.cls, "name", self.cls.__name__))

    def make(self) -> Any:
        """A fresh instance (dynamics take no options)."""
        if self.kind == "dynamics":
            return self.cls()
        return self.cls(**dict(self.options))

    def key(self) -> tuple[Any, ...]:
        """A hashable identity for caching solves of this subject."""
        return (self.kind, self.cls, tuple(sorted((k, repr(v)) for k, v in self.options.items())))


def kind_of(cls: type) -> str:
    """The plugin kind of a class, from its base class."""
    for kind, base in _BASES.items():
        if isinstance(cls, type) and issubclass(cls, base):
            return kind
    raise TypeError(f"{cls!r} is not a modcore plugin class (subclass one of {', '.join(b.__name__ for b in _BASES.values())})")


def as_subject(plugin: Any, kind: str | None = None, registry: PluginRegistry | None = None) -> Subject:
    """A :class:`Subject` from a registered name, a plugin class, an instance, or a Subject."""
    if isinstance(plugin, Subject):
        return plugin
    if isinstance(plugin, str):
        registry = registry or default_registry()
        kinds = [k for k in (KINDS if kind is None else (kind,)) if registry.find(k, plugin) is not None]
        if not kinds:
            known = ", ".join(f"{e.kind} {e.name}" for e in registry.all_entries()) or "none"
            raise LookupError(f"no plugin named {plugin!r}{'' if kind is None else f' of kind {kind}'}; installed: {known}")
        if len(kinds) > 1:
            raise LookupError(f"{plugin!r} names a plugin of several kinds ({', '.join(kinds)}); say which (kind=...)")
        return Subject(kinds[0], registry.find(kinds[0], plugin).cls)  # type: ignore[union-attr]
    if isinstance(plugin, type):
        return Subject(kind or kind_of(plugin), plugin)
    options = dict(getattr(plugin, "options", {}) or {})
    return Subject(kind or kind_of(type(plugin)), type(plugin), options)


def require_available(subject: Subject) -> None:
    """Skip when a module the plugin declares in ``requires_modules`` is not installed."""
    from modcore.plugin.registry import PluginEntry

    ok, why = PluginEntry(subject.kind, subject.name, subject.cls, "<under test>").availability()
    if not ok:
        raise CheckSkipped(f"{subject.kind} {subject.name!r} is unavailable here ({why})")


def reference_plugin(kind: str, name: str) -> Any:
    """An instance of a built-in reference plugin; CheckSkipped when it is not installed."""
    from modcore.errors import PluginError

    try:
        return default_registry().get(kind, name)()
    except PluginError as exc:
        raise CheckSkipped(f"the reference {kind} is needed and missing: {exc}") from None


def registry_with(subject: Subject, *others: Subject) -> PluginRegistry:
    """A copy of the installed registry in which ``subject`` (and ``others``) stand under their names."""
    base = default_registry()
    replaced = {(s.kind, s.name) for s in (subject, *others)}
    registry = PluginRegistry()
    for entry in base.all_entries():
        if (entry.kind, entry.name) not in replaced:
            registry.entries[entry.kind][entry.name] = entry
    registry.source = "<under test>"
    for s in (subject, *others):
        getattr(registry, f"add_{s.kind}")(s.cls)
    registry.source = "<direct>"
    return registry


@dataclass
class Solve:
    """One solve with every raw output a check may look at."""

    scene: Scene
    built: BuiltModel
    outcome: BackendResult
    seconds: float
    result: Result
    verification: Verification | None
    trajectory: Trajectory | None

    @property
    def x(self) -> np.ndarray | None:
        """The backend's solution vector."""
        return None if self.outcome.x is None else np.asarray(self.outcome.x, float)

    def describe(self) -> str:
        """One line: status, objective and the backend's message."""
        j = "n/a" if self.result.objective is None else f"{self.result.objective:.10g}"
        return f"status {self.outcome.status.value}, J = {j} ({self.outcome.message or 'no message'})"


def robot_dynamics_for(scene: Scene, override: RobotDynamics | None = None) -> RobotDynamics:
    """The robot model of ``scene``: ``override`` or the installed plugin of that name."""
    if override is not None:
        return override
    return reference_plugin("dynamics", scene.robot.model)


def solve_scene(
    scene: Scene,
    backend: Backend,
    encoding: CollisionEncoding,
    options: SolveOptions | None = None,
    robot_dynamics: RobotDynamics | None = None,
    obstacle_dynamics: ObstacleDynamics | None = None,
    warm_start: Result | None = None,
    prepare: Callable[[BuiltModel], MIQPModel] | None = None,
) -> Solve:
    """Build ``scene`` with ``encoding``, solve it with ``backend``, read it back and verify it.

    ``prepare`` turns the built model into the one the backend gets (same
    variables; e.g. binaries fixed for a continuous backend).  ``seconds`` is
    the wall time of ``backend.solve`` alone (the model is built before the
    clock starts).  A CapabilityError is raised, not caught; a model the
    backend's licence or size limit refuses (:func:`size_refusal`) raises
    :class:`SizeLimitSkipped` before the solve.
    """
    from modcore.planner import warm_start_vector

    options = options or SolveOptions()
    dynamics = robot_dynamics_for(scene, robot_dynamics)
    obstacles = obstacle_dynamics or reference_plugin("dynamics", OBSTACLE_MODEL)
    built = build_model(scene, dynamics, obstacles, encoding)
    if warm_start is not None:
        options = dataclasses.replace(options, warm_start=warm_start_vector(built, warm_start))
    model = built.model if prepare is None else prepare(built)
    needs = encoding.requires if model.n_binaries else encoding.requires - {"binary"}
    check_capabilities(backend, model, options, needs)
    skip_if_refused(backend, model)
    start = time.perf_counter()
    outcome = backend.solve(model, options)
    seconds = time.perf_counter() - start
    if not isinstance(outcome, BackendResult):
        raise AssertionError(f"backend {backend.name!r} returned {type(outcome).__name__}, not a BackendResult")
    result = Result(scene.name, outcome.status, backend.name, encoding.name, {}, scene.tau, seconds,
                    mip_gap=outcome.gap, best_bound=outcome.best_bound, message=outcome.message,
                    robot_model=scene.robot.model)
    trajectory = verification = None
    if outcome.x is not None and np.shape(outcome.x) == (built.model.n_variables,):
        trajectory = built.trajectory(np.asarray(outcome.x, float))
        result.robot, result.controls = trajectory.robot, trajectory.controls
        result.obstacles = {o.name: trajectory.obstacles[i] for i, o in enumerate(scene.obstacles)}
        result.recompute_costs(scene, dynamics)
        verification = verify(scene, result, dynamics)
    return Solve(scene, built, outcome, seconds, result, verification, trajectory)


_CACHE: dict[tuple[Any, ...], Any] = {}
_Value = TypeVar("_Value")


def cached(key: tuple[Any, ...], compute: Callable[[], _Value]) -> _Value:
    """``compute()`` once per ``key`` in this process (reference solves are shared between checks).

    Checks only read a cached solve; a check that needs a fresh one (the seed
    and time-limit checks) calls :func:`solve_scene` itself.  A ``compute``
    that raises caches nothing.
    """
    if key not in _CACHE:
        _CACHE[key] = compute()
    return _CACHE[key]  # type: ignore[no-any-return]


def relative_error(value: float, expected: float) -> float:
    """``|value - expected| / max(|expected|, 1e-9)``."""
    return abs(value - expected) / max(abs(expected), 1e-9)
