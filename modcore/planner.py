"""The planner: picks the plugins a config names, solves, and verifies every answer.

``Planner(config).solve(scene)`` resolves the backend, encoding, slicing
strategy and dynamics from the registry, makes the first three with it (a
plugin that uses another finds it there, :meth:`~modcore.options.Configurable.plugin_class`,
never in the process-wide registry), refuses at once an encoding or
strategy that needs a feature the backend does not declare (naming the
installed backends that do), checks the model against the backend's
capabilities before dispatch, and runs the strategy, which calls :meth:`Planner.solve_window`
for each exact sub-solve.  Every result with a solution, each window and the
joined one, goes through :func:`modcore.verify.verify`; one that fails is
reported as ``error`` with its arrays dropped, never as a success.

Window events: :meth:`Planner.add_window_listener` registers a callable run
after each verified window with ``(scene, result, outcome)`` (and optionally
one run as each window starts), so a harness watches a solve without
subclassing the Planner.  A window's anytime data (the backend's incumbent
trace, root bound and first incumbent, :class:`~modcore.backend.BackendResult`)
is copied to ``result.extra["anytime"]``; ``result.extra["backend"]`` holds the
backend's own ``details``.

Progress: ``Planner(config, on_progress=fn)``, :meth:`Planner.add_progress_listener` or
``planner.solve(scene, on_progress=fn)`` call ``fn`` with a :class:`~modcore.progress.Progress`
as the solve moves: the backend's events (``SolveOptions.on_progress``) with the window and round the
strategy reports (:meth:`Planner.report_stage`) and the seconds since the solve began, and the
Planner's ``solve_start``, ``window_start``, ``window_end``, ``solve_end``.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Callable

import numpy as np

from modcore import interrupt
from modcore.backend import (
    Backend,
    BackendResult,
    Capabilities,
    SolveOptions,
    Status,
    check_capabilities,
    relative_gap,
)
from modcore.config import SolveConfig
from modcore.dynamics import OBSTACLE_MODEL, ObstacleDynamics, RobotDynamics
from modcore.encoding import CollisionEncoding, scene_refusal
from modcore.errors import CapabilityError, ModcoreError, PluginError, SceneError
from modcore.formulation import BuiltModel, build_model
from modcore.input_limits import check_model_size, estimated_build_seconds
from modcore.options import check_solve_options, solve_option_spec
from modcore.geometry_check import check_geometry
from modcore.plugin import PluginRegistry, default_registry
from modcore.polish import keep_better, polish
from modcore.progress import ProgressCallback, ProgressRelay
from modcore.probing import probe_binaries
from modcore.result import Result
from modcore.scene import Scene
from modcore.slicing import SlicingStrategy, epsilon_report
from modcore.verify import verify
from modcore.warm_start import complete_warm_start, warm_start_vector


WindowListener = Callable[[Scene, Result, BackendResult], None]
"""A window listener (:meth:`Planner.add_window_listener`): the window's scene, its verified result, the backend's outcome."""

WindowStartListener = Callable[[Scene], None]
"""Called with a window's scene as it starts (:meth:`Planner.add_window_listener`'s ``before``)."""

FEATURE_WORDS = {
    "binary": "binary variables",
    "quadratic_objective": "a quadratic objective",
    "warm_start": "warm starts",
    "indicator": "indicator rows",
    "lazy": "lazy rows",
    "cuts": "cut rows",
}
"""How a refusal names each backend feature (:meth:`~modcore.backend.Capabilities.features`)."""

PROBE_SECONDS_WITHOUT_LIMIT = 60.0
"""The budget probing takes a share of when the solve has no time limit."""


class Planner:
    """Solves scenes with the plugins named by a :class:`~modcore.config.SolveConfig`.

    Observe the windows of a solve with :meth:`add_window_listener`
    (``planner.add_window_listener(lambda scene, result, outcome: ...)``).
    """

    def __init__(self, config: SolveConfig | None = None, registry: PluginRegistry | None = None,
                 on_progress: ProgressCallback | None = None) -> None:
        self.config = config or SolveConfig()
        self.registry = registry or default_registry()
        self.backend: Backend = self._make("backend", self.config.backend, self.config.backend_options)
        self.encoding: CollisionEncoding = self._make("encoding", self.config.encoding, self.config.encoding_options)
        self.strategy: SlicingStrategy = self._make("slicing", self.config.slicing, self.config.slicing_options)
        self.obstacle_dynamics: ObstacleDynamics = self._obstacle_model(self.config.obstacle_model)
        self._other_backends: dict[str, Backend] = {}
        self._other_encodings: dict[str, CollisionEncoding] = {}
        self._window_listeners: list[tuple[WindowListener | None, WindowStartListener | None]] = []
        self._progress_listeners: list[ProgressCallback] = [] if on_progress is None else [on_progress]
        self._relay = ProgressRelay(self._progress_listeners)
        self._solve_depth = 0
        self.polisher: Backend | None = (
            self._make("backend", self.config.polish_backend, self.config.polish_options) if self.config.polish else None
        )
        self._check_features()
        check_solve_options({key: getattr(self.config, key) for key in ("time_limit", "mip_gap", "threads", "seed")},
                            solve_option_spec(type(self.backend)), f"backend {self.backend.name!r}")
        self._deadline: float | None = None
        """perf_counter() time at which the whole solve's time limit runs out (set by :meth:`solve`)."""

    @property
    def time_limit(self) -> float | None:
        """The configured overall time limit, seconds."""
        return self.config.time_limit

    def _make(self, kind: str, name: str, options: Any) -> Any:
        """The ``kind`` plugin ``name`` made with ``options`` and this Planner's registry (the plugins it uses come from it)."""
        cls = self.registry.get(kind, name)
        return cls(registry=self.registry, **dict(options))

    def _check_features(self) -> None:
        """Refuse now, before any model is built, an encoding or strategy that needs what the backend lacks.

        The message names the missing feature and the installed (available)
        backends that declare it.  ``binary`` waits for the model (a scene
        without obstacles has none): :func:`~modcore.backend.check_capabilities`
        refuses it with the model's count.
        """
        needs = {feature: f"encoding {self.encoding.name!r} needs"
                 for feature in sorted(self.encoding.requires - {"binary"})}
        if self.strategy.needs_warm_start:
            needs.setdefault("warm_start", f"slicing {self.strategy.name!r} needs")
        have = self.backend.capabilities.features()
        for feature, who in needs.items():
            if feature in have:
                continue
            capable = [
                name for name in self.registry.names("backend", available_only=True)
                if feature in getattr(self.registry.entries["backend"][name].cls, "capabilities", Capabilities()).features()
            ]
            raise CapabilityError(
                f"{who} {FEATURE_WORDS.get(feature, feature.replace('_', ' '))}, which backend {self.backend.name!r} "
                f"does not declare; installed backends that do: {', '.join(capable) or 'none'}"
            )

    def _dynamics(self, name: str, base: type) -> Any:
        cls = self.registry.get("dynamics", name)
        if not issubclass(cls, base):
            raise PluginError(f"dynamics {name!r} is a {cls.__name__}, not a {base.__name__}")
        return cls()

    def _obstacle_model(self, name: str) -> ObstacleDynamics:
        """The obstacle model the config names (``obstacle_model``, default ``obstacle``)."""
        entry = self.registry.registered("dynamics", name)  # a lazy registry loads that plugin only
        if entry is None or not issubclass(entry.cls, ObstacleDynamics):
            installed = self.registry.entries["dynamics"]
            models = sorted(n for n, e in installed.items() if issubclass(e.cls, ObstacleDynamics))
            what = "not installed" if entry is None else "a robot model, not an ObstacleDynamics"
            default = "" if name == OBSTACLE_MODEL else f" (the built-in is {OBSTACLE_MODEL!r})"
            raise PluginError(f"obstacle_model {name!r} is {what}; installed obstacle models: "
                              f"{', '.join(models) or 'none'}{default}")
        return self._dynamics(name, ObstacleDynamics)  # type: ignore[no-any-return]

    def robot_dynamics(self, scene: Scene) -> RobotDynamics:
        """The robot dynamics plugin the scene names (SceneError if unknown)."""
        entry = self.registry.registered("dynamics", scene.robot.model)
        if entry is None or not issubclass(entry.cls, RobotDynamics):
            models = [n for n, e in self.registry.entries["dynamics"].items() if issubclass(e.cls, RobotDynamics)]
            raise SceneError(
                f"unknown model {scene.robot.model!r}; installed: {', '.join(sorted(models)) or 'none'}",
                source=scene.source,
                key="robot.model",
            )
        try:
            dynamics = self._dynamics(scene.robot.model, RobotDynamics)
            dynamics.initial_state(scene.robot)  # checks start_state's length
        except (PluginError, SceneError) as exc:
            reason = exc.reason if isinstance(exc, SceneError) else str(exc)
            key = exc.key if isinstance(exc, SceneError) and exc.key else "robot.model"
            raise SceneError(reason, source=scene.source, key=key) from None
        return dynamics

    def build(self, scene: Scene) -> BuiltModel:
        """The neutral model of ``scene`` with the configured encoding (refused first if its estimate is too large)."""
        check_model_size(scene, self.config.max_model_size)
        scene = self.scene_as_configured(scene)
        self.check_scene(scene, self.encoding)
        return build_model(scene, self.robot_dynamics(scene), self.obstacle_dynamics, self.encoding)

    def scene_as_configured(self, scene: Scene) -> Scene:
        """``scene`` with the config's overrides of its keys (``continuous_safety``)."""
        wanted = self.config.continuous_safety
        if wanted is None or wanted == scene.continuous_safety:
            return scene
        return scene.replace(continuous_safety=wanted)

    def check_scene(self, scene: Scene, encoding: CollisionEncoding) -> None:
        """Refuse a scene with a shape or contacts ``encoding`` does not declare, naming the installed ones that can."""
        if scene_refusal(encoding, scene) is None:
            return
        capable = [name for name in self.registry.names("encoding", available_only=True)
                   if scene_refusal(self.registry.entries["encoding"][name].cls, scene) is None]
        raise CapabilityError(scene_refusal(encoding, scene, capable))

    def remaining_seconds(self) -> float | None:
        """Seconds left of the whole solve's time limit (None: no limit, or not inside :meth:`solve`)."""
        return None if self._deadline is None else self._deadline - time.perf_counter()

    def _check_buildable(self, scene: Scene) -> None:
        """Refuse, before anything is allocated, a model too large (size estimate) or too slow to build in the limit."""
        check_model_size(scene, self.config.max_model_size)
        limit = self.config.time_limit
        if limit is not None and estimated_build_seconds(scene) > limit:
            raise SceneError(
                f"model too large to build in the time limit: building it takes at least "
                f"{estimated_build_seconds(scene):.3g} s (horizon {scene.horizon:,} x {len(scene.obstacles):,} "
                f"obstacles), the limit is {limit:g} s",
                source=scene.source, key="horizon")

    # ---- solving ------------------------------------------------------------------
    def solve(self, scene: Scene, on_progress: ProgressCallback | None = None) -> Result:
        """Solve ``scene`` with the configured strategy; the result is verified.

        ``on_progress`` is called, beside the Planner's progress listeners, with each
        :class:`~modcore.progress.Progress` of this solve (see :meth:`add_progress_listener`).
        """
        if on_progress is not None:
            self._progress_listeners.append(on_progress)
        try:
            return self._solve_reporting(scene)
        finally:
            if on_progress is not None and on_progress in self._progress_listeners:
                self._progress_listeners.remove(on_progress)

    def _solve_reporting(self, scene: Scene) -> Result:
        """:meth:`solve` between its ``solve_start`` and ``solve_end`` events (the outermost solve only)."""
        self._solve_depth += 1
        outermost = self._solve_depth == 1
        try:
            if outermost:
                self._relay.restart()
                self._relay.planner_event("solve_start", message=f"{self.strategy.name} m={self.config.slices}")
            result = self._solve(scene)
            if outermost:
                self._relay.set_stage(window=None, n_windows=None, round=None, phase=None)
                self._relay.planner_event("solve_end", result.objective, result.best_bound,
                                          f"{result.status.value}")
                self._relay.raise_pending()
            return result
        finally:
            self._solve_depth -= 1

    def _solve(self, scene: Scene) -> Result:
        """Solve ``scene`` with the configured strategy; the result is verified."""
        scene = self.scene_as_configured(scene)
        self.check_scene(scene, self.encoding)
        dynamics = self.robot_dynamics(scene)
        if self.config.slices > scene.horizon - 1:
            raise SceneError(
                f"--slices {self.config.slices} exceeds the {scene.horizon - 1} transitions of the horizon",
                source=scene.source,
                key="horizon",
            )
        self._check_buildable(scene)
        start = time.perf_counter()
        outer = self._deadline  # a solve inside a solve keeps the outer limit
        if self.config.time_limit is not None:
            self._deadline = min(start + self.config.time_limit, outer if outer is not None else float("inf"))
        try:
            result = self.strategy.run(scene, self.config.slices, self)
            result.slicing = {"strategy": self.strategy.name, "m": self.config.slices, **result.slicing}
            result.solve_seconds = result.solve_seconds or time.perf_counter() - start
            result.recompute_costs(scene, dynamics)
            self._verify_into(scene, result, dynamics)
            if interrupt.requested():
                _mark_interrupted(result)
            elif result.has_solution and (self.config.compare_exact or self.config.reference_objective is not None):
                self._attach_epsilon(scene, result, dynamics)
            self._describe(scene, result, dynamics)
        finally:
            self._deadline = outer
        return result

    def _describe(self, scene: Scene, result: Result, dynamics: RobotDynamics) -> None:
        """Fill the keys by which a result file explains itself: columns, versions, config, seed, the gap's meaning."""
        from modcore.result_provenance import config_record, gap_statement, result_columns, result_versions

        result.columns = result_columns(dynamics.state_names, dynamics.control_names)
        used = [("backend", self.backend), ("encoding", self.encoding), ("slicing", self.strategy)]
        used += [("backend", b) for b in [self.polisher, *self._other_backends.values()] if b is not None]
        used += [("encoding", e) for e in self._other_encodings.values()]
        models = [(scene.robot.model, type(dynamics)), (self.obstacle_dynamics.name, type(self.obstacle_dynamics))]
        result.versions = result_versions([(kind, p.name, type(p)) for kind, p in used] +
                                          [("dynamics", name, cls) for name, cls in models])
        options = {"backend_options": self.backend.options, "encoding_options": self.encoding.options,
                   "slicing_options": self.strategy.options}
        if self.polisher is not None:
            options["polish_options"] = self.polisher.options
        result.config = config_record(self.config, options)
        result.seed = self.config.seed
        raw = result.extra.get("backend")
        details: dict[str, Any] = raw if isinstance(raw, dict) else {}
        reason = None
        if not result.has_solution:
            reason = f"no solution ({result.status.value})"
        elif self.config.slices > 1:
            reason = "a sliced solve bounds each window, not the whole problem"
        elif result.mip_gap is None:
            reason = details.get("bound_reason") or f"backend {result.backend!r} reported no bound"
        entry = self.registry.registered("backend", result.backend) if result.backend else None
        exact = entry is None or getattr(getattr(entry.cls, "capabilities", None), "exact", True)
        stated = result.bound_source or details.get("bound_source")  # a strategy's own bound (capped's free_path)
        result.bound_source, result.gap_meaning = gap_statement(result.mip_gap, stated, reason, bool(exact))

    def _attach_epsilon(self, scene: Scene, result: Result, dynamics: RobotDynamics) -> None:
        """Add ``epsilon`` (and with ``compare_exact`` the deltas and the bound) to ``result.extra``."""
        exact = None
        if self.config.compare_exact:
            self.report_stage(window=None, n_windows=None, round=None, phase="exact reference solve")
            exact = self.solve_window(scene)
            result.extra["J_star_seconds"] = exact.solve_seconds
        lengths = result.slicing.get("lengths") or [scene.horizon - 1]
        report = epsilon_report(scene, result, lengths, dynamics, exact, self.config.reference_objective)
        result.extra.update(report)

    def solve_window(
        self,
        scene: Scene,
        time_limit: float | None = None,
        warm_start: Result | None = None,
        objective_cap: float | None = None,
        stop_at_objective: float | None = None,
        backend: str | None = None,
        probe: bool | None = None,
        encoding: str | None = None,
    ) -> Result:
        """Solve ``scene`` exactly (no slicing) with the configured backend and encoding.

        ``objective_cap`` (and the config's ``objective_cap``, the smaller
        wins) cuts the model to the solutions that cost no more
        (:mod:`modcore.cost_bounds`): same optimum, tighter encoding.
        ``stop_at_objective`` asks the backend to stop at an incumbent that good.
        ``backend`` names another backend for this solve (e.g. CP-SAT for an
        incumbent); its options are the config's only if it is the configured one.
        ``probe`` (default: the config's ``probe``): with a cap, first fix the
        binaries the capped relaxation rules out (:mod:`modcore.probing`).
        ``encoding`` names another encoding for this solve (options: the
        config's only if it is the configured one).
        """
        for _, before in self._window_listeners:
            if before is not None:
                before(scene)
        if self._solve_depth == 0:  # a window solved on its own: its clock starts now
            self._relay.restart()
        scene = self.scene_as_configured(scene)
        dynamics = self.robot_dynamics(scene)
        solver_backend = self._backend_named(backend)
        solver_encoding = self._encoding_named(encoding)
        self.check_scene(scene, solver_encoding)
        if interrupt.requested():  # SIGINT/SIGTERM: no new window is built or solved; the strategy returns
            return self._window_not_started(scene, solver_backend, solver_encoding)
        caps = [c for c in (objective_cap, self.config.objective_cap) if c is not None]
        cap = min(caps) if caps else None
        build_start = time.perf_counter()
        limit = self._window_limit(time_limit)
        window_deadline = None if limit is None else build_start + limit
        check_model_size(scene, self.config.max_model_size)
        built = build_model(scene, dynamics, self.obstacle_dynamics, solver_encoding, cap)
        build_seconds = time.perf_counter() - build_start
        if window_deadline is not None:  # the build counts against the limit (issue 18.5)
            limit = max(0.01, window_deadline - time.perf_counter())
        probe_record = None
        stopped = interrupt.requested()  # SIGINT/SIGTERM: no new solve starts (modcore.interrupt)
        if not stopped and cap is not None and (self.config.probe if probe is None else probe) and built.model.n_binaries:
            built, probe_record = self._probe(built, cap, limit)
            if limit is not None:
                limit = max(0.1, limit - probe_record["seconds"])
        options = SolveOptions(
            time_limit=limit,
            mip_gap=self.config.mip_gap,
            threads=self.config.threads,
            seed=self.config.seed,
            verbose=self.config.verbose,
            stop_at_objective=stop_at_objective,
        )
        start_record = None
        if warm_start is not None and not stopped:
            x0, start_record = self._warm_start(built, warm_start, options, solver_backend)
            left = None if limit is None else max(0.1, limit - start_record["seconds"])
            options = dataclasses.replace(options, warm_start=x0, time_limit=left)
        check_capabilities(solver_backend, built.model, options, solver_encoding.requires)
        if interrupt.requested():
            backend_result = BackendResult(
                Status.NO_SOLUTION, wall_seconds=0.0,
                message=f"stopped by {interrupt.signal_name() or 'a stop request'} before the solver started")
        elif window_deadline is not None and window_deadline - time.perf_counter() <= 0:
            backend_result = BackendResult(
                Status.NO_SOLUTION, wall_seconds=0.0,
                message=f"time limit reached before the solver started (model built in {build_seconds:.2f} s)")
        else:
            self._relay.planner_event("window_start", message=f"{solver_backend.name}, {built.model.n_binaries} binaries")
            relay = self._relay.emit if self._relay.active else None
            backend_result = self._call_backend(built, dataclasses.replace(options, on_progress=relay), solver_backend)
            self._relay.raise_pending()
        polish_record = None
        if (self.polisher is not None and backend_result.status.has_solution and backend_result.x is not None
                and not interrupt.requested()):
            if window_deadline is not None:
                options = dataclasses.replace(options, time_limit=max(0.1, window_deadline - time.perf_counter()))
            backend_result, polish_record = self._polish(built, backend_result, options)
        result = Result(
            scene=scene.name,
            status=backend_result.status,
            backend=solver_backend.name,
            encoding=solver_encoding.name,
            slicing={},
            tau=scene.tau,
            solve_seconds=backend_result.wall_seconds,
            mip_gap=backend_result.gap,
            best_bound=backend_result.best_bound,
            message=backend_result.message,
            robot_model=scene.robot.model,
            model={
                **built.model.summary(),
                "build_seconds": round(build_seconds, 6),
                **({} if built.objective_cap is None else {"objective_cap": built.objective_cap}),
                "encoding": built.encoding_report.details,
            },
        )
        if backend_result.details:
            result.extra["backend"] = backend_result.details
        if backend_result.incumbents or backend_result.root_bound is not None:
            result.extra["anytime"] = backend_result.anytime()
        if backend_result.nodes is not None:
            result.extra["nodes"] = backend_result.nodes
        if polish_record is not None:
            result.extra["polish"] = polish_record
        if start_record is not None:
            result.extra["warm_start"] = start_record
        if probe_record is not None:
            result.extra["probe"] = probe_record
        if result.status.has_solution:
            if backend_result.x is None or np.shape(backend_result.x) != (built.model.n_variables,):
                result.status = Status.ERROR
                result.message = f"backend {solver_backend.name!r} reported {backend_result.status.value} without a solution vector"
            else:
                trajectory = built.trajectory(np.asarray(backend_result.x, float))
                result.robot = trajectory.robot
                result.controls = trajectory.controls
                result.obstacles = {o.name: trajectory.obstacles[i] for i, o in enumerate(scene.obstacles)}
                result.recompute_costs(scene, dynamics)
                if backend_result.objective is not None and result.objective is not None:
                    result.extra["backend_objective"] = backend_result.objective
        self._verify_into(scene, result, dynamics)
        self._relay.planner_event("window_end", result.objective, result.best_bound, result.status.value)
        self._relay.raise_pending()
        for listener, _ in self._window_listeners:
            if listener is not None:
                listener(scene, result, backend_result)
        return result

    def _window_not_started(self, scene: Scene, backend: Backend, encoding: CollisionEncoding) -> Result:
        """The result of a window not started because a stop was requested (:mod:`modcore.interrupt`)."""
        message = f"stopped by {interrupt.signal_name() or 'a stop request'} before the window started"
        result = Result(scene=scene.name, status=Status.NO_SOLUTION, backend=backend.name, encoding=encoding.name,
                        slicing={}, tau=scene.tau, solve_seconds=0.0, message=message, robot_model=scene.robot.model)
        outcome = BackendResult(Status.NO_SOLUTION, wall_seconds=0.0, message=message)
        self._relay.planner_event("window_end", None, None, result.status.value)
        for listener, _ in self._window_listeners:
            if listener is not None:
                listener(scene, result, outcome)
        return result

    def _window_limit(self, requested: float | None) -> float | None:
        """A window's seconds: those asked for (else the config's), never beyond what is left of the whole solve."""
        limit = requested if requested is not None else self.config.time_limit
        left = self.remaining_seconds()
        if left is not None:
            limit = left if limit is None else min(limit, left)
        return limit

    def add_window_listener(self, listener: WindowListener | None = None, *,
                            before: WindowStartListener | None = None) -> None:
        """Call ``listener(scene, result, outcome)`` after each window, ``before(scene)`` as each starts.

        Parameters
        ----------
        listener
            Called at the end of every :meth:`solve_window` (each window of a
            sliced solve, an unsliced solve's one, a strategy's extra solves
            and ``compare_exact``'s reference solve) with the window's scene,
            its verified :class:`~modcore.result.Result` and the backend's
            :class:`~modcore.backend.BackendResult` (with a polish applied).
        before
            Called with the window's scene before it is built and solved.

        Listeners run in the order they were added, in the solving thread;
        an exception from one propagates (a listener must not hide a bug).
        """
        if listener is None and before is None:
            raise TypeError("add_window_listener needs a listener, a before listener, or both")
        self._window_listeners.append((listener, before))

    def add_progress_listener(self, listener: ProgressCallback) -> None:
        """Call ``listener(progress)`` with every :class:`~modcore.progress.Progress` of this Planner's solves.

        The events: ``solve_start``; per window ``window_start``, the backend's
        ``start``, ``incumbent``, ``bound`` and ``end`` (``SolveOptions.on_progress``;
        a backend that does not declare ``Capabilities.progress`` may fire none),
        ``window_end``; ``solve_end``.  Each carries the stage the strategy
        reported (:meth:`report_stage`) and the seconds since the solve began.
        Listeners run in the solver's thread; one that raises stops the solve
        with its exception once the backend returns.
        """
        self._progress_listeners.append(listener)

    def report_stage(self, **stage: Any) -> None:
        """What the strategy is doing (``window``, ``n_windows``, ``round``, ``phase``), for the progress events.

        Strategies call it through :func:`modcore.progress.report_stage`; only
        the keywords given change, None clears one.
        """
        self._relay.set_stage(**stage)

    def _probe(self, built: BuiltModel, cap: float, limit: float | None) -> tuple[BuiltModel, dict[str, Any]]:
        """``built`` with the binaries fixed that the relaxation capped at ``cap`` rules out."""
        budget = self.config.probe_share * (limit if limit is not None else PROBE_SECONDS_WITHOUT_LIMIT)
        qp_backend = self.polisher or self._backend_named(self.config.polish_backend, self.config.polish_options)
        model, report = probe_binaries(built.model, cap, qp_backend, budget)
        return dataclasses.replace(built, model=model), report.as_dict()

    def _encoding_named(self, name: str | None) -> CollisionEncoding:
        """The configured encoding, or another one by name (made once, with its defaults)."""
        if name is None or name == self.encoding.name:
            return self.encoding
        if name not in self._other_encodings:
            self._other_encodings[name] = self._make("encoding", name, {})
        return self._other_encodings[name]

    def _backend_named(self, name: str | None, options: Any = None) -> Backend:
        """The configured backend, or another one by name (made once, with ``options`` or the defaults)."""
        if name is None or name == self.backend.name:
            return self.backend
        if name not in self._other_backends:
            self._other_backends[name] = self._make("backend", name, options or {})
        return self._other_backends[name]

    def _warm_start(
        self, built: BuiltModel, start: Result, options: SolveOptions, backend: Backend
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """The start vector of ``start``'s trajectory, its encoding variables completed by the backend."""
        begin = time.perf_counter()
        x0 = warm_start_vector(built, start)
        how = "not completed: the backend takes no warm start or is not exact"
        if backend.capabilities.warm_start and backend.capabilities.exact:
            x0, how = complete_warm_start(built.model, x0, backend, options)
        return x0, {"objective": start.objective, "completion": how, "seconds": round(time.perf_counter() - begin, 3)}

    def _polish(self, built: BuiltModel, outcome: BackendResult, options: SolveOptions) -> tuple[BackendResult, dict[str, Any]]:
        """The ``polish = true`` step: re-solve with the backend's binaries fixed; keep it only if no worse."""
        assert self.polisher is not None and outcome.x is not None
        x = np.asarray(outcome.x, float)
        polished = polish(built.model, x, self.polisher, options)
        kept = keep_better(built.model, x, polished)
        record = {
            "backend": self.polisher.name,
            "status": polished.status.value,
            "objective_before": built.model.objective_value(x),
            "objective_after": polished.objective,
            "kept": kept,
            "seconds": polished.wall_seconds,
            "message": polished.message,
        }
        seconds = outcome.wall_seconds + polished.wall_seconds
        if not kept:
            return dataclasses.replace(outcome, wall_seconds=seconds), record
        gap = relative_gap(polished.objective, outcome.best_bound) if outcome.best_bound is not None else outcome.gap
        return dataclasses.replace(outcome, x=polished.x, objective=polished.objective, gap=gap, wall_seconds=seconds), record

    def _call_backend(self, built: BuiltModel, options: SolveOptions, backend: Backend | None = None) -> BackendResult:
        """Run the backend; an exception from it becomes an ``error`` result, not a crash."""
        backend = backend or self.backend
        start = time.perf_counter()
        try:
            outcome = backend.solve(built.model, options)
        except ModcoreError:
            raise
        except Exception as exc:  # noqa: BLE001 - a misbehaving plugin must not crash the user
            return BackendResult(
                Status.ERROR,
                wall_seconds=time.perf_counter() - start,
                message=f"backend {backend.name!r} failed: {type(exc).__name__}: {exc}",
            )
        if not isinstance(outcome, BackendResult):
            return BackendResult(
                Status.ERROR,
                wall_seconds=time.perf_counter() - start,
                message=f"backend {backend.name!r} returned {type(outcome).__name__}, not a BackendResult",
            )
        if built.model.has_cuts and not backend.capabilities.cuts:
            outcome.details.setdefault("cuts_ignored", "the backend does not read the encoding's cost cuts; "
                                       "it solved the same problem with a weaker relaxation")
        return outcome

    def _verify_into(self, scene: Scene, result: Result, dynamics: RobotDynamics) -> None:
        """Verify ``result``; on failure mark it ``error`` and drop its arrays."""
        if not result.has_solution:
            return
        report = verify(scene, result, dynamics)
        result.verification = report.to_dict()
        geometry = check_geometry(scene, result, dynamics.position_indices, report.tolerance)
        result.extra["geometry"] = geometry.to_dict()
        failures = report.failures + ["geometry: " + failure for failure in geometry.failures]
        if failures:
            result.status = Status.ERROR
            result.message = "solution rejected by the verifier: " + "; ".join(failures)
            result.drop_solution()


def _mark_interrupted(result: Result) -> None:
    """Say in ``result`` that SIGINT or SIGTERM stopped the solve (``extra["interrupted"]``, the message)."""
    name = interrupt.signal_name() or "a stop request"
    result.extra["interrupted"] = name
    what = "the best verified plan found so far" if result.has_solution else "no plan had been found"
    result.message = f"stopped by {name}: {what}" + (f" ({result.message})" if result.message else "")


def solve(scene: Scene, config: SolveConfig | None = None, registry: PluginRegistry | None = None, **overrides: Any) -> Result:
    """Solve ``scene``; keyword overrides (``backend="scip"``, ``slices=2``, ...) change the config."""
    config = (config or SolveConfig()).merged(**overrides)
    return Planner(config, registry).solve(scene)
