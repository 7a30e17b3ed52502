"""Dynamics plugins: the robot models and the obstacle model, one module (and entry point) each."""
