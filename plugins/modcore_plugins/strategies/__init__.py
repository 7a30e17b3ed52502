"""Horizon strategies: ``sliced`` ones join windows, ``exact`` ones return the unsliced optimum."""
