"""The plugin's own conformance test: the whole modcore suite, one pytest test per check (margin 0, the default)."""

from modcore.testing import parametrize_with_checks
from modcore_clearance import ClearanceEncoding


@parametrize_with_checks([ClearanceEncoding])
def test_modcore_conformance(plugin, check):
    check(plugin)

