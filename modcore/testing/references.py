"""Reference problems of the conformance suite: named factories of a scene and its known optimum.

Each factory returns a :class:`ReferenceProblem` (the qpsolvers
``problems.py`` pattern): a small scene (a few obstacles, ``T <= 12``, so the
paper's big-M form is proved by SCIP in seconds) and its optimum -- the
objective ``J``, and which obstacles move.  No value here comes from the code
under test: each is established by hand or closed form, or by
:func:`modcore.testing.enumeration.enumerate_optimum` (side choices, one
convex Clarabel QP each, built apart from ``modcore.formulation``), and the
derivation is written in the factory's docstring.  The test
``tests/test_conformance_references.py`` recomputes every number.
:data:`ENCODING_PROBLEMS` are made to expose encoding bugs (obstacles of
mixed sizes out of every order, rows that need a large M, the last or a
middle step deciding); encodings are checked on them, backends are not.

Below them are the suite's scenes with no stored optimum: seeded random
scenes (:func:`random_scene`), a scene too hard to prove in seconds
(:func:`time_limit_scene`), a probe scene for dynamics models
(:func:`dynamics_probe_scene`) and the trivial solution
(:func:`stand_still_result`).

Weights are the paper's (``alpha_r = 0.5``, ``alpha_o = 100``, ``alpha_re =
10``), ``tau = 0.5`` s, so one step moves at most ``u_max tau`` per component.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from modcore.backend import Status
from modcore.result import Result
from modcore.scene import ObstacleSpec, RobotSpec, Scene

SINGLE = "single_integrator"
DOUBLE = "double_integrator"


@dataclass(frozen=True)
class ReferenceProblem:
    """A scene and its known optimum.

    Attributes
    ----------
    status
        ``"optimal"`` or ``"infeasible"``.
    objective
        The optimum ``J*`` (None when infeasible).
    moved
        Names of the obstacles the optimum displaces (by more than 1 mm).
    derivation
        How ``objective`` was obtained (the factory's docstring).
    """

    name: str
    scene: Scene
    status: str
    objective: float | None
    moved: frozenset[str]
    derivation: str

    @property
    def feasible(self) -> bool:
        """True when the problem has an optimum."""
        return self.status == "optimal"


def _problem(factory: Callable[..., ReferenceProblem], scene: Scene, status: str, objective: float | None,
             moved: tuple[str, ...] = ()) -> ReferenceProblem:
    return ReferenceProblem(scene.name, scene, status, objective, frozenset(moved), (factory.__doc__ or "").strip())


def _robot(
    model: str = SINGLE,
    goal: tuple[float, float] = (4.0, 0.0),
    y: float = 2.0,
    x: tuple[float, float] = (-1.0, 5.0),
    radius: float = 0.2,
    v_max: float | None = None,
) -> RobotSpec:
    """A robot at the origin with ``u_max = 1`` in the box ``x`` by ``[-y, y]``."""
    return RobotSpec(model, radius, (0.0, 0.0), goal, 1.0, bounds={"x": x, "y": (-y, y)}, v_max=v_max)


def free_path() -> ReferenceProblem:
    """No obstacle: the robot drives straight to the goal; nothing moves.  Closed form.

    ``T = 11`` (``N = T - 1 = 10`` steps), start ``s = (0, 0)``, goal
    ``g = (4, 0)``, ``D = |g - s| = 4``.  Theta never enters the goal term and
    starts at 0, so it stays 0.  For an end point ``p_T = s + a (g - s)`` the
    path term ``sum |p_{k+1} - p_k|^2`` is smallest with equal steps,
    ``a^2 D^2 / N`` (Cauchy-Schwarz), and any sideways part only adds to both
    terms, so

        J_r(a) = a^2 D^2 / N + alpha_re (1 - a)^2 D^2,

    minimised at ``a = alpha_re N / (alpha_re N + 1) = 100/101``, giving
    ``J_r = alpha_re D^2 / (1 + alpha_re N) = 160/101`` and

        J* = alpha_r J_r = 80/101 = 0.792079207920792.

    The steps, ``a D / N = 0.396 m``, need ``u = 0.792 <= u_max = 1``: the
    bound is not active.  The enumeration (one QP, no side to choose) gives the
    same value to 1e-13.
    """
    scene = Scene("free_path", 11, 0.5, _robot())
    return _problem(free_path, scene, "optimal", 80 / 101)


def one_obstacle() -> ReferenceProblem:
    """One movable obstacle on the straight line, in a corridor too narrow to pass it: it moves.

    Robot radius 0.2 in ``|y| <= 0.4``, obstacle A (radius 0.3, ``s_max = 1``)
    at ``(2, 0)``: ``R = 0.5``.  While ``|x - o_x| < 0.5`` the robot needs
    ``|y - o_y| >= 0.5``, i.e. ``|o_y| >= 0.1``; the band ``(1.5, 2.5)`` is 1 m
    wide and a step is at most 0.5 m, so the robot cannot step over it and A
    must move at least 0.1 (by hand).  Moving 0.1 evenly over the 6
    transitions before the robot arrives costs ``J_o = 0.1^2 / (6 tau) =
    0.00333``, as found.

    Enumeration (21 QPs): the robot is left of A up to step 6, above it at
    step 7 (at the corridor's edge ``y = 0.4``, A at ``y = -0.1``) and right
    of it from step 8; ``J_r = 1.7406574``, ``J_o = 0.0033354``,

        J* = 1.2038715156715512, moved: A.
    """
    scene = Scene("one_obstacle", 11, 0.5, _robot(y=0.4), (ObstacleSpec("A", (2.0, 0.0), 0.3, 1.0),))
    return _problem(one_obstacle, scene, "optimal", 1.2038715156715512, ("A",))


def fixed_obstacle(mirrored: bool = False) -> ReferenceProblem:
    """A fixed obstacle on the straight line that must be gone around; nothing moves.

    W (radius 0.5, ``s_max = 0``) at ``(2, 0.1)``, robot radius 0.2: ``R = 0.7``.
    W sits 0.1 above the line, so passing below is the shorter detour.
    Enumeration (17 QPs): left of W up to step 4, below it at steps 5-7
    (``y <= -0.6``), right of it after; ``J_r = 1.7619636``, ``J_o = 0``,

        J* = 0.8809818099981186, moved: none.

    ``mirrored=True`` puts W at ``(2, -0.1)``; the mirror image ``y -> -y`` of
    every feasible point is feasible at the same cost, so the optimum is the
    same and passes above (used to check that an encoding keeps every side).
    """
    y = -0.1 if mirrored else 0.1
    name = "fixed_obstacle_mirrored" if mirrored else "fixed_obstacle"
    scene = Scene(name, 11, 0.5, _robot(), (ObstacleSpec("W", (2.0, y), 0.5, 0.0),))
    return _problem(fixed_obstacle, scene, "optimal", 0.8809818099981186)


def fig2_small() -> ReferenceProblem:
    """A small Fig. 2 scene: two obstacles block the upper way, one the lower; C moves.

    Robot radius 0.15 from ``(0, 0)`` to ``(5, 0)`` in ``|y| <= 1.4``,
    ``T = 12``.  F (radius 0.55, fixed) at ``(2.5, 0)`` forces the robot above
    ``y >= 0.7`` or below ``y <= -0.7`` while ``|x - 2.5| < 0.7``.  The upper
    lane holds A at ``(2, 1.05)`` and B at ``(3, 1.05)``, the lower lane C at
    ``(2.5, -1.05)`` (radius 0.25, ``R = 0.4``): each lane is 0.05 too narrow
    (the robot needs ``y <= 0.65`` below A, ``y >= 1.45`` above it), so the
    upper way moves two obstacles by 0.05 and the lower way one (by hand).
    The robot's detours are about equally long, and two obstacles moved by
    0.05 cost about twice one, so the lower way wins.  Enumeration (69 QPs): the robot passes below F at steps
    6-8 and above C at step 7 while C moves 0.05 down; ``J_r = 2.4781247``,
    ``J_o = 0.00083352``,

        J* = 1.3224146992214116, moved: C.
    """
    robot = _robot(goal=(5.0, 0.0), y=1.4, x=(-0.5, 5.5), radius=0.15)
    obstacles = (
        ObstacleSpec("A", (2.0, 1.05), 0.25, 1.0),
        ObstacleSpec("B", (3.0, 1.05), 0.25, 1.0),
        ObstacleSpec("C", (2.5, -1.05), 0.25, 1.0),
        ObstacleSpec("F", (2.5, 0.0), 0.55, 0.0),
    )
    scene = Scene("fig2_small", 12, 0.5, robot, obstacles)
    return _problem(fig2_small, scene, "optimal", 1.3224146992214116, ("C",))


def corridor_small() -> ReferenceProblem:
    """A small Fig. 4(c) corridor: three one-way obstacles, all of which must move.

    Robot radius 0.15 in ``|y| <= 0.3`` from ``(0, 0)`` to ``(4.5, 0)``,
    ``T = 12``; A, B, C (radius 0.3, ``R = 0.45``) at ``x = 1.5, 2.5, 3.5``
    on the centre line move only vertically (``s_x = 0``): A and C only down,
    B only up.  The robot cannot leave the corridor, so each obstacle must get
    ``|y - o_y| >= 0.45`` with ``|y| <= 0.3``: at least 0.15 each (by hand),
    and the robot weaves (above A, below B, above C).  Enumeration (161 QPs):
    each obstacle moves exactly 0.15; ``J_r = 2.3728906``, ``J_o = 0.0204286``,

        J* = 3.2293027307007094, moved: A, B, C.
    """
    robot = _robot(goal=(4.5, 0.0), y=0.3, x=(-0.5, 5.0), radius=0.15)
    one_way = ((-1.0, 0.0), (0.0, 1.0), (-1.0, 0.0))
    obstacles = tuple(
        ObstacleSpec(name, (1.5 + i, 0.0), 0.3, 1.0, s_bounds={"x": (0.0, 0.0), "y": one_way[i]})
        for i, name in enumerate("ABC")
    )
    scene = Scene("corridor_small", 12, 0.5, robot, obstacles)
    return _problem(corridor_small, scene, "optimal", 3.2293027307007094, ("A", "B", "C"))


def double_integrator() -> ReferenceProblem:
    """The double integrator in a narrow corridor with one movable obstacle on its way.

    Robot (``double_integrator``, radius 0.2, ``|a| <= 1``, ``|v| <= 1``) from
    rest at ``(0, 0)`` to ``(3, 0)`` in ``|y| <= 0.4``, ``T = 12``; A (radius
    0.3, ``R = 0.5``) at ``(1.5, 0.05)``.  As in :func:`one_obstacle` the
    band ``|x - 1.5| < 0.5`` cannot be stepped over, so A must leave
    ``|o_y| < 0.1``: it moves up by 0.05 (by hand) and the robot passes below.
    Enumeration (29 QPs): left of A to step 6, below it at steps 7-8, right
    from step 9; ``J_r = 0.9283205``, ``J_o = 0.00083412``,

        J* = 0.5475723642472303, moved: A.
    """
    robot = _robot(DOUBLE, goal=(3.0, 0.0), y=0.4, x=(-0.5, 3.5), v_max=1.0)
    scene = Scene("double_integrator", 12, 0.5, robot, (ObstacleSpec("A", (1.5, 0.05), 0.3, 1.0),))
    return _problem(double_integrator, scene, "optimal", 0.5475723642472303, ("A",))


def infeasible_walled_goal() -> ReferenceProblem:
    """The goal behind a fixed wall the robot cannot stop before: no solution.  By hand.

    The goal is soft, and a robot that may stand still always has a solution,
    so infeasibility needs motion it cannot undo: the double integrator starts
    at ``(0, 0)`` already moving at ``v_x = 1`` with ``|a| <= 0.5``, hard
    bounds ``|y| <= 1``, and a fixed wall W (radius 1.0, robot 0.1: ``R =
    1.1``) at ``(1.4, 0)`` between it and the goal ``(3.5, 0)``.  At step 2,
    ``x_2 = tau v_1 + tau^2/2 a_x`` lies in ``[0.4375, 0.5625]``, inside W's
    band ``[0.3, 2.5]``, and ``|y_2| <= 1 < 1.1``: no side of W is free at
    step 2, whatever the controls.  The enumeration agrees (5 QPs, all four
    sides of W at step 2 infeasible).
    """
    robot = RobotSpec(DOUBLE, 0.1, (0.0, 0.0), (3.5, 0.0), 0.5, bounds={"x": (-1.0, 4.0), "y": (-1.0, 1.0)},
                      start_state=(0.0, 0.0, 1.0, 0.0))
    scene = Scene("infeasible_walled_goal", 8, 0.5, robot, (ObstacleSpec("W", (1.4, 0.0), 1.0, 0.0),))
    return _problem(infeasible_walled_goal, scene, "infeasible", None)


def fixed_obstacle_mirrored() -> ReferenceProblem:
    """:func:`fixed_obstacle` mirrored (W at ``(2, -0.1)``): same optimum, passing above."""
    return fixed_obstacle(mirrored=True)


# ---- problems made to expose encoding bugs ------------------------------------
def mixed_sizes() -> ReferenceProblem:
    """Three one-way obstacles of three sizes, listed neither by name nor along the way: all must move.

    The :func:`corridor_small` corridor (robot radius 0.15 in ``|y| <= 0.3``
    from ``(0, 0)`` to ``(4.5, 0)``, ``T = 12``) with obstacles that move only
    vertically, given in the scene in the order ``Zed``, ``b``, ``A``:

    ========  ===========  ======  =============  ============
    obstacle  centre       radius  ``R``          may move
    ========  ===========  ======  =============  ============
    Zed       (3.5, 0)     0.25    0.40           down
    b         (1.5, 0)     0.35    0.50           down
    A         (2.5, 0)     0.30    0.45           up
    ========  ===========  ======  =============  ============

    Sorted by name the order is ``A, Zed, b`` (``A, b, Zed`` ignoring case)
    and along the way ``b, A, Zed``: all three differ from the scene's.  The
    robot cannot leave the corridor, so each obstacle must get ``|y - o_y| >=
    R`` with ``|y| <= 0.3``: it moves by at least ``R - 0.3``, i.e. 0.2 (b),
    0.15 (A), 0.1 (Zed) (by hand), and the cost of each depends on its own
    ``R``.  An encoding that gives one obstacle another's size (the first
    one's, or the sizes in name order, or in the order along the way)
    changes at least one of these displacements.  Enumeration (117 QPs): each
    obstacle moves its minimum (to 0.1 mm); ``J_r = 2.3963473``, ``J_o =
    0.0246508``,

        J* = 3.66325331008899, moved: Zed, b, A.
    """
    robot = _robot(goal=(4.5, 0.0), y=0.3, x=(-0.5, 5.0), radius=0.15)
    spec = (("Zed", 3.5, 0.25, (-1.0, 0.0)), ("b", 1.5, 0.35, (-1.0, 0.0)), ("A", 2.5, 0.3, (0.0, 1.0)))
    obstacles = tuple(ObstacleSpec(name, (x, 0.0), radius, 1.0, s_bounds={"x": (0.0, 0.0), "y": one_way})
                      for name, x, radius, one_way in spec)
    scene = Scene("mixed_sizes", 12, 0.5, robot, obstacles)
    return _problem(mixed_sizes, scene, "optimal", 3.66325331008899, ("Zed", "b", "A"))


def large_m() -> ReferenceProblem:
    """A fast robot runs 15 m away from a fixed obstacle behind it: rows that need ``M > 15`` m.  Closed form.

    Robot radius 0.2, ``u_max = 10`` (5 m per step), from ``(0, 0)`` to
    ``(15, 0)`` in the box ``[-5, 20] x [-2, 2]``, ``T = 6``; F (radius 0.3,
    fixed, ``R = 0.5``) at ``(-3, 0)`` behind it.  F is never in the way
    (the robot only moves right), so the optimum is the free path of
    :func:`free_path` with ``D = 15``, ``N = 5``:

        J* = alpha_r alpha_re D^2 / (1 + alpha_re N) = 1125/51 = 22.058823529411764,

    end point ``a D`` with ``a = 50/51``, steps of 2.94 m (``u = 5.9 <=
    10``).  But from step 2 on the robot's reachable box (``x`` in ``[-5,
    5 (k - 1)]`` at step ``k``) contains F's square, so every encoding keeps F's rows there, and
    with the robot right of F the rows of the three relaxed sides must be
    freed: the left side's ``-(x_k - o_x) + M >= R`` needs ``M >= R + x_k -
    o_x = 3.5 + x_k``, which is 15.26 at step 5 and 18.21 at step 6.  An M
    capped at 15 forces ``x_k <= 11.5`` there and a higher ``J``.
    Enumeration: 1 QP (the free path is separated), the same value.
    """
    robot = RobotSpec(SINGLE, 0.2, (0.0, 0.0), (15.0, 0.0), 10.0, bounds={"x": (-5.0, 20.0), "y": (-2.0, 2.0)})
    scene = Scene("large_m", 6, 0.5, robot, (ObstacleSpec("F", (-3.0, 0.0), 0.3, 0.0),))
    return _problem(large_m, scene, "optimal", 1125 / 51)


def last_step() -> ReferenceProblem:
    """The goal lies inside a movable obstacle's square: only the last step's separation binds.

    The :func:`free_path` scene (``T = 11``, ``(0, 0)`` to ``(4, 0)``, robot
    radius 0.2) with G (radius 0.3, ``s_max = 1``, ``R = 0.5``) at ``(4.2, 0)``:
    the goal is 0.2 from G's centre, inside its square.  Without G the free
    path (steps of 0.396 m) ends at ``x = 3.96`` and is at ``x <= 3.564``,
    left of G's square (``x <= 3.7``), before the last step, so G matters at
    step 11 alone: the robot stops short (at
    ``x <= o_x - 0.5``) or pushes G, and the cheapest mix does a little of
    both.  An encoding that leaves the last step out reaches the free path's
    80/101 instead (by hand).  Enumeration (5 QPs): left of G at step 11 only,
    robot at ``x = 3.752``, G pushed 0.0525 to the right; ``J_r = 2.0207091``,
    ``J_o = 0.00055115``,

        J* = 1.0654690619345075, moved: G.
    """
    scene = Scene("last_step", 11, 0.5, _robot(), (ObstacleSpec("G", (4.2, 0.0), 0.3, 1.0),))
    return _problem(last_step, scene, "optimal", 1.0654690619345075, ("G",))


def middle_step() -> ReferenceProblem:
    """A thin movable obstacle that one step, in the middle, must pass: that step decides the optimum.

    Robot radius 0.1 in ``|y| <= 0.25`` from ``(0, 0)`` to ``(4, 0)``, ``T =
    11``; M (radius 0.2, ``s_max = 1``, ``R = 0.3``) at ``(2, 0.02)``.  Its band
    ``|x - 2| < 0.3`` is 0.6 m wide and a step moves at most 0.5 m, so at
    least one step lies in it, where the robot needs ``|y - o_y| >= 0.3``
    with ``|y| <= 0.25``: M must move up by 0.03 (the robot passes below) or
    down by 0.07 (by hand).  The free path's steps are 0.396 m and only step
    6 (``x = 1.98``) is in the band, so step 6 decides: an encoding that
    leaves it out (or separates the robot at step 6 from M at another step)
    gets another optimum.  Enumeration (13 QPs): the robot keeps the free
    path's ``x`` and dips to ``y = -0.25`` at step 6, below M, which moves up
    0.03 over the first five transitions; ``J_r = 1.6089133``, ``J_o =
    0.00036``,

        J* = 0.8404566630568411, moved: M.
    """
    robot = _robot(goal=(4.0, 0.0), y=0.25, radius=0.1)
    scene = Scene("middle_step", 11, 0.5, robot, (ObstacleSpec("M", (2.0, 0.02), 0.2, 1.0),))
    return _problem(middle_step, scene, "optimal", 0.8404566630568411, ("M",))


# ---- shapes, contacts, rigid groups and continuous safety (docs/scene-format.md) -----------
def rectangle_wall() -> ReferenceProblem:
    """A thin fixed wall (a rectangle) across the way: the robot goes round its lower end; nothing moves.

    The :func:`free_path` scene (robot radius 0.2, ``(0, 0)`` to ``(4, 0)``,
    ``T = 11``) with W (``half_extents = [0.1, 0.6]``, fixed) at ``(2, 0.35)``:
    W covers ``x`` in ``[1.9, 2.1]``, ``y`` in ``[-0.25, 0.95]``.  With the
    robot's square its sides are ``|x - 2| >= 0.3`` or ``y - 0.35 >= 0.8``
    or ``0.35 - y >= 0.8``.  Only the free path's step 6 (``x = 1.98``) lies
    in the band ``|x - 2| < 0.3`` and a step (0.396 m) cannot jump the band
    (0.6 m), so the robot is below ``y = -0.45`` there (by hand).
    Enumeration (13 QPs): below W at step 6 only (``y = -0.45``), the free
    path's ``x``; ``J_r = 1.6643643``, ``J_o = 0``,

        J* = 0.8321821552722213, moved: none.

    W as the square of ``max(hx, hy) = 0.6`` widens the band to
    ``|x - 2| < 0.8`` (J = 0.8422658), as the square of ``min = 0.1`` puts
    the line ``y = 0`` clear of it (the free path, J = 80/101): an encoding
    that makes either square of the rectangle misses ``J*``.
    """
    scene = Scene("rectangle_wall", 11, 0.5, _robot(),
                  (ObstacleSpec("W", (2.0, 0.35), None, 0.0, half_extents=(0.1, 0.6)),))
    return _problem(rectangle_wall, scene, "optimal", 0.8321821552722213)


def polygon_diamond() -> ReferenceProblem:
    """A fixed diamond (a convex polygon) on the way: the robot passes under its lowest corner; nothing moves.

    The :func:`fixed_obstacle` scene with W replaced by D, the diamond of
    vertices ``(±0.5, 0), (0, ±0.5)`` about ``(2, 0.1)``, fixed; its bounding
    square is W's, so an encoding that takes the polygon as its box gets
    :func:`fixed_obstacle`'s ``0.8809818``.  D ⊕ the robot's square (0.2) is
    an octagon with a bottom edge ``y = 0.1 - 0.5 - 0.2 = -0.6`` over
    ``x`` in ``[1.8, 2.2]`` and slanted edges ``|x - 2| + |y - 0.1| >= 0.7``
    beside it (by hand).  Enumeration (25 QPs, 8 sides): only step 6
    (``x = 1.98``) is inside, on the bottom edge (``y = -0.6``); ``J_r =
    1.7267467``, ``J_o = 0``,

        J* = 0.8633733306218119, moved: none.
    """
    diamond = ((0.5, 0.0), (0.0, 0.5), (-0.5, 0.0), (0.0, -0.5))
    scene = Scene("polygon_diamond", 11, 0.5, _robot(), (ObstacleSpec("D", (2.0, 0.1), None, 0.0, vertices=diamond),))
    return _problem(polygon_diamond, scene, "optimal", 0.8633733306218119)


def _contacts_robot() -> RobotSpec:
    return _robot(y=0.3, radius=0.15)


def contacts_push() -> ReferenceProblem:
    """A pushed box may not pass through the fixed one below it (``obstacle_contacts``): it is pushed up instead.

    Robot radius 0.15 in ``|y| <= 0.3`` from ``(0, 0)`` to ``(4, 0)``,
    ``T = 11``; A (``half_extents = [0.3, 0.3]``, ``s_max = 1``) at
    ``(2, 0)``, B (``[0.3, 0.1]``, fixed) at ``(2, -0.5)``, 0.1 below A.  To
    pass A the robot needs ``|y - o_y| >= 0.45`` with ``|y| <= 0.3``: A moves
    down by 0.15 (the robot above) or up (the robot below).  Without
    contacts the cheaper way moves A down 0.15, into B (J = 1.5970255).
    With them A stops 0.1 lower at the latest (touching B), so it goes up,
    and the robot below it must keep ``y >= -0.25`` over B: A moves up 0.2
    (by hand).  Enumeration (97 QPs): A at ``y = 0.2``, the robot at ``y =
    -0.25`` at step 7 (``x = 2.03``), touching both; ``J_r = 1.6824009``,
    ``J_o = 0.0133351``,

        J* = 2.174713478279102, moved: A.
    """
    obstacles = (ObstacleSpec("A", (2.0, 0.0), None, 1.0, half_extents=(0.3, 0.3)),
                 ObstacleSpec("B", (2.0, -0.5), None, 0.0, half_extents=(0.3, 0.1)))
    scene = Scene("contacts_push", 11, 0.5, _contacts_robot(), obstacles, obstacle_contacts=True)
    return _problem(contacts_push, scene, "optimal", 2.174713478279102, ("A",))


def contacts_group() -> ReferenceProblem:
    """:func:`contacts_push` with A made of two halves in one rigid ``group``: they move as one.

    A1 and A2 (``half_extents = [0.15, 0.3]``, touching at ``x = 2``) at
    ``(1.85, 0)`` and ``(2.15, 0)`` form A; they share ``group = "A"``, so
    they get the same velocity at every step and no contact rows between
    them.  The optimum is :func:`contacts_push`'s motion with both halves
    paying for it (each weight 1: ``J_o`` doubles).  Enumeration (209 QPs):
    both up 0.2, the robot below at step 7; ``J_r = 1.6827598``, ``J_o =
    0.0266676``,

        J* = 3.5081368725552835, moved: A1, A2.

    Without the group the halves part (A2 is pushed right and up less) and
    J = 3.1631986: a model that ignores groups misses ``J*``.
    """
    obstacles = (ObstacleSpec("A1", (1.85, 0.0), None, 1.0, half_extents=(0.15, 0.3), group="A"),
                 ObstacleSpec("A2", (2.15, 0.0), None, 1.0, half_extents=(0.15, 0.3), group="A"),
                 ObstacleSpec("B", (2.0, -0.5), None, 0.0, half_extents=(0.3, 0.1)))
    scene = Scene("contacts_group", 11, 0.5, _contacts_robot(), obstacles, obstacle_contacts=True)
    return _problem(contacts_group, scene, "optimal", 3.5081368725552835, ("A1", "A2"))


def continuous_corner() -> ReferenceProblem:
    """:func:`fixed_obstacle` with ``continuous_safety``: the robot may not cut W's corners between steps.

    :func:`fixed_obstacle`'s optimum is below W only at steps 5-7 and cuts
    its lower corners on the steps into and out of that run.  With the
    same side held at both ends of every step (the segment between two
    steps then clears W), the robot must be below ``y = -0.6`` from the
    step before it enters W's band ``|x - 2| < 0.7`` to the one after it
    leaves.  Enumeration with a side per transition (21 QPs): below W from
    step 4 to step 8; ``J_r = 1.8202877``, ``J_o = 0``,

        J* = 0.9101438720353485, moved: none

    (the step-only optimum is 0.8809818).
    """
    scene = Scene("continuous_corner", 11, 0.5, _robot(), (ObstacleSpec("W", (2.0, 0.1), 0.5, 0.0),),
                  continuous_safety=True)
    return _problem(continuous_corner, scene, "optimal", 0.9101438720353485)


REFERENCE_PROBLEMS: dict[str, Callable[[], ReferenceProblem]] = {
    "free_path": free_path,
    "one_obstacle": one_obstacle,
    "fixed_obstacle": fixed_obstacle,
    "fig2_small": fig2_small,
    "corridor_small": corridor_small,
    "double_integrator": double_integrator,
    "infeasible_walled_goal": infeasible_walled_goal,
}
"""The reference problems every backend must solve, by name."""

ONE_OBSTACLE_PROBLEMS: dict[str, Callable[[], ReferenceProblem]] = {
    "one_obstacle": one_obstacle,
    "fixed_obstacle": fixed_obstacle,
    "fixed_obstacle_mirrored": fixed_obstacle_mirrored,
    "double_integrator": double_integrator,
}
"""One-obstacle problems whose optima use every side (left, right, above, below): the encoding cases."""

ENCODING_PROBLEMS: dict[str, Callable[[], ReferenceProblem]] = {
    "mixed_sizes": mixed_sizes,
    "large_m": large_m,
    "last_step": last_step,
    "middle_step": middle_step,
}
"""Problems made to expose encoding bugs: sizes paired wrongly, M capped, the last or a middle step left out."""


SHAPE_PROBLEMS: dict[str, Callable[[], ReferenceProblem]] = {
    "rectangle_wall": rectangle_wall,
    "polygon_diamond": polygon_diamond,
}
"""Problems with a rectangle and a polygon: an encoding that takes the shape must find the optimum."""

CONTACT_PROBLEMS: dict[str, Callable[[], ReferenceProblem]] = {
    "contacts_push": contacts_push,
}
"""Problems with ``obstacle_contacts``: an encoding that takes contacts must find the optimum."""

GROUP_PROBLEMS: dict[str, Callable[[], ReferenceProblem]] = {
    "contacts_group": contacts_group,
}
"""Problems with a rigid group: the model's (``modcore.formulation``'s rows, not an encoding's), so solved by the
model's own tests (``tests/test_contacts.py``) rather than per encoding."""

CONTINUOUS_PROBLEMS: dict[str, Callable[[], ReferenceProblem]] = {
    "continuous_corner": continuous_corner,
}
"""Problems with ``continuous_safety``: every encoding (the planner adds the segment-safe rows) finds the optimum."""

_ALL_PROBLEMS = (REFERENCE_PROBLEMS, ONE_OBSTACLE_PROBLEMS, ENCODING_PROBLEMS, SHAPE_PROBLEMS, CONTACT_PROBLEMS,
                 GROUP_PROBLEMS, CONTINUOUS_PROBLEMS)


def reference_problem(name: str) -> ReferenceProblem:
    """The reference problem ``name``; KeyError naming the known ones otherwise."""
    factory = next((table[name] for table in _ALL_PROBLEMS if name in table), None)
    if factory is None:
        known = ", ".join(sorted({name for table in _ALL_PROBLEMS for name in table}))
        raise KeyError(f"no reference problem {name!r}; known: {known}")
    return factory()


def feasible_reference_names() -> list[str]:
    """Names of the reference problems that have an optimum."""
    return [name for name, factory in REFERENCE_PROBLEMS.items() if factory().feasible]


# ---- scenes with no stored optimum ---------------------------------------------
RANDOM_SEEDS = (11, 12, 13, 14, 15, 16)
"""Seeds of the random scenes every encoding is checked on (fixed: the suite is reproducible)."""


def random_scene(seed: int, n_obstacles: int | None = None, horizon: int | None = None) -> Scene:
    """A small random single-integrator scene: 1-3 obstacles near the straight line, ``T`` in 6-9.

    Obstacles are placed between start and goal, at most 0.6 m off the line,
    with random radii and speed limits (some fixed, some one-way), never over
    the start.  The robot is boxed so that the big-M of any encoding is finite.
    """
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 4)) if n_obstacles is None else n_obstacles
    T = int(rng.integers(6, 10)) if horizon is None else horizon
    length = 0.45 * (T - 1)
    robot = RobotSpec(
        "single_integrator",
        float(rng.uniform(0.1, 0.25)),
        (0.0, 0.0),
        (length, float(rng.uniform(-0.3, 0.3))),
        1.0,
        bounds={"x": (-0.5, length + 0.5), "y": (-1.2, 1.2)},
    )
    obstacles = []
    for i in range(n):
        radius = float(rng.uniform(0.15, 0.35))
        x = float(rng.uniform(robot.radius + radius + 0.3, length))
        y = float(rng.uniform(-0.6, 0.6))
        s_max = float(rng.choice([0.0, 0.5, 1.0]))
        s_bounds = {"x": (0.0, 0.0)} if rng.random() < 0.3 else {}
        obstacles.append(ObstacleSpec(f"O{i}", (x, y), radius, s_max, s_bounds=s_bounds))
    return Scene(f"random_{seed}", T, 0.5, robot, tuple(obstacles))


def time_limit_scene() -> Scene:
    """Seven movable obstacles across the way, ``T = 20`` (560 binaries in the paper's form).

    Not a reference problem: its optimum is unknown.  SCIP 10 with the big-M
    encoding had not proved it after 30 s on a 2-core machine (gap 7 %), so a
    solve with a limit of a second or two is really stopped by the limit; and
    with no warm start its incumbent after 1 s (J of about 1900) was worse
    than standing still (J = 180, see :func:`stand_still_result`).
    """
    robot = RobotSpec("single_integrator", 0.2, (0.0, 0.0), (6.0, 0.0), 1.0,
                      bounds={"x": (-0.5, 6.5), "y": (-1.5, 1.5)})
    spots = ((1.5, 0.6), (1.5, -0.6), (3.0, 0.0), (4.5, 0.6), (4.5, -0.6), (3.0, 1.2), (3.0, -1.2))
    obstacles = tuple(ObstacleSpec(f"O{i}", spot, 0.35, 1.0) for i, spot in enumerate(spots))
    return Scene("time_limit", 20, 0.5, robot, obstacles)


def stand_still_objective(scene: Scene) -> float:
    """``J`` of standing still at the start: only the goal term, ``alpha_r alpha_re |g - s|^2``."""
    w = scene.weights
    gap = np.subtract(scene.robot.goal, scene.robot.start)
    return float(w.alpha_r * w.alpha_re * gap @ gap)


def stand_still_result(scene: Scene, state_dim: int = 3, control_dim: int = 3) -> Result:
    """The solution in which nothing moves: feasible whenever the robot starts at rest."""
    T = scene.horizon
    robot = np.zeros((T, state_dim))
    robot[:, :2] = scene.robot.start
    obstacles = {o.name: np.tile(np.asarray(o.start_state, float), (T, 1)) for o in scene.obstacles}
    return Result(scene.name, Status.FEASIBLE, "", "", {}, scene.tau, 0.0, robot=robot,
                  controls=np.zeros((T - 1, control_dim)), obstacles=obstacles, robot_model=scene.robot.model)


def dynamics_probe_scene(model: str) -> Scene:
    """A short scene for robot model ``model``: a boxed corridor whose one obstacle must move, every bound active.

    The robot (radius 0.2, ``|u| <= 1``, ``|v| <= 0.6`` where the model has a
    velocity) drives from ``(0, 0)`` towards ``(6, 0)`` in ``|y| <= 0.4``, a
    goal too far for the 4 s horizon, so the optimum saturates the controls
    (single integrator: ``ux = 1`` at every step) or the velocity (double
    integrator: ``vx = 0.6`` from step 3 on, ``ax = 1`` at the start), and
    passes the obstacle at ``y = -0.4``, on the position box.  The obstacle
    (radius 0.3) at ``(1.25, -0.05)`` may only move up (``s_bounds.y = [0,
    0.6]``): it moves up by 0.15 where moving down by 0.05 (the robot
    passing above) would be cheaper.  A model that widens or ignores any of
    these bounds gets a different optimum that leaves the scene's bounds.
    """
    robot = RobotSpec(model, 0.2, (0.0, 0.0), (6.0, 0.0), 1.0, bounds={"x": (-0.5, 5.0), "y": (-0.4, 0.4)}, v_max=0.6)
    obstacle = ObstacleSpec("P", (1.25, -0.05), 0.3, 0.6, s_bounds={"x": (-0.2, 0.2), "y": (0.0, 0.6)},
                            bounds={"x": (1.0, 1.5), "y": (-0.1, 1.0)})
    return Scene(f"dynamics_probe_{model}", 9, 0.5, robot, (obstacle,))
