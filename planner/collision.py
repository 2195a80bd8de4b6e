"""Self-intersection of a finger and crossing of coplanar fingers (SPEC section 3, rule 4).

"Meet" means a distance below floating-point noise, ``MEET_RTOL`` times the finger's length
scale, not the grasp tolerance: touching counts as meeting.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .geometry import point_segment_distance, segment_segment_distance
from .kinematics import junctions, junctions_batch, phalanx_lengths
from .schema import Finger

MEET_RTOL = 1e-12


def meet_eps(finger: Finger) -> float:
    """Distance below which two segments of this finger are said to meet."""
    size = float(np.sum(phalanx_lengths(finger))) + abs(finger.base_c)
    return MEET_RTOL * max(size, 1e-300)


def self_intersections(finger: Finger, u: Sequence[int], v: Sequence[int]) -> list[tuple[int, int]]:
    """Pairs (i, j), 1-based, of extended phalanges that meet where they must not.

    Consecutive extended phalanges share a junction and may meet only there: they self-intersect
    when one folds back over the other (possible when m omega = pi). Any other pair must not meet.
    """
    x = junctions(finger, u, v)
    eps = meet_eps(finger)
    ext = [k for k in range(len(u)) if u[k]]
    bad: list[tuple[int, int]] = []
    for a in range(len(ext)):
        i = ext[a]
        for b in range(a + 1, len(ext)):
            j = ext[b]
            if b == a + 1:
                # shared junction x[i+1] == x[j]; overlap iff a far end lies on the other segment
                fold = min(
                    point_segment_distance(x[j + 1], x[i], x[i + 1]),
                    point_segment_distance(x[i], x[j], x[j + 1]),
                )
                if fold < eps:
                    bad.append((i + 1, j + 1))
            elif segment_segment_distance(x[i], x[i + 1], x[j], x[j + 1]) < eps:
                bad.append((i + 1, j + 1))
    return bad


def self_intersecting_batch(finger: Finger, U: np.ndarray, V: np.ndarray, chunk: int = 1 << 16) -> np.ndarray:
    """Vectorised :func:`self_intersections`: a boolean per pattern, U and V of shape (N, K)."""
    U = np.asarray(U)
    V = np.asarray(V)
    n, k = U.shape
    out = np.zeros(n, dtype=bool)
    eps = meet_eps(finger)
    for start in range(0, n, chunk):
        u = U[start : start + chunk].astype(bool)
        x = junctions_batch(finger, U[start : start + chunk], V[start : start + chunk])
        count = np.cumsum(u, axis=1)  # extended phalanges among 1..k
        hit = np.zeros(len(u), dtype=bool)
        for i in range(k):
            for j in range(i + 1, k):
                both = u[:, i] & u[:, j]
                if not both.any():
                    continue
                consecutive = (count[:, j - 1] - count[:, i]) == 0
                a, b, c, d = x[:, i], x[:, i + 1], x[:, j], x[:, j + 1]
                fold = np.minimum(point_segment_distance(d, a, b), point_segment_distance(a, c, d)) < eps
                cross = segment_segment_distance(a, b, c, d) < eps
                hit |= both & np.where(consecutive, fold, cross)
        out[start : start + chunk] = hit
    return out


def fingers_cross(
    fa: Finger, ua: Sequence[int], va: Sequence[int], fb: Finger, ub: Sequence[int], vb: Sequence[int]
) -> list[tuple[int, int]]:
    """Pairs (phalanx of a, phalanx of b), 1-based, where two coplanar fingers meet.

    Fingers that share their base may share that one point: two segments that both end at the
    shared base meet legally unless they overlap (leave it in the same direction).
    """
    xa = junctions(fa, ua, va)
    xb = junctions(fb, ub, vb)
    eps = max(meet_eps(fa), meet_eps(fb))
    shared = abs(fa.base_c - fb.base_c) < eps
    base = fa.base_c
    bad: list[tuple[int, int]] = []
    for i in (k for k in range(len(ua)) if ua[k]):
        a0, a1 = xa[i], xa[i + 1]
        for j in (k for k in range(len(ub)) if ub[k]):
            b0, b1 = xb[j], xb[j + 1]
            if segment_segment_distance(a0, a1, b0, b1) >= eps:
                continue
            if shared:
                a_end = min(abs(a0 - base), abs(a1 - base)) < eps
                b_end = min(abs(b0 - base), abs(b1 - base)) < eps
                if a_end and b_end:
                    a_far = a1 if abs(a0 - base) < eps else a0
                    b_far = b1 if abs(b0 - base) < eps else b0
                    overlap = min(
                        point_segment_distance(a_far, b0, b1), point_segment_distance(b_far, a0, a1)
                    )
                    if overlap >= eps:
                        continue
            bad.append((i + 1, j + 1))
    return bad


def pad_segments(starts: Sequence[np.ndarray], ends: Sequence[np.ndarray], check=None) -> tuple[np.ndarray, np.ndarray]:
    """Stack per-configuration segment lists into (N, Kmax) complex arrays padded with NaN
    (``check()``, the deadline, every 4096 rows)."""
    n = len(starts)
    width = max([len(s) for s in starts] + [1])
    sa = np.full((n, width), np.nan + 0j)
    sb = np.full((n, width), np.nan + 0j)
    for i, (a, b) in enumerate(zip(starts, ends, strict=True)):
        if check is not None and i % 4096 == 4095:
            check()
        sa[i, : len(a)] = a
        sb[i, : len(b)] = b
    return sa, sb


def segment_boxes(sa: np.ndarray, sb: np.ndarray) -> np.ndarray:
    """(N, 4) bounding boxes (xmin, xmax, ymin, ymax) of padded segment sets."""
    xs = np.concatenate([sa.real, sb.real], axis=1)
    ys = np.concatenate([sa.imag, sb.imag], axis=1)
    return np.stack([np.nanmin(xs, axis=1), np.nanmax(xs, axis=1), np.nanmin(ys, axis=1),
                     np.nanmax(ys, axis=1)], axis=1)


def crossing_matrix(sa_a: np.ndarray, sb_a: np.ndarray, sa_b: np.ndarray, sb_b: np.ndarray,
                    base_a: complex, base_b: complex, eps: float, check=None,
                    pair_budget: int = 1 << 21) -> np.ndarray:
    """Vectorised :func:`fingers_cross` between every configuration of one finger (rows) and
    every configuration of a coplanar finger (columns): a boolean (Na, Nb) matrix, True = they
    meet illegally. Segments as padded by :func:`pad_segments` (NaN = no segment).

    Configuration pairs whose bounding boxes are apart by ``eps`` or more cannot meet and are
    skipped; for the rest, segment pairs whose boxes are apart are skipped too and the others
    are decided exactly, in chunks of about ``pair_budget`` segment pairs, calling ``check()``
    (the deadline) before each chunk.
    """
    na, ka = sa_a.shape
    nb, kb = sa_b.shape
    out = np.zeros((na, nb), dtype=bool)
    if na == 0 or nb == 0:
        return out
    box_a = segment_boxes(sa_a, sb_a)
    box_b = segment_boxes(sa_b, sb_b)
    near = ((box_a[:, None, 0] <= box_b[None, :, 1] + eps) & (box_b[None, :, 0] <= box_a[:, None, 1] + eps)
            & (box_a[:, None, 2] <= box_b[None, :, 3] + eps) & (box_b[None, :, 2] <= box_a[:, None, 3] + eps))
    ii, jj = np.nonzero(near)
    if ii.size == 0:
        return out
    shared = abs(base_a - base_b) < eps
    # per-segment boxes, NaN (no segment) compares False everywhere
    ax0, ax1 = np.fmin(sa_a.real, sb_a.real), np.fmax(sa_a.real, sb_a.real)
    ay0, ay1 = np.fmin(sa_a.imag, sb_a.imag), np.fmax(sa_a.imag, sb_a.imag)
    bx0, bx1 = np.fmin(sa_b.real, sb_b.real), np.fmax(sa_b.real, sb_b.real)
    by0, by1 = np.fmin(sa_b.imag, sb_b.imag), np.fmax(sa_b.imag, sb_b.imag)
    step = max(1, pair_budget // max(1, ka * kb))
    for s in range(0, ii.size, step):
        if check is not None:
            check()
        i, j = ii[s : s + step], jj[s : s + step]
        with np.errstate(invalid="ignore"):
            near_seg = ((ax0[i][:, :, None] <= bx1[j][:, None, :] + eps)
                        & (bx0[j][:, None, :] <= ax1[i][:, :, None] + eps)
                        & (ay0[i][:, :, None] <= by1[j][:, None, :] + eps)
                        & (by0[j][:, None, :] <= ay1[i][:, :, None] + eps))
        p, sa_i, sb_j = np.nonzero(near_seg)
        if p.size == 0:
            continue
        a0, a1 = sa_a[i[p], sa_i], sb_a[i[p], sa_i]
        b0, b1 = sa_b[j[p], sb_j], sb_b[j[p], sb_j]
        meet = segment_segment_distance(a0, a1, b0, b1) < eps
        if shared and meet.any():
            base = base_a
            a_end0 = np.abs(a0 - base) < eps
            a_end = np.minimum(np.abs(a0 - base), np.abs(a1 - base)) < eps
            b_end0 = np.abs(b0 - base) < eps
            b_end = np.minimum(np.abs(b0 - base), np.abs(b1 - base)) < eps
            a_far = np.where(a_end0, a1, a0)
            b_far = np.where(b_end0, b1, b0)
            overlap = np.minimum(point_segment_distance(a_far, b0, b1), point_segment_distance(b_far, a0, a1))
            meet &= ~(a_end & b_end & (overlap >= eps))
        hit = np.unique(p[meet])
        out[i[hit], j[hit]] = True
    return out
