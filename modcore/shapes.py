"""Plane geometry of obstacle shapes: outlines, convexity and the Minkowski sums the separation is written on.

A body is a square (half-size ``r``), an axis-aligned rectangle
(half-extents ``hx, hy``) or a convex polygon (vertex offsets from its
position, counter-clockwise).  Two bodies are apart when the offset
``d = p_first - p_second`` of their positions lies outside the Minkowski sum
``second ⊕ (-first)``: a convex polygon whose edges give the sides of the
separation disjunction, ``n_j . d >= c_j`` for some edge ``j`` (``n_j`` its
unit outward normal, ``c_j = n_j . v`` for a vertex ``v`` on it).  The sums
are computed with shapely (a convex hull of the translated vertices).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import shapely

__all__ = [
    "AREA_TOLERANCE",
    "rectangle_outline",
    "signed_area",
    "is_strictly_convex",
    "minkowski_outline",
    "edge_sides",
    "separation_sides",
    "inside_depth",
    "bounding_half_size",
]

AREA_TOLERANCE = 1e-12
"""A polygon with ``|area|`` at or below this is degenerate."""

Outline = tuple[tuple[float, float], ...]


def rectangle_outline(hx: float, hy: float) -> Outline:
    """The four corners of the rectangle ``[-hx, hx] x [-hy, hy]``, counter-clockwise from the lower left."""
    return ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))


def signed_area(vertices: Sequence[Sequence[float]]) -> float:
    """The shoelace area: positive for a counter-clockwise polygon, negative for a clockwise one."""
    v = np.asarray(vertices, float)
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def is_strictly_convex(vertices: Sequence[Sequence[float]]) -> bool:
    """True for a counter-clockwise polygon whose every corner turns left (no repeated or collinear vertex)."""
    v = np.asarray(vertices, float)
    if len(v) < 3:
        return False
    edge = np.roll(v, -1, axis=0) - v
    turn = edge[:, 0] * np.roll(edge, -1, axis=0)[:, 1] - edge[:, 1] * np.roll(edge, -1, axis=0)[:, 0]
    scale = max(1.0, float(np.abs(v).max())) ** 2
    return bool(np.all(turn > 1e-12 * scale))


def minkowski_outline(first_half_extents: tuple[float, float], outline: Sequence[Sequence[float]]) -> np.ndarray:
    """The outline of ``outline ⊕ [-hx, hx] x [-hy, hy]``, counter-clockwise, shape ``(m, 2)``.

    The sum of a convex polygon and a rectangle is the convex hull of the
    polygon's vertices moved to the rectangle's four corners (shapely).
    """
    hx, hy = first_half_extents
    corners = np.array(rectangle_outline(hx, hy))
    points = (np.asarray(outline, float)[:, None, :] + corners[None, :, :]).reshape(-1, 2)
    hull = shapely.MultiPoint([tuple(p) for p in points]).convex_hull
    if not isinstance(hull, shapely.Polygon):
        raise ValueError("the Minkowski sum is degenerate (a point or a segment)")
    ring = shapely.geometry.polygon.orient(hull, 1.0).exterior.coords
    return np.asarray(ring, float)[:-1]


def edge_sides(outline: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit outward normals ``(m, 2)`` and offsets ``(m,)`` of a counter-clockwise convex outline's edges."""
    edge = np.roll(outline, -1, axis=0) - outline
    normal = np.stack([edge[:, 1], -edge[:, 0]], axis=1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    return normal, np.einsum("ij,ij->i", normal, outline)


def separation_sides(
    first_half_extents: tuple[float, float],
    second_half_extents: tuple[float, float] | None = None,
    second_outline: Sequence[Sequence[float]] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The sides ``n_j . (p_first - p_second) >= c_j`` that keep a rectangle (first) clear of a second body.

    Two rectangles give four axis sides, in the toolkit's order (right of,
    left of, above, below): normals ``(±1, 0), (0, ±1)``, offsets the summed
    half-extents, exactly as the paper's square separation.  A polygon
    gives one side per edge of the Minkowski sum (:func:`minkowski_outline`).

    Parameters
    ----------
    first_half_extents
        ``(hx, hy)`` of the first body (the robot's square: ``(r, r)``).
    second_half_extents
        ``(hx, hy)`` of the second body when it is a rectangle.
    second_outline
        Its vertex offsets when it is a polygon (counter-clockwise).

    Returns
    -------
    tuple
        Normals ``(m, 2)`` and offsets ``(m,)``.
    """
    if second_outline is None:
        assert second_half_extents is not None
        ex = first_half_extents[0] + second_half_extents[0]
        ey = first_half_extents[1] + second_half_extents[1]
        normals = np.array([(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)])
        return normals, np.array([ex, ex, ey, ey], float)
    return edge_sides(minkowski_outline(first_half_extents, second_outline))


def inside_depth(offset: Sequence[float], normals: np.ndarray, offsets: np.ndarray) -> float:
    """How deep ``offset`` lies inside the sum: ``min_j (c_j - n_j . d)`` (<= 0 when the bodies are apart)."""
    d = np.asarray(offset, float)
    return float(np.min(offsets - normals @ d))


def bounding_half_size(outline: Sequence[Sequence[float]]) -> float:
    """Half-size of the smallest square centred on the position that holds every vertex."""
    return float(max(max(abs(x), abs(y)) for x, y in outline)) if len(outline) else 0.0
