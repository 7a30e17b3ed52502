"""Broken encodings: each is a big-M (or segment, or tight) form with one fault a real author could make.

Most are :class:`PaperBigM` -- the paper's form as a third-party author would
write it from docs/plugins.md, with small methods -- with one method
changed.  Each class names in ``must_fail`` the check that must fail it and
says in its docstring why that check catches it.  They run and return
plausible answers: none raises, except where the fault is the crash.
"""

from __future__ import annotations

import numpy as np

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.encodings import SIDES, SideReach, add_tight_big_m, side_reach
from modcore.model import MIQPModel
try:  # the layout by kind (issue 13)
    from modcore_plugins.encodings.bigm import derived_big_m
    from modcore_plugins.encodings.bigm_tight import TightBigMEncoding
    from modcore_plugins.encodings.segment import SegmentEncoding
except ModuleNotFoundError:  # the flat layout before it
    from modcore_plugins.bigm import derived_big_m  # type: ignore[no-redef]
    from modcore_plugins.bigm_tight import TightBigMEncoding  # type: ignore[no-redef]
    from modcore_plugins.segment import SegmentEncoding  # type: ignore[no-redef]


class PaperBigM(CollisionEncoding):
    """The paper's big-M form (eqs. linear_constraints1-5) in small overridable steps; correct as it stands.

    Not a mutant (no ``must_fail``): the base of those below, and the proof
    that their faults, not the way they are written, make them fail.
    """

    name = "paper_bigm_base"
    description = "the paper's big-M form written out for the broken variants"
    sides: tuple[tuple[int, float], ...] = SIDES

    def separation(self, context: CollisionContext) -> np.ndarray:
        """``R_i = r_robot + r_i`` per obstacle, in the order of the variables."""
        return np.asarray(context.separation, float)

    def steps(self, context: CollisionContext) -> np.ndarray:
        """The steps that get separation rows."""
        return np.asarray(context.steps)

    def obstacle_steps(self, steps: np.ndarray) -> np.ndarray:
        """The obstacle's step paired with each robot step."""
        return steps

    def big_m(self, model: MIQPModel, context: CollisionContext) -> float:
        """One M for every row."""
        return derived_big_m(model, context)

    def side_terms(self, j: int, robot: np.ndarray, obstacle: np.ndarray) -> list[tuple[float, np.ndarray]]:
        """``sign (p - o)[axis]`` of side ``j``: its terms over robot (n, S, 2) and obstacle (n, S, 2) indices."""
        axis, sign = self.sides[j]
        return [(sign, robot[..., axis]), (-sign, obstacle[..., axis])]

    def relaxed_at_most(self) -> float:
        """How many sides of a pair may be relaxed."""
        return len(self.sides) - 1.0

    def report(self, binaries: int, rows: int, model: MIQPModel, big_m: float) -> EncodingReport:
        """The report of what was added."""
        return EncodingReport(binaries, rows, {"M": big_m})

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        if context.n_obstacles == 0 or len(context.steps) == 0:
            return EncodingReport(0, 0, {"M": 0.0})
        return self.encode_pairs(model, context)

    def encode_pairs(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        """Four binaries per (obstacle, step), a row per side, at most three relaxed."""
        n, steps = context.n_obstacles, self.steps(context)
        big_m = self.big_m(model, context)
        xi = model.add_variables(f"{self.name}_side", (n, len(steps), len(self.sides)), binary=True)
        robot = np.broadcast_to(context.robot_position[steps][None], (n, len(steps), 2))
        obstacle = context.obstacle_position[:, self.obstacle_steps(steps)]
        separation = np.broadcast_to(self.separation(context)[:, None], (n, len(steps)))
        before = model.n_rows
        for j in range(len(self.sides)):
            model.add_rows(f"{self.name}_separation", [*self.side_terms(j, robot, obstacle), (big_m, xi[:, :, j])],
                           lower=separation)
        model.add_rows(f"{self.name}_one_side", [(1.0, xi[:, :, j]) for j in range(len(self.sides))],
                       upper=self.relaxed_at_most())
        return self.report(int(xi.size), model.n_rows - before, model, big_m)


# ---- wrong sides, signs, axes ---------------------------------------------------
class ForgetsSideEncoding(PaperBigM):
    """Big-M with three sides (right, left, above): the robot may never pass below an obstacle.

    Sound (every solution is separated) but it cuts off feasible points, so it
    must fail ``check_loses_no_feasible_point`` (on ``fixed_obstacle``, whose
    optimum passes below) and pass ``check_separation_on_random_scenes``.
    """

    name = "broken_forgets_side"
    description = "broken on purpose: big-M without the side below"
    must_fail = "check_loses_no_feasible_point"
    sides = SIDES[:3]


class WrongSignEncoding(PaperBigM):
    """The side below is written ``-y - o_y >= R`` (the sign put on the robot only), not ``-(y - o_y) >= R``.

    With the obstacle above the axis (``o_y > 0``) "below" asks for ``y <=
    -o_y - R``, 2 ``o_y`` further down than needed: ``fixed_obstacle`` (W at
    ``y = 0.1``, optimum below) gets a higher optimum, so
    ``check_loses_no_feasible_point`` fails; the mirrored case passes.
    """

    name = "broken_wrong_sign"
    description = "broken on purpose: the side below has the obstacle's sign wrong"
    must_fail = "check_loses_no_feasible_point"

    def side_terms(self, j: int, robot: np.ndarray, obstacle: np.ndarray) -> list[tuple[float, np.ndarray]]:
        if j == 3:
            return [(-1.0, robot[..., 1]), (-1.0, obstacle[..., 1])]
        return super().side_terms(j, robot, obstacle)


class WrongAxisEncoding(PaperBigM):
    """The sides above and below compare the robot's ``y`` with the obstacle's ``x`` (a copy-paste of the x sides).

    With obstacles at ``x`` near 2 "below" (``o_x - y >= R``) holds almost
    everywhere, so the robot drives through obstacles: a lower optimum that
    modcore.verify rejects; ``check_loses_no_feasible_point`` fails.
    """

    name = "broken_wrong_axis"
    description = "broken on purpose: the y sides read the obstacle's x"
    must_fail = "check_loses_no_feasible_point"

    def side_terms(self, j: int, robot: np.ndarray, obstacle: np.ndarray) -> list[tuple[float, np.ndarray]]:
        axis, sign = self.sides[j]
        return [(sign, robot[..., axis]), (-sign, obstacle[..., 0])]


class AllSidesRelaxedEncoding(PaperBigM):
    """"At most three relaxed" written ``<= 4``: every side of a pair may be relaxed, nothing separates.

    The robot drives straight through whatever is in its way, so on the
    random scenes modcore.verify finds overlaps:
    ``check_separation_on_random_scenes`` fails.
    """

    name = "broken_all_sides_relaxed"
    description = "broken on purpose: sum of the side binaries <= 4"
    must_fail = "check_separation_on_random_scenes"

    def relaxed_at_most(self) -> float:
        return float(len(self.sides))


# ---- wrong sizes -----------------------------------------------------------------
class OneSizeEncoding(PaperBigM):
    """Uses the first obstacle's ``R`` for every obstacle (``r_robot + scene.obstacles[0].radius``).

    On ``mixed_sizes`` the first obstacle (Zed, ``R = 0.4``) is the smallest,
    so b and A need to move less: a lower optimum whose solution overlaps b;
    ``check_exact_on_reference[mixed_sizes]`` fails.  On one-obstacle
    references it is right, so ``check_loses_no_feasible_point`` passes.
    """

    name = "broken_one_size"
    description = "broken on purpose: the first obstacle's R for all"
    must_fail = "check_exact_on_reference[mixed_sizes]"

    def separation(self, context: CollisionContext) -> np.ndarray:
        scene = context.scene
        return np.full(context.n_obstacles, scene.robot.radius + scene.obstacles[0].radius)


class SizesByNameEncoding(PaperBigM):
    """Takes the sizes from a ``{name: R}`` table in sorted name order, while the variables are in scene order.

    On ``mixed_sizes`` (scene order Zed, b, A; sorted A, Zed, b) every
    obstacle gets another's ``R``, so the displacements, hence ``J``, change:
    ``check_exact_on_reference[mixed_sizes]`` fails.  With one obstacle, or
    names already sorted (every other reference), it is right.
    """

    name = "broken_sizes_by_name"
    description = "broken on purpose: sizes in sorted name order"
    must_fail = "check_exact_on_reference[mixed_sizes]"

    def separation(self, context: CollisionContext) -> np.ndarray:
        scene = context.scene
        sizes = {o.name: scene.robot.radius + o.radius for o in scene.obstacles}
        return np.array([sizes[name] for name in sorted(sizes)])


class ShrunkSeparationEncoding(PaperBigM):
    """Keeps a 2 cm "solver tolerance" margin: ``R - 0.02`` instead of ``R`` (tolerance abuse).

    Wherever a separation binds the robot gets 2 cm into the square, so
    modcore.verify (tolerance 1e-5 m) rejects solutions on the random scenes
    and the optima of the one-obstacle references drop:
    ``check_separation_on_random_scenes`` and
    ``check_loses_no_feasible_point`` both fail.
    """

    name = "broken_shrunk_separation"
    description = "broken on purpose: R shrunk by 2 cm"
    must_fail = ("check_separation_on_random_scenes", "check_loses_no_feasible_point")

    def separation(self, context: CollisionContext) -> np.ndarray:
        return np.asarray(context.separation, float) - 0.02


# ---- M ---------------------------------------------------------------------------
class CappedBigMEncoding(PaperBigM):
    """Caps M at 15 m "for numerical safety": ``min(M, 15)``.

    On ``large_m`` the left side of F must be freed by ``M >= 3.5 + x_k``,
    over 15 at the last two steps, so the capped rows stop the robot at
    ``x <= 11.5``: a higher optimum; ``check_exact_on_reference[large_m]``
    fails.  Every other reference needs M < 15 and passes.
    """

    name = "broken_capped_m"
    description = "broken on purpose: M capped at 15"
    must_fail = "check_exact_on_reference[large_m]"

    def big_m(self, model: MIQPModel, context: CollisionContext) -> float:
        return min(derived_big_m(model, context), 15.0)


class BigMWithoutSeparationEncoding(PaperBigM):
    """Derives M as the largest reach ``max(robot_hi - obstacle_lo, obstacle_hi - robot_lo)``, forgetting ``+ R``.

    A relaxed row ``s + M >= R`` needs ``M >= R - s_min``: this M is ``R``
    short at the far corners of the reachable boxes.  No reference's
    optimum goes there, so every optimum is right; but the trajectory on
    ``large_m`` that drives at ``u_max`` to the box's far end (``x = 20``,
    F at -3: the left row needs 23.5, this M is 23) is cut off:
    ``check_keeps_separated_points`` fails.
    """

    name = "broken_m_without_separation"
    description = "broken on purpose: M without R"
    must_fail = "check_keeps_separated_points"

    def big_m(self, model: MIQPModel, context: CollisionContext) -> float:
        return derived_big_m(model, context) - float(np.max(context.separation))


class ContinuousSidesEncoding(PaperBigM):
    """Adds the side variables without ``binary=True``: continuous in [0, 1], so the rows only relax.

    A robot in the middle of an obstacle satisfies every row with each side
    variable at 3/4, so ``check_refuses_overlapping_points`` fails (and its
    report claims binaries it did not add).
    """

    name = "broken_continuous_sides"
    description = "broken on purpose: side variables are not binary"
    must_fail = "check_refuses_overlapping_points"

    def encode_pairs(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        n, steps = context.n_obstacles, self.steps(context)
        big_m = self.big_m(model, context)
        xi = model.add_variables(f"{self.name}_side", (n, len(steps), 4), 0.0, 1.0)
        robot = np.broadcast_to(context.robot_position[steps][None], (n, len(steps), 2))
        obstacle = context.obstacle_position[:, steps]
        separation = np.broadcast_to(self.separation(context)[:, None], (n, len(steps)))
        before = model.n_rows
        for j in range(4):
            model.add_rows(f"{self.name}_separation", [*self.side_terms(j, robot, obstacle), (big_m, xi[:, :, j])],
                           lower=separation)
        model.add_rows(f"{self.name}_one_side", [(1.0, xi[:, :, j]) for j in range(4)], upper=3.0)
        return EncodingReport(int(xi.size), model.n_rows - before, {"M": big_m})


class TightMFromStartEncoding(TightBigMEncoding):
    """bigm-tight's per-row M, computed with every obstacle at its start ("obstacles barely move").

    ``M = R - s_min`` from the robot's reachable box against the obstacle's
    start position instead of its reachable box: too small wherever the
    obstacle moves towards the robot's relaxed side, so the obstacles that
    must move (``corridor_small``: all three) cannot, or only at a price:
    ``check_exact_on_reference[corridor_small]`` fails.  Fixed obstacles
    (``fixed_obstacle``) are right.
    """

    name = "broken_tight_m_from_start"
    description = "broken on purpose: tight M with the obstacles at their start"
    must_fail = "check_exact_on_reference[corridor_small]"

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        if context.n_obstacles == 0 or len(context.steps) == 0:
            return EncodingReport(0, 0, {"pairs": 0})
        reach = side_reach(model, context)
        robot = context.robot_position[context.steps]  # (S, 2)
        start = np.array([o.position for o in context.scene.obstacles], float)[:, None, :]  # (n, 1, 2)
        d_min, d_max = model.lb[robot][None] - start, model.ub[robot][None] - start  # p - o, o at its start
        s_min = np.stack([d_min[..., 0], -d_max[..., 0], d_min[..., 1], -d_max[..., 1]], axis=-1)
        s_max = np.stack([d_max[..., 0], -d_min[..., 0], d_max[..., 1], -d_min[..., 1]], axis=-1)
        start_reach = SideReach(s_min, s_max, reach.separation, reach.steps)
        return add_tight_big_m(model, context, start_reach, "tight")


# ---- wrong steps ------------------------------------------------------------------
class SkipsLastStepEncoding(PaperBigM):
    """Separates steps ``1 .. T-1`` only: ``range(T - 1)``, the transitions' count, for the steps' (off by one).

    On ``last_step`` the goal is inside G's square and only the last step's
    separation binds: without it the robot drives into G, ``J`` drops to the
    free path's 80/101 and modcore.verify finds the overlap at step 11:
    ``check_exact_on_reference[last_step]`` fails.
    """

    name = "broken_skips_last_step"
    description = "broken on purpose: the last step is not separated"
    must_fail = "check_exact_on_reference[last_step]"

    def steps(self, context: CollisionContext) -> np.ndarray:
        return np.arange(context.scene.horizon - 1)


class EveryOtherStepEncoding(PaperBigM):
    """Separates every second step, reasoning that a step (<= 0.5 m) is shorter than an obstacle's square.

    It is not shorter than the band the robot must not enter: on
    ``middle_step`` the free path's only step in M's 0.6 m band is step 6,
    which this leaves out, so the robot drives through M and ``J`` drops to
    80/101: ``check_exact_on_reference[middle_step]`` fails.
    """

    name = "broken_every_other_step"
    description = "broken on purpose: every second step separated"
    must_fail = "check_exact_on_reference[middle_step]"

    def steps(self, context: CollisionContext) -> np.ndarray:
        return np.asarray(context.steps)[::2]


class ObstacleStepBehindEncoding(PaperBigM):
    """Pairs the robot at step k with the obstacle at step k-1 (the obstacle "before its velocity is applied").

    On ``middle_step`` M must be 0.03 higher at step 6, where the robot
    passes it; this asks it of M at step 5, one transition earlier, which
    costs more (or moves the robot's passage): a higher optimum (+1 %);
    ``check_exact_on_reference[middle_step]`` fails.
    """

    name = "broken_obstacle_step_behind"
    description = "broken on purpose: robot step k against obstacle step k-1"
    must_fail = "check_exact_on_reference[middle_step]"

    def obstacle_steps(self, steps: np.ndarray) -> np.ndarray:
        return np.maximum(steps - 1, 0)


# ---- counts, well-formedness, no obstacles, declarations -------------------------
class MiscountsRowsEncoding(PaperBigM):
    """Reports the separation rows (4 per pair) as its rows and forgets the "at most three relaxed" rows.

    The model is right, the report is not: ``check_reports_counts`` fails
    (reports 192 rows, added 240 on fig2_small).
    """

    name = "broken_miscounts_rows"
    description = "broken on purpose: rows reported without the one-side rows"
    must_fail = "check_reports_counts"

    def report(self, binaries: int, rows: int, model: MIQPModel, big_m: float) -> EncodingReport:
        return EncodingReport(binaries, binaries, {"M": big_m})


class NoneDetailsWithoutObstaclesEncoding(PaperBigM):
    """With no obstacle it adds nothing and reports ``EncodingReport(0, 0, None)`` ("no details"), not a dict.

    Right wherever obstacles are (fig2_small's report is exact); ``details``
    is typed a dict (the planner copies it into ``Result.extra["encoding"]``),
    so ``check_reports_counts``, which also counts on free_path, fails there.
    """

    name = "broken_none_details_without_obstacles"
    description = "broken on purpose: details None when there is no obstacle"
    must_fail = "check_reports_counts"

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        if context.n_obstacles == 0 or len(context.steps) == 0:
            return EncodingReport(0, 0, None)  # type: ignore[arg-type]
        return self.encode_pairs(model, context)


class SceneBoxBigMEncoding(PaperBigM):
    """Derives M from the scene's boxes instead of the model's bounds: an obstacle without a box gives M = inf.

    ``M = R + (robot box span) + (obstacle box span)``; the obstacles of
    ``corridor_small`` have no position box, so every row carries an
    infinite coefficient: ``check_model_well_formed`` fails.
    """

    name = "broken_scene_box_m"
    description = "broken on purpose: M from the scene's boxes (infinite without an obstacle box)"
    must_fail = "check_model_well_formed"

    def big_m(self, model: MIQPModel, context: CollisionContext) -> float:
        scene = context.scene
        span = 0.0
        for axis in ("x", "y"):
            low, high = scene.robot.bounds.get(axis, (-np.inf, np.inf))
            o_low = min(o.bounds.get(axis, (-np.inf, np.inf))[0] for o in scene.obstacles)
            o_high = max(o.bounds.get(axis, (-np.inf, np.inf))[1] for o in scene.obstacles)
            span = max(span, (high - low) + (o_high - o_low))
        return float(np.max(context.separation) + span)


class NoObstacleCrashEncoding(PaperBigM):
    """Has no case for a scene without obstacles: ``max()`` of the empty sizes raises.

    ``check_handles_no_obstacles`` (the free path) fails with the ValueError.
    """

    name = "broken_no_obstacle_crash"
    description = "broken on purpose: fails on a scene with no obstacle"
    must_fail = "check_handles_no_obstacles"

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        _ = float(np.max(context.separation))  # "the largest R", for the report
        return self.encode_pairs(model, context)


class UnknownFeatureEncoding(PaperBigM):
    """Declares ``requires = {"binary", "indicators"}``: a misspelt feature no backend declares.

    The planner would refuse every backend; ``check_requires_known_features`` fails.
    """

    name = "broken_unknown_feature"
    description = "broken on purpose: requires a feature that does not exist"
    must_fail = "check_requires_known_features"
    requires = frozenset({"binary", "indicators"})


class StaleBigMEncoding(PaperBigM):
    """Computes M on its first ``encode()`` and keeps it ("it only depends on the boxes").

    The planner reuses one instance for every solve and window, so the
    second scene gets the first scene's M: ``check_no_state_between_encodes``
    fails (corridor_small built after fig2_small has fig2_small's M).
    """

    name = "broken_stale_m"
    description = "broken on purpose: M kept from the first encode()"
    must_fail = "check_no_state_between_encodes"

    def __init__(self, **options: object) -> None:
        super().__init__(**options)
        self._big_m: float | None = None

    def big_m(self, model: MIQPModel, context: CollisionContext) -> float:
        if self._big_m is None:
            self._big_m = derived_big_m(model, context)
        return self._big_m


class OffByOneCutEncoding(PaperBigM):
    """Adds the cut "robot cost >= the free path's cost" with ``N = T - 2`` transitions instead of ``T - 1``.

    The free path's cost ``w_path beta D^2 / (1 + beta N)`` is a valid lower
    bound of the robot's cost; with one transition too few it is too high and
    cuts off the optimum wherever the robot's cost is close to the free
    path's.  On ``large_m`` the optimum is the free path itself (22.06; the cut
    claims 27.4), so SCIP (which reads cuts) ends higher:
    ``check_exact_on_reference[large_m]`` fails.
    """

    name = "broken_off_by_one_cut"
    description = "broken on purpose: an invalid free-path cost cut"
    must_fail = "check_exact_on_reference[large_m]"

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        report = super().encode(model, context)
        costs = context.costs
        if costs is None or context.n_obstacles == 0:
            return report
        beta = costs.goal_weight / costs.path_weight
        gap = np.asarray(costs.goal, float) - np.asarray(costs.robot_start, float)
        transitions = context.scene.horizon - 2  # the fault: T - 1 transitions
        bound = costs.path_weight * beta * float(gap @ gap) / (1.0 + beta * transitions)
        parts = np.asarray(costs.robot_parts).reshape(-1)
        model.add_objective_rows(f"{self.name}_free_path", [(1.0, parts[t:t + 1]) for t in range(parts.size)], [],
                                 lower=[bound - costs.robot_constant])
        return report


# ---- stricter encodings (exact = False) -------------------------------------------
class SegmentMissesLastTransitionEncoding(SegmentEncoding):
    """``segment`` whose transitions stop one short (``range(T - 2)``): the last step is never separated.

    It declares ``exact = False`` (stricter), but on ``last_step`` the robot
    drives into G at step 11 and ``J`` drops below J*:
    ``check_never_below_optimum`` fails.
    """

    name = "broken_segment_misses_last"
    description = "broken on purpose: segment-safe without the last transition"
    must_fail = "check_never_below_optimum"

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        import dataclasses

        if len(context.steps) > 2:
            context = dataclasses.replace(context, steps=np.asarray(context.steps)[:-1])
        return super().encode(model, context)


class StricterInfeasibleEncoding(PaperBigM):
    """A "safer" variant (``exact = False``) that demands two sides per pair: ``sum xi <= 2``.

    At the start the robot is left of an obstacle and nothing else, so no
    reference has a solution: ``check_never_below_optimum`` fails (before
    this issue it passed, every case being "no solution").
    """

    name = "broken_stricter_infeasible"
    description = "broken on purpose: two sides must hold (stricter, and infeasible)"
    must_fail = "check_never_below_optimum"
    exact = False

    def relaxed_at_most(self) -> float:
        return len(self.sides) - 2.0


# ---- shapes, contacts and continuous safety (issue 14) ------------------------------
class _SquaresOfTight(TightBigMEncoding):
    """``bigm-tight`` that declares every shape but separates each obstacle as the square of ``square_size``."""

    name = "broken_squares_of_tight_base"
    description = "base of the shape mutants"
    shapes = frozenset({"square", "rectangle", "polygon"})

    def square_size(self, obstacle) -> float:  # type: ignore[no-untyped-def]
        return float(obstacle.radius)

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        import dataclasses

        scene = context.scene
        separation = np.array([scene.robot.radius + self.square_size(o) for o in scene.obstacles], float)
        return super().encode(model, dataclasses.replace(context, pairs=None, separation=separation))


class RectangleAsMaxSquareEncoding(_SquaresOfTight):
    """Takes a rectangle as the square of ``max(hx, hy)`` (its bounding square): sound, but it loses points.

    On ``rectangle_wall`` the wall's band widens from ``|x - 2| < 0.3`` to
    ``< 0.8`` and J rises to 0.8422658 above J* = 0.8321822:
    ``check_shape_reference[rectangle_wall]`` fails.
    """

    name = "broken_rectangle_as_max_square"
    description = "broken on purpose: a rectangle taken as the square of max(hx, hy)"
    must_fail = "check_shape_reference[rectangle_wall]"
    shapes = frozenset({"square", "rectangle"})

    def square_size(self, obstacle) -> float:  # type: ignore[no-untyped-def]
        return float(max(obstacle.extents))


class RectangleAsMinSquareEncoding(_SquaresOfTight):
    """Takes a rectangle as the square of ``min(hx, hy)``: the robot drives through the wall's long side.

    On ``rectangle_wall`` the free path (80/101) is admitted, below J* and
    overlapping W: ``check_shape_reference[rectangle_wall]`` fails.
    """

    name = "broken_rectangle_as_min_square"
    description = "broken on purpose: a rectangle taken as the square of min(hx, hy)"
    must_fail = "check_shape_reference[rectangle_wall]"
    shapes = frozenset({"square", "rectangle"})

    def square_size(self, obstacle) -> float:  # type: ignore[no-untyped-def]
        return float(min(obstacle.extents))


class PolygonAsBoxEncoding(_SquaresOfTight):
    """Declares polygons but separates each as its bounding square (``radius``): the diamond's corners are lost.

    On ``polygon_diamond`` it finds ``fixed_obstacle``'s 0.8809818 above
    J* = 0.8633733: ``check_shape_reference[polygon_diamond]`` fails.
    """

    name = "broken_polygon_as_box"
    description = "broken on purpose: a polygon taken as its bounding square"
    must_fail = "check_shape_reference[polygon_diamond]"


class IgnoresContactsEncoding(TightBigMEncoding):
    """Declares ``contacts`` but separates only the robot's pairs: a pushed box passes through the fixed one.

    On ``contacts_push`` A is pushed down into B (J = 1.5970255 below
    J* = 2.1747135, A and B overlapping by 0.05 m): ``check_contact_reference`` fails.
    """

    name = "broken_ignores_contacts"
    description = "broken on purpose: obstacle contacts declared but not separated"
    must_fail = "check_contact_reference[contacts_push]"
    shapes = frozenset({"square", "rectangle", "polygon"})

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        import dataclasses

        pairs = context.geometry
        n = pairs.n_robot
        robot_only = dataclasses.replace(pairs, first=pairs.first[:n], second=pairs.second[:n], normals=pairs.normals[:n],
                                         offsets=pairs.offsets[:n], present=pairs.present[:n], labels=pairs.labels[:n])
        return super().encode(model, dataclasses.replace(context, pairs=robot_only))


class FalselySegmentSafeEncoding(PaperBigM):
    """The paper's big-M form declaring ``segment_safe = True``: the planner adds no segment-safe rows.

    Its rows hold at the steps only, so with ``continuous_safety`` the plan
    still cuts W's corners: on ``continuous_corner`` J = 0.8809818 (the
    step-only optimum) below J* = 0.9101439, and the verifier sees the cut
    between steps: ``check_continuous_safety`` fails.
    """

    name = "broken_falsely_segment_safe"
    description = "broken on purpose: declares its rows segment-safe when they hold at the steps only"
    must_fail = "check_continuous_safety[continuous_corner]"
    segment_safe = True
