"""modcore-tight-bigm: the paper's big-M encoding with one M per row and the impossible pruned."""

from modcore_tight_bigm.encoding import TightBigMEncoding

__all__ = ["TightBigMEncoding"]
