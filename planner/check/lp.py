"""Small dense LPs straight through highspy: what scipy's ``linprog(method="highs")`` does, with
about a third of its per-call overhead (its option checking costs more than these solves).

The result mimics :class:`scipy.optimize.OptimizeResult` where the planner reads it: ``status``
0 (optimal), 2 (infeasible), 4 (anything else) and ``x``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class LpResult:
    status: int
    x: np.ndarray | None


MIN_ITERATIONS = 20_000
ITERATIONS_PER_SIZE = 50


def linprog_highs(c: np.ndarray, a_ub: np.ndarray | None = None, b_ub: np.ndarray | None = None,
                  a_eq: np.ndarray | None = None, b_eq: np.ndarray | None = None,
                  bounds: list[tuple[float, float | None]] | None = None) -> LpResult:
    """min c x s.t. a_ub x <= b_ub, a_eq x = b_eq, bounds (None = unbounded above), dense."""
    c = np.asarray(c, dtype=float)
    n = c.size
    blocks, lo, hi = [], [], []
    if a_ub is not None and len(a_ub):
        blocks.append(np.asarray(a_ub, dtype=float))
        hi.append(np.asarray(b_ub, dtype=float))
        lo.append(np.full(len(b_ub), -np.inf))
    if a_eq is not None and len(a_eq):
        blocks.append(np.asarray(a_eq, dtype=float))
        hi.append(np.asarray(b_eq, dtype=float))
        lo.append(np.asarray(b_eq, dtype=float))
    a = np.vstack(blocks) if blocks else np.zeros((0, n))
    bl = np.array([b[0] for b in bounds] if bounds else [0.0] * n, dtype=float)
    bu = np.array([np.inf if b[1] is None else b[1] for b in bounds] if bounds else [np.inf] * n, dtype=float)
    a[np.abs(a) < 1e-13] = 0.0  # cos/sin round-off (docs/milp.md pitfall 4)
    cols = [np.nonzero(a[:, j])[0] for j in range(n)]
    start = np.concatenate([[0], np.cumsum([len(ix) for ix in cols])])
    index = np.concatenate(cols) if cols else np.zeros(0)
    value = np.concatenate([a[ix, j] for j, ix in enumerate(cols)]) if cols else np.zeros(0)
    row_lo = np.concatenate(lo) if lo else np.zeros(0)
    row_hi = np.concatenate(hi) if hi else np.zeros(0)
    return linprog_highs_csc(c, start, index, value, row_lo, row_hi, bl, bu)


def linprog_highs_csc(c: np.ndarray, start: np.ndarray, index: np.ndarray, value: np.ndarray,
                      row_lo: np.ndarray, row_hi: np.ndarray, col_lo: np.ndarray, col_hi: np.ndarray) -> LpResult:
    """min c x s.t. row_lo <= A x <= row_hi, col_lo <= x <= col_hi, with A column-wise (CSC:
    column j's rows ``index[start[j]:start[j+1]]``, values ``value[...]``; +-inf = no bound). Large
    sparse LPs (the catalog's block-diagonal ones) come here directly.

    The simplex may cycle on a degenerate, badly scaled LP (it did: 700,000 iterations in 5 s on
    a 10 x 4 box LP with two equal columns); its iterations are capped at
    ``ITERATIONS_PER_SIZE`` per row and column (at least ``MIN_ITERATIONS``), and a capped solve
    is status 4: no answer, never a proof."""
    import highspy

    from .quiet import silence_highs_banner

    silence_highs_banner()
    c = np.asarray(c, dtype=float)
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    # one thread, as every HiGHS user in this process: HiGHS's thread pool is global, and a
    # different count on a later solve makes that solve fail (docs/milp.md pitfall 5)
    h.setOptionValue("threads", 1)
    h.setOptionValue("simplex_iteration_limit", max(MIN_ITERATIONS, ITERATIONS_PER_SIZE * (c.size + len(row_lo))))
    inf = h.getInfinity()
    lp = highspy.HighsLp()
    lp.num_col_ = c.size
    lp.num_row_ = len(row_lo)
    lp.col_cost_ = c
    lp.col_lower_ = np.clip(np.asarray(col_lo, dtype=float), -inf, inf)
    lp.col_upper_ = np.clip(np.asarray(col_hi, dtype=float), -inf, inf)
    lp.row_lower_ = np.clip(np.asarray(row_lo, dtype=float), -inf, inf)
    lp.row_upper_ = np.clip(np.asarray(row_hi, dtype=float), -inf, inf)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = np.asarray(start).astype(np.int32)
    lp.a_matrix_.index_ = np.asarray(index).astype(np.int32)
    lp.a_matrix_.value_ = np.asarray(value, dtype=float)
    h.passModel(lp)
    h.run()
    status = h.getModelStatus()
    ms = highspy.HighsModelStatus
    if status == ms.kOptimal:
        return LpResult(0, np.asarray(h.getSolution().col_value, dtype=float))
    if status in (ms.kInfeasible,):
        return LpResult(2, None)
    return LpResult(4, None)


def box_excluded(cols: Any, rhs: np.ndarray, lim: float, fix: int | None,
                 widen: np.ndarray | None) -> bool:
    """Whether the LP relaxation of planner.check.forces' conic rule (``_conic_forces``, over
    the columns ``cols`` of a contact set) is infeasible (HiGHS's exact
    infeasibility: a proof for the conic rule, which lies inside it): every wrench component
    within ``lim`` (plus its widening; the box around each block's 2-norm ball), each cone in its
    circumscribed box ``|beta|, |gamma| <= mu alpha``, alphas in ``[0, 1]`` (a line contact's two
    summing to at most 1), ``fix``'s alpha 1. It decides what the conic solver leaves at the edge
    of feasibility (a load moment no frictionless normal on a disc can make: clarabel reports no
    certificate for a block whose rows are all zero)."""
    w = cols.w
    nrow, nx = w.shape
    e = np.zeros((nrow, nx))
    if widen is not None:
        for k, blk in enumerate(cols.blocks):
            for ci, a in enumerate(cols.alpha):
                e[blk, a] = float(widen[ci, k])
    # in units of lim: HiGHS's feasibility tolerance (1e-7, absolute) must not hide a miss of a
    # fraction of lim (a residual bound of 1e-6 missed by 1e-7)
    a_ub, b_ub = [(w - e) / lim, (-w - e) / lim], [1.0 + rhs / lim, 1.0 - rhs / lim]
    paired = {ci for g in cols.groups if len(g) == 2 for ci in g}
    for ci, a in enumerate(cols.alpha):
        for b in cols.tang[ci]:
            for sign in (1.0, -1.0):
                r = np.zeros((1, nx))
                r[0, a], r[0, b] = -cols.mu[ci], sign
                a_ub.append(r)
                b_ub.append(np.zeros(1))
    for g in cols.groups:
        if len(g) == 2:
            r = np.zeros((1, nx))
            r[0, [cols.alpha[g[0]], cols.alpha[g[1]]]] = 1.0
            a_ub.append(r)
            b_ub.append(np.ones(1))
    bounds: list[tuple[float, float | None]] = [(-np.inf, None)] * nx
    for ci, a in enumerate(cols.alpha):
        bounds[a] = (0.0, None if ci in paired else 1.0)
        # implied by the cone and alpha <= 1 (a pair's alphas sum to at most 1): stated, the
        # LP is bounded, and the simplex no longer cycles on two equal contacts' columns
        for b in cols.tang[ci]:
            bounds[b] = (-float(cols.mu[ci]), float(cols.mu[ci]))
    a_eq = b_eq = None
    if fix is not None:
        a_eq = np.zeros((1, nx))
        a_eq[0, [cols.alpha[ci] for ci in cols.groups[fix]]] = 1.0
        b_eq = np.ones(1)
    return linprog_highs(np.zeros(nx), a_ub=np.vstack(a_ub), b_ub=np.concatenate(b_ub), a_eq=a_eq, b_eq=b_eq,
                         bounds=bounds).status == 2
