"""Planner backends: one module per backend (only :mod:`.milp` imports cvxpy)."""
