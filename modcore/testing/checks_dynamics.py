"""Checks of a dynamics model: its steps against its continuous model, its bounds against the scene, a solve.

* ``matrices(tau)`` is compared with the model's own declared continuous model
  ``dx/dt = Ac x + Bc u`` (:meth:`~modcore.dynamics.LinearDynamics.continuous_matrices`),
  integrated here with RK4 in many sub-steps (never with the plugin's code),
  under the discretisation it declares; an exact discretisation must also
  compose (two steps of ``tau/2`` with the same control are one of ``tau``).
* The models of the spec (``single_integrator``, ``double_integrator`` and
  every obstacle model, eq. obs_dyn) are compared with the spec's matrices,
  written out independently in :mod:`modcore.testing.enumeration`.
* The bounds are compared, component by component, with what the scene says
  on several robots and obstacles: positions the scene's box,
  ``velocity_indices`` ``+-v_max`` (unbounded without one), every control
  exactly ``+-u_max``, an obstacle's velocity its ``s_max``/``s_bounds``, every
  other component unbounded.
* One solve of :func:`~modcore.testing.references.dynamics_probe_scene`
  (SCIP, big-M), with the model picked by a planner from a registry holding
  it under its own name (a robot model through ``robot.model``, an obstacle
  model through the config key ``obstacle_model``), must follow the model's
  steps and keep the scene's bounds, which are active at the probe's optimum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np

from modcore.backend import SolveOptions
from modcore.dynamics import (
    DISCRETISATIONS,
    EXACT_DISCRETISATIONS,
    FORWARD_EULER,
    OBSTACLE_MODEL,
    ZERO_ORDER_HOLD,
    LinearDynamics,
    ObstacleDynamics,
    RobotDynamics,
)
from modcore.scene import AXES, ObstacleSpec, RobotSpec, Scene
from modcore.testing.enumeration import spec_obstacle_model, spec_robot_model
from modcore.testing.harness import (
    REFERENCE_BACKEND,
    REFERENCE_ENCODING,
    Solve,
    Subject,
    cached,
    reference_plugin,
    registry_with,
    solve_scene,
)
from modcore.testing.references import dynamics_probe_scene
from modcore.testing.suite import Check, make_check

INF = np.inf
TAUS = (0.1, 0.5, 1.0)
"""Step lengths the spec comparison and the step check use."""
WELL_FORMED_TAUS = (0.05, 0.1, 0.25, 0.5, 1.0, 2.0)
"""Step lengths at which the matrices must be finite and shaped."""
INTEGRATION_TAUS = (0.1, 0.5, 1.0, 2.0)
"""Step lengths of the comparison with the continuous model (several: ``tau^2 = tau`` at 1, ``tau^2/2 = tau`` at 2)."""
COMPOSITION_SPLITS = ((0.05, 0.05), (0.25, 0.25), (0.5, 0.5), (0.2, 0.3), (0.3, 0.7))
"""``(t1, t2)``: a step of ``t1`` then one of ``t2`` must equal one of ``t1 + t2``."""
MATRIX_TOLERANCE = 1e-8
"""Allowed difference of a matrix entry, relative to ``1 + max |entry|`` of the reference."""
RK4_SUBSTEPS_PER_UNIT = 200
"""RK4 sub-steps per unit of ``tau * |M|`` (at least this many in all; the error is far below the tolerance)."""
RK4_MAX_SUBSTEPS = 20000
SPEC_MODELS = ("single_integrator", "double_integrator", OBSTACLE_MODEL)
"""Models whose matrices the spec fixes."""
SPEC_VELOCITIES = {"single_integrator": (), "double_integrator": (2, 3), OBSTACLE_MODEL: ()}
"""The velocity components of each spec model (spec section 1: ``|vx|, |vy| <= v_max`` for the double integrator)."""
BOUND_TOLERANCE = 1e-6
"""Slack allowed on a solved trajectory against a bound (solver tolerance)."""
ACTIVE_TOLERANCE = 1e-4
"""A bound counts as active in the probe's solution when reached to this."""


def dynamics_checks(subject: Subject) -> list[Check]:
    """The checks of a dynamics model (composition only for exact discretisations, spec comparison for spec models)."""
    checks = [
        make_check(check_matrices_well_formed, "dynamics"),
        make_check(check_step_matches_matrices, "dynamics"),
        make_check(check_matches_continuous_model, "dynamics"),
    ]
    if getattr(subject.cls, "discretisation", ZERO_ORDER_HOLD) != FORWARD_EULER:
        checks.append(make_check(check_steps_compose, "dynamics"))
    if spec_model_of(subject.cls) is not None:
        checks.append(make_check(check_matches_spec_model, "dynamics"))
    checks += [
        make_check(check_bounds_follow_scene, "dynamics"),
        make_check(check_initial_state_follows_scene, "dynamics"),
        make_check(check_solution_respects_bounds, "dynamics"),
    ]
    return checks


def spec_model_of(cls: type) -> str | None:
    """The spec model ``cls`` must equal: its name if it is a spec model's, else its ``spec_model``."""
    name = getattr(cls, "name", None)
    if name in SPEC_MODELS:
        return str(name)
    declared = getattr(cls, "spec_model", None)
    return None if declared is None else str(declared)


def _is_robot(subject: Subject) -> bool:
    return isinstance(subject.cls, type) and issubclass(subject.cls, RobotDynamics)


def _worst(got: np.ndarray, expected: np.ndarray) -> float:
    """``max |got - expected|`` relative to ``1 + max |expected|`` (inf when the shapes differ)."""
    got, expected = np.asarray(got, float), np.asarray(expected, float)
    if got.shape != expected.shape:
        return INF
    return float(np.max(np.abs(got - expected), initial=0.0)) / (1.0 + float(np.max(np.abs(expected), initial=0.0)))


def _fmt(m: np.ndarray) -> str:
    return np.array2string(np.asarray(m, float), precision=6, suppress_small=True, separator=", ",
                           max_line_width=10_000).replace("\n", "")


# ---- matrices ---------------------------------------------------------------------------------


def check_matrices_well_formed(subject: Subject) -> str:
    """``matrices(tau)`` returns finite A (nx, nx) and B (nx, nu) for step lengths from 0.05 to 2 s."""
    dyn = subject.make()
    nx, nu = dyn.state_dim, dyn.control_dim
    for tau in WELL_FORMED_TAUS:
        a, b = dyn.matrices(tau)
        assert np.shape(a) == (nx, nx) and np.shape(b) == (nx, nu), (
            f"matrices({tau}) gave shapes {np.shape(a)}, {np.shape(b)}; expected ({nx}, {nx}) and ({nx}, {nu})"
        )
        bad = [label for label, m in (("A", a), ("B", b)) if not np.all(np.isfinite(np.asarray(m, float)))]
        assert not bad, (
            f"matrices({tau}) holds a non-finite number in {' and '.join(bad)}: A = {_fmt(a)}, B = {_fmt(b)}; "
            "every step length a scene may give (tau > 0) needs finite matrices"
        )
    return f"A {nx}x{nx}, B {nx}x{nu}, finite at tau = {', '.join(map(str, WELL_FORMED_TAUS))}"


def check_step_matches_matrices(subject: Subject) -> str:
    """One step of the model, ``step(x, u, tau)``, equals ``A x + B u`` of its own matrices."""
    dyn, rng = subject.make(), np.random.default_rng(3)
    worst = 0.0
    for tau in TAUS:
        a, b = dyn.matrices(tau)
        for _ in range(5):
            x, u = rng.normal(size=dyn.state_dim), rng.normal(size=dyn.control_dim)
            worst = max(worst, float(np.max(np.abs(dyn.step(x, u, tau) - (a @ x + b @ u)))))
    assert worst <= 1e-12, (
        f"step() differs from A x + B u by {worst:.3g}; the model builder and the verifier use the matrices, "
        "so step() must not compute anything else"
    )
    return f"max |step - (A x + B u)| = {worst:.1e} on 15 random (x, u) at tau = {', '.join(map(str, TAUS))}"


def integrate_held_control(ac: np.ndarray, bc: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of one step of ``tau`` with ``u`` held, by RK4 on ``d/dt [x; u] = [[Ac, Bc], [0, 0]] [x; u]``.

    Written apart from any plugin's discretisation: classic RK4 with
    ``RK4_SUBSTEPS_PER_UNIT`` sub-steps per unit of ``tau * |M|``, on the
    identity, so the columns of the flow are the exact ``A`` and ``B`` to
    far below :data:`MATRIX_TOLERANCE`.
    """
    nx, nu = np.shape(bc)
    m = np.zeros((nx + nu, nx + nu))
    m[:nx, :nx], m[:nx, nx:] = ac, bc
    scale = tau * float(np.max(np.abs(m).sum(axis=1), initial=0.0))
    n = int(min(RK4_MAX_SUBSTEPS, max(RK4_SUBSTEPS_PER_UNIT, math.ceil(RK4_SUBSTEPS_PER_UNIT * scale))))
    h = tau / n
    flow = np.eye(nx + nu)
    for _ in range(n):
        k1 = m @ flow
        k2 = m @ (flow + 0.5 * h * k1)
        k3 = m @ (flow + 0.5 * h * k2)
        k4 = m @ (flow + h * k3)
        flow = flow + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return flow[:nx, :nx], flow[:nx, nx:]


def _declared_continuous(dyn: LinearDynamics) -> tuple[np.ndarray, np.ndarray]:
    """``continuous_matrices()`` as float arrays, shaped and finite (AssertionError naming the fault)."""
    try:
        ac, bc = dyn.continuous_matrices()
    except NotImplementedError as exc:
        raise AssertionError(str(exc)) from None
    ac, bc = np.asarray(ac, float), np.asarray(bc, float)
    nx, nu = dyn.state_dim, dyn.control_dim
    assert ac.shape == (nx, nx) and bc.shape == (nx, nu), (
        f"continuous_matrices() gave shapes {ac.shape}, {bc.shape}; expected ({nx}, {nx}) and ({nx}, {nu}) "
        f"for state ({', '.join(dyn.state_names)}) and control ({', '.join(dyn.control_names)})"
    )
    assert np.all(np.isfinite(ac)) and np.all(np.isfinite(bc)), "continuous_matrices() holds a non-finite number"
    return ac, bc


def _velocities_of(ac: np.ndarray, position: list[int]) -> list[int]:
    """State components, other than the position, that the continuous model integrates into the position."""
    return [j for j in range(ac.shape[0]) if j not in position and np.any(ac[position, j] != 0)]


def check_matches_continuous_model(subject: Subject) -> str:
    """``matrices(tau)`` equals the declared continuous model, integrated here, under the declared discretisation."""
    dyn = subject.make()
    method = getattr(dyn, "discretisation", ZERO_ORDER_HOLD)
    assert method in DISCRETISATIONS, (
        f"discretisation {method!r} is unknown; declare one of {', '.join(DISCRETISATIONS)} "
        f"({ZERO_ORDER_HOLD!r}: exact, u held over the step; {FORWARD_EULER!r}: A = I + tau Ac, B = tau Bc)"
    )
    ac, bc = _declared_continuous(dyn)
    position = [int(i) for i in dyn.position_indices]
    coupled, declared = _velocities_of(ac, position), sorted(int(i) for i in getattr(dyn, "velocity_indices", ()))
    names = dyn.state_names
    assert declared == coupled, (
        f"velocity_indices {tuple(declared)} ({', '.join(names[j] for j in declared) or 'none'}) are not the state "
        f"components the continuous model integrates into the position, {tuple(coupled)} "
        f"({', '.join(names[j] for j in coupled) or 'none'}); the scene's v_max bounds exactly those, so declare them"
    )
    worst, where = 0.0, ""
    for tau in INTEGRATION_TAUS:
        if method == ZERO_ORDER_HOLD:
            a_ref, b_ref = integrate_held_control(ac, bc, tau)
        else:
            a_ref, b_ref = np.eye(dyn.state_dim) + tau * ac, tau * bc
        a, b = dyn.matrices(tau)
        error = max(_worst(a, a_ref), _worst(b, b_ref))
        assert error <= MATRIX_TOLERANCE, (
            f"at tau = {tau} matrices() differ from the declared continuous model dx/dt = Ac x + Bc u "
            f"discretised by {method!r} ({'RK4 with u held' if method == ZERO_ORDER_HOLD else 'forward Euler'}), "
            f"by {error:.3g} (relative):\nA = {_fmt(a)}, integrated {_fmt(a_ref)}\n"
            f"B = {_fmt(b)}, integrated {_fmt(b_ref)}\n"
            "look for a wrong power of tau (tau^2 for tau^2/2), a missing tau coupling, a wrong gain or unit, "
            "matrices cached across step lengths, or a first-order step declared as "
            f"{ZERO_ORDER_HOLD!r} (declare discretisation = {FORWARD_EULER!r} if it is meant)"
        )
        if error >= worst:
            worst, where = error, f"tau = {tau}"
    return (f"{method} of the declared continuous model (RK4, u held) at tau = "
            f"{', '.join(map(str, INTEGRATION_TAUS))}: worst {worst:.1e} at {where}; velocities "
            f"({', '.join(names[j] for j in coupled) or 'none'}) as the model integrates them")


def check_steps_compose(subject: Subject) -> str:
    """For an exact discretisation: a step of ``t1`` then one of ``t2`` (same control) is one step of ``t1 + t2``."""
    dyn = subject.make()
    worst = 0.0
    for t1, t2 in COMPOSITION_SPLITS:
        a1, b1 = (np.asarray(m, float) for m in dyn.matrices(t1))
        a2, b2 = (np.asarray(m, float) for m in dyn.matrices(t2))
        a, b = (np.asarray(m, float) for m in dyn.matrices(t1 + t2))
        two_a, two_b = a2 @ a1, a2 @ b1 + b2
        error = max(_worst(two_a, a), _worst(two_b, b))
        assert error <= MATRIX_TOLERANCE, (
            f"a step of {t1} s then one of {t2} s with the same control gives A = {_fmt(two_a)}, B = {_fmt(two_b)}, "
            f"but one step of {t1 + t2:g} s gives A = {_fmt(a)}, B = {_fmt(b)} (off by {error:.3g}); the exact "
            f"discretisation {getattr(dyn, 'discretisation', ZERO_ORDER_HOLD)!r} composes, so a power of tau or a "
            f"coupling is wrong (declare discretisation = {FORWARD_EULER!r} if the step is first-order on purpose)"
        )
        worst = max(worst, error)
    splits = ", ".join(f"{t1:g}+{t2:g}" for t1, t2 in COMPOSITION_SPLITS)
    return f"A(t2) A(t1) = A(t1+t2) and A(t2) B(t1) + B(t2) = B(t1+t2) for {splits}: worst {worst:.1e}"


def check_matches_spec_model(subject: Subject) -> str:
    """The matrices and indices equal the spec's model it implements (eqs. robot_model1, robot_model2, obs_dyn)."""
    dyn, spec = subject.make(), spec_model_of(subject.cls)
    pose: tuple[int, ...]
    position: tuple[int, ...]
    assert spec in SPEC_MODELS, f"spec_model {spec!r} is not a model of the spec; known: {', '.join(SPEC_MODELS)}"
    if spec == OBSTACLE_MODEL:
        assert isinstance(dyn, ObstacleDynamics), f"only an ObstacleDynamics can implement the spec's {spec!r}"
        assert dyn.state_dim == 3 and dyn.control_dim == 3, (
            f"an obstacle model has the state (x, y, theta) and the velocity (sx, sy, stheta) of eq. obs_dyn "
            f"(the result file and the verifier read them so), got {dyn.state_dim} states and "
            f"{dyn.control_dim} controls"
        )
        pose, position = (0, 1, 2), (0, 1)
    else:
        assert isinstance(dyn, RobotDynamics), f"only a RobotDynamics can implement the spec's {spec!r}"
        reference = spec_robot_model(spec, 1.0)
        pose, position = reference.pose, reference.position
    layout = {"pose_indices": (tuple(dyn.pose_indices), pose),
              "position_indices": (tuple(dyn.position_indices), position),
              "velocity_indices": (tuple(getattr(dyn, "velocity_indices", ())), SPEC_VELOCITIES[spec])}
    for label, (got, wanted) in layout.items():
        what = {"pose_indices": "path term", "position_indices": "goal term and separation",
                "velocity_indices": "components bounded by v_max"}[label]
        assert got == wanted, (
            f"{label} {got} differ from the spec's {spec!r}, whose {what} is {wanted} "
            f"({', '.join(dyn.state_names[i] for i in wanted if i < dyn.state_dim) or 'none'})"
        )
    for tau in TAUS:
        if spec == OBSTACLE_MODEL:
            a_ref, b_ref = spec_obstacle_model(tau)
        else:
            model = spec_robot_model(spec, tau)
            a_ref, b_ref = model.a, model.b
        a, b = dyn.matrices(tau)
        assert np.allclose(a, a_ref, atol=1e-12) and np.allclose(b, b_ref, atol=1e-12), (
            f"at tau = {tau} the matrices differ from the spec's model {spec!r}:\n"
            f"A = {_fmt(a)}, spec {_fmt(a_ref)}\nB = {_fmt(b)}, spec {_fmt(b_ref)}"
        )
    return f"equal to the spec's {spec!r} (A, B at tau = {', '.join(map(str, TAUS))}; pose, position, velocity indices)"


# ---- bounds ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Case:
    """One robot or obstacle the bounds are compared on, with a label for messages."""

    label: str
    spec: RobotSpec | ObstacleSpec


def robot_cases(model: str) -> list[_Case]:
    """Robots with different u_max, v_max (and none) and boxes (full, one axis, none)."""
    probe = dynamics_probe_scene(model).robot
    return [
        _Case("the probe robot (u_max 1, v_max 0.6, box x [-0.5, 5], y [-0.4, 0.4])", probe),
        _Case("robot 2 (u_max 0.7, no v_max, box y [-1.5, 2] only)",
              RobotSpec(model, 0.2, (0.0, 0.0), (3.0, 1.0), 0.7, bounds={"y": (-1.5, 2.0)})),
        _Case("robot 3 (u_max 2.5, v_max 0.3, no box)",
              RobotSpec(model, 0.2, (0.5, -0.5), (3.0, 1.0), 2.5, bounds=None, v_max=0.3)),
    ]


def obstacle_cases() -> list[_Case]:
    """Obstacles with one-way velocity bounds, a theta box, no box, and a fixed one."""
    probe = dynamics_probe_scene("single_integrator").obstacles[0]
    return [
        _Case("the probe obstacle P (s_max 0.6, s_bounds x [-0.2, 0.2], y [0, 0.6]; box x [1, 1.5], y [-0.1, 1])",
              probe),
        _Case("obstacle Q (s_max 0.4, s_bounds x [0, 0.3], theta [-0.1, 0]; box theta [-1, 1] only)",
              ObstacleSpec("Q", (2.0, 1.0), 0.4, 0.4, s_bounds={"x": (0.0, 0.3), "theta": (-0.1, 0.0)},
                           bounds={"theta": (-1.0, 1.0)}, theta=0.4)),
        _Case("fixed obstacle F (s_max 0, no box)", ObstacleSpec("F", (0.0, 3.0), 0.5, 0.0)),
    ]


def _expected_robot_bounds(dyn: RobotDynamics, robot: RobotSpec) -> tuple[np.ndarray, np.ndarray, list[str],
                                                                            np.ndarray, np.ndarray, list[str]]:
    """What the scene says of a robot: state bounds, the rule of each, control bounds and their rules."""
    nx, nu = dyn.state_dim, dyn.control_dim
    lo, hi = np.full(nx, -INF), np.full(nx, INF)
    rules = ["unbounded: neither a position nor a velocity"] * nx
    box = robot.bounds or {}
    for axis, j in zip(("x", "y"), dyn.position_indices):
        lo[j], hi[j] = box.get(axis, (-INF, INF))
        rules[j] = f"robot.bounds.{axis}" if axis in box else f"unbounded: robot.bounds has no {axis}"
    v = INF if robot.v_max is None else robot.v_max
    for j in getattr(dyn, "velocity_indices", ()):
        lo[j], hi[j] = -v, v
        rules[j] = "+-v_max" if robot.v_max is not None else "unbounded: the scene gives no v_max"
    return lo, hi, rules, np.full(nu, -robot.u_max), np.full(nu, robot.u_max), ["+-u_max"] * nu


def _expected_obstacle_bounds(obstacle: ObstacleSpec) -> tuple[np.ndarray, np.ndarray, list[str],
                                                                np.ndarray, np.ndarray, list[str]]:
    """What the scene says of an obstacle (x, y, theta): its box and its s_max/s_bounds, with their rules."""
    lo = np.array([obstacle.bounds.get(a, (-INF, INF))[0] for a in AXES])
    hi = np.array([obstacle.bounds.get(a, (-INF, INF))[1] for a in AXES])
    rules = [f"bounds.{a}" if a in obstacle.bounds else f"unbounded: its bounds have no {a}" for a in AXES]
    velocity = [obstacle.velocity_bound(a) for a in AXES]
    control_rules = [f"s_bounds.{a}" if a in obstacle.s_bounds else "+-s_max" for a in AXES]
    return (lo, hi, rules, np.array([v[0] for v in velocity]), np.array([v[1] for v in velocity]), control_rules)


def _interval(lo: float, hi: float) -> str:
    return f"[{lo:g}, {hi:g}]"


def _same(a: float, b: float) -> bool:
    """Equal to 1e-12 relative; infinities of one sign are equal."""
    return bool(np.isclose(a, b, rtol=1e-12, atol=0.0))


def _compare(names: tuple[str, ...], got: tuple[np.ndarray, np.ndarray], wanted: tuple[np.ndarray, np.ndarray],
             rules: list[str]) -> list[str]:
    """``"vx [-inf, inf], not [-0.6, 0.6] (+-v_max)"`` for each component whose bounds are not the scene's."""
    problems = []
    for j, name in enumerate(names):
        pair, want = (float(got[0][j]), float(got[1][j])), (float(wanted[0][j]), float(wanted[1][j]))
        if not (_same(pair[0], want[0]) and _same(pair[1], want[1])):
            problems.append(f"{name} {_interval(*pair)}, not {_interval(*want)} ({rules[j]})")
    return problems


def _bound_hints(dyn: RobotDynamics, robot: RobotSpec, lo: np.ndarray, hi: np.ndarray, uhi: np.ndarray) -> list[str]:
    """Causes the mismatches of one robot point to: v_max ignored or swapped with u_max, the box's axes swapped."""
    hints = []
    velocity = list(getattr(dyn, "velocity_indices", ()))
    if velocity and robot.v_max is not None and np.all(np.isinf(hi[velocity])):
        hints.append("the model ignores v_max")
    if velocity and robot.v_max is not None and robot.v_max != robot.u_max and np.allclose(hi[velocity], robot.u_max) \
            and np.allclose(uhi, robot.v_max):
        hints.append("u_max and v_max are swapped")
    box = robot.bounds or {}
    if "x" in box and "y" in box and box["x"] != box["y"]:
        x, y = dyn.position_indices
        if (lo[x], hi[x]) == tuple(box["y"]) and (lo[y], hi[y]) == tuple(box["x"]):
            hints.append("x and y of the position box are swapped")
    return hints


def _control_hint(limits: list[tuple[float, np.ndarray]]) -> str | None:
    """How the upper control bounds relate to ``u_max`` over every robot: a common factor or offset, if any."""
    finite = [(u, uhi) for u, uhi in limits if u > 0 and np.all(np.isfinite(uhi))]
    if len(finite) < len(limits) or not finite or all(np.allclose(uhi, u) for u, uhi in finite):
        return None
    ratios = np.concatenate([uhi / u for u, uhi in finite])
    offsets = np.concatenate([uhi - u for u, uhi in finite])
    if np.allclose(ratios, ratios[0]):
        how = f"{ratios[0]:.4g} x u_max"
    elif np.allclose(offsets, offsets[0]):
        how = f"u_max {'+' if offsets[0] > 0 else '-'} {abs(offsets[0]):.4g}"
    else:
        how = "not +-u_max"
    wider = bool(np.all(offsets >= 0))
    return (f"its control bounds are {how}, {'wider' if wider else 'narrower'} than the scene's: the spec bounds "
            "each control component by exactly u_max, no margin and no slack")


def _layout_problems(dyn: LinearDynamics) -> list[str]:
    velocity = tuple(getattr(dyn, "velocity_indices", ()))
    ok = all(isinstance(j, int) and 0 <= j < dyn.state_dim for j in velocity) and len(set(velocity)) == len(velocity)
    if not ok:
        return [f"velocity_indices must be distinct state indices in 0..{dyn.state_dim - 1}, got {velocity!r}"]
    if set(velocity) & set(dyn.position_indices):
        return [f"velocity_indices {velocity} overlap the position {tuple(dyn.position_indices)}"]
    return []


def _case_problems(dyn: RobotDynamics | ObstacleDynamics, case: _Case) -> tuple[list[str], list[str]]:
    """The components of one robot or obstacle whose bounds are not the scene's, and hints at the cause."""
    nx, nu = dyn.state_dim, dyn.control_dim
    lo, hi = (np.asarray(v, float) for v in dyn.state_bounds(case.spec))  # type: ignore[arg-type]
    ulo, uhi = (np.asarray(v, float) for v in dyn.control_bounds(case.spec))  # type: ignore[arg-type]
    assert lo.shape == hi.shape == (nx,), f"{case.label}: state_bounds must be two arrays of shape ({nx},)"
    assert ulo.shape == uhi.shape == (nu,), f"{case.label}: control_bounds must be two arrays of shape ({nu},)"
    hints: list[str] = []
    expected = (_expected_robot_bounds(dyn, case.spec) if isinstance(dyn, RobotDynamics)  # type: ignore[arg-type]
                else _expected_obstacle_bounds(case.spec))  # type: ignore[arg-type]
    want_lo, want_hi, rules, want_ulo, want_uhi, control_rules = expected
    problems = _compare(dyn.state_names, (lo, hi), (want_lo, want_hi), rules)
    problems += _compare(dyn.control_names, (ulo, uhi), (want_ulo, want_uhi), control_rules)
    if problems and isinstance(dyn, RobotDynamics):
        hints = _bound_hints(dyn, case.spec, lo, hi, uhi)  # type: ignore[arg-type]
    elif any((w_lo == 0 < w_hi and g_lo < 0) or (w_lo < 0 == w_hi and g_hi > 0)
             for w_lo, w_hi, g_lo, g_hi in zip(want_ulo, want_uhi, ulo, uhi)):
        hints = ["a one-way velocity limit (s_bounds with 0 at one end) is made two-way"]
    initial: np.ndarray = dyn.initial_state(case.spec)  # type: ignore[arg-type]
    start = np.asarray(initial, float)
    if not (np.all(lo - BOUND_TOLERANCE <= start) and np.all(start <= hi + BOUND_TOLERANCE)):
        problems.append(f"the initial state {start.tolist()} lies outside the state bounds")
    return problems, hints


def check_bounds_follow_scene(subject: Subject) -> str:
    """Every state and control bound is exactly the scene's, component by component, on 3 robots or 3 obstacles."""
    dyn = subject.make()
    problems = _layout_problems(dyn)
    assert not problems, problems[0]
    robot = isinstance(dyn, RobotDynamics)
    if not robot:
        assert dyn.state_dim == 3 and dyn.control_dim == 3, (
            f"an obstacle model has the state (x, y, theta) and velocity (sx, sy, stheta) of eq. obs_dyn, "
            f"got {dyn.state_dim} states and {dyn.control_dim} controls"
        )
    cases = robot_cases(subject.name) if robot else obstacle_cases()
    lines: list[str] = []
    causes: list[str] = []
    for case in cases:
        wrong, hints = _case_problems(dyn, case)
        if wrong:
            lines.append(f"{case.label}: {'; '.join(wrong)}")
            causes += [h for h in hints if h not in causes]
    if robot and lines and "u_max and v_max are swapped" not in causes:
        hint = _control_hint([(cast(RobotSpec, c.spec).u_max, np.asarray(dyn.control_bounds(c.spec)[1], float))
                              for c in cases])
        causes += [hint] if hint else []
    assert not lines, (
        f"bounds are not the scene's{' (' + '; '.join(causes) + ')' if causes else ''}, on {len(lines)} of "
        f"{len(cases)} {'robots' if robot else 'obstacles'}: " + " | ".join(lines)
    )
    if robot:
        velocity = [dyn.state_names[j] for j in getattr(dyn, "velocity_indices", ())]
        others = [n for j, n in enumerate(dyn.state_names)
                  if j not in dyn.position_indices and j not in getattr(dyn, "velocity_indices", ())]
        parts = [f"{', '.join(dyn.state_names[j] for j in dyn.position_indices)} = the position box"]
        parts.append(f"{', '.join(velocity)} = +-v_max (unbounded without)" if velocity else "no velocity state")
        parts += [f"{', '.join(others)} unbounded"] if others else []
        parts.append(f"{', '.join(dyn.control_names)} = +-u_max")
        return (f"compared on {len(cases)} robots (u_max 1, 0.7, 2.5; v_max 0.6, none, 0.3; box full, y only, "
                f"none): {', '.join(parts)}; starts inside")
    return (f"compared on {len(cases)} obstacles (one-way s_bounds, theta box, fixed): x, y, theta = the obstacle's "
            f"box, {', '.join(dyn.control_names)} = its s_bounds/s_max per axis; starts inside")


def check_initial_state_follows_scene(subject: Subject) -> str:
    """The state at step 1 is the scene's: ``start_state`` when given, else the start position with the rest 0."""
    dyn = subject.make()
    cases: list[tuple[str, RobotSpec | ObstacleSpec, np.ndarray]]
    if isinstance(dyn, RobotDynamics):
        nx, position = dyn.state_dim, list(dyn.position_indices)
        plain = RobotSpec(subject.name, 0.2, (0.5, -0.25), (3.0, 0.0), 1.0)
        wanted = np.zeros(nx)
        wanted[position] = plain.start
        full = np.round(np.linspace(-0.3, 0.4, nx), 3)
        full[position] = plain.start
        given = RobotSpec(subject.name, 0.2, (0.5, -0.25), (3.0, 0.0), 1.0, start_state=tuple(full.tolist()))
        cases = [("robot.start (0.5, -0.25) without start_state", plain, wanted),
                 (f"robot.start_state {tuple(full.tolist())}", given, full)]
    else:
        obstacle = ObstacleSpec("Q", (2.0, -1.0), 0.4, 0.4, theta=0.4)
        cases = [("obstacle at (2, -1) with theta 0.4", obstacle, np.array([2.0, -1.0, 0.4]))]
    for label, spec, want in cases:
        got = np.asarray(dyn.initial_state(spec), float)  # type: ignore[arg-type]
        assert got.shape == want.shape and np.allclose(got, want, atol=1e-12), (
            f"{label}: initial_state gave {got.tolist()}, the scene says {want.tolist()}; a window of a sliced "
            "solve starts where the previous one ended through start_state, so it must be taken as given"
        )
    return "; ".join(f"{label}: {want.tolist()}" for label, _, want in cases)


# ---- the probe solve ---------------------------------------------------------------------------


def planner_models(subject: Subject) -> tuple[RobotDynamics, ObstacleDynamics, Scene]:
    """The probe scene and the models a planner picks for it from a registry holding ``subject`` under its name.

    A robot model is picked through the scene's ``robot.model``, an obstacle
    model through the config key ``obstacle_model``: the suite takes the
    plugin the way a user's solve does, never the built-in in its place.
    """
    from modcore.config import SolveConfig
    from modcore.planner import Planner

    reference_plugin("backend", REFERENCE_BACKEND)  # skip, not fail, without SCIP
    robot_model = _is_robot(subject)
    scene = dynamics_probe_scene(subject.name if robot_model else "single_integrator")
    config = SolveConfig(backend=REFERENCE_BACKEND, encoding=REFERENCE_ENCODING,
                         obstacle_model=OBSTACLE_MODEL if robot_model else subject.name)
    planner = Planner(config, registry_with(subject))
    robot, obstacles = planner.robot_dynamics(scene), planner.obstacle_dynamics
    picked = robot if robot_model else obstacles
    assert type(picked) is subject.cls, (
        f"the planner picked {type(picked).__name__} for {subject.name!r}, not the plugin under test "
        f"({subject.cls.__name__})"
    )
    return robot, obstacles, scene


def _probe_solve(subject: Subject) -> Solve:
    def compute() -> Solve:
        backend = reference_plugin("backend", REFERENCE_BACKEND)
        encoding = reference_plugin("encoding", REFERENCE_ENCODING)
        robot, obstacles, scene = planner_models(subject)
        return solve_scene(scene, backend, encoding, SolveOptions(time_limit=60.0),
                           robot_dynamics=robot, obstacle_dynamics=obstacles)

    return cached((subject.key(), "dynamics probe"), compute)


def _excess(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """How far each column of ``values`` leaves ``[lo, hi]`` at worst (0 inside)."""
    values = np.asarray(values, float).reshape(-1, len(lo))
    with np.errstate(invalid="ignore"):
        below, above = np.max(lo - values, axis=0), np.max(values - hi, axis=0)
    return np.maximum(np.maximum(below, above), 0.0)


def _scene_bound_failures(solve: Solve, robot_dyn: RobotDynamics) -> tuple[list[str], list[str]]:
    """Where the solved trajectory leaves the *scene's* bounds (not the model's), and which bounds it reaches."""
    scene, traj = solve.scene, solve.trajectory
    assert traj is not None
    failures, active = [], []
    spec = scene.robot
    box = spec.bounds or {}
    position = list(robot_dyn.position_indices)
    for axis, j in zip(("x", "y"), position):
        lo, hi = box.get(axis, (-INF, INF))
        over = float(_excess(traj.robot[:, j], np.array([lo]), np.array([hi]))[0])
        if over > BOUND_TOLERANCE:
            failures.append(f"robot {axis} leaves robot.bounds.{axis} {_interval(lo, hi)} by {over:.3g}")
        reach = float(np.min(np.minimum(traj.robot[:, j] - lo, hi - traj.robot[:, j])))
        if reach <= ACTIVE_TOLERANCE:
            active.append(f"robot {axis} on its box")
    u = np.abs(traj.controls)
    if float(u.max(initial=0.0)) > spec.u_max + BOUND_TOLERANCE:
        failures.append(f"a robot control reaches {float(u.max()):.4g} > u_max = {spec.u_max:g}")
    active.append(f"max |u| = {float(u.max(initial=0.0)):.4g} of u_max {spec.u_max:g}")
    velocity = list(getattr(robot_dyn, "velocity_indices", ()))
    if velocity and spec.v_max is not None:
        v = float(np.max(np.abs(traj.robot[:, velocity])))
        if v > spec.v_max + BOUND_TOLERANCE:
            failures.append(f"a robot velocity ({', '.join(robot_dyn.state_names[j] for j in velocity)}) "
                            f"reaches {v:.4g} > v_max = {spec.v_max:g}")
        active.append(f"max |v| = {v:.4g} of v_max {spec.v_max:g}")
    for i, obstacle in enumerate(scene.obstacles):
        olo, ohi, _, slo, shi, _ = _expected_obstacle_bounds(obstacle)
        for axis, over in zip(AXES, _excess(traj.obstacles[i], olo, ohi)):
            if over > BOUND_TOLERANCE:
                failures.append(f"obstacle {obstacle.name!r} {axis} leaves its bounds.{axis} by {over:.3g}")
        for axis, over in zip(AXES, _excess(traj.velocities[i], slo, shi)):
            if over > BOUND_TOLERANCE:
                failures.append(f"obstacle {obstacle.name!r} velocity s_{axis} leaves its scene bounds "
                                f"{_interval(*obstacle.velocity_bound(axis))} by {over:.3g}")
        shift = traj.obstacles[i, -1] - traj.obstacles[i, 0]
        active.append(f"{obstacle.name} moved ({shift[0]:+.3f}, {shift[1]:+.3f})")
    return failures, active


def check_solution_respects_bounds(subject: Subject) -> str:
    """A solve of the probe scene (bounds active) follows the model's steps and keeps the scene's own bounds."""
    dyn, solve = subject.make(), _probe_solve(subject)
    assert solve.trajectory is not None, f"the probe scene (always feasible) ended {solve.describe()}"
    traj, scene, tau = solve.trajectory, solve.scene, solve.scene.tau
    if isinstance(dyn, RobotDynamics):
        states, controls = traj.robot, traj.controls
    else:
        states, controls = traj.obstacles[0], traj.velocities[0]
    a, b = dyn.matrices(tau)
    residual = float(np.max(np.abs(states[1:] - (states[:-1] @ np.asarray(a).T + controls @ np.asarray(b).T))))
    assert residual <= BOUND_TOLERANCE, f"the solved trajectory breaks x_(k+1) = A x_k + B u_k by {residual:.3g}"
    failures, active = _scene_bound_failures(solve, solve.built.robot_dynamics)
    assert not failures, (
        f"{scene.name}: the solution leaves the scene's bounds (the probe's optimum presses on them, so a model "
        f"that widens or drops a bound shows here): {'; '.join(failures)}"
    )
    assert solve.verification is not None and solve.verification.ok, (
        "modcore.verify rejects the solution: " + "; ".join(solve.verification.failures if solve.verification else [])
    )
    return f"{scene.name}: {solve.describe()}; residual {residual:.1e}; inside the scene's bounds; {', '.join(active)}"
