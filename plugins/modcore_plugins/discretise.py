"""Moved to the core: :mod:`modcore.discretise` (the integer-grid rewrite of a model, solver-free).

This module only re-exports it so that ``modcore_plugins.discretise`` keeps
working for code written before the move; import :mod:`modcore.discretise`.
"""

from modcore.discretise import *  # noqa: F401,F403 - the old import path
from modcore.discretise import __all__  # noqa: F401
