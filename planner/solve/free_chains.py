"""The free pose's enumeration (planner.solve.free_pose): every finger's configurations near the
region as chains of segments, the region with the object's section, the contact lines of the
segments and the pairs of them that may meet in the region's box (docs/proofs.md, free pose).
The rules applied are the verifier's (planner.geometry: the self-intersection rule, the
section's support and depth)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..geometry import meet_eps, new_segment_meets
from ..geometry.disc import penetration_intervals
from ..geometry.kinematics import direction_table, orientation_period, phalanx_lengths
from ..geometry.plane import _dot, point_segment_distance
from ..model.pose import reference_point
from ..model.schema import Finger

#: prefixes (configurations ending at an extended phalanx) one finger may have before the
#: enumeration stops without a proof
MAX_PREFIXES = 4_000_000
#: lines this close to parallel (|sin| of the angle between them) give no point pose
PARALLEL_SIN = 1e-9
#: the rounding margin of the penetration rule (relative): the cuts keep what is this close to it
PEN_SLACK = 1e-9
#: pairs solved per numpy call
PAIR_CHUNK = 1 << 20
#: prefixes checked per numpy call (the deadline is looked at between them)
CHUNK = 1 << 15


@dataclass
class Chains:
    """One finger's prefixes: segment ``i`` runs from ``p[i]`` to
    ``q[i]``, the last extended phalanx of its configuration, whose previous extended phalanx is
    segment ``parent[i]`` (-1: none). The controls are not kept: each pose is decided by the
    fixed-pose method, which finds them."""

    finger: Finger
    p: np.ndarray
    q: np.ndarray
    parent: np.ndarray
    complete: bool = True
    #: the segments that may touch the object somewhere in the region (within its reach of the box)
    near: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.p)

    def ancestor_table(self) -> np.ndarray:
        """Row ``i``: segment ``i`` and its ancestors' ids, padded with -1 (memoised)."""
        if getattr(self, "_anc", None) is None:
            K = self.finger.phalanges
            out = np.full((len(self), K), -1, dtype=np.int64)
            cur = np.arange(len(self), dtype=np.int64)
            for col in range(K):
                out[:, col] = cur
                cur = np.where(cur >= 0, self.parent[np.maximum(cur, 0)], -1)
            self._anc = out
        return self._anc

    def clear(self, ids: np.ndarray, centres: np.ndarray, rho: float | np.ndarray) -> np.ndarray:
        """Per (segment ``ids[m]``, centre ``centres[m]``): no segment of its chain up to it is
        nearer than ``rho`` (one, or one per centre: a free radius's) (a pose where a contact's
        own configuration penetrates holds no grasp with that configuration, so the pair that
        gave it gives nothing)."""
        out = np.ones(len(ids), dtype=bool)
        table = self.ancestor_table()
        rho = np.broadcast_to(np.asarray(rho, dtype=float), (len(ids),))
        for lo in range(0, len(ids), CHUNK):
            rows = table[ids[lo:lo + CHUNK]]
            c = centres[lo:lo + CHUNK, None]
            valid = rows >= 0
            safe = np.where(valid, rows, 0)
            d = point_segment_distance(np.broadcast_to(c, safe.shape), self.p[safe], self.q[safe])
            out[lo:lo + CHUNK] = ~((d < rho[lo:lo + CHUNK, None]) & valid).any(axis=1)
        return out

    def contact_lines(self, region: Region) -> dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Per side (+1: the left normal, -1: the right) every segment's :func:`_contact_line`
        (memoised; the far segments' too, which are never asked for)."""
        if getattr(self, "_lines", None) is None:
            t, n, _L = _frames(self.p, self.q)
            self._lines = {sg: _contact_line(region, self.p, t, sg * n) for sg in (1, -1)}
        return self._lines

    def ancestors(self, i: int) -> list[int]:
        out = []
        a = int(self.parent[i])
        while a >= 0:
            out.append(a)
            a = int(self.parent[a])
        return out


@dataclass(frozen=True)
class Region:
    """The reference point's box ``[lo, hi]`` (complex corners), the object's section at the
    given pose (its reference point ``section.center``) and the tolerance."""

    lo: complex
    hi: complex
    section: Any
    tol: float
    #: a free radius's half-width (a disc's radius within ``r +- radius_slack``): the reach is the
    #: largest disc's, the penetration the smallest's (planner.solve.free_radius)
    radius_slack: float = 0.0

    @property
    def ref(self) -> complex:
        return complex(self.section.center)

    @property
    def reach(self) -> float:
        """How far a contact phalanx can be from the reference point."""
        return float(self.section.size) + self.radius_slack + self.section.contact_slack(self.tol)

    @property
    def margin(self) -> float:
        return PEN_SLACK * (1.0 + float(self.section.size) + self.radius_slack)

    @property
    def penetration(self) -> float:
        """Nearer than this to the reference point, a segment penetrates the section (its disc
        ``inner_radius`` about that point lies inside): the verifier's ``r - tol`` on a disc, less
        a rounding margin, so that nothing the verifier would let pass is cut."""
        return float(self.section.inner_radius) - self.radius_slack - self.tol - self.margin

    @property
    def family_tol(self) -> float:
        """The band a family's graspable part is computed with: the verifier's, less the rounding
        margin, so that the point chosen at its end passes the verifier's closed rules."""
        return self.tol - self.margin

    @property
    def corners(self) -> list[complex]:
        """The corners of the box with the tolerance: every point :meth:`contains` accepts (the
        verifier's membership rule) lies in their hull."""
        t = self.tol
        return [complex(x, y) for x in (self.lo.real - t, self.hi.real + t)
                for y in (self.lo.imag - t, self.hi.imag + t)]

    def contains(self, c: np.ndarray) -> np.ndarray:
        t = self.tol
        return ((c.real >= self.lo.real - t) & (c.real <= self.hi.real + t)
                & (c.imag >= self.lo.imag - t) & (c.imag <= self.hi.imag + t))

    def box_distance(self, x: np.ndarray) -> np.ndarray:
        """Distance from points to the box with the tolerance (what :meth:`contains` accepts)."""
        t = self.tol
        dx = np.maximum(np.maximum(self.lo.real - t - x.real, 0.0), x.real - self.hi.real - t)
        dy = np.maximum(np.maximum(self.lo.imag - t - x.imag, 0.0), x.imag - self.hi.imag - t)
        return np.hypot(dx, dy)


def seg_box_distance(region: Region, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """A lower bound of the distance from segments to the box (exact when an end is nearest; a
    segment crossing the box gets 0 through its sampled points)."""
    best = np.minimum(region.box_distance(p), region.box_distance(q))
    for s in (0.25, 0.5, 0.75):
        best = np.minimum(best, region.box_distance(p + s * (q - p)))
    # a segment passing between samples is at most a quarter of its length away from one
    return np.maximum(best - 0.125 * np.abs(q - p), 0.0)


def finger_chains(finger: Finger, region: Region, deadline: Any, max_prefixes: int = MAX_PREFIXES) -> Chains:
    """Every canonical prefix of ``finger`` that matters for ``region`` (module docstring), level
    by level (a level: the prefixes of as many extended phalanges), each new segment checked
    against its chain by the searches' incremental rule (planner.geometry.new_segment_meets)."""
    K = finger.phalanges
    lengths = phalanx_lengths(finger)
    dirs = direction_table(finger, K)
    q_period = orientation_period(finger.omega)
    cap = (q_period - 1) if q_period is not None else K
    reach_after = np.concatenate([np.cumsum(lengths[::-1])[::-1][1:], [0.0]])  # sum of l_{k > j}
    r_hi = region.reach
    r_kill = region.penetration
    eps = meet_eps(finger)

    P, Q, PAR = [], [], []
    # level 1: the first extended phalanx j after c <= min(j + 1, cap) rotations
    rows = [(j, c) for j in range(K) for c in range(min(j + 1, cap) + 1)]
    j_arr = np.array([r[0] for r in rows], dtype=np.int64)
    m_arr = np.array([r[1] for r in rows], dtype=np.int64)
    start = np.full(len(rows), finger.base_c, dtype=complex)
    parent = np.full(len(rows), -1, dtype=np.int64)
    SA = np.zeros((len(rows), 0), dtype=complex)  # the chain's earlier segments, per row
    SB = np.zeros((len(rows), 0), dtype=complex)
    total = 0
    complete = True
    while len(j_arr):
        end = start + lengths[j_arr] * dirs[m_arr]
        # a segment that penetrates the object at every pose of the region (every box corner nearer
        # than the penetration radius: the distance is convex) kills its subtree
        keep = np.zeros(len(j_arr), dtype=bool)
        for corner in region.corners:
            keep |= point_segment_distance(np.full(len(j_arr), corner), start, end) >= r_kill
        for lo in range(0, len(j_arr), CHUNK):
            if deadline.expired():
                return _chains(finger, P, Q, PAR, False)
            sl = slice(lo, lo + CHUNK)
            live = np.flatnonzero(keep[sl]) + lo
            if len(live):
                keep[live[new_segment_meets(SA[live], SB[live], start[live], end[live], eps)]] = False
        if not keep.any():
            break
        j_arr, m_arr, start, end, parent, SA, SB = (a[keep] for a in (j_arr, m_arr, start, end, parent, SA, SB))
        base_id = total
        P.append(start)
        Q.append(end)
        PAR.append(parent)
        total += len(j_arr)
        if total > max_prefixes or deadline.expired():
            complete = False
            break
        # expand: only prefixes whose tip can still reach a disc of the region
        alive = (region.box_distance(end) <= reach_after[j_arr] + r_hi) & (j_arr < K - 1)
        if not alive.any():
            break
        ids = base_id + np.flatnonzero(alive)
        j0, m0, x0 = j_arr[alive], m_arr[alive], end[alive]
        # the next level's size before it is built: a level past the cap, or the deadline, ends
        # the enumeration here (without a proof) rather than after building it
        children = int(sum(int(np.count_nonzero(j0 + jn < K)) * (min(jn, cap) + 1) for jn in range(1, K)))
        if total + children > max_prefixes or deadline.expired():
            complete = False
            break
        SA0 = np.concatenate([SA[alive], start[alive][:, None]], axis=1)
        SB0 = np.concatenate([SB[alive], end[alive][:, None]], axis=1)
        src_l, j_l, c_l = [], [], []
        for jn in range(1, K):
            for c in range(0, min(jn, cap) + 1):
                sel = np.flatnonzero(j0 + jn < K)
                if len(sel):
                    src_l.append(sel)
                    j_l.append(j0[sel] + jn)
                    c_l.append(np.full(len(sel), c, dtype=np.int64))
        if not src_l:
            break
        src = np.concatenate(src_l)
        j_arr = np.concatenate(j_l)
        m_arr = m0[src] + np.concatenate(c_l)
        if q_period is not None:
            m_arr = m_arr % q_period
        start = x0[src]
        parent = ids[src]
        SA, SB = SA0[src], SB0[src]
    return _chains(finger, P, Q, PAR, complete)


def hand_chains(problem: Any, region: Region, stop: Any, budget: int | None) -> tuple[list[Chains], int]:
    """Every interacting finger's :func:`finger_chains` within what is left of ``budget`` (work:
    a prefix 1), each with its segments near the region marked: (the chains, the work done)."""
    chains: list[Chains] = []
    work = 0
    for f in problem.hand.fingers:
        if not problem.interacting(f):
            continue
        cap = MAX_PREFIXES if budget is None else max(0, min(MAX_PREFIXES, budget - work))
        ch = finger_chains(f, region, stop, cap)
        work += len(ch)
        ch.near = seg_box_distance(region, ch.p, ch.q) <= region.reach
        chains.append(ch)
    return chains, work


def region_of(problem: Any) -> Region:
    """The problem's free region: its centre box about the object's reference point, the
    section at the given pose."""
    obj, free = problem.object, problem.free
    assert free is not None
    wx, wy = free.half_widths
    c = reference_point(obj)
    return Region(complex(c.real - wx, c.imag - wy), complex(c.real + wx, c.imag + wy), obj.section, problem.tol)


def _chains(finger: Finger, P: list, Q: list, PAR: list, complete: bool) -> Chains:
    if not P:
        empty = np.zeros(0, dtype=complex)
        return Chains(finger, empty, empty, np.zeros(0, dtype=np.int64), complete)
    return Chains(finger, np.concatenate(P), np.concatenate(Q), np.concatenate(PAR), complete)


def _frames(p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    d = q - p
    L = np.abs(d)
    t = d / np.where(L > 0, L, 1.0)
    return t, 1j * t, L


def _contact_line(region: Region, p: np.ndarray, t: np.ndarray, nu: np.ndarray):
    """The line of reference points at which the section touches the line of segments from
    ``p`` (direction ``t``) on its ``nu`` side: ``nu . c = rhs``, and the range ``[lo, hi]`` of
    the support set's ``t`` coordinate relative to the reference point (the contact's feet are
    ``t . (c - p) + [lo, hi]``)."""
    s, lo, hi = region.section.support(nu, t, region.tol)
    ref = region.ref
    tr = _dot(t, ref)
    return _dot(nu, p) - s + _dot(nu, ref), lo - tr, hi - tr


def _pair_points(region: Region, A: Chains, ia: np.ndarray, B: Chains, ib: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference points at which the section touches the lines of segments ``A[ia]`` and
    ``B[ib]``, every choice of sides, whose contacts' feet lie on both segments and which lie in
    the box: (points, index into the pairs, side code)."""
    tol = region.tol
    pa, qa, pb, qb = A.p[ia], A.q[ia], B.p[ib], B.q[ib]
    ta, na, La = _frames(pa, qa)
    tb, nb, Lb = _frames(pb, qb)
    det = na.real * nb.imag - na.imag * nb.real
    ok = np.abs(det) > PARALLEL_SIN
    outs, idx, codes = [], [], []
    la, lb = A.contact_lines(region), B.contact_lines(region)
    for code, (sa, sb) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        # (sa na) . c = ra, (sb nb) . c = rb
        ra, alo, ahi = (x[ia] for x in la[sa])
        rb, blo, bhi = (x[ib] for x in lb[sb])
        ua, ub = sa * na, sb * nb
        safe = np.where(ok, sa * sb * det, 1.0)
        cx = (ra * ub.imag - rb * ua.imag) / safe
        cy = (ua.real * rb - ub.real * ra) / safe
        c = cx + 1j * cy
        fa = ((c - pa) * np.conj(ta)).real
        fb = ((c - pb) * np.conj(tb)).real
        good = (ok & (fa + ahi >= -tol) & (fa + alo <= La + tol) & (fb + bhi >= -tol) & (fb + blo <= Lb + tol)
                & region.contains(c))
        sel = np.flatnonzero(good)
        outs.append(c[sel])
        idx.append(sel)
        codes.append(np.full(len(sel), code))
    return np.concatenate(outs), np.concatenate(idx), np.concatenate(codes)


def _nearest_on_family(target: complex, c0: complex, d: complex, t_lo: float, t_hi: float,
                       blocked: list[tuple[float, float]]) -> float | None:
    """The ``t`` in ``[t_lo, t_hi]`` outside every open interval of ``blocked`` nearest to the
    projection of ``target`` on the line ``c0 + t d``."""
    free = _free_pieces(t_lo, t_hi, blocked)
    if not free:
        return None
    t0 = ((target - c0) * d.conjugate()).real
    best = None
    for x, y in free:
        t = min(max(t0, x), y)
        if best is None or abs(t - t0) < abs(best - t0):
            best = t
    return best


def _free_pieces(t_lo: float, t_hi: float, blocked: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """``[t_lo, t_hi]`` less the open intervals of ``blocked``: its closed pieces."""
    if t_lo > t_hi:
        return []
    free = [(t_lo, t_hi)]
    for a, b in blocked:
        nxt = []
        for x, y in free:
            if b <= x or a >= y:
                nxt.append((x, y))
                continue
            if a > x:
                nxt.append((x, a))
            if b < y:
                nxt.append((b, y))
        free = nxt
    return free


def _box_intervals(region: Region, c0: np.ndarray, d, slack: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_box_interval` of many lines (directions ``d``: one, or one per line); ``slack``
    the box's (default the tolerance; a family's point picked at an end of its interval takes
    :attr:`Region.family_tol`, so that the verifier's closed rule ``<= w + tol`` holds it after
    the rounding of the object's placement)."""
    t = region.tol if slack is None else slack
    d = np.broadcast_to(np.asarray(d, dtype=complex), np.shape(c0))
    a = np.full(len(c0), -np.inf)
    b = np.full(len(c0), np.inf)
    for v0, vd, lo, hi in ((c0.real, d.real, region.lo.real - t, region.hi.real + t),
                           (c0.imag, d.imag, region.lo.imag - t, region.hi.imag + t)):
        flat = np.abs(vd) < 1e-300
        inside = (v0 >= lo) & (v0 <= hi)
        safe = np.where(flat, 1.0, vd)
        t1, t2 = (lo - v0) / safe, (hi - v0) / safe
        a = np.where(flat, np.where(inside, a, np.inf), np.maximum(a, np.minimum(t1, t2)))
        b = np.where(flat, np.where(inside, b, -np.inf), np.minimum(b, np.maximum(t1, t2)))
    return a, b


def _contact_spans(region: Region, ch: Chains, ids: np.ndarray | None = None
                   ) -> dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Per side, every segment's contact line ``c0 + t d`` (``d`` the segment's direction) and
    the range ``[t0, t1]`` of it where the segment can be a contact: the feet rule, then the
    ends moved out of the open intervals where one of the chain's own earlier segments comes
    nearer than the penetration radius (:meth:`Chains.clear` rejects those poses; the
    intervals a hair narrower than its rule, so that the spans are a superset of what it
    accepts), the latter for the segments near the region among ``ids`` (default: all of them;
    the others' spans are the feet rule's alone, a superset). Memoised on the chain, the cut
    made once per segment when it is first asked for: the region's box does not enter."""
    memo = getattr(ch, "_spans", None)
    if memo is None:
        t, _n, L = _frames(ch.p, ch.q)
        n = 1j * t
        lines = ch.contact_lines(region)
        tol = region.tol
        memo = {}
        for sg in (1, -1):
            rhs, lo, hi = lines[sg]
            nu = sg * n
            c0 = ch.p + (rhs - _dot(nu, ch.p)) * nu
            memo[sg] = (c0, t, -tol - hi, L + tol - lo)
        ch._spans = memo
        ch._cut = np.zeros(len(ch), dtype=bool)  # the segments whose spans are cut
    anc = ch.ancestor_table()[:, 1:]  # the chain's earlier segments (-1: none)
    band = region.tol + region.margin + 1e-12 * (1.0 + float(region.section.size))
    rho_r = float(region.section.inner_radius)
    near = ch.near if ch.near is not None else np.ones(len(ch), dtype=bool)
    ask = np.arange(len(ch)) if ids is None else np.asarray(ids, dtype=np.int64)
    rows = np.unique(ask[near[ask] & ~ch._cut[ask]])
    if not len(rows) or not anc.shape[1] or not rho_r > band:
        ch._cut[rows] = True
        return memo
    has = anc >= 0
    safe = np.where(has, anc, 0)
    for sg in (1, -1):
        c0, t, t0, t1 = memo[sg]
        for start in range(0, len(rows), CHUNK):
            sl = rows[start:start + CHUNK]
            k_lo, k_hi, cut = penetration_intervals(c0[sl, None], t[sl, None], ch.p[safe[sl]], ch.q[safe[sl]],
                                                    rho_r, band)
            cut &= has[sl]
            a, b = t0[sl], t1[sl]
            for _ in range(anc.shape[1]):  # an end inside an interval moves to its edge, until none is
                in_lo = cut & (k_lo < a[:, None]) & (a[:, None] < k_hi)
                in_hi = cut & (k_lo < b[:, None]) & (b[:, None] < k_hi)
                if not in_lo.any() and not in_hi.any():
                    break
                a = np.maximum(a, np.where(in_lo, k_hi, -np.inf).max(axis=1))
                b = np.minimum(b, np.where(in_hi, k_lo, np.inf).min(axis=1))
            t0[sl], t1[sl] = a, b
    ch._cut[rows] = True
    return memo


def _in_box(box: Region, ch: Chains, ids: np.ndarray) -> np.ndarray:
    """Per segment ``ids[m]``: whether its contact line, either side, within the feet rule
    (:func:`_contact_spans`, a superset of where it can be a contact), meets the box (with the
    tolerance): the segments that can take part in a pose there."""
    spans = _contact_spans(box, ch, ids[:0])
    out = np.zeros(len(ids), dtype=bool)
    for sg in (1, -1):
        c0, t, t0, t1 = (x[ids] for x in spans[sg])
        b_lo, b_hi = _box_intervals(box, c0, t)
        out |= np.maximum(t0, b_lo) <= np.minimum(t1, b_hi)
    return out


def _contact_pieces(region: Region, ch: Chains, ids: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The reference points at which segment ``ids[m]`` can be a contact (either side): its
    :func:`_contact_spans` clipped by the region's box, cut in pieces no longer than ``h``:
    (the pieces' midpoints, the index ``m`` of each)."""
    mids, owners = [], []
    spans = _contact_spans(region, ch, ids[:0])
    clip = {}
    for sg in (1, -1):  # the feet rule clipped by the box first: only what is left is cut
        c0, t, t0, t1 = (x[ids] for x in spans[sg])
        clip[sg] = _box_intervals(region, c0, t)
        b_lo, b_hi = clip[sg]
        clip[sg] += (np.flatnonzero(np.maximum(t0, b_lo) <= np.minimum(t1, b_hi)),)
    spans = _contact_spans(region, ch, ids[np.union1d(clip[1][2], clip[-1][2])])
    for sg in (1, -1):
        c0, t, t0, t1 = (x[ids] for x in spans[sg])
        b_lo, b_hi, _live = clip[sg]
        t0, t1 = np.maximum(t0, b_lo), np.minimum(t1, b_hi)
        live = np.flatnonzero(t0 <= t1)
        if not len(live):
            continue
        span = t1[live] - t0[live]
        count = np.maximum(1, np.ceil(span / h)).astype(np.int64)
        own = np.repeat(live, count)
        first = np.repeat(np.cumsum(count) - count, count)
        k = np.arange(len(own)) - first
        step = (span / count)[np.searchsorted(np.cumsum(count), np.arange(len(own)), side="right")]
        mids.append(c0[own] + (t0[own] + (k + 0.5) * step) * t[own])
        owners.append(own)
    if not mids:
        return np.zeros(0, dtype=complex), np.zeros(0, dtype=np.int64)
    return np.concatenate(mids), np.concatenate(owners)


def _cross_pairs(region: Region, A: Chains, ia: np.ndarray, B: Chains, ib: np.ndarray) -> Iterator[np.ndarray]:
    """The pairs ``(m, j)`` of segments ``A[ia[m]]``, ``B[ib[j]]`` whose contact lines' pieces
    (:func:`_contact_pieces`) lie in the same or neighbouring cells of a grid over the box: a
    superset of the pairs that :func:`_pair_points` can accept (its point lies on both clipped
    lines; two pieces no longer than ``h`` that share a point have midpoints within ``h`` of
    each other, and a cell is wider than that), as rows of ``(n, 2)`` arrays, one per chunk of
    A's pieces (a pair may come again in another chunk)."""
    span = max(region.hi.real - region.lo.real, region.hi.imag - region.lo.imag, region.tol)
    cells = int(min(512, max(1, math.sqrt(len(ia) + len(ib)))))
    h = span / cells
    size = h * (1.0 + 1e-6)  # the pieces are clipped by the rules _pair_points applies: no margin but rounding
    ma, oa = _contact_pieces(region, A, ia, h)
    mb, ob = _contact_pieces(region, B, ib, h)
    if not len(ma) or not len(mb):
        return
    width = int(math.ceil(span / size)) + 4

    def key(m: np.ndarray, dx: int = 0, dy: int = 0) -> np.ndarray:
        gx = np.floor((m.real - region.lo.real) / size).astype(np.int64) + 2 + dx
        gy = np.floor((m.imag - region.lo.imag) / size).astype(np.int64) + 2 + dy
        return gx * width + gy

    order = np.argsort(key(mb), kind="stable")
    kb, ob = key(mb)[order], ob[order]
    for start in range(0, len(ma), CHUNK):  # A's pieces a chunk at a time: the caller looks at the deadline
        mc, oc = ma[start:start + CHUNK], oa[start:start + CHUNK]
        out = []
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                ka = key(mc, dx, dy)
                lo = np.searchsorted(kb, ka, side="left")
                cnt = np.searchsorted(kb, ka, side="right") - lo
                if not cnt.any():
                    continue
                rows = np.repeat(np.arange(len(ka)), cnt)
                first = np.repeat(np.cumsum(cnt) - cnt, cnt)
                cols = np.repeat(lo, cnt) + np.arange(len(rows)) - first
                out.append(oc[rows] * len(ib) + ob[cols])
        if out:
            code = np.unique(np.concatenate(out))
            yield np.stack([code // len(ib), code % len(ib)], axis=1)


def _box_interval(region: Region, c0: complex, d: complex, slack: float | None = None) -> tuple[float, float]:
    """The ``t`` range where ``c0 + t d`` lies in the box (with the tolerance, or ``slack``)."""
    a, b = _box_intervals(region, np.array([c0]), d, slack)
    return float(a[0]), float(b[0])
