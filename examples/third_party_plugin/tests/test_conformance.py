"""The plugin's own conformance test: the whole modcore suite, one pytest test per check."""

from modcore.testing import parametrize_with_checks
from modcore_tight_bigm import TightBigMEncoding


@parametrize_with_checks([TightBigMEncoding])
def test_modcore_conformance(plugin, check):
    check(plugin)
