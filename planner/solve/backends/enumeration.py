"""Exact, complete enumeration of grasps (docs/conventions.md, what a grasp is) by a pruned, vectorised search.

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
* **Several fingers.** Every finger's candidate configurations (valid alone, ending with a
  contact phalanx: any other configuration is dominated by dropping its trailing segments) are
  enumerated, grouped by contact-normal signature, reduced to the cone their normals span, and
  (for fingers with no coplanar partner) dominated cones are removed. Combinations are searched
  depth-first over fingers with a half-plane relaxation (forces; for a cylinder also the moment
  conditions ``sum (z_f - lambda) N_f = 0`` at every height split ``lambda``), and the joint
  equilibrium LP (contact.wrench_matrix) decides at the leaves. Coplanar fingers are checked
  not to cross (the rule of collision.fingers_cross).

Friction and loads (docs/conventions.md, friction). The equilibrium relaxations become
:class:`EquilibriumTest`: normals widened by the cone's half angle ``atan(mu)`` (so a gap may
shrink by ``2 atan(mu)``), the load's in-plane direction added as one more point, and the
residual slack of a load derived from a lower bound of the total force it requires; it only
cuts what no descendant can balance. The reductions that rely on frictionless normals (a
group balanced alone dominating every combination that contains it, cone dominance between
groups, the cylinder's height splits and its leaf LP) are not used then: the exact conic
problem (forces.solve_forces) decides at the leaves, and a rejection that
forces.forces_excluded cannot prove withdraws the proof of infeasibility.

Objectives ``max_margin`` and ``max_quality`` (the ``epsilon_l1`` of planner.check.quality) rank by a
score of the contact set that only grows with it: one finger, every candidate is scored (once
per normal signature) and verified best first, so the best verified one is optimal once the
search is complete; several fingers, the combination search bounds a branch by the score of
its chosen normals plus every normal the remaining fingers can produce. On a cylinder with
friction ``epsilon_l1`` is that of the 8-edge inscribed cone, a lower bound of the true one,
and it is that bound which is maximised.

Every returned candidate has its forces from forces.solve_forces on the verifier's contact
set (contact.contact_candidates) and has passed planner.check.verify.verify.

Distinct solutions (``max_solutions``) are distinct *canonical, non-dominated* patterns: the
symmetric variants that the reductions above remove are not listed separately.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...check.contact import (
    ContactCandidate,
    contact_candidates,
    contact_from_angle,
    grasp_margin,
    normal_wrench,
    wrench_key,
)
from ...check.forces import settle
from ...check.quality import epsilon_l1
from ...check.result import Candidate, candidate_with_forces
from ...geometry import (
    GAP_EPS,
    TWO_PI,
    EquilibriumTest,
    arm_interval,
    balanced,
    crossing_matrix,
    gap_eps,
    meet_eps,
    new_segment_meets,
    normal_angle,
    normal_signature,
    normal_spread,
    penetrates,
    point_segment_distance,
    proof_limit,
    residual_limit,
    sector_of,
    signature_order,
    touch,
    verifier_noise,
    widening,
)
from ...geometry.kinematics import direction_table, orientation_period, phalanx_lengths
from ...model.deadline import DeadlineReached
from ...model.methods import Objective, method_info
from ...model.schema import Finger, Problem
from ...model.status import Status, status_of
from .base import BackendOutcome, SolveOptions

#: slack (rad) added to the arc of possible future normals
ARC_SLACK = 1e-9
#: relative slack on reach comparisons (times the finger's size)
REACH_RTOL = 1e-12

DEFAULT_NODE_LIMIT = 200_000_000
#: several fingers on a section other than a disc: after this many proposals of the MILP with the
#: relaxed normalisation (sum alpha >= 1) fail the exact check, the exact one is added
NORMALISE_AFTER = 2
#: verifier violations about forces only: a configuration rejected for these alone may still be a
#: grasp with other forces, so its rejection proves nothing
FORCE_VIOLATIONS = frozenset({"alpha_range", "friction_cone", "force_balance", "moment_balance", "trivial",
                              "line_ends", "tangential_force"})
#: objectives that rank grasps by a score of their contact set, which only grows with it
SCORED = (Objective.MAX_MARGIN, Objective.MAX_QUALITY)


def score(problem: Problem, objective: str, contacts: list[ContactCandidate]) -> float:
    """The score of a contact set for a scored objective: the margin or ``epsilon_l1``."""
    if objective == Objective.MAX_QUALITY:
        return epsilon_l1(problem, contacts)
    return grasp_margin(problem, contacts)
DEFAULT_CHUNK = 4096




# ----------------------------------------------------------------------------------------------
# one finger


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


class _FingerModel:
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

    def truncated(self, j: int) -> _FingerModel:
        """The finger with phalanges ``j+1..K`` retracted for good: its search lists the
        configurations that use phalanges ``1..j`` only, a subset of this model's by the same
        rules (the meeting threshold and the reach slack stay this model's; the reach of the
        missing phalanges is 0, so it keeps alive only what this model keeps alive)."""
        if j >= self.k:
            return self
        fm = _FingerModel(self.finger.model_copy(update={"phalanges": j}), self.problem)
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


FingerModel = _FingerModel  # the public name (the master builds on it)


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


def finger_configurations(fm: _FingerModel, check, stats: dict[str, int],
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

    def __init__(self, fm: _FingerModel, check, stats: dict[str, int], chunk: int = DEFAULT_CHUNK,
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


# ----------------------------------------------------------------------------------------------
# the backend


@dataclass
class _Found:
    """A verified grasp and its ranking key."""

    candidate: Candidate
    nphal: int
    margin: float
    order: int


@dataclass
class _Ctx:
    problem: Problem
    options: SolveOptions
    objective: str
    nsol: int
    node_limit: int
    chunk: int
    stats: dict[str, Any] = field(default_factory=dict)
    found: list[_Found] = field(default_factory=list)
    seen: set = field(default_factory=set)
    order: int = 0
    margin_cache: dict = field(default_factory=dict)
    pending: list = field(default_factory=list)
    layer: tuple | None = None  # min_phalanges: the candidates of the unfinished layer
    verifier: Any = None  # the request's memoising verifier (planner.check.verify.Verifier)
    member_contacts: dict = field(default_factory=dict)  # (finger index, config index) -> contacts

    def check(self) -> None:
        """The request's deadline (planner.model.deadline), and the node budget as a second limit."""
        if self.options.expired():
            self.stats["stopped_by"] = "time"
            raise DeadlineReached
        if self.stats.get("nodes", 0) > self.node_limit:
            self.stats["stopped_by"] = "nodes"
            raise DeadlineReached


def _null(f: Finger) -> tuple[tuple[int, ...], tuple[int, ...]]:
    return (0,) * f.phalanges, (0,) * f.phalanges


class EnumerationBackend:
    """Exhaustive pruned enumeration: exact, complete, proves infeasibility.

    Parameters
    ----------
    node_limit:
        maximum number of generated search nodes (child patterns) before stopping.
    chunk:
        nodes of a layer expanded per numpy batch.
    """

    name = "enumeration"
    proves_infeasibility = method_info("enumeration").proves_infeasibility
    exact = method_info("enumeration").exact

    def __init__(self, node_limit: int = DEFAULT_NODE_LIMIT, chunk: int = DEFAULT_CHUNK) -> None:
        self.node_limit = node_limit
        self.chunk = chunk
        self._gap_eps = GAP_EPS
        self._tol = 1e-6
        self._residual_limit = self._proof_limit = self._radius = 0.0  # set per problem by solve()
        self._plain = True
        self._eq = EquilibriumTest(GAP_EPS, None, True, 2)

    def available(self) -> tuple[bool, str]:
        return True, ""

    # -- public entry -----------------------------------------------------------------------

    def solve(self, problem: Problem, options: SolveOptions) -> BackendOutcome:
        t0 = time.monotonic()
        self._gap_eps = gap_eps(problem.tol)
        self._tol = problem.tol
        self._residual_limit = residual_limit(problem)
        self._proof_limit = proof_limit(problem)
        self._radius = problem.object.size
        self._plain = problem.frictionless and problem.object.round
        self._eq = EquilibriumTest.of(problem)
        objective = options.objective
        ctx = _Ctx(problem, options, objective, max(1, int(options.max_solutions)), self.node_limit, self.chunk)
        ctx.verifier = options.verifier_for(problem)
        st = ctx.stats
        for key in ("nodes", "dead_penetration", "dead_self_intersection", "dominated", "pruned_equilibrium",
                    "pruned_bound", "evaluated", "candidates", "lp_calls", "verified", "rejected"):
            st[key] = 0
        inter = [f for f in problem.hand.fingers if problem.interacting(f)]
        st["interacting_fingers"] = len(inter)
        st["patterns_total"] = int(sum(4 ** f.phalanges for f in inter)) if inter else 0
        complete = False
        try:
            if len(inter) == 1:
                complete = self._single(ctx, inter[0])
            elif len(inter) >= 2:
                complete = self._multi(ctx, inter)
            else:
                complete = True
        except DeadlineReached:
            complete = False
        if ctx.pending:
            self._flush_pending(ctx)
        if ctx.layer is not None and not complete:
            fm_open, recs_open = ctx.layer  # stopped inside a layer: its grasps are still grasps
            for recs in recs_open:
                if self._take(ctx, fm_open, recs, limit=ctx.nsol):
                    break
        found = self._ranked(ctx)
        st["patterns_visited"] = st["nodes"]
        st["visited_fraction"] = (st["nodes"] / st["patterns_total"]) if st["patterns_total"] else 0.0
        st["wall_time"] = time.monotonic() - t0
        cands = [f.candidate for f in found]
        proven = complete and not st.get("unproven_rejections")
        status = status_of(bool(found), proven, objective)
        if complete and not proven:
            msg = (f"search finished, but {st['unproven_rejections']} candidate(s) were rejected without a proof "
                   "(alphas at the edge of the tolerance): no proof claimed")
        elif status == Status.INFEASIBLE:
            msg = "exhaustive enumeration: no grasp exists"
        elif status == Status.TIMEOUT:
            msg = f"stopped by the {st.get('stopped_by', 'time')} limit before a grasp was found or excluded"
        elif status == Status.FEASIBLE:
            msg = f"stopped by the {st.get('stopped_by', 'time')} limit before optimality was proven"
        else:
            msg = f"{len(cands)} grasp(s)"
        return BackendOutcome(status=status, candidates=cands, solver="enumeration", message=msg, stats=st)

    # -- shared helpers ---------------------------------------------------------------------

    def _ranked(self, ctx: _Ctx) -> list[_Found]:
        if ctx.objective == Objective.MIN_PHALANGES:
            key = lambda f: (f.nphal, f.order)  # noqa: E731
        elif ctx.objective in SCORED:
            key = lambda f: (-f.margin, f.nphal, f.order)  # noqa: E731
        else:
            key = lambda f: f.order  # noqa: E731
        return sorted(ctx.found, key=key)[: ctx.nsol]

    def _accept(self, ctx: _Ctx, config: dict[str, tuple[tuple[int, ...], tuple[int, ...]]]) -> _Found | None:
        """LP alphas on the verifier's contact set, then the verifier itself."""
        problem = ctx.problem
        key = tuple(config[f.name] for f in problem.hand.fingers)
        if key in ctx.seen:
            return None
        ctx.seen.add(key)
        contacts = contact_candidates(problem, config)
        ctx.stats["lp_calls"] += 1
        forces, proven = settle(problem, contacts, check=ctx.check)
        if forces is None:
            ctx.stats["rejected"] += 1
            if not proven:
                ctx.stats["unproven_rejections"] = ctx.stats.get("unproven_rejections", 0) + 1
            return None
        cand = candidate_with_forces(problem, config, contacts, forces)
        report = ctx.verifier(cand)
        if not report.valid:
            ctx.stats["rejected"] += 1
            if report.kinds() <= FORCE_VIOLATIONS:  # the geometry holds, the forces found did not: no proof
                ctx.stats["unproven_rejections"] = ctx.stats.get("unproven_rejections", 0) + 1
            return None
        ctx.stats["verified"] += 1
        margin = 0.0
        if ctx.objective == Objective.MAX_MARGIN:
            margin = ctx.verifier.margin(cand)  # from the report's contacts, memoised for the facade
        elif ctx.objective == Objective.MAX_QUALITY:
            margin = ctx.verifier.quality(cand)["epsilon_l1"]
        found = _Found(cand, cand.extended(), margin, ctx.order)
        ctx.order += 1
        ctx.found.append(found)
        return found

    def _full_config(self, ctx: _Ctx, part: dict[str, tuple[tuple[int, ...], tuple[int, ...]]]):
        return {f.name: part.get(f.name, _null(f)) for f in ctx.problem.hand.fingers}

    # -- one interacting finger ---------------------------------------------------------------

    def _single(self, ctx: _Ctx, finger: Finger) -> bool:
        """BFS by extended phalanges with equilibrium pruning. Returns True when complete."""
        fm = _FingerModel(finger, ctx.problem)
        st = ctx.stats
        frontier = fm.root()
        objective, nsol = ctx.objective, ctx.nsol
        layers = 0
        for depth in range(fm.k):
            if not len(frontier):
                break
            layers += 1
            parts: list[_Frontier] = []
            layer_recs: list[_Records] = []
            ctx.layer = (fm, layer_recs)
            max_depth = fm.k
            if objective == Objective.MIN_PHALANGES and len(ctx.found) >= nsol:
                break
            for lo in range(0, len(frontier), ctx.chunk):
                ctx.check()
                hi = min(lo + ctx.chunk, len(frontier))
                child, recs = fm.expand(frontier, lo, hi, True, max_depth, st)
                parts.append(child)
                if objective == Objective.FEASIBLE:
                    if self._take(ctx, fm, recs, limit=nsol):
                        st["layers"] = layers
                        return True
                elif objective == Objective.MIN_PHALANGES:
                    layer_recs.append(recs)
                else:
                    self._pend(ctx, fm, recs)
            if objective == Objective.MIN_PHALANGES:
                ctx.layer = None
                for recs in layer_recs:
                    if self._take(ctx, fm, recs, limit=nsol):
                        break
                if len(ctx.found) >= nsol:
                    st["pruned_bound"] += int(sum(len(p) for p in parts))
                    st["layers"] = layers
                    return True
            frontier = _Frontier.concat(parts, depth + 1)
            del parts
        st["layers"] = layers
        return True

    def _pend(self, ctx: _Ctx, fm: _FingerModel, recs: _Records) -> None:
        """max_margin / max_quality: score every candidate pattern (once per wrench key)."""
        problem = ctx.problem
        name = fm.finger.name
        for i in range(recs.idx.shape[0]):
            if i % 32 == 0:
                ctx.check()
            u, v = fm.controls(recs.idx[i], recs.ms[i])
            config = self._full_config(ctx, {name: (u, v)})
            contacts = None
            if problem.has_friction or not problem.object.round:  # the points count: the contacts' key
                contacts = contact_candidates(problem, config)
                sig = wrench_key(problem, contacts)
            else:  # one finger, one plane: its normals decide the wrenches (no contact search on a hit)
                ang = recs.ang[i]
                sig = normal_signature(ang[~np.isnan(ang)])
            margin = ctx.margin_cache.get(sig)
            if margin is None:
                ctx.stats["lp_calls"] += 1
                margin = score(problem, ctx.objective, contacts or contact_candidates(problem, config))
                ctx.margin_cache[sig] = margin
            ctx.pending.append((-margin, int(recs.idx.shape[1]), len(ctx.pending), config))

    def _flush_pending(self, ctx: _Ctx) -> None:
        """Verify the scored patterns best first until max_solutions grasps are held."""
        ctx.pending.sort(key=lambda p: p[:3])
        for neg_margin, _nph, _order, config in ctx.pending:
            if len(ctx.found) >= ctx.nsol:
                break
            found = self._accept(ctx, config)
            if found is not None:
                found.margin = -neg_margin
        ctx.pending.clear()

    def _take(self, ctx: _Ctx, fm: _FingerModel, recs: _Records, limit: int | None) -> bool:
        """Verify the candidate rows in order; True when ``limit`` grasps are held."""
        name = fm.finger.name
        for i in range(recs.idx.shape[0]):
            if limit is not None and len(ctx.found) >= limit:
                return True
            if ctx.objective in SCORED:
                ctx.check()
            u, v = fm.controls(recs.idx[i], recs.ms[i])
            self._accept(ctx, self._full_config(ctx, {name: (u, v)}))
        return limit is not None and len(ctx.found) >= limit

    # -- several interacting fingers ------------------------------------------------------------

    def _collect(self, ctx: _Ctx, fm: _FingerModel) -> list[dict[str, Any]]:
        """Every valid configuration of one finger that ends with a contact phalanx."""
        return finger_configurations(fm, ctx.check, ctx.stats, ctx.chunk)

    def _multi(self, ctx: _Ctx, fingers: list[Finger]) -> bool:
        problem = ctx.problem
        st = ctx.stats
        objective, nsol = ctx.objective, ctx.nsol
        tol = problem.tol
        cyl = problem.object.extruded
        zc = problem.object.center_3d[2]
        models = [_FingerModel(f, problem) for f in fingers]
        coplanar = [[i2 for i2, g in enumerate(fingers) if i2 != i and abs(g.plane_z - f.plane_z) <= tol]
                    for i, f in enumerate(fingers)]
        # the papers' model: the cone-dominance and self-balance reductions (frictionless normals
        # through the centre: a disc)
        plain = problem.frictionless and problem.object.round
        eq = EquilibriumTest.of(problem)
        self._eq = eq
        dominate = nsol == 1 and objective in (Objective.FEASIBLE, Objective.MIN_PHALANGES) and plain

        # per-finger configurations, grouped by contact signature
        opts: list[list[dict[str, Any]]] = []
        configs: list[list[dict[str, Any]]] = []
        per_finger_counts = []
        for i, fm in enumerate(models):
            cfgs = self._collect(ctx, fm)
            configs.append(cfgs)
            groups: dict[Any, dict[str, Any]] = {}
            for ci, c in enumerate(cfgs):
                sig = c["sig"]  # the candidate's normal signature (finger_configurations)
                key = (sig, c["nphal"]) if objective == Objective.MIN_PHALANGES else sig
                g = groups.get(key)
                if g is None:
                    lo, width, bal = sector_of(c["ang"])
                    # "self": its normals span no open half plane (then its cone is the plane);
                    # "alone": it may be a grasp by itself, by the half-plane test with the slack
                    # for the verifier's tolerance (EquilibriumTest; with friction and loads its
                    # relaxation), so that a finger balanced within 10 tol is tried alone
                    alone = bool(eq.holds(np.asarray(c["ang"]))[0]) and len(c["ang"]) >= eq.min_contacts
                    g = {"finger": i, "members": [], "nphal": c["nphal"], "lo": lo, "width": width,
                         "self": bal, "alone": alone,
                         "ang": np.asarray(c["ang"], dtype=float)[signature_order(c["ang"])]}
                    groups[key] = g
                g["members"].append(ci)
                g["nphal"] = min(g["nphal"], c["nphal"])
            glist = sorted(groups.values(), key=lambda g: (g["nphal"], g["members"][0]))
            for g in glist:
                g["members"].sort(key=lambda ci: (cfgs[ci]["nphal"], ci))
                g["spread"] = normal_spread(g["ang"], [cfgs[ci]["ang"] for ci in g["members"]])
                g["gen"] = np.array(g["ang"] if (g["self"] or objective in SCORED)
                                    else [g["lo"], g["lo"] + g["width"]])
            per_finger_counts.append((len(cfgs), len(glist)))
            # a finger alone in equilibrium is a grasp with every other finger retracted
            for g in (g for g in glist if g["alone"] and objective not in SCORED):
                if objective == Objective.FEASIBLE and len(ctx.found) >= nsol:
                    break
                if g["nphal"] >= self._bound(ctx):
                    break  # sorted by phalanges
                accepted = 0
                for ci in g["members"]:
                    ctx.check()
                    u, v = fm.controls(cfgs[ci]["idx"], cfgs[ci]["ms"])
                    if self._accept(ctx, self._full_config(ctx, {fm.finger.name: (u, v)})) is not None:
                        accepted += 1
                        g["held_alone"] = True
                    if accepted >= nsol or (objective == Objective.FEASIBLE and len(ctx.found) >= nsol):
                        break
            if objective == Objective.FEASIBLE and len(ctx.found) >= nsol:
                st["configs_per_finger"] = per_finger_counts
                return True
            if objective in SCORED:
                # most normals first (strong incumbents early); a group whose normals are a
                # sub-multiset of another's (with no fewer phalanges) has no larger margin
                keep = sorted(glist, key=lambda g: (-len(g["ang"]), g["nphal"], g["members"][0]))
                if nsol == 1 and not coplanar[i] and not _points_matter(problem):  # normals decide the score
                    keep = self._undominated_sets(keep)
            else:
                # a combination containing a self-balanced group is dominated by that finger alone
                # once one of its members is a grasp alone (for min_phalanges a group's members
                # share their phalanx count). "self" is the half-plane test with its slack, not
                # the verifier: a group none of whose members holds alone (its normals miss
                # balancing by more than 10 tol) stays an option (friction, a load: always)
                keep = [g for g in glist if not g.get("held_alone")] if plain else list(glist)
                if dominate and not coplanar[i] and keep:
                    keep = self._undominated(keep, objective == Objective.MIN_PHALANGES, ctx.check)
            opts.append(keep)
        st["configs_per_finger"] = per_finger_counts
        st["options_per_finger"] = [len(o) for o in opts]

        heights = [f.plane_z - zc for f in fingers] if cyl else [0.0] * len(fingers)
        hs = sorted({round(h, 12) for h in heights})
        lambdas = [-math.inf] + [0.5 * (hs[i] + hs[i + 1]) for i in range(len(hs) - 1)]
        # relaxation of each finger: the cone of every normal it can produce
        relax = []
        for o in opts:
            if not o:
                relax.append(None)
                continue
            allang = np.concatenate([g["gen"] for g in o])
            lo, width, bal = sector_of(allang)
            relax.append({"bal": bal, "gen": np.array([lo, lo + width])})

        nf = len(fingers)
        self._combo_dfs(ctx, models, configs, opts, relax, heights, lambdas, coplanar, cyl, nf)
        return True

    @staticmethod
    def _undominated(groups: list[dict[str, Any]], use_nphal: bool, check=None) -> list[dict[str, Any]]:
        """Drop groups whose cone lies in another's (with no more phalanges for min_phalanges)."""
        lo = np.array([g["lo"] for g in groups])
        w = np.array([g["width"] for g in groups])
        nph = np.array([g["nphal"] for g in groups])
        n = len(groups)
        keep = np.ones(n, dtype=bool)
        etol = 1e-12
        for s in range(0, n, 512):
            if check is not None:
                check()
            e = min(n, s + 512)
            # h (columns) contains g (rows)?
            off = np.mod(lo[s:e, None] - lo[None, :] + etol, TWO_PI) - etol
            contains = (off >= -etol) & (off + w[s:e, None] <= w[None, :] + etol)
            if use_nphal:
                contains &= nph[None, :] <= nph[s:e, None]
            same = (np.abs(off) <= etol) & (np.abs(w[s:e, None] - w[None, :]) <= etol)
            if use_nphal:
                same &= nph[None, :] == nph[s:e, None]
            idx = np.arange(n)[None, :]
            rowi = np.arange(s, e)[:, None]
            strict = contains & ~same
            earlier_same = same & (idx < rowi)
            keep[s:e] = ~np.any((strict | earlier_same) & (idx != rowi), axis=1)
        return [g for g, k in zip(groups, keep, strict=True) if k]

    @staticmethod
    def _undominated_sets(groups: list[dict[str, Any]]) -> list[dict[str, Any]]:
        """Drop groups whose rounded normal multiset is contained in an earlier-kept group's
        (with no more phalanges): any completion's margin can only grow with the contacts."""
        from collections import Counter

        kept: list[tuple[Counter, int, dict[str, Any]]] = []
        for g in groups:  # sorted by decreasing size: a superset comes first
            cnt = Counter(normal_signature(g["ang"]))
            if any(g["nphal"] >= nph and not (cnt - big) for big, nph, _g in kept):
                continue
            kept.append((cnt, g["nphal"], g))
        return [g for _c, _n, g in kept]

    def _relax_ok(self, chosen: list[tuple[int, np.ndarray]], rest: list[int], relax, heights, lambdas) -> bool:
        """Necessary condition for a balanced completion (half-plane tests at every height split).

        At a split ``lambda`` the forces weighted by ``h_f - lambda`` sum to ``M' - lambda F`` (M'
        the moment turned by -90 degrees), whose norm the verifier lets reach ``10 tol (1 +
        |lambda|)``; weighted directions inside an arc narrower than ``pi - delta`` sum to at
        least ``g sin(delta / 2)`` (``g`` the smallest ``|h_f - lambda|``, one alpha at 1). So the
        split may cut only with the angular slack ``2 asin(10 tol (1 + |lambda|) / g)``, and not at
        all when that ratio reaches 1 (soft contacts on close planes).
        """
        if not self._plain:
            # friction / load: the in-plane force condition only (EquilibriumTest)
            parts = [gen for _i, gen in chosen]
            for i in rest:
                rx = relax[i]
                if rx is None:
                    continue
                if rx["bal"]:
                    return True
                parts.append(rx["gen"])
            if not parts:
                return False
            return bool(self._eq.holds(np.concatenate(parts))[0])
        for lam in lambdas:
            eps = self._gap_eps
            if math.isfinite(lam):
                g = min(abs(h - lam) for h in heights)
                ratio = self._residual_limit * (1.0 + abs(lam)) / max(g, 1e-300)
                if ratio >= 1.0:
                    continue
                eps = max(eps, 2.0 * math.asin(ratio) + GAP_EPS)
            parts = []
            free = False
            for i, gen in chosen:
                parts.append(gen if heights[i] > lam else gen + math.pi)
            for i in rest:
                rx = relax[i]
                if rx is None:
                    continue
                if rx["bal"]:
                    free = True
                    break
                parts.append(rx["gen"] if heights[i] > lam else rx["gen"] + math.pi)
            if free:
                continue
            if not parts:
                return False
            if not balanced(np.concatenate(parts)[None, :], eps=eps)[0]:
                return False
        return True

    def _exact_ok(self, gens: list[tuple[int, np.ndarray]], groups: list[tuple[int, dict[str, Any]]], heights,
                  cyl: bool) -> bool:
        """Necessary condition for the joint equilibrium of the chosen groups: the half-plane test
        on their cones (circle), or (cylinder) an LP over every normal of the chosen groups:
        ``alpha in [0, 1]``, ``sum alpha >= 1``, each force and moment component within the
        verifier's bound (geometry.proof_limit; a box around its 2-norm ball), widened by the
        groups' normal spread (geometry.widening) so that it holds for every member."""
        ang = np.concatenate([g for _i, g in gens])
        if not self._plain:
            return bool(self._eq.holds(ang)[0])  # friction / load: the exact problem decides at the leaf
        if not balanced(ang[None, :], eps=self._gap_eps)[0]:
            return False
        if not cyl:
            return True
        w = np.array([normal_wrench(a, heights[i], True) for i, g in groups for a in g["ang"].tolist()]).T
        spread = np.concatenate([g["spread"] for _i, g in groups])
        height = np.concatenate([np.full(len(g["ang"]), heights[i]) for i, g in groups])
        e = widening(0.0, height, 0.0, spread, 0.0, True)  # frictionless: (e_F, e_M) per contact
        e_rows = np.vstack([np.tile(e[:, 0], (2, 1)), np.tile(e[:, 1], (2, 1))])
        arm = self._radius + self._tol + max(abs(h) for h in height)
        lim = self._proof_limit + verifier_noise(w.shape[1], 0.0, arm)  # and the verifier's alpha slack
        a_ub = np.vstack([w - e_rows, -w - e_rows, -np.ones((1, w.shape[1]))])
        b_ub = np.concatenate([np.full(2 * w.shape[0], lim), [-1.0]])
        from scipy.optimize import linprog  # the multi-finger leaf LP only: not at import (start-up)

        res = linprog(c=np.zeros(w.shape[1]), A_ub=a_ub, b_ub=b_ub, bounds=[(0.0, 1.0)] * w.shape[1],
                      method="highs")
        return res.status == 0

    def _combo_dfs(self, ctx: _Ctx, models, configs, opts, relax, heights, lambdas, coplanar, cyl, nf) -> None:
        """Depth-first search over fingers: one group (or nothing) per finger.

        feasible / min_phalanges: combinations of >= 2 fingers (a finger balanced alone was
        handled before), pruned by the phalanx bound and the half-plane relaxation.
        max_margin: any non-empty combination, pruned by the margin of the relaxation (the chosen
        normals plus every normal the remaining fingers can produce: margins only grow with the
        contact set).
        """
        st = ctx.stats
        objective, nsol = ctx.objective, ctx.nsol
        margin_mode = objective in SCORED
        min_nonnull = 1 if margin_mode else 2
        chosen: list[tuple[int, dict[str, Any]]] = []
        counter = [0]
        for key in ("combo_leaves", "combo_balanced", "pruned_relaxation", "pruned_margin"):
            st.setdefault(key, 0)
        fingers = [m.finger for m in models]
        if margin_mode:
            rest_normals = []
            for o in opts:
                rest_normals.append(np.concatenate([g["ang"] for g in o]) if o else np.zeros(0))

        def done() -> bool:
            return objective == Objective.FEASIBLE and len(ctx.found) >= nsol

        def margin_threshold() -> float:
            if len(ctx.found) < nsol:
                return -math.inf
            return sorted((f.margin for f in ctx.found), reverse=True)[nsol - 1]

        # with friction a contact's quality depends on its arm, which its normal does not fix:
        # the bound by normals is no bound, and every combination is scored (docs/proofs.md)
        bounded = margin_mode and not _points_matter(ctx.problem)
        global_ub = math.inf
        if bounded:
            global_ub = self._margin_of(ctx, fingers, [(k, rest_normals[k]) for k in range(nf)])

        def margin_ok(i_next: int) -> bool:
            """Upper bound of the margin of any completion beats the incumbent?"""
            if not bounded:
                return True
            items = [(k, g["ang"]) for k, g in chosen] + [(k, rest_normals[k]) for k in range(i_next, nf)]
            ub = self._margin_of(ctx, fingers, items)
            if ub <= margin_threshold() + 1e-12:
                st["pruned_margin"] += 1
                return False
            return True

        def leaf() -> None:
            gens = [(i, g["gen"]) for i, g in chosen]
            st["combo_leaves"] += 1
            if not self._exact_ok(gens, chosen, heights, cyl):
                return
            st["combo_balanced"] += 1
            self._assign_members(ctx, models, configs, chosen, coplanar)

        def rec(i: int, nph: int, nonnull: int) -> None:
            if done():
                return
            if margin_mode and margin_threshold() >= global_ub - 1e-12:
                return  # the incumbent attains the margin of every normal at once: optimal
            counter[0] += 1
            ctx.check()
            if margin_mode and chosen and not margin_ok(i):
                return
            if i == nf:
                if nonnull >= min_nonnull:
                    leaf()
                return
            rest = list(range(i + 1, nf))
            for g in opts[i]:
                if done():
                    return
                need = max(0, min_nonnull - (nonnull + 1))  # at least this many more phalanges
                if nph + g["nphal"] + need >= self._bound(ctx):
                    st["pruned_bound"] += 1
                    break  # options are sorted by phalanges
                chosen.append((i, g))
                if self._relax_ok([(k, gg["gen"]) for k, gg in chosen], rest, relax, heights, lambdas):
                    rec(i + 1, nph + g["nphal"], nonnull + 1)
                else:
                    st["pruned_relaxation"] += 1
                chosen.pop()
            # finger i retracted
            if nonnull + len(rest) >= min_nonnull:
                if not chosen or self._relax_ok([(k, gg["gen"]) for k, gg in chosen], rest, relax, heights,
                                                lambdas):
                    rec(i + 1, nph, nonnull)
                else:
                    st["pruned_relaxation"] += 1

        rec(0, 0, 0)
        st["combo_nodes"] = counter[0]

    def _multi_milp(self, ctx: _Ctx, fingers: list[Finger]) -> bool:
        """Several fingers on a section other than a disc: the master's method there
        (:class:`ShapeMaster`; docs/proofs.md, convex objects). The enumeration itself keeps its
        combination search (its groups by normals only relax; every member combination of a
        balanced group choice is decided exactly), so the two cross-check.

        Contacts with equal normals have different points, so grouping by normals decides
        nothing: every finger's configurations (valid alone, ending with a contact phalanx, the
        same complete set as on a disc) are the columns of one MILP (HiGHS). A binary per
        configuration, at most one per finger; the forces of its contacts bounded by it (each
        phalanx's modulus at most 1; the cones by their circumscribed boxes ``|beta|, |gamma| <=
        mu alpha``); every balance row within the exclusion limit (the box around the verifier's
        2-norm ball, float noise included); the moduli summing to at least 1 without a load. It is
        a relaxation of every combination, so infeasible is a proof. Each solution is checked for
        crossing (the first crossing of two fingers adds every crossing pair of their configurations
        as rows, lazily), decided exactly
        (forces.settle, the verifier) and cut off by a no-good on the whole selection, so
        supersets stay possible. min_phalanges minimises the extended phalanges (the first
        verified solution is optimal); the scored objectives score every verified solution.
        """
        from scipy.optimize import Bounds, LinearConstraint, milp
        from scipy.sparse import coo_matrix, csr_matrix, hstack, vstack

        from ...check.contact import exclusion_limit
        from ...check.forces import _columns, load_rows
        from ...geometry import pad_segments

        problem = ctx.problem
        st = ctx.stats
        models = [_FingerModel(f, problem) for f in fingers]
        configs = [self._collect(ctx, fm) for fm in models]
        st["configs_per_finger"] = [len(c) for c in configs]
        coplanar = [[j for j, g in enumerate(fingers) if j != i and abs(g.plane_z - f.plane_z) <= problem.tol]
                    for i, f in enumerate(fingers)]
        ybin = [(i, ci) for i, cf in enumerate(configs) for ci in range(len(cf))]
        ny = len(ybin)
        if ny == 0:
            return True
        yidx = {key: n for n, key in enumerate(ybin)}
        col_blocks, nvar, contacts_all = [], ny, []
        for n, (i, ci) in enumerate(ybin):
            if n % 256 == 255:
                ctx.check()  # the deadline: thousands of columns take a while to build
            cts = self._member_contacts(ctx, models[i], configs[i][ci], (i, ci))
            cols = _columns(problem, cts)
            col_blocks.append((n, nvar, cols))
            nvar += cols.w.shape[1]
            contacts_all.extend(cts)
        nrow = col_blocks[0][2].w.shape[0]
        lim = exclusion_limit(problem, contacts_all)
        rhs = -load_rows(problem) if problem.has_load else np.zeros(nrow)
        ri, cj, val, lo_b, hi_b = [], [], [], [], []

        def add(coefs: dict[int, float], lo: float, hi: float) -> None:
            r = len(lo_b)
            for j, v in coefs.items():
                ri.append(r)
                cj.append(j)
                val.append(v)
            lo_b.append(lo)
            hi_b.append(hi)

        for i in range(len(fingers)):  # at most one configuration per finger
            add({yidx[(i, ci)]: 1.0 for ci in range(len(configs[i]))}, -np.inf, 1.0)
        balance: list[dict[int, float]] = [{} for _ in range(nrow)]
        alphas, lb = [], np.zeros(nvar)
        for n, off, cols in col_blocks:
            if n % 256 == 255:
                ctx.check()
            for g in cols.groups:  # a phalanx's modulus, bounded by its configuration's binary
                add({**{off + cols.alpha[c]: 1.0 for c in g}, n: -1.0}, -np.inf, 0.0)
            for ci, a in enumerate(cols.alpha):
                alphas.append(off + a)
                for b in cols.tang[ci]:
                    lb[off + b] = -1.0
                    add({off + b: 1.0, off + a: -cols.mu[ci]}, -np.inf, 0.0)
                    add({off + b: -1.0, off + a: -cols.mu[ci]}, -np.inf, 0.0)
            for r in range(nrow):
                for j in np.flatnonzero(cols.w[r]).tolist():
                    balance[r][off + j] = float(cols.w[r, j])
        for r in range(nrow):
            add(balance[r], rhs[r] - lim, rhs[r] + lim)
        blocks = col_blocks[0][2].blocks
        for blk in blocks:  # a block's 2-norm ball also lies inside |r_i +- r_j| <= sqrt(2) lim
            for r1, r2 in itertools.combinations(blk, 2):
                for sgn in (1.0, -1.0):
                    row = dict(balance[r1])
                    for j, v in balance[r2].items():
                        row[j] = row.get(j, 0.0) + sgn * v
                    c = rhs[r1] + sgn * rhs[r2]
                    add(row, c - math.sqrt(2.0) * lim, c + math.sqrt(2.0) * lim)
        if not problem.has_load:
            add(dict.fromkeys(alphas, 1.0), 1.0, np.inf)
        base = coo_matrix((val, (ri, cj)), shape=(len(lo_b), nvar)).tocsr()
        extra_rows: list[Any] = []  # crossing exclusions and no-goods: over the binaries only
        extra_lo: list[float] = []
        extra_hi: list[float] = []
        cost = np.zeros(nvar)
        if ctx.objective == Objective.MIN_PHALANGES:
            for n, (i, ci) in enumerate(ybin):
                cost[n] = configs[i][ci]["nphal"]
        integrality = np.zeros(nvar)
        integrality[:ny] = 1
        upper = np.ones(nvar)
        crossed: dict[tuple[int, int], bool] = {}  # finger pairs whose crossing rows are in
        rejected = 0
        exact_norm = problem.has_load  # with a load there is no normalisation to make exact

        def normalise_exactly() -> None:
            """Some phalanx at full modulus, as the verifier asks (``sum alpha >= 1`` is its
            relaxation): a binary per phalanx below its modulus, at least one of them set. A
            larger model, used once the cheap one has proposed a few combinations in vain."""
            nonlocal base, lb, upper, cost, integrality, nvar
            zr, zc, zv, zlo, zhi = [], [], [], [], []
            nz = 0
            for _n, off, cols in col_blocks:
                for g in cols.groups:
                    r = len(zlo)
                    for c in g:
                        zr.append(r)
                        zc.append(off + cols.alpha[c])
                        zv.append(1.0)
                    zr.append(r)
                    zc.append(nvar + nz)
                    zv.append(-1.0)
                    zlo.append(0.0)
                    zhi.append(np.inf)
                    nz += 1
            zr.extend([len(zlo)] * nz)
            zc.extend(range(nvar, nvar + nz))
            zv.extend([1.0] * nz)
            zlo.append(1.0)
            zhi.append(np.inf)
            width = nvar + nz
            base = vstack([hstack([base, csr_matrix((base.shape[0], nz))]),
                           coo_matrix((zv, (zr, zc)), shape=(len(zlo), width))]).tocsr()
            lo_b.extend(zlo)
            hi_b.extend(zhi)
            lb, upper = np.concatenate([lb, np.zeros(nz)]), np.concatenate([upper, np.ones(nz)])
            cost = np.concatenate([cost, np.zeros(nz)])
            integrality = np.concatenate([integrality, np.ones(nz)])
            nvar = width

        while True:
            ctx.check()
            if not exact_norm and rejected >= NORMALISE_AFTER:
                normalise_exactly()
                exact_norm = True
            rows_y = [hstack([r, csr_matrix((r.shape[0], nvar - r.shape[1]))]) if r.shape[1] < nvar else r
                      for r in extra_rows]
            a_all = vstack([base, *rows_y]) if rows_y else base
            cons = LinearConstraint(a_all, np.concatenate([lo_b, extra_lo]), np.concatenate([hi_b, extra_hi]))
            st["lp_calls"] += 1
            res = milp(cost, constraints=cons, integrality=integrality, bounds=Bounds(lb, upper),
                       options={"time_limit": max(0.05, ctx.options.remaining())})
            if res.status == 2:  # infeasible: no remaining combination balances
                return True
            if res.status != 0 or res.x is None:
                ctx.check()  # the deadline, else a solver failure: no proof
                st["unproven_rejections"] = st.get("unproven_rejections", 0) + 1
                return True
            pick = [n for n in range(ny) if res.x[n] > 0.5]
            cross = set()
            for n1 in pick:
                for n2 in pick:
                    (i1, c1), (i2, c2) = ybin[n1], ybin[n2]
                    if n1 < n2 and i2 in coplanar[i1] and (min(i1, i2), max(i1, i2)) not in crossed and \
                            _configs_cross(models[i1], configs[i1][c1], models[i2], configs[i2][c2]):
                        cross.add((min(i1, i2), max(i1, i2)))
            if cross:  # these fingers can cross: every crossing pair of their configurations, as rows, at once
                for i1, i2 in cross:
                    crossed[(i1, i2)] = True
                    sa1, sb1 = pad_segments([c["sa"] for c in configs[i1]], [c["sb"] for c in configs[i1]], ctx.check)
                    sa2, sb2 = pad_segments([c["sa"] for c in configs[i2]], [c["sb"] for c in configs[i2]], ctx.check)
                    hit = crossing_matrix(sa1, sb1, sa2, sb2, models[i1].base, models[i2].base,
                                          max(models[i1].eps, models[i2].eps), ctx.check)
                    m1, m2 = np.nonzero(hit)
                    if m1.size:
                        cols_ = np.concatenate([[yidx[(i1, int(a))] for a in m1], [yidx[(i2, int(b))] for b in m2]])
                        rows_ = np.concatenate([np.arange(m1.size), np.arange(m1.size)])
                        pairs = coo_matrix((np.ones(2 * m1.size), (rows_, cols_)), shape=(m1.size, ny))
                        extra_rows.append(pairs.tocsr())
                        extra_lo.extend([-np.inf] * m1.size)
                        extra_hi.extend([1.0] * m1.size)
                continue
            part = {}
            for n in pick:
                i, ci = ybin[n]
                part[models[i].finger.name] = models[i].controls(configs[i][ci]["idx"], configs[i][ci]["ms"])
            if self._accept(ctx, self._full_config(ctx, part)) is not None:
                if ctx.objective in (Objective.FEASIBLE, Objective.MIN_PHALANGES) and len(ctx.found) >= ctx.nsol:
                    return True
            else:
                rejected += 1
            # no-good: sum over the picked of (1 - y) + sum over the others of y >= 1
            row = np.ones(ny)
            row[pick] = -1.0
            extra_rows.append(coo_matrix((row, (np.zeros(ny, dtype=int), np.arange(ny))), shape=(1, ny)).tocsr())
            extra_lo.append(1.0 - len(pick))
            extra_hi.append(np.inf)

    def _member_contacts(self, ctx: _Ctx, fm: _FingerModel, cfg: dict[str, Any], key: tuple[int, int]) -> list:
        """The contacts of one member configuration, memoised."""
        cache = ctx.member_contacts
        got = cache.get(key)
        if got is None:
            u, v = fm.controls(cfg["idx"], cfg["ms"])
            got = contact_candidates(ctx.problem, {fm.finger.name: (u, v)})
            cache[key] = got
        return got

    def _margin_of(self, ctx: _Ctx, fingers: list[Finger], items: list[tuple[int, np.ndarray]]) -> float:
        """grasp_margin of contacts with the given normal angles (points on the circle)."""
        key = tuple((i, normal_signature(a)) for i, a in items if len(a))
        hit = ctx.margin_cache.get(key)
        if hit is not None:
            return hit
        contacts = [contact_from_angle(ctx.problem, fingers[i], a) for i, angs in items
                    for a in np.asarray(angs).tolist()]
        ctx.stats["lp_calls"] += 1
        m = score(ctx.problem, ctx.objective, contacts)
        ctx.margin_cache[key] = m
        return m

    @staticmethod
    def _bound(ctx: _Ctx) -> float:
        """Phalanges a new grasp must beat (min_phalanges with enough grasps held), else inf."""
        if ctx.objective != Objective.MIN_PHALANGES or len(ctx.found) < ctx.nsol:
            return math.inf
        return sorted(f.nphal for f in ctx.found)[ctx.nsol - 1]

    def _assign_members(self, ctx: _Ctx, models, configs, chosen, coplanar) -> None:
        """Pick one configuration per chosen group so that coplanar fingers do not cross.

        Members of a group have the same contact normals (and, for min_phalanges, the same
        number of phalanges), so without friction any non-crossing assignment is as good as
        another and up to ``max_solutions`` of them are accepted per group combination; with
        friction and a scored objective every member is scored (its arms change its moments).
        """
        nsol = ctx.nsol
        fingers_idx = [i for i, _g in chosen]
        groups = [g for _i, g in chosen]
        pick: list[int] = []
        accepted = [0]
        cache: dict[tuple[int, int, int, int], bool] = {}

        def crosses(ia: int, ca: int, ib: int, cb: int) -> bool:
            key = (ia, ca, ib, cb)
            hit = cache.get(key)
            if hit is None:
                hit = _configs_cross(models[ia], configs[ia][ca], models[ib], configs[ib][cb])
                cache[key] = hit
            return hit

        def enough() -> bool:
            if ctx.objective == Objective.FEASIBLE:
                return len(ctx.found) >= nsol
            if ctx.objective in SCORED and _points_matter(ctx.problem):
                return False  # members' arms change their scores: every member is scored
            return accepted[0] >= nsol

        def rec(k: int) -> bool:
            if k == len(groups):
                part = {}
                for i, ci in zip(fingers_idx, pick, strict=True):
                    fm = models[i]
                    part[fm.finger.name] = fm.controls(configs[i][ci]["idx"], configs[i][ci]["ms"])
                if self._accept(ctx, self._full_config(ctx, part)) is not None:
                    accepted[0] += 1
                return enough()
            i = fingers_idx[k]
            partners = [(kk, fingers_idx[kk]) for kk in range(k) if fingers_idx[kk] in coplanar[i]]
            for ci in groups[k]["members"]:
                ctx.check()  # every try: a crossing test or a leaf's LP and verification follows
                if any(crosses(i, ci, ib, pick[kk]) for kk, ib in partners):
                    continue
                pick.append(ci)
                stop = rec(k + 1)
                pick.pop()
                if stop:
                    return True
            return False

        rec(0)


def _points_matter(problem: Problem) -> bool:
    """Whether a contact's wrench depends on its point, not on its normal alone: with friction (a
    tangential force's arm) or on a section other than a disc (a normal force's arm)."""
    return problem.has_friction or not problem.object.round


def _configs_cross(fa: _FingerModel, ca: dict[str, Any], fb: _FingerModel, cb: dict[str, Any]) -> bool:
    """Whether two coplanar configurations meet (the rule of collision.fingers_cross)."""
    hit = crossing_matrix(ca["sa"][None, :], ca["sb"][None, :], cb["sa"][None, :], cb["sb"][None, :], fa.base,
                          fb.base, max(fa.eps, fb.eps))
    return bool(hit[0, 0])


class ShapeMaster(EnumerationBackend):
    """The master on a section other than a disc: the per-finger enumeration of configurations
    (the same complete columns) and one MILP over all of them (:meth:`_multi_milp`, HiGHS
    through scipy), instead of the disc's normal groups, which decide nothing there."""

    name = "master"

    def _multi(self, ctx: _Ctx, fingers: list[Finger]) -> bool:
        return self._multi_milp(ctx, fingers)
