"""The small LPs (planner.check.lp) end: a simplex that cycles is stopped and says so.

The LP below is the box relaxation ``box_excluded`` built for hand 107 of test_proofs' family
(two contacts of one finger with the same normal: two equal columns, rows scaled by a residual
bound of 3e-6). HiGHS's dual simplex cycled on it for ever (700,000 iterations in 5 s) and the
CI run never ended.
"""

from __future__ import annotations

import math
import time

import numpy as np

from planner.check.lp import LpResult, linprog_highs

A = np.array([
    [-317424.3107001879, 10801.82588246131, -317424.3107001872, 10801.825882482999],
    [-10801.82588246131, -317424.3107001879, -10801.825882482999, -317424.3107001872],
    [-2.2038485515019537e-12, -317638.7289405263, 0.0, -317638.7289405263],
    [317424.3107001879, -10801.82588246131, 317424.3107001872, -10801.825882482999],
    [10801.82588246131, 317424.3107001879, 10801.825882482999, 317424.3107001872],
    [2.2038485515019537e-12, 317638.7289405263, 0.0, 317638.7289405263],
    [-1.0, 1.0, 0.0, 0.0], [-1.0, -1.0, 0.0, 0.0], [0.0, 0.0, -1.0, 1.0], [0.0, 0.0, -1.0, -1.0]])
B = np.array([-241477.97699066764, 164887.63454567507, 387765.1983849665, 241479.97699066764,
              -164885.63454567507, -387763.1983849665, 0.0, 0.0, 0.0, 0.0])


def _solve(beta_bound: float | None) -> LpResult:
    bounds = [(0.0, 1.0), (-math.inf if beta_bound is None else -beta_bound, beta_bound)] * 2
    return linprog_highs(np.zeros(4), a_ub=A, b_ub=B, bounds=bounds)


def test_a_cycling_simplex_is_stopped_and_is_no_proof():
    t = time.process_time()
    res = _solve(None)
    assert res.status in (2, 4)  # stopped by the iteration cap (4), or solved if HiGHS learns
    assert time.process_time() - t < 30  # was: never


def test_the_box_relaxation_states_the_tangential_bounds_and_is_decided():
    """|beta| <= mu alpha <= mu (mu = 1 here): stated as bounds, the same LP is decided."""
    assert _solve(1.0).status == 2
