"""Free pose (docs/contract.md, free pose): where an object must be for the hand to grasp it,
within the problem's region, decided with the controls and the forces; every section (disc,
ellipse, polygon) at its given angle and size; a disc's free radius is planner.solve.free_radius,
a polygon's free angle planner.solve.free_angle (which calls :func:`solve_centre` per angle).

**Structure.** At a fixed angle a contact is one equation linear in the reference point ``c``:
the phalanx's line ``nu . x = nu . p`` supports the object on its ``nu`` side when
``nu . c = nu . p - s(nu) + nu . C`` (``s`` the section's least ``nu . x`` at the given pose,
``C`` its reference point: :meth:`support` of the sections; a disc: ``nu . (c - p) = r``). A
grasp's pose therefore solves a determined subset of its contacts' equations exactly:

* **two contacts on lines that are not parallel** fix it (a *point* pose);
* contacts on **parallel lines only** leave a segment of poses along them: two lines facing
  each other the object's width apart (the frictionless antiparallel pair), or one line when a
  load can be held by one contact. Along such a segment the normals, the contact frames and the
  forces do not change, so its graspable part is the segment less the open intervals where
  another phalanx of the fingers' chains penetrates (each an interval:
  planner.geometry.translate): its point nearest the given pose is exact.

**Search.** Every finger's canonical configurations are enumerated level by level (the
extended phalanges in order, the rotations of a block first; rotations mod ``q`` when
``omega = 2 pi p / q``), each new segment checked against its chain by the verifier's
self-intersection rule, and cut: a prefix whose tip cannot reach the object anywhere in the
region any more ends there (its descendants add segments that touch nothing), and one with a
segment that penetrates it at every pose of the region dies. The candidate poses are solved
from every pair of segments near the region (in one chain, or of two fingers whose contact
lines meet in the box: a grid over it), every antiparallel pair and, with a load, every single
segment; those in the region are decided nearest first by the exact fixed-pose method the
problem names (its own verdict at that pose: a grasp, or a proof that there is none there).

**What is proven.** The candidates are every pose of the region at which a determined subset of
some configuration's contacts' equations holds exactly (the contract's definition of a free
pose's answer); every one is decided exactly, so when the enumeration and every decision are
complete, ``nearest`` is optimal and no grasp is ``infeasible``. The fixed-pose method's own
tolerance band applies at each pose; poses graspable only inside the band of every contact at
once are not candidates (docs/proofs.md, free pose). ``max_quality`` decides the poses best
bound first and stops when no bound is above the answer (planner.solve.free_quality).
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..check.result import Candidate
from ..check.verify import Verifier
from ..geometry.disc import penetration_interval
from ..geometry.kinematics import junctions
from ..geometry.plane import _dot
from ..geometry.translate import penetration_spans
from ..model.methods import Objective
from ..model.pose import moved, pose_distance
from ..model.schema import POSE_WORK, Problem
from ..model.status import Status
from .backends.base import BackendOutcome, SolveOptions, kth_best
from .free_angle import solve_free_angle
from .free_chains import (
    PAIR_CHUNK,
    PARALLEL_SIN,
    Chains,
    Region,
    _box_interval,
    _box_intervals,
    _contact_line,
    _cross_pairs,
    _frames,
    _in_box,
    _nearest_on_family,
    _pair_points,
    hand_chains,
    region_of,
)
from .free_quality import SCORE_SLACK, BestFirst, QualityBound
from .free_radius import solve_free_radius

#: pair poses this close (relative to the coordinates' size) are one before the deduplication
#: within tol (far below it, so that what it keeps is what that keeps)
SAME_PAIR_POSE = 1e-12
#: two fingers' segment pairs solved per numpy call (the deadline is looked at between them)
PAIR_SLICE = 1 << 16
#: the first ring of two fingers' pair poses (nearest first) spans this fraction of the
#: region's width about the given pose; each next ring is twice as wide
RING_SPLIT = 16
#: max_quality: the share of the time left that bounding the candidate poses may take
BOUND_SHARE = 0.5
#: max_quality: the bounds' index is built only with at least this much time left per row (a
#: segment's side; about 1e-5 s here): else the poses are decided unbounded
INDEX_SECONDS_PER_ROW = 2e-5


@dataclass
class _Pose:
    center: complex
    distance: float
    how: str  # "pair", "antiparallel", "single"
    #: a family's direction (the pose moves along it without changing the contacts' frames)
    direction: complex | None = None
    #: the nearer pose within tol that this one follows (:func:`_dedupe`): decided only when that
    #: one holds no grasp (a pose within tol of another can differ in its contacts, depths and
    #: forces by up to tol, so the nearer one's answer does not decide it)
    follows: complex | None = None


def _blocked_segments(region: Region, c0: complex, d: complex, a: list, b: list, t_lo: float,
                      t_hi: float) -> list[tuple[float, float]]:
    """The open intervals of ``t`` in ``[t_lo, t_hi]`` where a segment ``[a_i, b_i]`` penetrates
    the section with its reference point at ``c0 + t d``: the verifier's rule over the band
    :attr:`Region.family_tol` (a little wider than it)."""
    if not len(a):
        return []
    if region.section.kind == "disc":  # the closed form, one segment at a time
        r = float(region.section.radius)
        m0 = c0 + (region.section.center - region.ref)
        found = (penetration_interval(m0, d, complex(x), complex(y), r, region.family_tol)
                 for x, y in zip(a, b, strict=True))
        return [iv for iv in found if iv is not None]
    lo, hi = penetration_spans(region.section, region.ref, c0, d, np.array(a), np.array(b), region.family_tol,
                               t_lo, t_hi)
    return [(float(x), float(y)) for x, y in zip(lo, hi, strict=True) if x < y]


def family_interval(problem: Problem, region: Region, candidate: Candidate, center: complex,
                    d: complex) -> tuple[float, float] | None:
    """The ``t`` range (containing 0) over which ``candidate``, a grasp at reference point
    ``center``, stays a grasp as the object moves to ``center + t d``, or None when that is not
    known to hold: every contact a point contact on a line along ``d`` (then the normals, the
    frames, the contact points on the object and hence the forces and moments do not change,
    no finger moves), the feet on their segments, no other segment penetrating, in the box; all
    within the band :attr:`Region.family_tol`."""
    placed = problem.at(moved(problem.object, center)).object.section
    ftol = region.family_tol
    lo, hi = _box_interval(region, center, d)
    lo, hi = lo + region.margin, hi - region.margin
    others_a, others_b = [], []
    for f in problem.hand.fingers:
        if f.name not in candidate.fingers:
            continue
        u, v, _alpha = candidate.fingers[f.name]
        x = junctions(f, u, v)
        a = np.array([x[k] for k in range(len(u)) if u[k]], dtype=complex)
        b = np.array([x[k + 1] for k in range(len(u)) if u[k]], dtype=complex)
        if not len(a):
            continue
        ok, normal, p1, _p2, line = placed.arrays(a, b, problem.tol)
        for i in range(len(a)):
            if not ok[i]:
                others_a.append(a[i])
                others_b.append(b[i])
                continue
            if line[i] or abs(float(_dot(normal[i], d))) > PARALLEL_SIN:
                return None
            seg = b[i] - a[i]
            t_seg = seg / abs(seg)
            f0, slope = float(_dot(t_seg, p1[i] - a[i])), float(_dot(t_seg, d))
            if abs(slope) <= PARALLEL_SIN:
                return None
            e1, e2 = (-ftol - f0) / slope, (abs(seg) + ftol - f0) / slope
            lo, hi = max(lo, min(e1, e2)), min(hi, max(e1, e2))
    for x, y in _blocked_segments(region, center, d, others_a, others_b, lo, hi):
        if y <= 0.0:
            lo = max(lo, y)
        elif x >= 0.0:
            hi = min(hi, x)
        else:
            return None  # penetrating at the grasp itself: not ours to extend
    return (lo, hi) if lo <= 0.0 <= hi else None


@dataclass
class _Search:
    problem: Problem
    region: Region
    chains: list[Chains]
    #: False when the deadline cut the candidates short
    complete: bool = True
    #: families that reach the box only within its rounding margin of the tolerance: not decided
    slivers: int = 0

    def _blocked(self, c0: complex, d: complex, owners: list[tuple[int, int]],
                 skip: set[tuple[int, int]], t_lo: float, t_hi: float) -> list[tuple[float, float]]:
        """The open intervals of ``t`` in ``[t_lo, t_hi]`` where a segment of the owners' chains
        (but ``skip``) penetrates the section with its reference point at ``c0 + t d``: the
        verifier's rule over the band :attr:`Region.family_tol` (a little wider than it)."""
        a_l, b_l = [], []
        for ci, i in owners:
            ch = self.chains[ci]
            for a in [i, *ch.ancestors(i)]:
                if (ci, a) not in skip:
                    a_l.append(ch.p[a])
                    b_l.append(ch.q[a])
        return _blocked_segments(self.region, c0, d, a_l, b_l, t_lo, t_hi)

    def family_poses(self, target: complex, with_singles: bool, stop: Any,
                     band: tuple[float, float] = (-math.inf, math.inf), box: Region | None = None) -> list[_Pose]:
        """The nearest graspable point of every antiparallel pair's and (with a load) every
        single segment's segment of centres (module docstring); of the pairs only those whose
        segment of centres comes within ``band`` (``(lo, hi]``) of ``target``: a ring's, whose
        ``box`` (the points within ``band[1]`` of ``target`` in the region) both segments'
        contact lines must then meet."""
        out: list[_Pose] = []
        if with_singles:
            out += self._singles(target, stop)
        near_ids = [np.flatnonzero(ch.near) for ch in self.chains]
        if box is not None:
            near_ids = [ids[_in_box(box, ch, ids)] for ch, ids in zip(self.chains, near_ids, strict=True)]
        owner, P, Q = self._rows(near_ids)
        if not owner:
            return out
        T, _N, _L = _frames(P, Q)
        out += self._antiparallel_groups(target, near_ids, owner, P, Q, T, stop, band)
        return out

    def _rows(self, near_ids: list[np.ndarray]) -> tuple[list[tuple[int, int]], np.ndarray, np.ndarray]:
        """The segments ``near_ids`` (per chain) as one list: (chain, segment), their ends."""
        owner = [(ci, int(i)) for ci, ids in enumerate(near_ids) for i in ids]
        if not owner:
            return owner, np.zeros(0, dtype=complex), np.zeros(0, dtype=complex)
        return (owner, np.concatenate([ch.p[ids] for ch, ids in zip(self.chains, near_ids, strict=True)]),
                np.concatenate([ch.q[ids] for ch, ids in zip(self.chains, near_ids, strict=True)]))

    def _singles(self, target: complex, stop: Any) -> list[_Pose]:
        """With a load: the nearest graspable point of every single segment's segment of centres."""
        region = self.region
        ftol = region.family_tol
        out: list[_Pose] = []
        near_ids = [np.flatnonzero(ch.near) for ch in self.chains]
        owner, P, Q = self._rows(near_ids)
        if not owner:
            return out
        T, N, L = _frames(P, Q)
        for k, (ci, i) in enumerate(owner):
            if stop.expired():
                self.complete = False
                break
            t_ = complex(T[k])
            for side in (1, -1):
                nu = side * complex(N[k])
                rhs, s_lo, s_hi = (float(x[0]) for x in _contact_line(region, np.array([P[k]]), np.array([t_]),
                                                                       np.array([nu])))
                # the line nu . c = rhs through c0; along it t . (c - p) = t
                c0 = complex(P[k]) + (rhs - float(_dot(nu, P[k]))) * nu
                lo, hi = _box_interval(region, c0, t_)
                flo, fhi = _box_interval(region, c0, t_, ftol)
                lo, hi = max(lo, -ftol - s_hi), min(hi, float(L[k]) + ftol - s_lo)
                if lo > hi:
                    continue
                if max(lo, flo) > min(hi, fhi):  # it reaches the box only in the rounding sliver
                    self.slivers += 1
                    continue
                lo, hi = max(lo, flo), min(hi, fhi)
                t = _nearest_on_family(target, c0, t_, lo, hi,
                                       self._blocked(c0, t_, [(ci, i)], {(ci, i)}, lo, hi))
                if t is not None:
                    c = c0 + t * t_
                    out.append(_Pose(c, abs(c - target), "single", t_))
        return out

    def _antiparallel_groups(self, target: complex, near_ids: list[np.ndarray], owner: list[tuple[int, int]],
                             P: np.ndarray, Q: np.ndarray, T: np.ndarray, stop: Any,
                             band: tuple[float, float]) -> list[_Pose]:
        """The antiparallel pairs' families among the segments ``near_ids`` (``owner``, ``P``,
        ``Q``, ``T`` their concatenation) within ``band`` of ``target``."""
        region = self.region
        out: list[_Pose] = []
        # antiparallel pairs: parallel lines the section's width apart (within tol), grouped by direction mod pi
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
            # the section's width across the lines: the gap between two lines that both touch it
            w = self._width(n_ref)
            tol = region.tol
            lo_j = np.searchsorted(os_, os_ + w - tol, side="left")
            hi_j = np.searchsorted(os_, os_ + w + tol, side="right")
            cnt = np.maximum(hi_j - lo_j, 0)
            if band[1] < math.inf:
                # a pair's centres lie on the line n_ref . c = off_a + h_a: no nearer to the target
                # than that line (a lower bound of the band's test in _antiparallel)
                zero = np.zeros(1, dtype=complex)
                h_a = float(_contact_line(region, zero, zero + t_ref, zero + n_ref)[0][0])
                cnt[np.abs(os_ + h_a - float((target * np.conj(n_ref)).real)) > band[1] + tol] = 0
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
                                          t_ref, stop, band)
        return out

    def _antiparallel(self, target: complex, A: np.ndarray, B: np.ndarray, P: np.ndarray, Q: np.ndarray,
                      owner: list[tuple[int, int]], chain_of: np.ndarray, seg_of: np.ndarray, anc: np.ndarray,
                      t_ref: complex, stop: Any, band: tuple[float, float]) -> list[_Pose]:
        """The families of the pairs (A, B) of parallel lines the section's width apart (B's offset
        the larger; A touches it on the side ``n_ref``, B on ``-n_ref``) whose segments of centres
        come within ``band`` of ``target`` (a lower bound of their nearest free point's distance:
        the blocked parts only push it farther)."""
        region = self.region
        ftol = region.family_tol
        n_ref = 1j * t_ref
        out: list[_Pose] = []
        # where the reference point's t lets both contacts' feet lie on their segments
        one = np.ones(1, dtype=complex)
        h_a, a_lo, a_hi = (float(x[0]) for x in _contact_line(region, 0 * one, t_ref * one, n_ref * one))
        _h_b, b_lo, b_hi = (float(x[0]) for x in _contact_line(region, 0 * one, t_ref * one, -n_ref * one))
        pa0, pa1 = (P[A] * np.conj(t_ref)).real, (Q[A] * np.conj(t_ref)).real
        pb0, pb1 = (P[B] * np.conj(t_ref)).real, (Q[B] * np.conj(t_ref)).real
        lo = np.maximum(np.minimum(pa0, pa1) - a_hi, np.minimum(pb0, pb1) - b_hi) - ftol
        hi = np.minimum(np.maximum(pa0, pa1) - a_lo, np.maximum(pb0, pb1) - b_lo) + ftol
        keep = lo <= hi
        # two segments of one finger meet in a configuration only when one is the other's ancestor
        same = chain_of[A] == chain_of[B]
        b_anc = (anc[A] == seg_of[B][:, None]).any(axis=1)  # b is an ancestor of a
        a_anc = (anc[B] == seg_of[A][:, None]).any(axis=1)
        keep &= ~same | b_anc | a_anc
        # the reference points' line (h_a from a's line towards b's) must cross the box where
        # both feet are; h_a is rhs of a's contact line through the origin: n_ref . c = off_a + h_a
        c0s = ((P[A] * np.conj(n_ref)).real + h_a) * n_ref
        # the box with the tolerance decides whether the family reaches the region; its point is
        # picked in the box less the rounding margin (the verifier's closed rule after rounding),
        # and a family that reaches it only in that sliver is not decided (no proof)
        blo, bhi = _box_intervals(self.region, c0s, t_ref)
        flo, fhi = _box_intervals(self.region, c0s, t_ref, ftol)
        lo, hi = np.maximum(lo, blo), np.minimum(hi, bhi)
        keep &= lo <= hi
        sliver = keep & (np.maximum(lo, flo) > np.minimum(hi, fhi))
        lo, hi = np.maximum(lo, flo), np.minimum(hi, fhi)
        if band != (-math.inf, math.inf):
            t_near = np.clip(((target - c0s) * np.conj(t_ref)).real, np.minimum(lo, hi), np.maximum(lo, hi))
            bound = np.abs(c0s + t_near * t_ref - target)
            inside = (bound > band[0]) & (bound <= band[1] * (1.0 + 1e-9))
            keep &= inside
            sliver &= inside
        self.slivers += int(np.count_nonzero(sliver))
        keep &= ~sliver
        for m, (a, b, t_lo, t_hi) in enumerate(zip(A[keep], B[keep], lo[keep], hi[keep], strict=True)):
            if m % 256 == 255 and stop.expired():
                self.complete = False
                break
            (ca, ia), (cb, ib) = owner[a], owner[b]
            if ca == cb:
                owners = [(ca, ia)] if ib in self.chains[ca].ancestors(ia) else [(cb, ib)]
            else:
                owners = [(ca, ia), (cb, ib)]
            # the reference points' line, t along the group's direction
            oa = float((P[a] * np.conj(n_ref)).real)
            c0 = (oa + h_a) * n_ref
            t = _nearest_on_family(target, c0, t_ref, float(t_lo), float(t_hi),
                                   self._blocked(c0, t_ref, owners, {(ca, ia), (cb, ib)}, float(t_lo), float(t_hi)))
            if t is not None:
                c = c0 + t * t_ref
                out.append(_Pose(c, abs(c - target), "antiparallel", t_ref))
        return out

    def _width(self, n: complex) -> float:
        """The section's width across direction ``n``: ``max n . x - min n . x``."""
        s_pos = self.region.section.support(np.array([n]), np.array([1j * n]), self.region.tol)[0]
        s_neg = self.region.section.support(np.array([-n]), np.array([1j * n]), self.region.tol)[0]
        return float(-s_neg[0] - s_pos[0])

    def pair_poses(self, target: complex, stop: Any, box: Region | None = None, within: bool = True,
                   across: bool = True) -> list[_Pose]:
        """Every point pose (two non-parallel tangent lines) in the region (two fingers': in
        ``box``, a part of it) at which neither contact's own chain penetrates: of two segments
        of one finger (``within``), of two fingers (``across``)."""
        found: list[np.ndarray] = []
        rho = self.region.penetration
        box = box or self.region
        # within one finger: each near segment with each near ancestor
        for ch in self.chains if within else ():
            if stop.expired():
                self.complete = False
                break
            near = np.flatnonzero(ch.near)
            if box is not self.region:  # only the segments whose contact lines meet the box
                ok = np.zeros(len(ch), dtype=bool)
                ok[near] = _in_box(box, ch, near)
                near = np.flatnonzero(ok)
            else:
                ok = ch.near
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
                use = ok[aa]
                if use.any():
                    b_use = bb[use]
                    c, i, _code = _pair_points(box, ch, aa[use], ch, b_use)
                    found.append(c[ch.clear(b_use[i], c, rho)])
                b, a = bb, ch.parent[aa]
        # across fingers: the near segments of one with those of another whose contact lines
        # may meet in the box (_cross_pairs)
        for x in range(len(self.chains) if across else 0):
            for y in range(x + 1, len(self.chains)):
                if stop.expired():
                    self.complete = False
                    break
                A, B = self.chains[x], self.chains[y]
                ia, ib = np.flatnonzero(A.near), np.flatnonzero(B.near)
                if not len(ia) or not len(ib):
                    continue
                for chunk in _cross_pairs(box, A, ia, B, ib):
                    for lo in range(0, len(chunk), PAIR_SLICE):  # the deadline looked at every slice
                        if stop.expired():
                            self.complete = False
                            break
                        pairs = chunk[lo:lo + PAIR_SLICE]
                        aa, bb = ia[pairs[:, 0]], ib[pairs[:, 1]]
                        c, i, _code = _pair_points(box, A, aa, B, bb)
                        keep = A.clear(aa[i], c, rho)
                        keep[keep] = B.clear(bb[i][keep], c[keep], rho)
                        found.append(c[keep])
                    if stop.expired():
                        break
        if not found or stop.expired():
            self.complete = self.complete and not stop.expired()
            return []
        c = np.concatenate(found)
        # one pose once: the same two lines through many configurations' segments give it many
        # times, equal to round-off (:func:`_dedupe` drops what lies within tol of a nearer one)
        scale = SAME_PAIR_POSE * (1.0 + float(np.max(np.abs(c), initial=0.0)))
        _keys, first = np.unique(np.round(c.real / scale) + 1j * np.round(c.imag / scale), return_index=True)
        c = c[np.sort(first)]
        out = [_Pose(complex(x), float(abs(x - target)), "pair") for x in c]
        if stop.expired():  # a million poses take seconds to list: not past the deadline
            self.complete = False
            return []
        return out


def _interval_objects(problem: Problem, region: Region, candidate: Candidate, pose: _Pose) -> tuple | None:
    """A family grasp's ``pose_interval``: the objects at the two ends of the straight segment of
    poses over which it stays a grasp (:func:`family_interval`), or None."""
    if pose.direction is None:
        return None
    span = family_interval(problem, region, candidate, pose.center, pose.direction)
    if span is None or not span[0] < span[1]:
        return None
    return (moved(problem.object, pose.center + span[0] * pose.direction),
            moved(problem.object, pose.center + span[1] * pose.direction))


def _nearest_first(poses: list[_Pose]) -> list[_Pose]:
    """Poses by distance (ties by position: the same order on every run)."""
    if not poses:
        return []
    key = np.array([(p.distance, p.center.real, p.center.imag) for p in poses])
    return [poses[j] for j in np.lexsort((key[:, 2], key[:, 1], key[:, 0])).tolist()]


def _dedupe(poses: list[_Pose], tol: float) -> Iterator[_Pose]:
    """Poses nearest first (lazily), each within ``tol`` of an earlier kept one marked as its
    follower (``follows``: decided only when the kept one holds no grasp; the kept one is
    nearer, so it is decided first)."""
    cells: dict[tuple[int, int], list[complex]] = {}
    for p in _nearest_first(poses):
        key = (math.floor(p.center.real / tol), math.floor(p.center.imag / tol))
        lead = next((c for dx in (-1, 0, 1) for dy in (-1, 0, 1) for c in cells.get((key[0] + dx, key[1] + dy), ())
                     if abs(c - p.center) <= tol), None)
        if lead is not None:
            yield replace(p, follows=lead)
            continue
        cells.setdefault(key, []).append(p.center)
        yield p


def _bounded(problem: Problem, region: Region, chains: list[Chains], poses: list[_Pose], stop: Any) -> BestFirst:
    """max_quality: the poses best bound first (planner.solve.free_quality: a family's bound over
    its whole segment of centres, the segments extended by twice the box's diagonal and reach;
    inf for the poses not bounded within :data:`BOUND_SHARE` of the time left)."""
    centres = np.fromiter((p.center for p in poses), dtype=complex, count=len(poses))
    rows = 2 * sum(int(np.count_nonzero(ch.near)) for ch in chains if ch.near is not None)
    if stop.remaining() < INDEX_SECONDS_PER_ROW * rows:  # no time to build the index: every pose unbounded
        return BestFirst(None, centres, [p.distance for p in poses], np.full(len(poses), math.inf),
                         [p.direction is not None for p in poses], stop)
    qb = QualityBound(problem, region, chains)
    reach = 2.0 * (abs(region.hi - region.lo) + region.reach)
    extend = np.array([reach if p.direction is not None else 0.0 for p in poses])
    got = qb.bounds(centres, extend if extend.any() else None, stop, BOUND_SHARE * stop.remaining())
    return BestFirst(qb, centres, [p.distance for p in poses], got, [p.direction is not None for p in poses], stop)


def solve_free(problem: Problem, backend: Any, options: SolveOptions) -> BackendOutcome:
    """The free-pose answer of ``problem`` (an object with ``object.free``), each candidate pose
    decided by ``backend`` (an exact fixed-pose method) at that pose (module docstring); a free
    radius is planner.solve.free_radius's, a polygon's free angle planner.solve.free_angle's."""
    keys = problem.free_keys
    if keys in (("radius",), ("center", "radius")):  # a free radius: its own search
        return solve_free_radius(problem, backend, options)
    if "angle" in keys and "radius" not in keys and problem.object.kind in ("polygon", "ellipse"):
        return solve_free_angle(problem, backend, options, solve_centre)
    if keys != ("center",):
        raise ValueError("object.free: the free-pose search plans a free centre (a polygon's or ellipse's: with "
                         "its angle) "
                         f"and a disc's radius, not {keys} of a {problem.object.shape}")
    return solve_centre(problem, backend, options)


def solve_centre(problem: Problem, backend: Any, options: SolveOptions, chains: list[Chains] | None = None,
                 work: int = 0) -> BackendOutcome:
    """The free centre at the object's given angle and size (module docstring). ``chains``: the
    hand's :func:`hand_chains` for this region when the caller has them (they do not depend on
    the section's angle: planner.solve.free_angle asks at many angles), ``work`` the work done
    so far (counted against ``options.work_budget``)."""
    t0 = time.monotonic()
    obj = problem.object
    region = region_of(problem)
    target = obj.center_c
    stop = options.stop
    budget = options.work_budget
    if chains is None:
        chains, done = hand_chains(problem, region, stop, None if budget is None else budget - work)
        work += done
    else:  # fresh copies: a chain memoises its contact lines, which depend on the angle
        chains = [replace(ch) for ch in chains]
    search = _Search(problem, region, chains)
    objective = options.objective
    # nearest first: two fingers' pairs (the many) in rings about the given pose, each ring
    # decided before the next is solved; the other objectives need every candidate at once
    rings = objective in (Objective.NEAREST, Objective.FEASIBLE) and len(chains) > 1
    # (rings: each ring's pairs, within one finger and across, are solved in its box)
    poses = [] if rings else search.pair_poses(target, stop)
    if not rings:
        poses += search.family_poses(target, problem.has_load, stop)
    families_within = -math.inf  # the antiparallel families nearer than this are in poses (rings)
    stats: dict[str, Any] = {"prefixes": sum(len(c) for c in chains), "rings": 0,
                             "enumeration_time": time.monotonic() - t0}
    sub_objective = Objective.FEASIBLE if objective == Objective.NEAREST else objective
    found: list[Candidate] = []
    undecided = 0
    decided = 0
    families_rejected = 0
    stopped_by = ""
    seen: list[_Pose] = []
    span = max(region.hi.real - region.lo.real, region.hi.imag - region.lo.imag)
    reach = span / RING_SPLIT if rings else math.inf
    decided_within = -1.0
    candidates = 0
    scored = objective == Objective.MAX_QUALITY
    scores: list[float] = []  # the found grasps' epsilon_l1 (max_quality)
    open_families: list[float] = []  # the bounds of families whose point did not reach them
    cut_by_bound = 0
    best_first: BestFirst | None = None
    held_at: set[complex] = set()  # the poses decided with a grasp (their followers are not decided)
    while True:
        if rings:
            ring = replace(region, lo=complex(max(region.lo.real, target.real - reach),
                                              max(region.lo.imag, target.imag - reach)),
                           hi=complex(min(region.hi.real, target.real + reach),
                                      min(region.hi.imag, target.imag + reach)))
            whole = ring.lo == region.lo and ring.hi == region.hi
            stats["rings"] += 1
            # the families that can reach into this ring (a lower bound of their distance), once
            upto = math.inf if whole else reach
            poses += search.family_poses(target, problem.has_load and families_within == -math.inf, stop,
                                         (families_within, upto), None if whole else ring)
            families_within = upto
            batch = poses + search.pair_poses(target, stop, ring)
            # this ring's reach first: a pose's lead is nearer than it, so the poses within
            # reach are deduplicated as in the whole list
            batch = _dedupe([p for p in batch if p.distance <= reach or whole], region.tol)
        else:
            whole = True
            # min_phalanges, max_margin, max_quality: every candidate pose is its own (poses
            # within tol of each other can differ in their contacts, hence in their scores),
            # nearest first (max_quality: best bound first, planner.solve.free_quality)
            if stop.expired():  # sorting a million poses takes seconds: none is decided now anyway
                poses, search.complete = [], False
            batch = (list(_dedupe(poses, region.tol)) if objective in (Objective.NEAREST, Objective.FEASIBLE)
                     else _nearest_first(poses))
            candidates = len(batch)
        # what an earlier ring decided (every candidate within its reach) is not decided again
        batch = [p for p in batch if p.distance > decided_within] if not rings else (
            p for p in batch if p.distance > decided_within)  # a ring's lazily: nearest stops at its first grasp
        complete = all(ch.complete for ch in chains) and search.complete
        if not complete:
            stopped_by = "time_limit" if stop.expired() else "budget"
        items: Any = ((p, math.inf) for p in batch)
        if scored:
            t_bound = time.monotonic()
            best_first = _bounded(problem, region, chains, batch, stop)
            stats["bound_time"] = time.monotonic() - t_bound
            # best bound first, until no pose's bound is above the max_solutions-th best found
            items = ((batch[j], u) for j, u in best_first.items(
                lambda held=scores: kth_best(held, options.max_solutions) + SCORE_SLACK))  # grows in place
        for pose, ceiling in items:
            if pose.follows is not None and pose.follows in held_at:
                continue  # within tol of a nearer pose that holds a grasp
            if stop.expired() or (budget is not None and work + POSE_WORK > budget):
                undecided += 1
                complete = False
                stopped_by = "time_limit" if stop.expired() else "budget"
                break
            work += POSE_WORK
            seen.append(pose)
            placed = moved(obj, pose.center)
            sub = problem.at(placed)
            verifier = Verifier(sub)
            # every objective asks a pose for as many solutions as the problem (nearest: a pose
            # can hold several contact sets, and max_solutions counts those)
            sub_opts = replace(options, objective=sub_objective, verifier=verifier,
                               score_ceiling=ceiling if scored and math.isfinite(ceiling) else None)
            out = backend.solve(sub, sub_opts)
            decided += 1
            dist = pose_distance(obj, sub.object)
            here = [float(verifier.quality(c)["epsilon_l1"]) for c in out.candidates] if scored else []
            if out.candidates:
                held_at.add(pose.center)
                found += [replace(c, pose=placed, pose_distance=dist,
                                  pose_interval=_interval_objects(problem, region, c, pose)) for c in out.candidates]
                scores.extend(here)
                if objective in (Objective.NEAREST, Objective.FEASIBLE) and len(found) >= options.max_solutions:
                    break
            if scored:
                if out.status not in (Status.OPTIMAL, Status.INFEASIBLE):
                    undecided += 1  # this pose's best is not proven
                elif pose.direction is not None and max(here, default=-math.inf) < ceiling - SCORE_SLACK:
                    # a family: the grasps farther along it are bounded by its bound, which its
                    # point's answer must reach, or the final answer must (checked at the end)
                    open_families.append(ceiling)
            elif not out.candidates and out.status != Status.INFEASIBLE:
                undecided += 1  # neither a grasp nor a proof at this pose
            elif not out.candidates and pose.direction is not None:
                # a family's nearest free point holds no grasp: one that needs other contacts (a
                # load, moments at flush edges) may hold farther along it, so this is no proof
                undecided += 1
                families_rejected += 1
        done = (objective in (Objective.NEAREST, Objective.FEASIBLE) and len(found) >= options.max_solutions)
        if whole or done or stopped_by:
            break
        decided_within = reach
        reach *= 2.0
    if scored and best_first is not None:
        if best_first.stopped:  # the deadline while refining: the poses left are not bounded
            undecided += 1
            complete = False
            stopped_by = "time_limit"
        cut_by_bound = best_first.cut
        stats["bound_refinements"] = best_first.refinements
    if scored:
        # a family whose point did not reach its bound is bounded only by the answer
        still_open = sum(1 for b in open_families if b > kth_best(scores, options.max_solutions) + SCORE_SLACK)
        undecided += still_open
        families_rejected += still_open
        stats["poses_bounded_out"] = cut_by_bound
    stats["candidate_poses"] = len(seen) if rings else candidates
    stats["candidates"] = dict(Counter(p.how for p in (seen if rings else poses)))
    # a family that reaches the box only in the sliver of its rounding margin is not decided
    undecided += search.slivers
    families_rejected += search.slivers
    if undecided and not stopped_by:
        stopped_by = "family" if families_rejected == undecided else "time_limit"
    stats.update({"poses_decided": decided, "poses_undecided": undecided, "families_rejected": families_rejected,
                  "work": work, "stopped_by": stopped_by, "wall_time": time.monotonic() - t0})
    message = (f"{stats['candidate_poses']} candidate pose(s) in the region, {decided} decided"
               + ("" if complete and not undecided else "; the search was cut short: not a proof"))
    if found:
        proven = complete and not undecided
        status = Status.OPTIMAL if proven else Status.FEASIBLE
        return BackendOutcome(status, found, "free-pose", message, stats)
    if complete and not undecided:
        return BackendOutcome(Status.INFEASIBLE, [], "free-pose", "no pose of the region is graspable: " + message,
                              stats)
    return BackendOutcome(Status.TIMEOUT, [], "free-pose", message, stats)
