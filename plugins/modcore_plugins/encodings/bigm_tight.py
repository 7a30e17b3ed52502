"""Big-M with the smallest valid M per obstacle, step and side (``bigm-tight``).

The model's bounds on the positions are per-step reachable boxes (the
scene's boxes intersected with what the dynamics can reach, see
``modcore.formulation.reachable_boxes``).  For side ``j`` of obstacle ``i`` at
step ``k``, ``s = ±(p_a - o_a)`` ranges over ``[s_min, s_max]`` on those
boxes, so

- the side's row ``s + M xi >= R`` needs only ``M = R - s_min``;
- if ``s_min >= R`` the side always holds: the pair is always separated and
  gets no binary and no row at all;
- if ``s_max < R`` the side can never hold and is dropped;
- of the ``c`` sides left, at least one holds: ``sum xi <= c - 1`` (with
  ``c = 1`` the side's row is plain, without a binary).

It encodes the same problem as ``bigm`` (it only removes what no feasible
point can use) with fewer binaries and tighter rows.  The whole form is the
toolkit's :func:`modcore.encodings.add_tight_big_m`, which other encodings
use for the pairs they leave to it.
"""

from __future__ import annotations

from modcore.encoding import CollisionContext, CollisionEncoding, EncodingReport
from modcore.encodings import add_tight_big_m, side_reach
from modcore.model import MIQPModel
from modcore.plugin import hookimpl


class TightBigMEncoding(CollisionEncoding):
    """The paper's big-M form with per-row M from the reachable boxes and impossible pairs/sides removed."""

    name = "bigm-tight"
    description = "big-M with the smallest valid M per obstacle, step and side; never-close pairs dropped"
    shapes = frozenset({"square", "rectangle", "polygon"})
    contacts = True

    def encode(self, model: MIQPModel, context: CollisionContext) -> EncodingReport:
        return add_tight_big_m(model, context, side_reach(model, context), "tight")


@hookimpl
def modcore_register_encodings(registry) -> None:  # type: ignore[no-untyped-def]
    """Register the tight big-M encoding."""
    registry.add_encoding(TightBigMEncoding)
