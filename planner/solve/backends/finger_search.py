"""The configurations of one finger: a pruned, vectorised, breadth-first search of its control patterns.

The search space of one finger is every control pattern ``(u, v) in {0,1}^K x {0,1}^K``
(seed 000 eq. 11). It is explored breadth-first by *number of extended phalanges*: a node is a
canonical pattern, given by the ordered list of its extended phalanges ``j_1 < j_2 < ...`` and
their orientation counts ``m_{j_1} <= m_{j_2} <= ...``; its children extend one more phalanx
``j > j_last`` with ``c`` more rotations. Every node is a complete pattern (all later ``u = 0``).
A whole layer is expanded with numpy at once (chunked), so the per-node Python cost is nil.

Reductions, each exact for the verifier's definition of a grasp (planner.check.verify; the arguments
with their tolerance bands are docs/proofs.md sections 3 and 5):

* **Canonical rotations.** Only the orientation counts of extended phalanges change the
  geometry (a retracted phalanx is no segment, docs/conventions.md, fingers), so the ``v`` of a block of
  retracted phalanges and of the next extended one matter only through their sum ``c``: the
  canonical pattern puts the rotations first (``v = 1`` on the first ``c`` of them). Rotations
  after the last extended phalanx change nothing: canonical ``v = 0`` there.
* **Rotations mod q.** When ``omega = 2 pi p / q`` the directions ``m`` and ``m + q`` coincide
  (to rounding), so a block needs ``c <= q - 1`` only. Controls stay exact: the returned ``v``
  has exactly the rotations that were counted, the geometry is computed with the exact ``m``.
* **Permanent segments.** A new segment that enters the object (distance < r - tol) or meets an
  earlier phalanx illegally (a fold-back onto the previous extended phalanx, any contact with
  another) kills the node and its subtree: later controls never move earlier segments.
* **Reach.** When the remaining reach ``R_j = l_{j+1} + ... + l_K`` cannot bring any later
  segment within ``r + tol`` of the centre, every descendant has the node's contacts plus
  segments that touch nothing: the node itself (canonical completion ``u = 0``) dominates them
  (same contacts, fewer segments, fewer phalanges), so the subtree is cut. A child that adds a
  segment without a contact is never itself a candidate (its parent dominates it), and is
  dropped outright when it cannot reach the object any more.
* **Equilibrium relaxation (one interacting finger).** The possible future contact normals of a
  node all lie in the arc of directions of the circle points within ``R_j + tol`` of its tip.
  If the node's normals together with that whole arc lie in an open half plane, no descendant
  balances (frictionless forces ``alpha n`` with ``alpha >= 0`` balance iff the normals do not
  lie in an open half plane); the subtree is cut. For a single finger on a cylinder the moment
  condition is the force condition times the plane's height offset, so the same rule holds.

The enumeration (planner.solve.backends.enumeration) and the master build their searches on it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...geometry import (
    EquilibriumTest,
    arm_interval,
    meet_eps,
    new_segment_meets,
    normal_angle,
    normal_signature,
    penetrates,
    point_segment_distance,
    touch,
)
from ...geometry.kinematics import direction_table, orientation_period, phalanx_lengths
from ...model.schema import Finger, Problem

#: slack (rad) added to the arc of possible future normals
ARC_SLACK = 1e-9
#: relative slack on reach comparisons (times the finger's size)
REACH_RTOL = 1e-12

DEFAULT_CHUNK = 4096


@dataclass
class _Frontier:
    """Nodes with the same number ``d`` of extended phalanges (one BFS layer)."""

    d: int
    last: np.ndarray  # (N,) index of the last extended phalanx, 1-based (0: none)
    y: np.ndarray  # (N,) complex: tip minus base (the kinematics' cumulative sum)
    m: np.ndarray  # (N,) orientation count at the last extended phalanx
    sa: np.ndarray  # (N, d) complex segment starts
    sb: np.ndarray  # (N, d) complex segment ends
    idx: np.ndarray  # (N, d) extended phalanx indices, 1-based
    ms: np.ndarray  # (N, d) their orientation counts
    ang: np.ndarray  # (N, d) contact normal angle of each segment, NaN when no contact

    def __len__(self) -> int:
        return int(self.last.shape[0])

    @staticmethod
    def concat(parts: list[_Frontier], d: int) -> _Frontier:
        if not parts:
            return _Frontier.empty(d)
        return _Frontier(d, *(np.concatenate([getattr(p, k) for p in parts]) for k in
                              ("last", "y", "m", "sa", "sb", "idx", "ms", "ang")))

    @staticmethod
    def empty(d: int) -> _Frontier:
        return _Frontier(d, np.zeros(0, np.int64), np.zeros(0, complex), np.zeros(0, np.int64),
                         np.zeros((0, d), complex), np.zeros((0, d), complex), np.zeros((0, d), np.int64),
                         np.zeros((0, d), np.int64), np.zeros((0, d)))


@dataclass
class _Records:
    """Candidate configurations produced by one expansion (rows of the child layer)."""

    idx: np.ndarray
    ms: np.ndarray
    ang: np.ndarray
    sa: np.ndarray
    sb: np.ndarray


class FingerModel:
    """Precomputed tables of one finger against the object."""

    def __init__(self, finger: Finger, problem: Problem) -> None:
        self.finger = finger
        self.problem = problem
        self.k = k = finger.phalanges
        lengths = phalanx_lengths(finger)
        self.l1 = np.concatenate([[0.0], lengths])  # 1-based
        self.reach = np.concatenate([np.cumsum(lengths[::-1])[::-1], [0.0]])  # reach[j] = l_{j+1}+..+l_K
        self.dirs = direction_table(finger, k)
        self.base = finger.base_c
        self.eps = meet_eps(finger)
        self.size = float(np.sum(lengths)) + abs(self.base)
        obj = problem.object
        self.center = obj.center_c
        #: a disc: the circle's own rules and bounds (the arc of future normals); another section:
        #: its contact rule and distance bounds, no arc (docs/proofs.md, convex objects)
        self.round = obj.round
        self.section = obj.section
        self.r = float(obj.radius) if obj.round else float(obj.size)
        self.tol = problem.tol
        #: how far from the section a contact phalanx can be (the reach prunes' margin)
        self.slack = self.section.contact_slack(problem.tol)
        self.interacting = problem.interacting(finger)
        self.eq = EquilibriumTest.of(problem)
        self.q = orientation_period(finger.omega)
        opts: list[list[tuple[int, int]]] = []
        for last in range(k + 1):
            row = []
            for j in range(last + 1, k + 1):
                cmax = j - last if self.q is None else min(j - last, self.q - 1)
                row.extend((j, c) for c in range(cmax + 1))
            opts.append(row)
        width = max(1, max(len(r) for r in opts))
        self.nopt = np.array([len(r) for r in opts], dtype=np.int64)
        self.opt_j = np.zeros((k + 1, width), dtype=np.int64)
        self.opt_c = np.zeros((k + 1, width), dtype=np.int64)
        for last, row in enumerate(opts):
            for i, (j, c) in enumerate(row):
                self.opt_j[last, i] = j
                self.opt_c[last, i] = c
        # upto[last, j]: options of row ``last`` whose phalanx is <= j (rows are sorted by j)
        self.upto = np.zeros((k + 1, k + 1), dtype=np.int64)
        for last, row in enumerate(opts):
            js = np.array([jj for jj, _c in row], dtype=np.int64)
            self.upto[last] = np.searchsorted(js, np.arange(k + 1), side="right")

    def truncated(self, j: int) -> FingerModel:
        """The finger with phalanges ``j+1..K`` retracted for good: its search lists the
        configurations that use phalanges ``1..j`` only, a subset of this model's by the same
        rules (the meeting threshold and the reach slack stay this model's; the reach of the
        missing phalanges is 0, so it keeps alive only what this model keeps alive)."""
        if j >= self.k:
            return self
        fm = FingerModel(self.finger.model_copy(update={"phalanges": j}), self.problem)
        fm.eps, fm.size = self.eps, self.size
        return fm

    def root(self) -> _Frontier:
        f = _Frontier.empty(0)
        f.last = np.zeros(1, np.int64)
        f.y = np.zeros(1, complex)
        f.m = np.zeros(1, np.int64)
        f.sa = np.zeros((1, 0), complex)
        f.sb = np.zeros((1, 0), complex)
        f.idx = np.zeros((1, 0), np.int64)
        f.ms = np.zeros((1, 0), np.int64)
        f.ang = np.zeros((1, 0))
        return f

    def normal_arc(self, tip: np.ndarray, reach: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centre and half width of the arc of normals of contacts within ``reach`` of ``tip``: a
        future contact's foot lies within ``reach + tol`` of the tip, at an arm in the contact
        rule's band (geometry.arm_interval) from the centre."""
        r, tol = self.r, self.tol
        rel = tip - self.center
        d = np.abs(rel)
        rp = reach + tol + REACH_RTOL * self.size
        lo_r, hi_r = arm_interval(r, tol)
        if lo_r <= 1e-300:
            return np.angle(rel) + math.pi, np.full(tip.shape, math.pi)
        safe_d = np.where(d > 1e-300, d, 1.0)
        star = np.clip(np.sqrt(np.maximum(d * d - rp * rp, 0.0)), lo_r, hi_r)
        g = np.full(tip.shape, np.inf)
        for rho in (np.full(tip.shape, lo_r), np.full(tip.shape, hi_r), star):
            g = np.minimum(g, (d * d + rho * rho - rp * rp) / (2.0 * safe_d * rho))
        g = g - ARC_SLACK
        half = np.arccos(np.clip(g, -1.0, 1.0)) + ARC_SLACK
        half = np.where((g <= -1.0) | (d <= 1e-300), math.pi, half)
        half = np.where(g > 1.0, np.nan, half)
        return np.angle(rel) + math.pi, half

    def expand(self, fr: _Frontier, lo: int, hi: int, single: bool, max_depth: int,
               st: dict[str, int]) -> tuple[_Frontier, _Records]:
        """Children of nodes ``lo:hi`` of the layer: the next layer's part and the candidates.

        ``single``: equilibrium pruning (one interacting finger); candidates are the balanced
        children. Otherwise candidates are all children that add a contact.
        """
        d = fr.d
        last = fr.last[lo:hi]
        # children that extend phalanx j start at the node's tip; when even the whole remaining
        # chain l_j + ... + l_K = reach[j-1] cannot bring them within r + tol of the centre they
        # neither touch nor can reach (the rule below): they are not generated at all
        if self.round:
            gap = np.abs(self.base + fr.y[lo:hi] - self.center) - (self.r + self.tol + 4.0 * REACH_RTOL * self.size)
        else:
            gap = self.section.distance_lower(self.base + fr.y[lo:hi]) - (self.slack + 4.0 * REACH_RTOL * self.size)
        jmax = np.minimum(np.searchsorted(-self.reach, -gap, side="right"), self.k)
        nopt = self.upto[last, jmax]
        total = int(nopt.sum())
        st["nodes"] += total
        node = np.repeat(np.arange(lo, hi), nopt)
        within = np.arange(total) - np.repeat(np.cumsum(nopt) - nopt, nopt)
        lastn = fr.last[node]
        j = self.opt_j[lastn, within]
        mc = fr.m[node] + self.opt_c[lastn, within]
        y0 = fr.y[node]
        y1 = y0 + self.l1[j] * self.dirs[mc]
        a = self.base + y0
        b = self.base + y1
        center, r, tol = self.center, self.r, self.tol

        if self.round:
            dist = point_segment_distance(center, a, b)
            keep = ~penetrates(center, r, tol, dist=dist)
        else:
            dist = np.zeros(a.shape)
            keep = ~self.section.penetrates(a, b, tol)
        st["dead_penetration"] += int(total - keep.sum())
        sel = np.nonzero(keep)[0]
        node, j, mc, y1, a, b, dist = node[sel], j[sel], mc[sel], y1[sel], a[sel], b[sel], dist[sel]

        if d >= 1 and node.size:
            bad = new_segment_meets(fr.sa[node, :d], fr.sb[node, :d], a, b, self.eps)
            st["dead_self_intersection"] += int(bad.sum())
            sel = np.nonzero(~bad)[0]
            node, j, mc, y1, a, b, dist = node[sel], j[sel], mc[sel], y1[sel], a[sel], b[sel], dist[sel]

        reach = self.reach[j]
        if self.round:
            contact, foot, _dist = touch(center, r, tol, a, b, dist)
            new_ang = np.where(contact, normal_angle(center, foot), np.nan)
            reach_ok = (np.abs(b - center) - reach <= r + tol + REACH_RTOL * self.size) & (j < self.k)
        else:
            contact, normal, _p1, _p2, _line = self.section.arrays(a, b, tol)
            new_ang = np.where(contact, np.angle(normal), np.nan)
            reach_ok = (self.section.distance_lower(b) - reach <= self.slack + REACH_RTOL * self.size) & (j < self.k)
        if d + 1 >= max_depth:
            reach_ok[:] = False
        alive = contact | reach_ok
        st["dominated"] += int((~alive).sum())
        ang = np.concatenate([fr.ang[node], new_ang[:, None]], axis=1)

        if single and alive.any():
            if self.round:
                cen, half = self.normal_arc(b, reach)
            else:  # any normal may follow (the force test alone, on the node's own normals, cuts)
                cen, half = np.zeros(b.shape), np.full(b.shape, math.pi)
            half = np.where(reach_ok, half, np.nan)
            possible = np.zeros(alive.shape, dtype=bool)
            ai = np.nonzero(alive)[0]
            possible[ai] = self.eq.holds(ang[ai], cen[ai], half[ai])
            st["pruned_equilibrium"] += int((alive & ~possible).sum())
            alive &= possible
            reach_ok &= possible
            cand = np.zeros(alive.shape, dtype=bool)
            ci = np.nonzero(alive & contact)[0]
            if ci.size:
                cand[ci] = self.eq.holds(ang[ci]) & (np.sum(~np.isnan(ang[ci]), axis=1) >= self.eq.min_contacts)
        else:
            cand = contact.copy()
        st["evaluated"] += int(contact.sum())
        st["candidates"] += int(cand.sum())

        idx = np.concatenate([fr.idx[node], j[:, None]], axis=1)
        ms = np.concatenate([fr.ms[node], mc[:, None]], axis=1)
        sa = np.concatenate([fr.sa[node], a[:, None]], axis=1)
        sb = np.concatenate([fr.sb[node], b[:, None]], axis=1)
        ci = np.nonzero(cand)[0]
        recs = _Records(idx[ci], ms[ci], ang[ci], sa[ci], sb[ci])
        ei = np.nonzero(reach_ok)[0]
        child = _Frontier(d + 1, j[ei], y1[ei], mc[ei], sa[ei], sb[ei], idx[ei], ms[ei], ang[ei])
        return child, recs

    def controls(self, idx_row: np.ndarray, ms_row: np.ndarray) -> tuple[tuple[int, ...], tuple[int, ...]]:
        """Canonical (u, v) of a node: rotations first in each block, none after the last."""
        u = [0] * self.k
        v = [0] * self.k
        prev_j, prev_m = 0, 0
        for j, m in zip(idx_row.tolist(), ms_row.tolist(), strict=True):
            u[j - 1] = 1
            for pos in range(prev_j + 1, prev_j + 1 + (m - prev_m)):
                v[pos - 1] = 1
            prev_j, prev_m = j, m
        return tuple(u), tuple(v)




def _rebatch(parts: list[_Frontier], d: int, size: int, check) -> list[_Frontier]:
    """Small frontier pieces joined into batches of about ``size`` nodes (bounded concatenations)."""
    out: list[_Frontier] = []
    group: list[_Frontier] = []
    count = 0
    for p in parts:
        group.append(p)
        count += len(p)
        if count >= size:
            check()
            out.append(_Frontier.concat(group, d) if len(group) > 1 else group[0])
            group, count = [], 0
    if group:
        out.append(_Frontier.concat(group, d) if len(group) > 1 else group[0])
    return out


def finger_configurations(fm: FingerModel, check, stats: dict[str, int],
                          chunk: int = DEFAULT_CHUNK) -> list[dict[str, Any]]:
    """Every configuration of one finger that is valid alone and ends with a contact phalanx.

    Valid alone: no penetration, no self-intersection (docs/conventions.md, what a grasp is, rules 3-4). Complete up to
    dominance: any valid configuration that touches the object has the contacts of one of these
    with a superset of its segments (drop the trailing segments after its last contact phalanx,
    and every subtree that the reach rule cuts adds only segments that touch nothing), so no grasp
    is lost by using only these. Each is a dict: ``idx`` and ``ms`` (extended phalanges and their
    orientation counts, for :meth:`FingerModel.controls`), ``ang`` (contact normal angles, in
    phalanx order), ``sa`` / ``sb`` (complex segment ends), ``nphal`` (extended phalanges),
    ``sig`` (the normal signature of ``ang``, :func:`planner.geometry.normal_signature`).
    ``check()`` is called before every batch (the deadline); ``stats`` gets the search counters.
    In breadth-first order (fewest phalanges first, then the extended phalanges and their counts
    lexicographically): :class:`CandidateStream` run to its end.
    """
    stream = CandidateStream(fm, check, stats, chunk)
    stream.advance(math.inf)
    return stream.candidates()


class CandidateStream:
    """:func:`finger_configurations` a piece at a time, for the many-finger master's anytime
    search (``feasible``): :meth:`advance` runs it for a number of nodes, :meth:`candidates` gives
    the ones found so far in the breadth-first order of :func:`finger_configurations` (fewest
    phalanges, then extended phalanges and counts lexicographically; the same list once
    :attr:`done`).

    ``levels`` (phalanx counts ``J``, ascending; K is always the last): first the whole search of
    the finger restricted to phalanges ``1..J`` (:meth:`FingerModel.truncated`), then the next
    ``J``: the long phalanges, which decide most contacts, are combined every way before the
    short ones multiply the nodes (a soft ring hand at K = 32 has millions of nodes of tail
    variations). Each level's search goes depth first over batches (a batch's children before
    its siblings). A candidate found again at a later level is not added twice; the last level
    is the complete search, so the complete list is exactly :func:`finger_configurations`'."""

    def __init__(self, fm: FingerModel, check, stats: dict[str, int], chunk: int = DEFAULT_CHUNK,
                 levels: Sequence[int] = ()) -> None:
        for key in ("nodes", "dead_penetration", "dead_self_intersection", "dominated", "pruned_equilibrium",
                    "evaluated", "candidates"):
            stats.setdefault(key, 0)
        self.fm = fm
        self.check = check
        self.stats = stats
        self.levels = sorted({min(int(j), fm.k) for j in levels if j >= 1} | {fm.k})
        self._chunk0 = chunk
        self._level = -1
        self._stack: list[tuple[_Frontier, int, int]] = []
        self._found: list[tuple[tuple, dict[str, Any]]] = []
        self._keys: set[tuple] = set()
        self._sorted = True
        self.signatures: set[tuple] = set()
        self._next_level()

    def _next_level(self) -> None:
        self._level += 1
        self._model = self.fm.truncated(self.levels[self._level])
        # about 1e5 children per batch whatever K is, so that the deadline is looked at often
        self.chunk = max(64, min(self._chunk0, 100_000 // max(1, int(self._model.nopt.max()))))
        self._stack = [(self._model.root(), 0, 0)]  # (batch, first node, depth)

    @property
    def done(self) -> bool:
        return not self._stack and self._level == len(self.levels) - 1

    def advance(self, nodes: float) -> int:
        """Search on for about ``nodes`` more children; returns how many candidates it added."""
        st = self.stats
        start, before = st["nodes"], len(self._found)
        while st["nodes"] - start < nodes:
            if not self._stack:
                if self._level == len(self.levels) - 1:
                    break
                self._next_level()
            self.check()
            fm = self._model
            fr, lo, depth = self._stack.pop()
            hi = min(lo + self.chunk, len(fr))
            if hi < len(fr):
                self._stack.append((fr, hi, depth))
            child, recs = fm.expand(fr, lo, hi, False, fm.k, st)
            for i in range(recs.idx.shape[0]):
                if i % 4096 == 4095:
                    self.check()
                key = (depth + 1, tuple(zip(recs.idx[i].tolist(), recs.ms[i].tolist(), strict=True)))
                if key in self._keys:
                    continue  # found at an earlier level
                self._keys.add(key)
                ang = recs.ang[i]
                ang = ang[~np.isnan(ang)]
                sig = normal_signature(ang)
                self._found.append((key, {"idx": recs.idx[i], "ms": recs.ms[i], "ang": ang, "sa": recs.sa[i],
                                          "sb": recs.sb[i], "nphal": depth + 1, "sig": sig}))
                self.signatures.add(sig)
            if len(child):
                self._stack.append((child, 0, depth + 1))
        if len(self._found) > before:
            self._sorted = False
        return len(self._found) - before

    def candidates(self) -> list[dict[str, Any]]:
        """The candidates found so far, fewest phalanges first, then by extended phalanges and
        orientation counts (the order in which a breadth-first search finds them)."""
        if not self._sorted:
            self._found.sort(key=lambda kv: kv[0])
            self._sorted = True
        return [c for _k, c in self._found]
