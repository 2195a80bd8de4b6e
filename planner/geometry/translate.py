"""A section under translation (the free pose's geometry): where along a line of translations a
segment penetrates it, by the section's own rules.

Translating a section by ``delta`` is the same, for the rules, as translating the segments by
``-delta``; so every function here calls the section's rule on moved segments and no rule is
written twice. The disc has a closed form (:func:`planner.geometry.disc.penetration_intervals`);
any other convex section goes through its ``clearance``, which is ``-f`` for a concave ``f``:
``f(delta) = -min over x in S of sd(x - delta)``, ``sd`` the signed distance to the section
(convex for a convex set), is concave in ``delta`` (a partial minimum of a jointly convex
function is convex), and it equals the depth where the segment enters and ``-dist`` where it
misses. The translations at which a segment penetrates (depth above ``tol``) are therefore the
open superlevel set ``{f > tol}`` of a concave function of the line's parameter: one interval,
found by grid searches (a grid over a bracket, narrowed round its best point) for the maximum
and for the two ends.
"""

from __future__ import annotations

import numpy as np

from .disc import penetration_intervals
from .plane import segment_segment_distance

#: points per call of the section's rule, and rounds of the searches (each narrows the bracket
#: about PROBES / 2 times: double precision within the rounds)
PROBES = 33
SEARCH_ROUNDS = 14
#: a bracket this narrow (relative) is the answer: far below the margin the free pose leaves
#: at a family's ends (planner.solve.free_chains.PEN_SLACK, 1e-9)
NARROW = 1e-13


def penetration_spans(section, ref: complex, m0: complex, d: complex, a, b, tol: float, s_lo: float,
                      s_hi: float) -> tuple[np.ndarray, np.ndarray]:
    """For the section moved so that its reference point ``ref`` lies at ``m0 + s d`` (``|d| = 1``,
    ``s`` in ``[s_lo, s_hi]``): per segment ``[a_i, b_i]`` the open interval ``(lo_i, hi_i)`` of
    ``s`` at which it penetrates (depth above ``tol``), empty as ``lo_i >= hi_i``. An end of the
    range the segment penetrates at is returned as +-inf."""
    a = np.atleast_1d(np.asarray(a, dtype=complex))
    b = np.atleast_1d(np.asarray(b, dtype=complex))
    n = len(a)
    lo = np.full(n, np.inf)
    hi = np.full(n, -np.inf)
    if n == 0 or s_lo > s_hi:
        return lo, hi
    if section.kind == "disc":
        # the closed form: the centre (the reference point) on the line
        l2, h2, cut = penetration_intervals(m0 + (section.center - ref), d, a, b, float(section.radius), tol)
        return np.where(cut, l2, np.inf), np.where(cut, h2, -np.inf)
    # only segments that come within the section's size of the path can enter it
    p0, p1 = m0 + s_lo * d, m0 + s_hi * d
    near = segment_segment_distance(a, b, np.full(n, p0), np.full(n, p1)) < section.size + abs(section.center - ref)
    idx = np.flatnonzero(near)
    if not len(idx):
        return lo, hi
    aa, bb = a[idx], b[idx]
    m = len(idx)

    def f(s: np.ndarray) -> np.ndarray:  # s: (m, k)
        delta = m0 + s * d - ref
        return -np.asarray(section.clearance(aa[:, None] - delta, bb[:, None] - delta), dtype=float).reshape(s.shape)

    rows = np.arange(m)[:, None]
    grid = np.linspace(0.0, 1.0, PROBES)
    # the maximum of a concave function: a grid over the bracket, then the bracket of the best
    # point's neighbours, until it is as narrow as rounding allows
    x, y = np.full(m, s_lo), np.full(m, s_hi)
    top = np.full(m, s_lo)
    f_top = np.full(m, -np.inf)
    for _ in range(SEARCH_ROUNDS):
        g = x[:, None] + (y - x)[:, None] * grid
        fg = f(g)
        k = np.argmax(fg, axis=1)
        better = fg[rows[:, 0], k] > f_top
        top = np.where(better, g[rows[:, 0], k], top)
        f_top = np.where(better, fg[rows[:, 0], k], f_top)
        x, y = g[rows[:, 0], np.maximum(k - 1, 0)], g[rows[:, 0], np.minimum(k + 1, PROBES - 1)]
        if np.all(y - x <= NARROW * max(1.0, abs(s_lo), abs(s_hi))):
            break
    cut = f_top > tol
    if not cut.any():
        return lo, hi
    ends = f(np.stack([np.full(m, s_lo), np.full(m, s_hi)], axis=1))
    out_lo = _crossing(f, np.full(m, s_lo), top, tol, rising=True)
    out_hi = _crossing(f, top, np.full(m, s_hi), tol, rising=False)
    out_lo = np.where(ends[:, 0] > tol, -np.inf, out_lo)
    out_hi = np.where(ends[:, 1] > tol, np.inf, out_hi)
    lo[idx] = np.where(cut, out_lo, np.inf)
    hi[idx] = np.where(cut, out_hi, -np.inf)
    return lo, hi


def _crossing(f, x: np.ndarray, y: np.ndarray, tol: float, rising: bool) -> np.ndarray:
    """Where a monotone ``f`` crosses ``tol`` on ``[x, y]`` (rising: ``f`` grows on it, the last
    point at or below ``tol``'s neighbour above is returned as the open end; falling: the first
    point at or below ``tol``), by grids over the bracket."""
    m = len(x)
    rows = np.arange(m)
    grid = np.linspace(0.0, 1.0, PROBES)
    for _ in range(SEARCH_ROUNDS):
        g = x[:, None] + (y - x)[:, None] * grid
        over = f(g) > tol
        if rising:  # the first point over tol: the crossing lies before it
            k = np.where(over.any(axis=1), np.argmax(over, axis=1), PROBES - 1)
            x, y = g[rows, np.maximum(k - 1, 0)], g[rows, k]
        else:  # the first point not over tol: the crossing lies before it
            k = np.where((~over).any(axis=1), np.argmax(~over, axis=1), PROBES - 1)
            x, y = g[rows, np.maximum(k - 1, 0)], g[rows, k]
        if np.all(y - x <= NARROW * np.maximum(1.0, np.maximum(np.abs(x), np.abs(y)))):
            break
    return x if rising else y
