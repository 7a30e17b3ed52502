"""The geometric verifier: a result's real shapes checked with shapely, trusting neither solver nor encoding.

:func:`modcore.verify.verify` checks the paper's square separation with its own
arithmetic; this module checks the same result a second, independent way, on
the shapes themselves, and reports what it finds as signed distances (positive:
the gap between the two bodies; negative: how deep they overlap, the
penetration depth, i.e. the shortest translation that separates them), each
with its step and its pair.

Shapes (``ObstacleSpec``): a square of ``radius``; an axis-aligned rectangle
of ``half_extents``; a convex polygon of ``vertices`` (offsets from the
position).  The robot's footprint is the square of ``robot.radius``; rotations
(theta) are ignored, as in the paper's model.  All shapes are convex, so every
test reduces to a point against a convex *configuration-space* region: bodies
``A`` at ``a`` and ``B`` at ``b`` overlap exactly when ``b - a`` lies in the
Minkowski difference ``A (+) (-B)`` (built with shapely as the convex hull of
the vertex differences), and the signed distance of ``b - a`` to that region
is the signed clearance of the two bodies (its distance when outside, minus
its distance to the boundary when inside).

What is checked:

* **robot at every step**: footprint against every obstacle (a failure below
  ``-tolerance``);
* **robot along every step** ``k -> k+1``: robot and obstacle move on straight
  lines at constant speed (the chord, as :mod:`modcore.verify` and the
  ``segment`` encoding assume), so their relative position is a segment and
  the robot's footprint, seen from the obstacle, sweeps the Minkowski sum of
  the footprint with that segment.  Its distance to the obstacle is the exact
  smallest gap over the step; when they overlap, the depth reported is the
  deepest instantaneous penetration over the step (a concave piecewise-linear
  function of the time, maximised exactly over its breakpoints).  For a fixed
  obstacle this is the swept footprint against the obstacle shape; for a
  moving one it is sound where "the swept footprint against the obstacle at
  both step ends" is not (an obstacle passing through a robot that stands
  still is caught).  A failure when ``scene.continuous_safety`` is on, a
  *corner cut* reported otherwise;
* **obstacle against obstacle at every step** (pairs of two fixed obstacles and
  pairs of one rigid ``group`` are skipped): a failure when
  ``scene.obstacle_contacts`` is on, reported otherwise, with the pairs that
  already overlap at the start told apart; with contacts on, also along
  every step (the same relative-motion test), a failure when
  ``continuous_safety`` is on too.

Only shapely and numpy are used: nothing of the model, the encodings or
:mod:`modcore.verify` but its tolerance.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Sequence

import numpy as np
import shapely

from modcore.result import Result
from modcore.scene import ObstacleSpec, Scene
from modcore.verify import DEFAULT_TOLERANCE

__all__ = [
    "Clearance",
    "PairOverlap",
    "GeometryReport",
    "check_geometry",
    "obstacle_outline",
    "footprint_outline",
    "signed_clearance",
    "segment_clearance",
]

ROBOT = "robot"
"""The name the robot goes by in a :class:`Clearance`."""

NEAR = 1.0
"""Obstacle pairs whose bounding boxes stay farther apart than this (m) at every step are not measured."""


@dataclass(frozen=True)
class Clearance:
    """One signed clearance between two bodies (negative: penetration depth).

    ``step`` is 1-based; along a step it is the first step of ``k -> k+1`` and
    ``t`` in ``[0, 1]`` says where in the step the clearance is smallest (for
    an overlap, where it is deepest), ``point`` the robot's position there.
    """

    first: str
    second: str
    step: int
    clearance: float
    t: float | None = None
    point: tuple[float, float] | None = None

    @property
    def depth(self) -> float:
        """How deep the bodies overlap (0 when apart)."""
        return max(0.0, -self.clearance)


@dataclass(frozen=True)
class PairOverlap:
    """Two obstacles that overlap at some steps: which steps, how deep at worst, and whether from the start."""

    first: str
    second: str
    steps: tuple[int, ...]
    depth: float
    worst_step: int
    at_start: bool


@dataclass
class GeometryReport:
    """What the geometric verifier found; ``ok`` is False when a required separation fails."""

    ok: bool = True
    tolerance: float = DEFAULT_TOLERANCE
    obstacle_contacts: bool = False
    continuous_safety: bool = False
    failures: list[str] = field(default_factory=list)
    robot_at_steps: Clearance | None = None
    robot_between_steps: Clearance | None = None
    obstacles_at_steps: Clearance | None = None
    obstacles_between_steps: Clearance | None = None
    robot_overlaps: list[Clearance] = field(default_factory=list)
    corner_cuts: list[Clearance] = field(default_factory=list)
    obstacle_overlaps: list[PairOverlap] = field(default_factory=list)
    obstacle_cuts: list[Clearance] = field(default_factory=list)
    pairs_checked: int = 0

    def to_dict(self) -> dict[str, Any]:
        """Plain data for the result file."""
        return asdict(self)

    @property
    def deepest_cut(self) -> Clearance | None:
        """The deepest corner cut, if any."""
        return min(self.corner_cuts, key=lambda c: c.clearance) if self.corner_cuts else None

    @property
    def new_obstacle_overlaps(self) -> list[PairOverlap]:
        """The overlapping pairs that were apart at the start (the plan pushed them into each other)."""
        return [p for p in self.obstacle_overlaps if not p.at_start]

    def summary_lines(self) -> list[str]:
        """Plain-language lines for a person: the verdict, corner cuts and overlapping obstacles."""
        lines = []
        if self.failures:
            lines.append("geometry check FAILED: " + "; ".join(self.failures))
        else:
            worst = self.robot_at_steps
            tail = f" (closest {worst.clearance + 0.0:.3g} m, {worst.second!r} at step {worst.step})" if worst else ""
            lines.append(f"geometry check (shapely) passed: the robot clears every obstacle shape at every step{tail}")
        cut = self.deepest_cut
        if cut is not None and not self.continuous_safety:
            count = len(self.corner_cuts)
            where = f" at ({cut.point[0]:.2f}, {cut.point[1]:.2f})" if cut.point else ""
            lines.append(
                f"corner cut: the robot's straight motion between steps passes into an obstacle "
                f"{'once' if count == 1 else f'{count} times'}; deepest {cut.depth:.2f} m into {cut.second!r} "
                f"between steps {cut.step} and {cut.step + 1}{where} (the paper's model checks the steps only)")
            lines.append("  --continuous-safety (or continuous_safety = true in the scene) keeps the robot clear "
                         "along every step")
        elif self.robot_between_steps is not None and not self.failures:
            lines.append(f"between steps: no corner cut (closest {self.robot_between_steps.clearance:.3g} m)")
        new = self.new_obstacle_overlaps
        if new and not self.obstacle_contacts:
            deepest = max(new, key=lambda p: p.depth)
            lines.append(
                f"obstacles pushed into each other: {len(new)} pair{'s' if len(new) > 1 else ''} "
                f"(deepest {deepest.depth:.2f} m, {deepest.first!r} and {deepest.second!r} at step "
                f"{deepest.worst_step}); the paper's model lets obstacles pass through each other. "
                f"Set obstacle_contacts = true in the scene to forbid it."
            )
        return lines


# ---- shapes --------------------------------------------------------------------------------


def _square(half: float) -> np.ndarray:
    return _rectangle(half, half)


def _rectangle(hx: float, hy: float) -> np.ndarray:
    return np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]], float)


def obstacle_outline(obstacle: ObstacleSpec) -> np.ndarray:
    """The obstacle's shape as vertices ``(m, 2)`` relative to its position (polygon, rectangle or square)."""
    if obstacle.vertices is not None:
        return np.asarray(obstacle.vertices, float).reshape(-1, 2)
    if obstacle.half_extents is not None:
        return _rectangle(float(obstacle.half_extents[0]), float(obstacle.half_extents[1]))
    return _square(float(obstacle.radius))  # type: ignore[arg-type]  # validated: a square has its radius


def footprint_outline(scene: Scene) -> np.ndarray:
    """The robot's footprint, the square of ``robot.radius``, as vertices relative to its position."""
    return _square(float(scene.robot.radius))


def minkowski_difference(first: np.ndarray, second: np.ndarray) -> shapely.Geometry:
    """``first (+) (-second)``, the convex hull of the vertex differences: where ``b - a`` makes them overlap."""
    differences = (first[:, None, :] - second[None, :, :]).reshape(-1, 2)
    return shapely.convex_hull(shapely.multipoints(differences))


def signed_clearance(points: np.ndarray, region: shapely.Geometry) -> np.ndarray:
    """Signed distance of each point ``(..., 2)`` to a convex ``region``: outside positive, inside minus depth.

    ``region`` may be one geometry or an array broadcasting against the points.
    """
    points = np.asarray(points, float)
    geoms = shapely.points(points)
    distance = shapely.distance(geoms, region)
    boundary = shapely.boundary(region)
    depth = shapely.distance(geoms, boundary)
    has_area = shapely.area(region) > 0
    inside = (distance == 0) & has_area
    return np.where(inside, -depth, distance)


def _half_planes(region: shapely.Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals ``n`` and offsets ``b`` of a convex polygon: it is ``{x : n @ x <= b}``."""
    ring = np.asarray(shapely.get_coordinates(region.exterior), float)
    edges = np.diff(ring, axis=0)
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    keep = lengths > 0
    edges, starts, lengths = edges[keep], ring[:-1][keep], lengths[keep]
    twice_area = float(np.sum(starts[:, 0] * edges[:, 1] - starts[:, 1] * edges[:, 0]))
    normals = np.column_stack([edges[:, 1], -edges[:, 0]]) / lengths[:, None]  # outward for a CCW ring
    if twice_area < 0:
        normals = -normals
    return normals, np.einsum("ij,ij->i", normals, starts)


def _deepest_on_segment(start: np.ndarray, end: np.ndarray, normals: np.ndarray, offsets: np.ndarray) -> tuple[float, float]:
    """``max over t in [0, 1] of min_j (b_j - n_j . d(t))`` with ``d(t) = start + t (end - start)``, and its ``t``.

    The penetration depth of a point inside a convex polygon is its distance to
    the nearest edge line, so the deepest point of a straight motion is the top
    of a concave piecewise-linear function: it lies at an end or where two
    edge lines cross, and every such candidate is tried.
    """
    intercept = offsets - normals @ start          # g_j(t) = intercept_j - t * slope_j
    slope = normals @ (end - start)
    di = intercept[:, None] - intercept[None, :]
    ds = slope[:, None] - slope[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        crossings = di / ds
    crossings = crossings[np.isfinite(crossings) & (crossings > 0.0) & (crossings < 1.0)]
    candidates = np.concatenate([[0.0, 1.0], crossings])
    values = np.min(intercept[None, :] - candidates[:, None] * slope[None, :], axis=1)
    best = int(np.argmax(values))
    return float(values[best]), float(candidates[best])


def segment_clearance(starts: np.ndarray, ends: np.ndarray, region: shapely.Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Smallest signed clearance of points moving on straight segments ``starts -> ends`` to a convex ``region``.

    Returns the clearances and the ``t`` in ``[0, 1]`` where each is smallest
    (for an overlap, deepest); exact: shapely's segment distance when apart,
    the exact deepest penetration (:func:`_deepest_on_segment`) when not.
    """
    starts = np.asarray(starts, float).reshape(-1, 2)
    ends = np.asarray(ends, float).reshape(-1, 2)
    lines = shapely.linestrings(np.stack([starts, ends], axis=1))
    distance = shapely.distance(lines, region)
    clearance = distance.astype(float).copy()
    where = np.full(len(starts), np.nan)
    touching = np.flatnonzero(distance == 0)
    if len(touching) and shapely.area(region) > 0:
        normals, offsets = _half_planes(region)
        for index in touching:
            depth, t = _deepest_on_segment(starts[index], ends[index], normals, offsets)
            clearance[index] = -max(depth, 0.0)
            where[index] = t
    apart = np.flatnonzero(distance > 0)
    if len(apart):
        nearest = shapely.get_coordinates(shapely.shortest_line(lines[apart], region)).reshape(-1, 2, 2)[:, 0]
        span = ends[apart] - starts[apart]
        norm = np.einsum("ij,ij->i", span, span)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.einsum("ij,ij->i", nearest - starts[apart], span) / norm
        where[apart] = np.clip(np.nan_to_num(t, nan=0.0), 0.0, 1.0)
    return clearance, where


# ---- the check ------------------------------------------------------------------------------


def check_geometry(
    scene: Scene,
    result: Result,
    position_indices: Sequence[int] = (0, 1),
    tolerance: float = DEFAULT_TOLERANCE,
) -> GeometryReport:
    """Check ``result`` against the real shapes of ``scene``; see the module docstring.

    Parameters
    ----------
    scene : Scene
        The scene the result solves; its ``obstacle_contacts`` and
        ``continuous_safety`` keys decide what is required and what is reported.
    result : Result
        A result; one without a solution passes trivially.
    position_indices : sequence of int
        Columns of the robot state holding x and y (both built-in models: 0, 1).
    tolerance : float
        Overlap allowed before a required separation fails (the verifier's).

    Returns
    -------
    GeometryReport
    """
    report = GeometryReport(
        tolerance=tolerance,
        obstacle_contacts=bool(scene.obstacle_contacts),
        continuous_safety=bool(scene.continuous_safety),
    )
    if not result.has_solution or not scene.obstacles:
        return report
    robot_xy = np.asarray(result.robot, float)[:, list(position_indices)]
    obstacles_xy = result.obstacle_array(scene)[:, :, :2]
    if not (np.all(np.isfinite(robot_xy)) and np.all(np.isfinite(obstacles_xy))):
        report.ok = False
        report.failures.append("the trajectory holds non-finite values")
        return report
    outlines = [obstacle_outline(o) for o in scene.obstacles]
    _robot_checks(report, scene, robot_xy, obstacles_xy, outlines)
    _pair_checks(report, scene, obstacles_xy, outlines)
    report.ok = not report.failures
    return report


def _robot_checks(report: GeometryReport, scene: Scene, robot_xy: np.ndarray, obstacles_xy: np.ndarray,
                  outlines: list[np.ndarray]) -> None:
    """Robot footprint against every obstacle shape, at every step and along every step."""
    tol = report.tolerance
    footprint = footprint_outline(scene)
    worst_step: Clearance | None = None
    worst_segment: Clearance | None = None
    for i, obstacle in enumerate(scene.obstacles):
        region = minkowski_difference(outlines[i], footprint)  # where p - o puts the robot on the obstacle
        relative = robot_xy - obstacles_xy[i]
        at_steps = signed_clearance(relative, region)
        k = int(np.argmin(at_steps))
        if worst_step is None or at_steps[k] < worst_step.clearance:
            worst_step = Clearance(ROBOT, obstacle.name, k + 1, float(at_steps[k]), point=_point(robot_xy[k]))
        for hit in np.flatnonzero(at_steps < -tol):
            report.robot_overlaps.append(
                Clearance(ROBOT, obstacle.name, int(hit) + 1, float(at_steps[hit]), point=_point(robot_xy[hit])))
        if len(relative) < 2:
            continue
        along, where = segment_clearance(relative[:-1], relative[1:], region)
        k = int(np.argmin(along))
        if worst_segment is None or along[k] < worst_segment.clearance:
            worst_segment = _along(obstacle.name, robot_xy, k, float(along[k]), float(where[k]))
        for hit in np.flatnonzero(along < -tol):
            report.corner_cuts.append(_along(obstacle.name, robot_xy, int(hit), float(along[hit]), float(where[hit])))
    report.robot_at_steps, report.robot_between_steps = worst_step, worst_segment
    report.corner_cuts.sort(key=lambda c: c.clearance)
    if report.robot_overlaps:
        deepest = min(report.robot_overlaps, key=lambda c: c.clearance)
        report.failures.append(
            f"robot overlaps obstacle {deepest.second!r} at step {deepest.step} by {deepest.depth:.4g} m "
            f"({len(report.robot_overlaps)} overlap(s) at steps)")
    if report.continuous_safety and report.corner_cuts:
        cut = report.corner_cuts[0]
        report.failures.append(
            f"continuous_safety: between steps {cut.step} and {cut.step + 1} the robot passes {cut.depth:.4g} m "
            f"into obstacle {cut.second!r} ({len(report.corner_cuts)} cut(s))")


def _along(name: str, robot_xy: np.ndarray, k: int, clearance: float, t: float) -> Clearance:
    t = 0.0 if not np.isfinite(t) else t
    return Clearance(ROBOT, name, k + 1, clearance, t=t, point=_point(robot_xy[k] + t * (robot_xy[k + 1] - robot_xy[k])))


def _point(xy: np.ndarray) -> tuple[float, float]:
    return (float(xy[0]), float(xy[1]))


def _pair_checks(report: GeometryReport, scene: Scene, obstacles_xy: np.ndarray, outlines: list[np.ndarray]) -> None:
    """Every pair of obstacles that may meet, at every step: apart when contacts are on, reported when off."""
    obstacles = scene.obstacles
    pairs = [
        (i, j) for i in range(len(obstacles)) for j in range(i + 1, len(obstacles))
        if not (obstacles[i].is_fixed and obstacles[j].is_fixed) and not _same_group(obstacles[i], obstacles[j])
    ]
    report.pairs_checked = len(pairs)
    if not pairs:
        return
    first = np.array([p[0] for p in pairs])
    second = np.array([p[1] for p in pairs])
    # Pre-filter: a pair whose bounding boxes stay more than NEAR apart at every step cannot meet (not reported).
    extent = np.array([np.max(np.abs(o), axis=0) for o in outlines])  # half sizes of the bounding boxes
    gap = np.abs(obstacles_xy[second] - obstacles_xy[first]) - (extent[first] + extent[second])[:, None, :]
    near = np.min(np.max(gap, axis=2), axis=1) <= NEAR
    regions = np.empty(len(pairs), dtype=object)
    regions[near] = [minkowski_difference(outlines[i], outlines[j]) for i, j in zip(first[near], second[near])]
    clearances = np.full(obstacles_xy[first].shape[:2], np.inf)
    if near.any():
        relative = obstacles_xy[second[near]] - obstacles_xy[first[near]]  # (P, T, 2): o_j - o_i
        clearances[near] = signed_clearance(relative, regions[near][:, None])
    p, k = np.unravel_index(int(np.argmin(clearances)), clearances.shape)
    if np.isfinite(clearances[p, k]):
        report.obstacles_at_steps = Clearance(obstacles[first[p]].name, obstacles[second[p]].name, int(k) + 1,
                                              float(clearances[p, k]))
    tol = report.tolerance
    for p in np.flatnonzero(np.any(clearances < -tol, axis=1)):
        steps = np.flatnonzero(clearances[p] < -tol)
        worst = int(np.argmin(clearances[p]))
        report.obstacle_overlaps.append(PairOverlap(
            obstacles[first[p]].name, obstacles[second[p]].name, tuple(int(s) + 1 for s in steps),
            float(-clearances[p, worst]), worst + 1, bool(clearances[p, 0] < -tol)))
    report.obstacle_overlaps.sort(key=lambda o: -o.depth)
    if report.obstacle_contacts:
        _pair_segments(report, scene, obstacles_xy, first[near], second[near], regions[near])
        new = report.new_obstacle_overlaps
        if new:
            o = new[0]
            report.failures.append(
                f"obstacle_contacts: obstacles {o.first!r} and {o.second!r} overlap by {o.depth:.4g} m at step "
                f"{o.worst_step} ({len(new)} pair(s))")


def _pair_segments(report: GeometryReport, scene: Scene, obstacles_xy: np.ndarray, first: np.ndarray,
                   second: np.ndarray, regions: np.ndarray) -> None:
    """With contacts on: the pairs that come near, along every step (relative straight motion, as for the robot)."""
    obstacles = scene.obstacles
    if obstacles_xy.shape[1] < 2:
        return
    for i, j, region in zip(first, second, regions):
        relative = obstacles_xy[j] - obstacles_xy[i]
        along, where = segment_clearance(relative[:-1], relative[1:], region)
        k = int(np.argmin(along))
        worst = report.obstacles_between_steps
        if worst is None or along[k] < worst.clearance:
            report.obstacles_between_steps = Clearance(obstacles[i].name, obstacles[j].name, k + 1, float(along[k]),
                                                       t=float(where[k]))
        for hit in np.flatnonzero(along < -report.tolerance):
            report.obstacle_cuts.append(Clearance(obstacles[i].name, obstacles[j].name, int(hit) + 1,
                                                  float(along[hit]), t=float(where[hit])))
    report.obstacle_cuts.sort(key=lambda c: c.clearance)
    if report.continuous_safety and report.obstacle_cuts:
        cut = report.obstacle_cuts[0]
        report.failures.append(
            f"continuous_safety: between steps {cut.step} and {cut.step + 1} obstacles {cut.first!r} and "
            f"{cut.second!r} pass {cut.depth:.4g} m into each other ({len(report.obstacle_cuts)} cut(s))")


def _same_group(a: ObstacleSpec, b: ObstacleSpec) -> bool:
    return a.group is not None and a.group == b.group
