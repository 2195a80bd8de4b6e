"""Free pose of a disc (docs/contract.md, free pose): where a circle or a cylinder must be for the
hand to grasp it, within the problem's region, decided with the controls and the forces.

**Structure.** A contact of a disc of radius ``r`` is one equation linear in its centre,
``n . (c - x_{k-1}) = r`` (``n`` the phalanx's unit normal on the disc's side). A grasp's pose
therefore solves a determined subset of its contacts' equations exactly:

* **two contacts on lines that are not parallel** fix the centre (a *point* pose);
* contacts on **parallel lines only** leave a segment of centres along them: two lines facing
  each other ``2 r`` apart (the frictionless antiparallel pair), or one line when a load can be
  held by one contact. Along such a segment the normals, the contact frames and the forces do not
  change, so its graspable part is the segment less the open intervals where another phalanx of
  the fingers' chains penetrates (each an interval: the distance from a moving point to a
  segment is convex): its point nearest the given pose is exact.

**Search.** Every finger's canonical configurations are enumerated level by level (the
extended phalanges in order, the rotations of a block first; rotations mod ``q`` when
``omega = 2 pi p / q``), each new segment checked against its chain by the verifier's
self-intersection rule, and cut: a prefix whose tip cannot reach a disc of the region any more
ends there (its descendants add segments that touch nothing), and one with a segment inside
every disc of the region dies. The candidate poses are solved from every pair of segments near
the region (in one chain, or of two fingers), every antiparallel pair and, with a load, every
single segment; those in the region are decided nearest first by the exact fixed-pose method
the problem names (its own verdict at that pose: a grasp, or a proof that there is none there).

**What is proven.** The candidates are every pose of the region at which a determined subset of
some configuration's contacts' equations holds exactly (the contract's definition of a free
pose's answer); every one is decided exactly, so when the enumeration and every decision are
complete, ``nearest`` is optimal and no grasp is ``infeasible``. The fixed-pose method's own
tolerance band applies at each pose; poses graspable only inside the band of every contact at
once are not candidates (docs/proofs.md, free pose).
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..check.result import Candidate
from ..check.verify import Verifier
from ..geometry import meet_eps, new_segment_meets
from ..geometry.kinematics import direction_table, orientation_period, phalanx_lengths
from ..geometry.plane import point_segment_distance
from ..model.methods import Objective
from ..model.pose import moved, pose_distance
from ..model.schema import POSE_WORK, Finger, Problem
from ..model.status import Status
from .backends.base import BackendOutcome, SolveOptions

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
    #: the segments that may touch a disc of the region (within r + tol of its box)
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

    def clear(self, ids: np.ndarray, centres: np.ndarray, rho: float) -> np.ndarray:
        """Per (segment ``ids[m]``, centre ``centres[m]``): no segment of its chain up to it is
        nearer than ``rho`` (a pose where a contact's own configuration penetrates holds no grasp
        with that configuration, so the pair that gave it gives nothing)."""
        out = np.ones(len(ids), dtype=bool)
        table = self.ancestor_table()
        for lo in range(0, len(ids), CHUNK):
            rows = table[ids[lo:lo + CHUNK]]
            c = centres[lo:lo + CHUNK, None]
            valid = rows >= 0
            safe = np.where(valid, rows, 0)
            d = point_segment_distance(np.broadcast_to(c, safe.shape), self.p[safe], self.q[safe])
            out[lo:lo + CHUNK] = ~((d < rho) & valid).any(axis=1)
        return out

    def ancestors(self, i: int) -> list[int]:
        out = []
        a = int(self.parent[i])
        while a >= 0:
            out.append(a)
            a = int(self.parent[a])
        return out


@dataclass(frozen=True)
class Region:
    """The centres' box ``[lo, hi]`` (complex corners) and the radius, with the tolerance."""

    lo: complex
    hi: complex
    radius: float
    tol: float

    @property
    def penetration(self) -> float:
        """Nearer than this to a centre, a segment penetrates the disc there: the verifier's
        ``r - tol``, less a rounding margin, so that nothing the verifier would let pass is cut."""
        return self.radius - self.tol - PEN_SLACK * (1.0 + self.radius)

    @property
    def corners(self) -> list[complex]:
        return [complex(x, y) for x in (self.lo.real, self.hi.real) for y in (self.lo.imag, self.hi.imag)]

    def contains(self, c: np.ndarray) -> np.ndarray:
        t = self.tol
        return ((c.real >= self.lo.real - t) & (c.real <= self.hi.real + t)
                & (c.imag >= self.lo.imag - t) & (c.imag <= self.hi.imag + t))

    def box_distance(self, x: np.ndarray) -> np.ndarray:
        """Distance from points to the box."""
        dx = np.maximum(np.maximum(self.lo.real - x.real, 0.0), x.real - self.hi.real)
        dy = np.maximum(np.maximum(self.lo.imag - x.imag, 0.0), x.imag - self.hi.imag)
        return np.hypot(dx, dy)


def _seg_box_distance(region: Region, p: np.ndarray, q: np.ndarray) -> np.ndarray:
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
    r_hi = region.radius + region.tol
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
        # a segment inside every disc of the region (every box corner nearer than r - tol) kills its subtree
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


def _pair_points(region: Region, pa, qa, pb, qb) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres tangent (at the region's radius) to the lines of segments a and b, every choice of
    sides, whose feet lie on both segments and which lie in the box: (centres, index into the
    pairs, side code)."""
    r, tol = region.radius, region.tol
    ta, na, La = _frames(pa, qa)
    tb, nb, Lb = _frames(pb, qb)
    det = na.real * nb.imag - na.imag * nb.real
    ok = np.abs(det) > PARALLEL_SIN
    outs, idx, codes = [], [], []
    for code, (sa, sb) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        # (c - pa) . (sa na) = r, (c - pb) . (sb nb) = r
        ra = r * sa + (pa.real * na.real + pa.imag * na.imag)
        rb = r * sb + (pb.real * nb.real + pb.imag * nb.imag)
        safe = np.where(ok, det, 1.0)
        cx = (ra * nb.imag - rb * na.imag) / safe
        cy = (na.real * rb - nb.real * ra) / safe
        c = cx + 1j * cy
        fa = ((c - pa) * np.conj(ta)).real
        fb = ((c - pb) * np.conj(tb)).real
        good = ok & (fa >= -tol) & (fa <= La + tol) & (fb >= -tol) & (fb <= Lb + tol) & region.contains(c)
        sel = np.flatnonzero(good)
        outs.append(c[sel])
        idx.append(sel)
        codes.append(np.full(len(sel), code))
    return np.concatenate(outs), np.concatenate(idx), np.concatenate(codes)


def _penetration_interval(c0: complex, d: complex, p: complex, q: complex, rho: float) -> tuple[float, float] | None:
    """The open interval of ``t`` where ``c0 + t d`` (``|d| = 1``) is nearer than ``rho`` to the
    segment ``pq`` (a stadium met by a line: one interval), or None."""
    lo, hi = math.inf, -math.inf
    for x in (p, q):  # the two end discs
        rel = c0 - x
        b = (rel * d.conjugate()).real
        cq = abs(rel) ** 2 - rho * rho
        disc = b * b - cq
        if disc > 0:
            s = math.sqrt(disc)
            lo, hi = min(lo, -b - s), max(hi, -b + s)
    seg = q - p
    L = abs(seg)
    if L > 0:  # the rectangle: |normal offset| < rho and the foot within the segment
        t_ = seg / L
        n_ = 1j * t_
        off0, offd = ((c0 - p) * n_.conjugate()).real, (d * n_.conjugate()).real
        al0, ald = ((c0 - p) * t_.conjugate()).real, (d * t_.conjugate()).real
        a, b = -math.inf, math.inf
        for v0, vd, vlo, vhi in ((off0, offd, -rho, rho), (al0, ald, 0.0, L)):
            if abs(vd) < 1e-300:
                if not vlo < v0 < vhi:
                    a, b = math.inf, -math.inf
                continue
            t1, t2 = (vlo - v0) / vd, (vhi - v0) / vd
            a, b = max(a, min(t1, t2)), min(b, max(t1, t2))
        if a < b:
            lo, hi = min(lo, a), max(hi, b)
    return (lo, hi) if lo < hi else None


def _nearest_on_family(target: complex, c0: complex, d: complex, t_lo: float, t_hi: float,
                       blocked: list[tuple[float, float]]) -> float | None:
    """The ``t`` in ``[t_lo, t_hi]`` outside every open interval of ``blocked`` nearest to the
    projection of ``target`` on the line ``c0 + t d``."""
    if t_lo > t_hi:
        return None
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
    if not free:
        return None
    t0 = ((target - c0) * d.conjugate()).real
    best = None
    for x, y in free:
        t = min(max(t0, x), y)
        if best is None or abs(t - t0) < abs(best - t0):
            best = t
    return best


def _box_intervals(region: Region, c0: np.ndarray, d: complex) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_box_interval` of many lines of one direction ``d``."""
    t = region.tol
    a = np.full(len(c0), -np.inf)
    b = np.full(len(c0), np.inf)
    for v0, vd, lo, hi in ((c0.real, d.real, region.lo.real - t, region.hi.real + t),
                           (c0.imag, d.imag, region.lo.imag - t, region.hi.imag + t)):
        if abs(vd) < 1e-300:
            inside = (v0 >= lo) & (v0 <= hi)
            a = np.where(inside, a, np.inf)
            b = np.where(inside, b, -np.inf)
            continue
        t1, t2 = (lo - v0) / vd, (hi - v0) / vd
        a, b = np.maximum(a, np.minimum(t1, t2)), np.minimum(b, np.maximum(t1, t2))
    return a, b


def _box_interval(region: Region, c0: complex, d: complex) -> tuple[float, float]:
    """The ``t`` range where ``c0 + t d`` lies in the box (with the tolerance)."""
    a, b = _box_intervals(region, np.array([c0]), d)
    return float(a[0]), float(b[0])


@dataclass
class _Pose:
    center: complex
    distance: float
    how: str  # "pair", "antiparallel", "single"


@dataclass
class _Search:
    problem: Problem
    region: Region
    chains: list[Chains]
    #: False when the deadline cut the candidates short
    complete: bool = True

    def _blocked(self, c0: complex, d: complex, owners: list[tuple[int, int]],
                 skip: set[tuple[int, int]]) -> list[tuple[float, float]]:
        """The open intervals of ``t`` where a segment of the owners' chains (but ``skip``)
        penetrates the disc centred at ``c0 + t d``."""
        rho = self.region.penetration
        out = []
        for ci, i in owners:
            ch = self.chains[ci]
            for a in [i, *ch.ancestors(i)]:
                if (ci, a) in skip:
                    continue
                iv = _penetration_interval(c0, d, complex(ch.p[a]), complex(ch.q[a]), rho)
                if iv is not None:
                    out.append(iv)
        return out

    def family_poses(self, target: complex, with_singles: bool, stop: Any) -> list[_Pose]:
        """The nearest graspable point of every antiparallel pair's and (with a load) every
        single segment's segment of centres (module docstring)."""
        r, tol = self.region.radius, self.region.tol
        out: list[_Pose] = []
        near_ids = [np.flatnonzero(ch.near) for ch in self.chains]
        owner = [(ci, int(i)) for ci, ids in enumerate(near_ids) for i in ids]
        n = len(owner)
        if not n:
            return out
        P = np.concatenate([ch.p[ids] for ch, ids in zip(self.chains, near_ids, strict=True)])
        Q = np.concatenate([ch.q[ids] for ch, ids in zip(self.chains, near_ids, strict=True)])
        T, N, L = _frames(P, Q)
        if with_singles:
            for k, (ci, i) in enumerate(owner):
                if stop.expired():
                    self.complete = False
                    break
                t_ = complex(T[k])
                for side in (1, -1):
                    c0 = complex(P[k]) + side * r * complex(N[k])
                    lo, hi = _box_interval(self.region, c0, t_)
                    lo, hi = max(lo, -tol), min(hi, float(L[k]) + tol)
                    if lo > hi:
                        continue
                    t = _nearest_on_family(target, c0, t_, lo, hi, self._blocked(c0, t_, [(ci, i)], {(ci, i)}))
                    if t is not None:
                        c = c0 + t * t_
                        out.append(_Pose(c, abs(c - target), "single"))
        # antiparallel pairs: parallel lines 2 r apart (within tol), grouped by direction mod pi
        ang = np.mod(np.angle(T), math.pi)
        order = np.argsort(ang)
        cuts = np.flatnonzero(np.diff(ang[order]) > PARALLEL_SIN) + 1
        groups = np.split(order, cuts)
        if len(groups) > 1 and abs(ang[order[0]] + math.pi - ang[order[-1]]) <= PARALLEL_SIN:
            groups[0] = np.concatenate([groups.pop(), groups[0]])  # directions near 0 and near pi are one
        chain_of = np.concatenate([np.full(len(ids), ci) for ci, ids in enumerate(near_ids)])
        seg_of = np.concatenate(near_ids).astype(np.int64)
        width = max(ch.finger.phalanges for ch in self.chains)
        anc = np.concatenate([np.pad(ch.ancestor_table()[ids], ((0, 0), (0, width - ch.finger.phalanges)),
                                     constant_values=-1) for ch, ids in zip(self.chains, near_ids, strict=True)])
        for g in groups:
            if len(g) < 2:
                continue
            if stop.expired():
                self.complete = False
                break
            t_ref = complex(T[g[0]])
            n_ref = 1j * t_ref
            off = (P[g] * np.conj(n_ref)).real  # each line's offset along the group's normal
            srt = np.argsort(off)
            gs, os_ = g[srt], off[srt]
            lo_j = np.searchsorted(os_, os_ + 2 * r - tol, side="left")
            hi_j = np.searchsorted(os_, os_ + 2 * r + tol, side="right")
            cnt = np.maximum(hi_j - lo_j, 0)
            if not cnt.any():
                continue
            # the pairs in chunks of about PAIR_CHUNK, the deadline looked at between them
            bounds = np.searchsorted(np.cumsum(cnt), np.arange(PAIR_CHUNK, int(cnt.sum()) + PAIR_CHUNK, PAIR_CHUNK))
            first = 0
            for last in list(bounds + 1):
                if stop.expired():
                    self.complete = False
                    break
                rows = np.arange(first, min(int(last), len(gs)))
                first = int(last)
                if not len(rows) or not cnt[rows].any():
                    continue
                a_idx = np.repeat(rows, cnt[rows])
                starts = np.repeat(lo_j[rows] - np.concatenate([[0], np.cumsum(cnt[rows])[:-1]]), cnt[rows])
                b_idx = starts + np.arange(len(a_idx))
                out += self._antiparallel(target, gs[a_idx], gs[b_idx], P, Q, owner, chain_of, seg_of, anc,
                                          t_ref, stop)
        return out

    def _antiparallel(self, target: complex, A: np.ndarray, B: np.ndarray, P: np.ndarray, Q: np.ndarray,
                      owner: list[tuple[int, int]], chain_of: np.ndarray, seg_of: np.ndarray, anc: np.ndarray,
                      t_ref: complex, stop: Any) -> list[_Pose]:
        """The families of the pairs (A, B) of parallel lines 2 r apart (B's offset the larger)."""
        r, tol = self.region.radius, self.region.tol
        n_ref = 1j * t_ref
        out: list[_Pose] = []
        # both feet ranges along the group's direction must meet
        pa0, pa1 = (P[A] * np.conj(t_ref)).real, (Q[A] * np.conj(t_ref)).real
        pb0, pb1 = (P[B] * np.conj(t_ref)).real, (Q[B] * np.conj(t_ref)).real
        lo = np.maximum(np.minimum(pa0, pa1), np.minimum(pb0, pb1)) - tol
        hi = np.minimum(np.maximum(pa0, pa1), np.maximum(pb0, pb1)) + tol
        keep = lo <= hi
        # two segments of one finger meet in a configuration only when one is the other's ancestor
        same = chain_of[A] == chain_of[B]
        b_anc = (anc[A] == seg_of[B][:, None]).any(axis=1)  # b is an ancestor of a
        a_anc = (anc[B] == seg_of[A][:, None]).any(axis=1)
        keep &= ~same | b_anc | a_anc
        # the midline (r from a's line towards b's) must cross the box where both feet are
        c0s = ((P[A] * np.conj(n_ref)).real + r) * n_ref
        blo, bhi = _box_intervals(self.region, c0s, t_ref)
        lo, hi = np.maximum(lo, blo), np.minimum(hi, bhi)
        keep &= lo <= hi
        for m, (a, b, t_lo, t_hi) in enumerate(zip(A[keep], B[keep], lo[keep], hi[keep], strict=True)):
            if m % 256 == 255 and stop.expired():
                self.complete = False
                break
            (ca, ia), (cb, ib) = owner[a], owner[b]
            if ca == cb:
                owners = [(ca, ia)] if ib in self.chains[ca].ancestors(ia) else [(cb, ib)]
            else:
                owners = [(ca, ia), (cb, ib)]
            # the midline: r from a's line towards b's; t along the group's direction
            oa = float((P[a] * np.conj(n_ref)).real)
            c0 = (oa + r) * n_ref
            t = _nearest_on_family(target, c0, t_ref, float(t_lo), float(t_hi),
                                   self._blocked(c0, t_ref, owners, {(ca, ia), (cb, ib)}))
            if t is not None:
                c = c0 + t * t_ref
                out.append(_Pose(c, abs(c - target), "antiparallel"))
        return out

    def pair_poses(self, target: complex, stop: Any) -> list[_Pose]:
        """Every point pose (two non-parallel tangent lines) in the region at which neither
        contact's own chain penetrates."""
        found: list[np.ndarray] = []
        rho = self.region.penetration
        # within one finger: each near segment with each near ancestor
        for ch in self.chains:
            if stop.expired():
                self.complete = False
                break
            near = np.flatnonzero(ch.near)
            if len(near) < 2:
                continue
            b = near
            a = ch.parent[b]
            while True:
                if stop.expired():
                    self.complete = False
                    break
                live = a >= 0
                if not live.any():
                    break
                bb, aa = b[live], a[live]
                use = ch.near[aa]
                if use.any():
                    b_use = bb[use]
                    c, i, _code = _pair_points(self.region, ch.p[aa[use]], ch.q[aa[use]], ch.p[b_use], ch.q[b_use])
                    found.append(c[ch.clear(b_use[i], c, rho)])
                b, a = bb, ch.parent[aa]
        # across fingers: every near segment of one with every near segment of another
        for x in range(len(self.chains)):
            for y in range(x + 1, len(self.chains)):
                A, B = self.chains[x], self.chains[y]
                ia, ib = np.flatnonzero(A.near), np.flatnonzero(B.near)
                if not len(ia) or not len(ib):
                    continue
                step = max(1, PAIR_CHUNK // len(ib))
                for s in range(0, len(ia), step):
                    if stop.expired():
                        self.complete = False
                        break
                    aa = np.repeat(ia[s:s + step], len(ib))
                    bb = np.tile(ib, len(ia[s:s + step]))
                    c, i, _code = _pair_points(self.region, A.p[aa], A.q[aa], B.p[bb], B.q[bb])
                    keep = A.clear(aa[i], c, rho)
                    keep[keep] = B.clear(bb[i][keep], c[keep], rho)
                    found.append(c[keep])
        if not found:
            return []
        c = np.concatenate(found)
        return [_Pose(complex(x), float(abs(x - target)), "pair") for x in c]


def _dedupe(poses: list[_Pose], tol: float) -> list[_Pose]:
    """Poses sorted by distance, those within ``tol`` of an earlier one dropped."""
    poses = sorted(poses, key=lambda p: (p.distance, p.center.real, p.center.imag))
    out: list[_Pose] = []
    cells: dict[tuple[int, int], list[complex]] = {}
    for p in poses:
        key = (math.floor(p.center.real / tol), math.floor(p.center.imag / tol))
        near = [c for dx in (-1, 0, 1) for dy in (-1, 0, 1) for c in cells.get((key[0] + dx, key[1] + dy), [])]
        if any(abs(c - p.center) <= tol for c in near):
            continue
        cells.setdefault(key, []).append(p.center)
        out.append(p)
    return out


def region_of(problem: Problem) -> Region:
    obj, free = problem.object, problem.free
    assert free is not None
    wx, wy = free.half_widths
    c = obj.center_c
    return Region(complex(c.real - wx, c.imag - wy), complex(c.real + wx, c.imag + wy), float(obj.radius),
                  problem.tol)


def solve_free(problem: Problem, backend: Any, options: SolveOptions) -> BackendOutcome:
    """The free-pose answer of ``problem`` (a disc with ``object.free``), each candidate pose
    decided by ``backend`` (an exact fixed-pose method) at that pose (module docstring)."""
    t0 = time.monotonic()
    obj = problem.object
    if obj.kind != "disc":
        raise ValueError(f"options.method: the free-pose search plans discs (circles, cylinders), not a {obj.shape}")
    if problem.free_keys != ("center",):
        raise ValueError("object.free: the free-pose search plans a free centre of one radius, "
                         f"not {problem.free_keys}")
    region = region_of(problem)
    target = obj.center_c
    stop = options.stop
    budget = options.work_budget
    chains = []
    work = 0
    for f in problem.hand.fingers:
        if not problem.interacting(f):
            continue
        cap = MAX_PREFIXES if budget is None else max(0, min(MAX_PREFIXES, budget - work))
        ch = finger_chains(f, region, stop, cap)
        work += len(ch)
        ch.near = _seg_box_distance(region, ch.p, ch.q) <= region.radius + region.tol
        chains.append(ch)
    search = _Search(problem, region, chains)
    poses = search.pair_poses(target, stop) + search.family_poses(target, problem.has_load, stop)
    complete = all(ch.complete for ch in chains) and search.complete
    poses = _dedupe(poses, region.tol)
    stats: dict[str, Any] = {"prefixes": sum(len(c) for c in chains), "candidate_poses": len(poses),
                             "candidates": dict(Counter(p.how for p in poses)),
                             "enumeration_time": time.monotonic() - t0}
    objective = options.objective
    sub_objective = Objective.FEASIBLE if objective == Objective.NEAREST else objective
    found: list[Candidate] = []
    undecided = 0
    decided = 0
    stopped_by = "" if complete else ("time_limit" if stop.expired() else "budget")
    for pose in poses:
        if stop.expired() or (budget is not None and work + POSE_WORK > budget):
            undecided += 1
            complete = False
            stopped_by = "time_limit" if stop.expired() else "budget"
            break
        work += POSE_WORK
        placed = moved(obj, pose.center)
        sub = problem.at(placed)
        sub_opts = replace(options, objective=sub_objective, max_solutions=1 if objective == Objective.NEAREST
                           else options.max_solutions, verifier=Verifier(sub))
        out = backend.solve(sub, sub_opts)
        decided += 1
        dist = pose_distance(obj, sub.object)
        if out.candidates:
            found += [replace(c, pose=placed, pose_distance=dist) for c in out.candidates]
            if objective in (Objective.NEAREST, Objective.FEASIBLE) and len(found) >= options.max_solutions:
                break
        elif out.status != Status.INFEASIBLE:
            undecided += 1
    if undecided and not stopped_by:
        stopped_by = "time_limit"
    stats.update({"poses_decided": decided, "poses_undecided": undecided, "work": work, "stopped_by": stopped_by,
                  "wall_time": time.monotonic() - t0})
    message = (f"{len(poses)} candidate pose(s) in the region, {decided} decided"
               + ("" if complete and not undecided else "; the search was cut short: not a proof"))
    if found:
        proven = complete and not undecided
        status = Status.OPTIMAL if proven else Status.FEASIBLE
        return BackendOutcome(status, found, "free-pose", message, stats)
    if complete and not undecided:
        return BackendOutcome(Status.INFEASIBLE, [], "free-pose", "no pose of the region is graspable: " + message,
                              stats)
    return BackendOutcome(Status.TIMEOUT, [], "free-pose", message, stats)
