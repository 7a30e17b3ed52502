"""Broken value cuts: each is the ``value-cuts`` encoding with one fault that cuts off the optimum.

Each names in ``must_fail`` the check that must fail it; ``check_exact_on_reference``
on ``corridor_small`` (three obstacles that must each be pushed) catches both,
since SCIP reads the cut rows and the optimum no longer satisfies them.
"""

from __future__ import annotations

from modcore.scene import Scene
from modcore.value_cuts import SubBound, sub_scene

from modcore_plugins.encodings.value_cuts import ValueCutsEncoding


class ForgetsShareSplitEncoding(ValueCutsEncoding):
    """Solves every sub-problem with the whole robot cost (w = 1) but writes the row with the share w.

    ``w J_r + J_o^i >= v_i(1)`` is no valid row: ``v_i(1)`` pays the robot's
    whole path, which the row's left-hand side pays only a share of; summed
    over the groups it counts the robot once per obstacle.
    """

    name = "broken_value_cuts_no_share"
    description = "value cuts whose sub-problems keep the whole robot cost"
    must_fail = ("check_exact_on_reference",)

    def sub_problem_scene(self, scene: Scene, group: tuple[int, ...], share: float, keep_fixed: bool) -> Scene:
        return sub_scene(scene, group, 1.0, keep_fixed)


class IncumbentNotBoundEncoding(ValueCutsEncoding):
    """Uses each sub-solve's incumbent instead of its proven bound, here an incumbent 10 % above the optimum.

    An incumbent is an upper bound of the sub-problem; only the dual bound
    is below every solution.  Stopped early, SCIP's incumbent is often
    worse than the optimum: the mutant stands for that by taking
    ``1.1 * objective`` (deterministic, unlike a time limit).
    """

    name = "broken_value_cuts_incumbent"
    description = "value cuts from the sub-solves' incumbents"
    must_fail = ("check_exact_on_reference",)

    def proven_value(self, bound: SubBound) -> float | None:
        return None if bound.objective is None else 1.1 * bound.objective


__all__ = ["ForgetsShareSplitEncoding", "IncumbentNotBoundEncoding"]
