"""``max_quality`` over a free centre (planner.solve.free_pose): an upper bound of the score at
every candidate pose, so that the poses are decided best bound first and the search stops when
no undecided pose's bound is above the answer (docs/proofs.md, free pose, max_quality over a
region).

**The bound.** ``epsilon_l1`` only grows with the contact set (the hull of more primitive
wrenches contains the smaller one; planner.check.quality). A grasp at a pose has its contacts
from its configurations' segments, and every segment of every configuration that matters is a
segment of the fingers' chains (planner.solve.free_chains: the same enumeration the candidates
come from). So the score of the contacts that *every* chain segment makes at the pose, by the
verifier's own contact rule (the section's ``arrays``, with its band widened by the rounding
margin :attr:`Region.margin`, a superset of the segments it accepts; a polygon's line contact
whose band admits one more vertex has ends whose hull holds the point contact's), is at least
the score of every grasp there. Wrenches are invariant under moving the object and the contacts
together, so every pose's contacts are computed at the given pose (the segments moved back by
the pose's offset) and scored on the given problem. A family (a segment of centres along
parallel contact lines) is bounded over its whole segment: its lines' segments extended along
them by the family's span, so that every foot of a point of it is inside (a contact's point and
normal there do not depend on where along the line the object is; a line contact's ends cover
every overlap).

**Tighter, lazily** (:meth:`QualityBound.refined`, :class:`BestFirst`). A configuration's
contacts lie on one path of its finger's chain (its last touching segment and the ancestors),
none of which penetrates the object there; the best over one clear path per finger of their
union's score bounds every grasp at a point pose. It costs a hull per choice, so it is computed
only for the pose at the top of the order, which then goes back with it; a refined pose at the
top is decided, with its bound as the fixed-pose method's ``score_ceiling``.

**Finding the segments.** A segment touches the object with its reference point at ``c`` on
its ``nu`` side only if ``|nu . c - rhs| <= tol`` (``rhs`` its contact line's,
free_chains._contact_line). The segments are grouped by normal direction (a finger has few:
its rotations), sorted by ``rhs`` within a group, and each pose looks up the window of
``nu_ref . c`` widened by three tolerances and the group's spread; the exact rule then decides.
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from typing import Any

import numpy as np

from ..check.contact import ContactCandidate, contact_from_foot, contacts_on_section
from ..check.quality import epsilon_l1, subspace
from ..model.schema import Problem
from .free_chains import Chains, Region, _contact_line, _frames

#: normals closer than this (radians) are one group of the index
GROUP_GAP = 1e-9
#: a pose's or a branch's bound must exceed the incumbent by this to be decided (the contract's
#: proof is within 1e-6 absolute; this covers qhull's rounding of the scores, about 1e-12)
SCORE_SLACK = 1e-9
#: a pose's choices of one path per finger scored one by one up to this many (else their union)
COMBO_CAP = 64
#: poses looked up per numpy call
QUERY_CHUNK = 64


class QualityBound:
    """The upper bound of ``epsilon_l1`` at poses of the region (module docstring)."""

    def __init__(self, problem: Problem, region: Region, chains: list[Chains]) -> None:
        self.problem = problem
        self.region = region
        self.chains = chains
        self.cache: dict[tuple, float] = {}
        self.evaluations = 0
        self.basis = subspace(problem)
        fingers, segs, P, Q, NU, RHS = [], [], [], [], [], []
        for ci, ch in enumerate(chains):
            ids = np.flatnonzero(ch.near) if ch.near is not None else np.arange(len(ch))
            if not len(ids):
                continue
            p, q = ch.p[ids], ch.q[ids]
            t, n, _L = _frames(p, q)
            for side in (1.0, -1.0):
                nu = side * n
                rhs = _contact_line(region, p, t, nu)[0]
                fingers.append(np.full(len(ids), ci))
                segs.append(ids.astype(np.int64))
                P.append(p)
                Q.append(q)
                NU.append(nu)
                RHS.append(np.asarray(rhs, dtype=float))
        self.groups: list[tuple[complex, float, np.ndarray, np.ndarray]] = []
        if not fingers:
            self.finger = np.zeros(0, dtype=np.int64)
            return
        self.finger = np.concatenate(fingers)
        self.seg = np.concatenate(segs)
        self.p, self.q = np.concatenate(P), np.concatenate(Q)
        nu_all = np.concatenate(NU)
        rhs_all = np.concatenate(RHS)
        ang = np.mod(np.angle(nu_all), 2 * math.pi)
        order = np.argsort(ang, kind="stable")
        cuts = np.flatnonzero(np.diff(ang[order]) > GROUP_GAP) + 1
        parts = np.split(order, cuts)
        if len(parts) > 1 and ang[order[0]] + 2 * math.pi - ang[order[-1]] <= GROUP_GAP:
            parts[0] = np.concatenate([parts.pop(), parts[0]])  # angles near 0 and near 2 pi are one group
        for g in parts:
            nu_ref = complex(nu_all[g[0]])
            spread = float(np.max(np.abs(nu_all[g] - nu_ref)))
            srt = np.argsort(rhs_all[g], kind="stable")
            self.groups.append((nu_ref, spread, rhs_all[g][srt], g[srt]))
        self.scale = 1.0 + float(np.max(np.abs(np.concatenate([self.p, self.q]))))

    def _touching(self, centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(pose index, row) of every row whose contact line passes within the window of a pose."""
        tol = self.region.tol
        pose_l, row_l = [], []
        cmax = float(np.max(np.abs(centres), initial=0.0))
        for nu_ref, spread, rhs, rows in self.groups:
            key = (centres * np.conj(nu_ref)).real
            band = 3.0 * tol + 4.0 * self.region.margin + spread * (cmax + self.scale) + 1e-12 * self.scale
            lo = np.searchsorted(rhs, key - band, side="left")
            hi = np.searchsorted(rhs, key + band, side="right")
            cnt = hi - lo
            if not cnt.any():
                continue
            pose = np.repeat(np.arange(len(centres)), cnt)
            start = np.repeat(lo - np.concatenate([[0], np.cumsum(cnt)[:-1]]), cnt)
            pose_l.append(pose)
            row_l.append(rows[start + np.arange(len(pose))])
        if not pose_l:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        return np.concatenate(pose_l), np.concatenate(row_l)

    def contacts(self, centres: np.ndarray, extend: np.ndarray | None = None,
                 rows: bool = False) -> list[list[Any]]:
        """Per pose (reference point ``centres[j]``), the contacts every chain segment near the
        region makes there by the contact rule over its band widened by the rounding margin, at
        the given pose (the segments moved back by the pose's offset); ``extend[j] > 0``: each
        segment extended along itself by that much at both ends (a family's whole span).
        ``rows``: per pose a list of (row, its contacts) instead."""
        problem, region = self.problem, self.region
        out: list[list[Any]] = [[] for _ in range(len(centres))]
        if not len(self.groups) or not len(centres):
            return out
        pose, row = self._touching(centres)
        if not len(pose):
            return out
        delta = centres[pose] - region.ref
        a, b = self.p[row] - delta, self.q[row] - delta
        if extend is not None:
            d = b - a
            u = d / np.where(np.abs(d) > 0, np.abs(d), 1.0)
            a, b = a - extend[pose] * u, b + extend[pose] * u
        ok, normal, p1, p2, line = region.section.arrays(a, b, region.tol + region.margin)
        round_ = problem.object.round
        for m in np.flatnonzero(ok).tolist():
            f = self.chains[int(self.finger[row[m]])].finger
            if round_:
                cs = [contact_from_foot(problem, f, 0, complex(p1[m]))]
            else:
                pts = (complex(p1[m]), complex(p2[m])) if line[m] else (complex(p1[m]),)
                cs = contacts_on_section(problem, f, 0, complex(normal[m]), pts)
            if rows:
                out[int(pose[m])].append((int(row[m]), cs))
            else:
                out[int(pose[m])].extend(cs)
        return out

    def refined(self, centre: complex, stop: Any = None) -> float:
        """A tighter bound at a point pose: a configuration's contacts lie on one path of its
        finger's chain (its last touching segment and that one's ancestors), none of whose
        segments penetrates the object there (Chains.clear, the penetration radius: a sufficient
        test); so the bound is the best, over one such path per finger, of the score of the
        union of their touching segments' contacts (the maximal paths suffice: the score grows
        with the contacts). Past :data:`COMBO_CAP` choices: the union of every clear path's;
        inf (no bound) when ``stop`` expires inside."""
        per = self.contacts(np.array([centre], dtype=complex), rows=True)[0]
        touch: dict[int, dict[int, list[ContactCandidate]]] = {}
        for row, cs in per:
            touch.setdefault(int(self.finger[row]), {}).setdefault(int(self.seg[row]), []).extend(cs)
        options: list[list[list[ContactCandidate]]] = []
        for ci, by_seg in touch.items():
            ch = self.chains[ci]
            sids = np.array(sorted(by_seg), dtype=np.int64)
            clear = ch.clear(sids, np.full(len(sids), centre, dtype=complex), self.region.penetration)
            paths = {frozenset(int(x) for x in ch.ancestor_table()[s] if x >= 0 and int(x) in by_seg)
                     for s, ok in zip(sids.tolist(), clear.tolist(), strict=True) if ok}
            maximal = [m for m in paths if not any(m < o for o in paths)]
            if maximal:
                options.append([[c for sid in sorted(m) for c in by_seg[sid]] for m in maximal])
        if not options:
            return 0.0
        if math.prod(len(o) for o in options) > COMBO_CAP:
            return self.score([c for o in options for cs in o for c in cs])
        best = 0.0
        for pick in itertools.product(*options):
            if stop is not None and stop.expired():
                return math.inf
            best = max(best, self.score([c for cs in pick for c in cs]))
        return best

    def score(self, contacts: list[ContactCandidate]) -> float:
        """``epsilon_l1`` of a pose's contacts on the given problem, memoised by the contacts'
        rounded frames; a hull qhull cannot build bounds nothing (inf)."""
        if not contacts:
            return 0.0
        key = tuple(sorted({(float(c.point[2]), c.mu, round(float(c.normal[0]), 12), round(float(c.normal[1]), 12),
                             round(float(c.point[0]), 12), round(float(c.point[1]), 12)) for c in contacts}))
        got = self.cache.get(key)
        if got is None:
            self.evaluations += 1
            got = epsilon_l1(self.problem, _distinct(contacts), failed=math.inf, basis=self.basis)
            self.cache[key] = got
        return got

    def bounds(self, centres: np.ndarray, extend: np.ndarray | None = None, stop: Any = None,
               seconds: float = math.inf) -> np.ndarray:
        """The bound at every pose (module docstring), in order; inf for the poses not bounded
        when ``stop`` expired or ``seconds`` passed first (they are decided unbounded)."""
        t0 = time.monotonic()
        out = np.full(len(centres), math.inf)

        def late() -> bool:
            return (stop is not None and stop.expired()) or time.monotonic() - t0 > seconds

        for lo in range(0, len(centres), QUERY_CHUNK):
            if late():
                break
            sl = slice(lo, lo + QUERY_CHUNK)
            ext = None if extend is None else extend[sl]
            for j, cs in enumerate(self.contacts(centres[sl], ext)):
                if late():  # a hull in 6-D can take 0.1 s: the clock is looked at every pose
                    return out
                out[lo + j] = self.score(cs)
        return out


def _distinct(contacts: list[ContactCandidate]) -> list[ContactCandidate]:
    """One contact per frame (the same contact made by many configurations' segments adds
    nothing to a hull)."""
    if len(contacts) < 2:
        return list(contacts)
    frame = np.array([(float(c.point[2]), c.mu, *c.normal[:2], *c.point[:2]) for c in contacts], dtype=float)
    frame[:, 2:] = np.round(frame[:, 2:], 13)
    _keys, first = np.unique(frame, axis=0, return_index=True)
    return [contacts[j] for j in np.sort(first).tolist()]


class BestFirst:
    """The candidate poses in decreasing bound, each refined (:meth:`QualityBound.refined`) when
    it comes to the top, until no bound is above the floor (docs/proofs.md, free pose, max_quality
    over a region). ``cut`` counts the poses left bounded, ``stopped`` a deadline inside."""

    def __init__(self, qb: QualityBound | None, centres: np.ndarray, distances: list[float], bounds: np.ndarray,
                 family: list[bool], stop: Any) -> None:
        self.qb, self.centres, self.bounds, self.family, self.stop = qb, centres, bounds, family, stop
        b = np.asarray(bounds, dtype=float)
        self.order = np.lexsort((np.asarray(distances, dtype=float), -b, np.isinf(b))).tolist()
        self.distances = distances
        self.cut = 0
        self.refinements = 0
        self.stopped = False
        #: with a pose left unbounded (inf: the time box) no proof can follow, and refining (a
        #: hull per choice of paths) would only take the time the decisions need
        self.refine = qb is not None and bool(np.all(np.isfinite(bounds)))

    def items(self, floor: Any):
        """Yield (pose index, its bound) best first while a bound is above ``floor()``."""
        if not self.refine:  # no proof can follow: the bounded poses best first, then the others
            for j in self.order:
                if float(self.bounds[j]) <= floor():
                    self.cut += 1
                    continue
                yield j, float(self.bounds[j])
            return
        heap: list[tuple[float, float, int]] = []
        i, n = 0, len(self.order)
        while True:
            limit = floor()
            top0 = float(self.bounds[self.order[i]]) if i < n else -math.inf
            top1 = -heap[0][0] if heap else -math.inf
            if max(top0, top1) <= limit:
                self.cut = (n - i) + len(heap)
                return
            if i < n and top0 >= top1:
                if self.stop.expired():
                    self.stopped = True
                    return
                j = self.order[i]
                i += 1
                if self.family[j] or not self.refine:
                    u = float(self.bounds[j])
                else:
                    self.refinements += 1
                    assert self.qb is not None
                    u = min(float(self.bounds[j]), self.qb.refined(complex(self.centres[j]), self.stop))
                heapq.heappush(heap, (-u, self.distances[j], j))
                continue
            neg, _d, j = heapq.heappop(heap)
            yield j, -neg
