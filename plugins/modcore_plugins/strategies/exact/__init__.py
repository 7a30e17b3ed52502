"""Exact strategies: they return the unsliced problem's optimum for every number of slices (given the time)."""
