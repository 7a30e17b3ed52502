"""modcore-clearance: the square separation with a safety margin beyond r_robot + r_i."""

from modcore_clearance.encoding import ClearanceEncoding

__all__ = ["ClearanceEncoding"]
