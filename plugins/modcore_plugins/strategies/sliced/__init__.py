"""Sliced strategies: the horizon is solved in windows that are joined (an upper bound of J*)."""
