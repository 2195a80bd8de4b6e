"""Self-intersection of a finger and crossing of coplanar fingers (the verifier's rule 4).

"Meet" means a distance below floating-point noise, ``MEET_RTOL`` times the finger's length
scale, not the grasp tolerance: touching counts as meeting. Two extended phalanges that are
consecutive among the extended ones share a junction and meet illegally only when one folds
back over the other (:func:`folds_back`); any other two must not meet (:func:`meets`). The
per-configuration checks, the batch over patterns, the searches' incremental test of one new
segment (:func:`new_segment_meets`) and the crossing matrix all apply these two predicates.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .kinematics import junctions, phalanx_directions, phalanx_lengths
from .plane import _cross, _dot, modulus, segment_distance_near, segment_segment_distance

if TYPE_CHECKING:
    from ..model.schema import Finger

MEET_RTOL = 1e-12
#: two segments of one finger meet when closer than the meet distance less this share of it: a
#: distance exactly at the meet distance (a phalanx of the meet distance growing out between two
#: segments keeps them exactly that far apart) is no meeting, whatever the last bits say
MEET_SLACK = 1e-9


def meet_eps(finger: Finger) -> float:
    """Distance below which two segments of this finger are said to meet."""
    size = float(np.sum(phalanx_lengths(finger))) + abs(finger.base_c)
    return MEET_RTOL * max(size, 1e-300)


def segment_phalanges(finger: Finger, u: Sequence[float]) -> list[int]:
    """The phalanges (0-based) that are segments: on a binary finger the extended ones
    (``u_k = 1``); on a continuous one those of length ``u_k l_k`` at least the meet distance
    (a shorter one is no segment: docs/conventions.md, continuous controls). Every rule that
    looks at a finger's segments (contacts, self-intersection, crossing, drawing) takes them
    from here."""
    if finger.controls != "continuous":
        return [k for k in range(len(u)) if u[k]]
    lengths = phalanx_lengths(finger, len(u))
    eps = meet_eps(finger)
    return [k for k in range(len(u)) if u[k] > 0 and u[k] * lengths[k] >= eps]


def antiparallel(d1, d2):
    """Directions ``d1``, ``d2`` (complex) point exactly opposite ways: a turn of pi, to the
    relative precision ``MEET_RTOL`` (element-wise)."""
    return (_dot(d1, d2) < 0) & (np.abs(_cross(d1, d2)) <= MEET_RTOL * modulus(d1) * modulus(d2))


def parallel(d1, d2):
    """Directions ``d1``, ``d2`` point the same way, to the relative precision ``MEET_RTOL``."""
    return (_dot(d1, d2) > 0) & (np.abs(_cross(d1, d2)) <= MEET_RTOL * modulus(d1) * modulus(d2))


def folds_back(pa, pb, a, b):
    """Consecutive extended segments ``[pa, pb]`` then ``[a, b]`` (``pb == a``, the shared
    junction) meet illegally: the second turns back onto the first, a turn of exactly pi
    (docs/conventions.md: consecutive segments meet only at their junction unless the turn is
    pi; an angle, not a distance, so that a short phalanx of a continuous finger at any other
    turn is legal however short it is). Element-wise."""
    return antiparallel(np.asarray(pb) - np.asarray(pa), np.asarray(b) - np.asarray(a))


def meets(a0, a1, b0, b1, eps: float):
    """Two segments that must stay apart meet: closer than ``eps`` (element-wise)."""
    return segment_segment_distance(a0, a1, b0, b1) < eps


def new_segment_meets(sa: np.ndarray, sb: np.ndarray, a: np.ndarray, b: np.ndarray, eps: float) -> np.ndarray:
    """The searches' incremental rule: does the new segment ``[a, b]`` (one per row), appended
    after the extended segments ``sa[:, :d], sb[:, :d]`` of its chain (the last one consecutive
    with it), make the chain self-intersect? Earlier segments never move, so this decides the
    whole subtree. Segments whose bounding boxes are ``eps`` apart are skipped (they cannot meet)."""
    sa, sb = np.atleast_2d(sa), np.atleast_2d(sb)
    a, b = np.atleast_1d(a), np.atleast_1d(b)
    n, d = sa.shape
    bad = np.zeros(n, dtype=bool)
    if d == 0:
        return bad
    bad |= folds_back(sa[:, d - 1], sb[:, d - 1], a, b)
    if d >= 2:
        ea, eb = sa[:, : d - 1], sb[:, : d - 1]
        minx = np.minimum(a.real, b.real)[:, None]
        maxx = np.maximum(a.real, b.real)[:, None]
        miny = np.minimum(a.imag, b.imag)[:, None]
        maxy = np.maximum(a.imag, b.imag)[:, None]
        sx0, sx1 = np.minimum(ea.real, eb.real), np.maximum(ea.real, eb.real)
        sy0, sy1 = np.minimum(ea.imag, eb.imag), np.maximum(ea.imag, eb.imag)
        near = (np.maximum(minx, sx0) <= np.minimum(maxx, sx1) + eps) & (
            np.maximum(miny, sy0) <= np.minimum(maxy, sy1) + eps)
        ii, kk = np.nonzero(near)
        if ii.size:
            hit = meets(ea[ii, kk], eb[ii, kk], a[ii], b[ii], eps)
            bad[ii[hit]] = True
    return bad


def phalanx_steps(finger: Finger, U: np.ndarray, V: np.ndarray) -> np.ndarray:
    """The phalanges as vectors ``u_k l_k d_k`` (rows of patterns): a finger's own rules take its
    segments relative to one another from these, not as differences of junctions, whose rounding
    (the junctions' size, not the phalanges') would decide distances at the meet distance."""
    U = np.asarray(U, dtype=float)
    return U * phalanx_lengths(finger, U.shape[-1]) * phalanx_directions(finger, np.asarray(V, dtype=float))


def relative_pair(steps: np.ndarray, i: int, j: int) -> tuple:
    """Segments ``i < j`` of rows of phalanx vectors, relative to the end of ``i``: ``i`` is
    ``[-step_i, 0]``, ``j`` starts at the sum of the phalanges between them (exact to their own
    rounding, however long ``i`` is), summed in order from 0 as :func:`junction_frames` does."""
    b0 = np.zeros_like(steps[..., i])
    for t in range(i + 1, j):
        b0 = b0 + steps[..., t]
    return -steps[..., i], np.zeros_like(b0), b0, b0 + steps[..., j]


def junction_frames(steps: np.ndarray) -> np.ndarray:
    """Every phalanx's end in the frame of every junction, at once: ``C[..., i, t]`` is the sum
    of the phalanx vectors ``i + 1 .. t`` (0 for ``t <= i``), added in order from 0, so that
    :func:`relative_pair`'s ``(i, j)`` is ``(-step_i, 0, C[i, j - 1], C[i, j])`` to the last bit."""
    k = steps.shape[-1]
    after = np.arange(k)[None, :] > np.arange(k)[:, None]
    return np.cumsum(np.where(after, steps[..., None, :], 0.0), axis=-1)


def pair_meets(p0, p1, q0, q1, eps: float):
    """Two phalanges of one finger that must stay apart meet (their coordinates from
    :func:`relative_pair`): closer than the meet distance less :data:`MEET_SLACK` of it."""
    return segment_distance_near(p0, p1, q0, q1) < eps * (1.0 - MEET_SLACK)


def pair_rule(p0, q0, q1, consecutive, eps: float) -> np.ndarray:
    """The finger's own rule on pairs of its segments ``i < j`` (element-wise), in the frame of
    the junction ending ``i`` (:func:`relative_pair`: ``i`` is ``[p0, 0]``, ``j`` is ``[q0, q1]``):
    segments consecutive among the segments meet illegally when ``j`` folds back over ``i``
    (:func:`folds_back`), any other two when closer than the meet distance (:func:`pair_meets`).
    Every self-intersection check decides its pairs here."""
    p0, q0, q1, consecutive = np.broadcast_arrays(p0, q0, q1, consecutive)
    out = np.zeros(p0.shape, dtype=bool)
    c = np.asarray(consecutive, dtype=bool)
    zero = np.zeros(p0.shape, dtype=p0.dtype)
    if c.any():
        out[c] = folds_back(p0[c], zero[c], q0[c], q1[c])
    if (~c).any():
        out[~c] = pair_meets(p0[~c], zero[~c], q0[~c], q1[~c], eps)
    return out


def self_intersections(finger: Finger, u: Sequence[float], v: Sequence[float]) -> list[tuple[int, int]]:
    """Pairs (i, j), 1-based, of extended phalanges that meet where they must not.

    Consecutive extended phalanges share a junction and may meet only there: they self-intersect
    when one folds back over the other (possible when m omega = pi; for a continuous finger when
    the real turn between them is pi). Any other pair must not meet: closer than the meet
    distance (less :data:`MEET_SLACK` of it), the two taken relative to each other from the
    phalanges between them (:func:`phalanx_steps`). Every pair of segments at once
    (:func:`junction_frames`, :func:`pair_rule`).
    """
    ext = np.array(segment_phalanges(finger, u), dtype=np.int64)
    if ext.size < 2:
        return []
    steps = phalanx_steps(finger, np.array([u], dtype=float), np.array([v], dtype=float))[0]
    frames = junction_frames(steps)
    a, b = np.triu_indices(ext.size, 1)
    i, j = ext[a], ext[b]
    hit = pair_rule(-steps[i], frames[i, j - 1], frames[i, j], b == a + 1, meet_eps(finger))
    return [(int(p) + 1, int(q) + 1) for p, q in zip(i[hit], j[hit], strict=True)]


def self_intersecting_batch(finger: Finger, U: np.ndarray, V: np.ndarray, chunk: int = 1 << 16) -> np.ndarray:
    """Vectorised :func:`self_intersections`: a boolean per pattern, U and V of shape (N, K)
    (every nonzero ``u`` taken for a segment: binary patterns, or real ones whose nonzero
    lengths are all at least the meet distance). Per pair of phalanges only the rows where both
    are segments and nothing met yet are decided (:func:`pair_rule`); of a non-consecutive pair
    only those whose bounding boxes come within ``eps`` (farther cannot meet)."""
    U = np.asarray(U)
    V = np.asarray(V)
    n, k = U.shape
    out = np.zeros(n, dtype=bool)
    eps = meet_eps(finger)
    for start in range(0, n, chunk):
        u = U[start : start + chunk] != 0
        steps = phalanx_steps(finger, U[start : start + chunk], V[start : start + chunk])
        count = np.cumsum(u, axis=1)  # extended phalanges among 1..k
        hit = np.zeros(len(u), dtype=bool)
        for i in range(k):
            # rel[:, t]: the end of phalanx i + t, from the end of i (junction_frames' sums, from 0)
            rel = np.cumsum(np.concatenate([np.zeros((len(u), 1), dtype=steps.dtype), steps[:, i + 1:]], axis=1),
                            axis=1)
            for j in range(i + 1, k):
                rows = np.flatnonzero(u[:, i] & u[:, j] & ~hit)
                if rows.size == 0:
                    continue
                p0 = -steps[rows, i]
                q0 = rel[rows, j - i - 1]
                q1 = rel[rows, j - i]
                consecutive = (count[rows, j - 1] - count[rows, i]) == 0
                # of a non-consecutive pair, only the rows whose boxes come within eps
                near = consecutive | (
                    (np.maximum(np.minimum(0.0, p0.real), np.minimum(q0.real, q1.real))
                     <= np.minimum(np.maximum(0.0, p0.real), np.maximum(q0.real, q1.real)) + eps)
                    & (np.maximum(np.minimum(0.0, p0.imag), np.minimum(q0.imag, q1.imag))
                       <= np.minimum(np.maximum(0.0, p0.imag), np.maximum(q0.imag, q1.imag)) + eps))
                r = np.flatnonzero(near)
                if r.size:
                    hit[rows[r]] = pair_rule(p0[r], q0[r], q1[r], consecutive[r], eps)
        out[start : start + chunk] = hit
    return out


def crossing(a0, a1, b0, b1, base_a, base_b, eps):
    """The crossing rule for pairs of segments of two coplanar fingers (element-wise, the bases
    and ``eps`` too): they meet illegally when they meet, except that fingers sharing their base
    may share that one point: two segments that both end at the shared base meet legally unless
    they overlap (leave it in the same direction: :func:`parallel`)."""
    meet = np.asarray(meets(a0, a1, b0, b1, eps))
    shared = np.abs(np.asarray(base_a) - np.asarray(base_b)) < eps
    if np.any(shared & meet):
        base = np.asarray(base_a)
        a_end0 = np.abs(a0 - base) < eps
        a_end = np.minimum(np.abs(a0 - base), np.abs(a1 - base)) < eps
        b_end0 = np.abs(b0 - base) < eps
        b_end = np.minimum(np.abs(b0 - base), np.abs(b1 - base)) < eps
        a_far = np.where(a_end0, a1, a0)
        b_far = np.where(b_end0, b1, b0)
        # they overlap when they leave the base in one direction (an angle, as folds_back)
        meet = meet & ~(shared & a_end & b_end & ~parallel(a_far - base, b_far - base))
    return meet


def hand_crossings(chains: Sequence[tuple[Finger, np.ndarray, Sequence[int]]],
                   pairs: Sequence[tuple[int, int]]) -> list[list[tuple[int, int]]]:
    """:func:`fingers_cross` of many pairs of coplanar fingers at once: ``chains`` are (finger,
    junctions, segment phalanges), ``pairs`` index them; per pair the 1-based (phalanx of a,
    phalanx of b) that meet. Every pair of segments of every pair of fingers whose bounding
    boxes come within ``eps`` goes through one :func:`crossing` call (farther cannot meet)."""
    boxes = []
    for _f, x, seg in chains:
        ix = np.asarray(seg, dtype=np.int64)
        pts = np.concatenate([x[ix], x[ix + 1]]) if ix.size else np.zeros(0, dtype=complex)
        boxes.append((pts.real.min(), pts.real.max(), pts.imag.min(), pts.imag.max()) if ix.size else None)
    rows = []  # (pair, i, j, eps)
    for p, (a, b) in enumerate(pairs):
        (fa, _xa, sa), (fb, _xb, sb) = chains[a], chains[b]
        if boxes[a] is None or boxes[b] is None:
            continue
        eps = max(meet_eps(fa), meet_eps(fb))
        ba, bb = boxes[a], boxes[b]
        if (ba[0] > bb[1] + eps or bb[0] > ba[1] + eps or ba[2] > bb[3] + eps or bb[2] > ba[3] + eps):
            continue  # the fingers' boxes are apart: no pair of their segments can meet
        i, j = np.repeat(np.asarray(sa, dtype=np.int64), len(sb)), np.tile(np.asarray(sb, dtype=np.int64), len(sa))
        rows.append((p, a, b, i, j, eps))
    out: list[list[tuple[int, int]]] = [[] for _ in pairs]
    if not rows:
        return out
    a0 = np.concatenate([chains[a][1][i] for _p, a, _b, i, _j, _e in rows])
    a1 = np.concatenate([chains[a][1][i + 1] for _p, a, _b, i, _j, _e in rows])
    b0 = np.concatenate([chains[b][1][j] for _p, _a, b, _i, j, _e in rows])
    b1 = np.concatenate([chains[b][1][j + 1] for _p, _a, b, _i, j, _e in rows])
    sizes = [i.size for *_r, i, _j, _e in rows]
    base_a = np.repeat([complex(chains[a][0].base_c) for _p, a, *_r in rows], sizes)
    base_b = np.repeat([complex(chains[b][0].base_c) for _p, _a, b, *_r in rows], sizes)
    eps = np.repeat([e for *_r, e in rows], sizes)
    # only the pairs of segments whose boxes come within eps can meet: crossing() decides those
    near = ((np.maximum(np.minimum(a0.real, a1.real), np.minimum(b0.real, b1.real))
             <= np.minimum(np.maximum(a0.real, a1.real), np.maximum(b0.real, b1.real)) + eps)
            & (np.maximum(np.minimum(a0.imag, a1.imag), np.minimum(b0.imag, b1.imag))
               <= np.minimum(np.maximum(a0.imag, a1.imag), np.maximum(b0.imag, b1.imag)) + eps))
    hit = np.zeros(near.shape, dtype=bool)
    r = np.flatnonzero(near)
    if r.size:
        hit[r] = crossing(a0[r], a1[r], b0[r], b1[r], base_a[r], base_b[r], eps[r])
    at = 0
    for (p, _a, _b, i, j, _e), n in zip(rows, sizes, strict=True):
        h = hit[at:at + n]
        out[p] = [(int(q) + 1, int(r) + 1) for q, r in zip(i[h], j[h], strict=True)]
        at += n
    return out


def fingers_cross(
    fa: Finger, ua: Sequence[int], va: Sequence[int], fb: Finger, ub: Sequence[int], vb: Sequence[int]
) -> list[tuple[int, int]]:
    """Pairs (phalanx of a, phalanx of b), 1-based, where two coplanar fingers meet
    (:func:`crossing` on every pair of extended phalanges, unless the bounding boxes of the two
    fingers are ``eps`` apart: :func:`hand_crossings` of one pair)."""
    chains = [(fa, np.asarray(junctions(fa, ua, va)), segment_phalanges(fa, ua)),
              (fb, np.asarray(junctions(fb, ub, vb)), segment_phalanges(fb, ub))]
    return hand_crossings(chains, [(0, 1)])[0]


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
        meet = crossing(a0, a1, b0, b1, base_a, base_b, eps)
        hit = np.unique(p[meet])
        out[i[hit], j[hit]] = True
    return out
