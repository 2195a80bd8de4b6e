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
