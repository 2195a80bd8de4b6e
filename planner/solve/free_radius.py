"""Free radius (docs/contract.md, free pose; docs/proofs.md, free radius): a circle's or
cylinder's centre and radius both decided, the radius within ``r +- wr`` (and the centre within the
region's box, a point when the centre is fixed).

**Structure.** A contact on the ``nu`` side of a phalanx's line from ``p`` is ``nu . (c - p) = r``,
one equation linear in ``(c, r)``. A grasp's pose solves a determined subset of its contacts'
equations exactly:

* **three contacts on lines not all parallel** fix ``(c, r)`` (a 3x3 solve): a *point*;
* **two on lines that are not parallel** leave a line ``c = c0 + r w`` (a *pair line*);
* **two on antiparallel lines** fix ``r`` to half their gap and leave a segment of centres on
  their midline (an *antiparallel* family).

Every candidate is a line ``(c, r) = (c0, r0) + s (dc, dr)`` over ``s`` in an interval (a point:
the interval ``[0, 0]``); along it the normals and frames do not change. The feet, the box and the
radius range clip ``s`` to an interval; another segment penetrating the disc,
``dist(c(s), seg) < r(s) - tol``, is a convex function below 0: one open interval of ``s``,
found by a golden-section search for its minimum and two bisections. The candidate's pose is
the point of what is left that the order prefers: the nearest centre, then the smaller radius
change (``nearest``, docs/contract.md), or the smaller radius change, then the nearest centre
(``nearest_radius``).

**Which candidates.** Load-free and frictionless, a disc balances only on normals whose
positive hull holds 0: three of them (a point) or two antiparallel (a family with the same
normals, so the same forces along it); with friction also two non-parallel contacts whose
chord lies in both cones (a pair line: the chord's direction does not change along it, nor the
forces). With a load the moments change along a family and one contact may suffice: the
candidates are searched but are no proof (``feasible`` at best). The candidates are decided by
the fixed-pose method best first (a lazy heap over the families' lower bounds) and
deduplicated within ``tol``.

**What is proven.** Load-free, when the chains, the tuples and every decision are complete,
``nearest`` is optimal and no grasp is ``infeasible`` (docs/proofs.md, free radius).
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..check.result import Candidate
from ..check.verify import Verifier
from ..geometry.plane import _cross, _dot, point_segment_distance
from ..model.methods import Objective
from ..model.pose import moved, nearest_order, pose_distance, reference_point
from ..model.schema import POSE_WORK, Problem
from ..model.status import Status
from .backends.base import BackendOutcome, SolveOptions
from .free_chains import (
    PARALLEL_SIN,
    Chains,
    Region,
    _box_intervals,
    _frames,
    _free_pieces,
    hand_chains,
)

#: the tuples of segments of different fingers tried per kind before the search gives up its proof
CROSS_CAP = 1 << 21
#: tuples of segments solved per numpy call (the deadline and the budget are looked at between them)
TUPLE_CHUNK = 1 << 16
#: families evaluated exactly per numpy batch
BATCH = 256
#: below this |det| three contact lines fix no (centre, radius)
SINGULAR = 1e-9
#: iterations of the golden-section search and of each bisection (relative precision 1e-13)
GOLDEN_STEPS, BISECT_STEPS = 64, 48


@dataclass
class _Families:
    """Candidate lines ``(c, r) = (c0, r0) + s (dc, dr)``, ``s`` in ``[lo, hi]``, each with the
    global ids of the segments that may penetrate it (``rows``, -1 padded), its contacts'
    (``skip``) and the tolerance its penetration cut is computed with."""

    how: np.ndarray
    c0: np.ndarray
    dc: np.ndarray
    r0: np.ndarray
    dr: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    rows: np.ndarray
    ptol: np.ndarray


def radius_region(problem: Problem) -> Region:
    """The free pose's box with the free radius's half-width (planner.solve.free_chains.Region)."""
    obj, free = problem.object, problem.free
    assert free is not None
    wx, wy = free.half_widths
    c = reference_point(obj)
    return Region(complex(c.real - wx, c.imag - wy), complex(c.real + wx, c.imag + wy), obj.section, problem.tol,
                  float(free.radius))


class _Segments:
    """Every chain's segments under global ids (chain offsets) with their ancestor rows."""

    def __init__(self, chains: list[Chains]) -> None:
        self.chains = chains
        width = max((ch.finger.phalanges for ch in chains), default=1)
        offs = np.cumsum([0] + [len(ch) for ch in chains])
        self.offset = offs
        self.p = np.concatenate([ch.p for ch in chains]) if chains else np.zeros(0, complex)
        self.q = np.concatenate([ch.q for ch in chains]) if chains else np.zeros(0, complex)
        tabs = []
        for k, ch in enumerate(chains):
            t = ch.ancestor_table()
            t = np.where(t >= 0, t + offs[k], -1)
            tabs.append(np.pad(t, ((0, 0), (0, width - t.shape[1])), constant_values=-1))
        self.anc = np.concatenate(tabs) if tabs else np.zeros((0, width), np.int64)
        self.t, self.n, self.L = _frames(self.p, self.q)
        self.near = [offs[k] + np.flatnonzero(ch.near) for k, ch in enumerate(chains)]


def _within(seg: _Segments, size: int) -> Iterator[np.ndarray]:
    """Tuples of ``size`` (2 or 3) near segments of one configuration, in chunks: a segment with
    one or two of its near ancestors (its row's later columns), deepest first."""
    near_all = np.zeros(len(seg.p), dtype=bool)
    for ids in seg.near:
        near_all[ids] = True
    W = seg.anc.shape[1]
    for ids in seg.near:
        if not len(ids):
            continue
        rows = seg.anc[ids]
        for i in range(1, W):
            a = rows[:, i]
            ok_a = (a >= 0) & near_all[np.maximum(a, 0)]
            if not ok_a.any():
                break  # the later columns are further ancestors: none is left
            if size == 2:
                yield np.stack([ids[ok_a], a[ok_a]], axis=1)
                continue
            for j in range(i + 1, W):
                b = rows[:, j]
                ok = ok_a & (b >= 0) & near_all[np.maximum(b, 0)]
                if ok.any():
                    yield np.stack([ids[ok], a[ok], b[ok]], axis=1)


def _product(*parts: np.ndarray) -> np.ndarray | None:
    """Every row of each part joined (a Cartesian product of row sets), None past CROSS_CAP."""
    total = math.prod(len(p) for p in parts)
    if total > CROSS_CAP:
        return None
    out = parts[0]
    for p in parts[1:]:
        out = np.concatenate([np.repeat(out, len(p), axis=0), np.tile(p, (len(out), 1))], axis=1)
    return out


def _across(seg: _Segments, size: int) -> tuple[list[np.ndarray], bool]:
    """Tuples of ``size`` near segments of different fingers (each finger's share one
    configuration's), and whether none was left out by CROSS_CAP."""
    n = len(seg.chains)
    if n < 2:
        return [], True
    singles = [ids[:, None] for ids in seg.near]
    pairs: list[np.ndarray] = []
    if size == 3:
        both = np.concatenate([np.zeros((0, 2), np.int64), *_within(seg, 2)])
        owner = np.searchsorted(seg.offset, both[:, 0], side="right") - 1
        pairs = [both[owner == k] for k in range(n)]
    combos: list[tuple[np.ndarray, ...]] = []
    for x in range(n):
        for y in range(x + 1, n):
            if size == 2:
                combos.append((singles[x], singles[y]))
            else:
                combos += [(pairs[x], singles[y]), (singles[x], pairs[y])]
                combos += [(singles[x], singles[y], singles[z]) for z in range(y + 1, n)]
    out, complete = [], True
    for parts in combos:
        if any(not len(p) for p in parts):
            continue
        got = _product(*parts)
        if got is None:
            complete = False
        else:
            out.append(got)
    return out, complete


def _rows(seg: _Segments, tuples: np.ndarray) -> np.ndarray:
    """The segments that may penetrate a tuple's pose: every contact's chain up to it, the
    contacts left out."""
    rows = np.concatenate([seg.anc[tuples[:, k]] for k in range(tuples.shape[1])], axis=1)
    for k in range(tuples.shape[1]):
        rows = np.where(rows == tuples[:, k:k + 1], -1, rows)
    return rows


def _feet(seg: _Segments, ids: np.ndarray, c0: np.ndarray, dc: np.ndarray, tol: float,
          lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``[lo, hi]`` clipped to where the contact's foot ``t . (c - p)`` lies on segment ``ids``."""
    f0 = _dot(seg.t[ids], c0 - seg.p[ids])
    f1 = _dot(seg.t[ids], dc)
    flat = np.abs(f1) < 1e-15
    safe = np.where(flat, 1.0, f1)
    a, b = (-tol - f0) / safe, (seg.L[ids] + tol - f0) / safe
    inside = (f0 >= -tol) & (f0 <= seg.L[ids] + tol)
    lo = np.where(flat, np.where(inside, lo, np.inf), np.maximum(lo, np.minimum(a, b)))
    hi = np.where(flat, np.where(inside, hi, -np.inf), np.minimum(hi, np.maximum(a, b)))
    return lo, hi


@dataclass
class _Builder:
    """The families of tuples of segments (module docstring), chunk by chunk."""

    problem: Problem
    region: Region
    seg: _Segments
    r_lo: float
    r_hi: float

    def __post_init__(self) -> None:
        self.parts: list[_Families] = []
        #: lines that reach the box only within its rounding margin of the tolerance: not decided
        self.slivers = 0
        self.friction = self.problem.has_friction
        self.mu_of = np.concatenate([np.full(len(ch), self.problem.friction_of(ch.finger)) for ch in self.seg.chains]) \
            if self.seg.chains else np.zeros(0)

    def _add(self, how: str, keep: np.ndarray, tuples: np.ndarray, c0: np.ndarray, dc: np.ndarray, r0: np.ndarray,
             dr: float, lo: np.ndarray, hi: np.ndarray, ptol: float) -> None:
        if keep.any():
            m = int(keep.sum())
            dcs = np.broadcast_to(dc, keep.shape)[keep].astype(complex)
            self.parts.append(_Families(np.full(m, how), c0[keep], dcs,
                                        np.broadcast_to(r0, keep.shape)[keep].astype(float), np.full(m, dr),
                                        lo[keep], hi[keep], _rows(self.seg, tuples[keep]), np.full(m, ptol)))

    def points(self, triples: np.ndarray) -> None:
        """Three contact lines, every choice of sides: a 3x3 solve."""
        seg, region, tol = self.seg, self.region, self.region.tol
        for sides in itertools.product((1, -1), repeat=3):
            nu = [sides[k] * seg.n[triples[:, k]] for k in range(3)]
            if not self.friction:  # 0 in the normals' positive hull: the three crosses of one sign
                cr = [_cross(nu[k], nu[(k + 1) % 3]) for k in range(3)]
                span = ((cr[0] >= -1e-12) & (cr[1] >= -1e-12) & (cr[2] >= -1e-12)) | \
                    ((cr[0] <= 1e-12) & (cr[1] <= 1e-12) & (cr[2] <= 1e-12))
            else:
                span = np.ones(len(triples), dtype=bool)
            if not span.any():
                continue
            tri = triples[span]
            nu = [x[span] for x in nu]
            M = np.stack([np.stack([x.real, x.imag, -np.ones(len(tri))], axis=1) for x in nu], axis=1)
            good = np.abs(np.linalg.det(M)) > SINGULAR
            if not good.any():
                continue
            rhs = np.stack([_dot(nu[k], seg.p[tri[:, k]]) for k in range(3)], axis=1)
            sol = np.linalg.solve(M[good], rhs[good][:, :, None])[:, :, 0]
            c, r, tri = sol[:, 0] + 1j * sol[:, 1], sol[:, 2], tri[good]
            keep = (r >= self.r_lo - tol) & (r <= self.r_hi + tol) & region.contains(c)
            lo, hi = np.zeros(len(c)), np.zeros(len(c))
            for k in range(3):
                lo, hi = _feet(seg, tri[:, k], c, np.zeros(len(c), complex), tol, lo, hi)
            self._add("point", keep & (lo <= hi), tri, c, 0j, r, 0.0, lo, hi, tol + region.margin)

    def _boxed(self, c0: np.ndarray, d: np.ndarray, a_: np.ndarray, b_: np.ndarray, s_lo: float, s_hi: float,
               valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The ``s`` interval of the lines ``c0 + s d`` (``s`` also within ``[s_lo, s_hi]``) in the
        box and on both segments' feet, over :attr:`Region.family_tol` (a point picked at an end
        passes the verifier's closed rules after rounding); a ``valid`` line that reaches the
        box with the tolerance but not with ``family_tol`` is counted in :attr:`slivers`."""
        seg, region, ftol = self.seg, self.region, self.region.family_tol
        feet = _feet(seg, b_, c0, d, ftol, *_feet(seg, a_, c0, d, ftol, np.full(len(c0), s_lo),
                                                  np.full(len(c0), s_hi)))
        lo_t, hi_t = _box_intervals(region, c0, d)
        lo, hi = _box_intervals(region, c0, d, ftol)
        lo, hi = np.maximum(lo, feet[0]), np.minimum(hi, feet[1])
        reach = valid & (np.maximum(lo_t, feet[0]) <= np.minimum(hi_t, feet[1]))
        self.slivers += int(np.count_nonzero(reach & ~(lo <= hi)))
        return lo, hi

    def lines(self, pairs: np.ndarray) -> None:
        """Two contact lines, every choice of sides: antiparallel (``r`` half the gap, the centres
        on the midline) or, with friction, a pair line ``c = c0 + r w`` whose chord lies in both
        cones (the forces' line, the same at every ``(c, r)`` of the pair)."""
        seg, tol, ftol = self.seg, self.region.tol, self.region.family_tol
        A, B = pairs[:, 0], pairs[:, 1]
        for sa, sb in itertools.product((1, -1), repeat=2):
            ua, ub = sa * seg.n[A], sb * seg.n[B]
            det = _cross(ua, ub)
            par = np.abs(det) <= PARALLEL_SIN
            anti = par & (_dot(ua, ub) < 0)
            if anti.any():
                a_, b_, u = A[anti], B[anti], ua[anti]
                r = 0.5 * _dot(u, seg.p[b_] - seg.p[a_])
                c0, d = seg.p[a_] + r * u, seg.t[a_]
                lo, hi = self._boxed(c0, d, a_, b_, -np.inf, np.inf, (r >= self.r_lo - tol) & (r <= self.r_hi + tol))
                keep = (r >= self.r_lo - tol) & (r <= self.r_hi + tol) & (lo <= hi)
                self._add("antiparallel", keep, pairs[anti], c0, d, r, 0.0, lo, hi, ftol)
            if not self.friction:
                continue
            ok = ~par
            chord = ua - ub
            cl = np.where(np.abs(chord) > 0, np.abs(chord), 1.0)
            mu_a, mu_b = self.mu_of[A], self.mu_of[B]
            ok &= (_dot(ua, chord) / cl >= 1.0 / np.sqrt(1.0 + mu_a * mu_a) - 1e-9) & \
                (-_dot(ub, chord) / cl >= 1.0 / np.sqrt(1.0 + mu_b * mu_b) - 1e-9)
            if not ok.any():
                continue
            a_, b_, u, v, dt = A[ok], B[ok], ua[ok], ub[ok], det[ok]
            ra, rb = _dot(u, seg.p[a_]), _dot(v, seg.p[b_])
            c0 = ((ra * v.imag - rb * u.imag) + 1j * (u.real * rb - v.real * ra)) / dt
            w = ((v.imag - u.imag) + 1j * (u.real - v.real)) / dt
            lo, hi = self._boxed(c0, w, a_, b_, self.r_lo, self.r_hi, np.ones(len(a_), dtype=bool))
            self._add("pair", lo <= hi, pairs[ok], c0, w, 0.0, 1.0, lo, hi, ftol)

    def families(self) -> _Families:
        if not self.parts:
            e = np.zeros(0)
            return _Families(e.astype(str), e.astype(complex), e.astype(complex), e, e, e, e,
                             np.zeros((0, 1), np.int64), e)
        width = max(p.rows.shape[1] for p in self.parts)
        fields = {k: np.concatenate([getattr(p, k) for p in self.parts]) for k in
                  ("how", "c0", "dc", "r0", "dr", "lo", "hi", "ptol")}
        rows = np.concatenate([np.pad(p.rows, ((0, 0), (0, width - p.rows.shape[1])), constant_values=-1)
                               for p in self.parts])
        return _Families(rows=rows, **fields)


def families(problem: Problem, region: Region, seg: _Segments, r_lo: float, r_hi: float, stop: Any,
             allowance: int | None) -> tuple[_Families, int, str]:
    """Every candidate line (module docstring) with a non-empty interval, the work done (a
    tuple of segments 1) and what cut the tuples short ("": nothing; "budget": ``allowance`` or
    CROSS_CAP; "time_limit")."""
    build = _Builder(problem, region, seg, r_lo, r_hi)
    cross2, ok2 = _across(seg, 2)
    cross3, ok3 = _across(seg, 3)
    stopped = "" if ok2 and ok3 else "budget"
    work = 0
    chunks = itertools.chain(((2, t) for t in _within(seg, 2)), ((2, t) for t in cross2),
                             ((3, t) for t in _within(seg, 3)), ((3, t) for t in cross3))
    for size, tuples in chunks:
        for lo in range(0, len(tuples), TUPLE_CHUNK):
            part = tuples[lo:lo + TUPLE_CHUNK]
            if stop.expired():
                return build.families(), work, "time_limit"
            if allowance is not None and work + len(part) > allowance:
                return build.families(), work, "budget"
            work += len(part)
            (build.points if size == 3 else build.lines)(part)
    return build.families(), work, stopped or ("family" if build.slivers else "")


def _lower_bounds(fam: _Families, target: complex, r: float, radius_first: bool) -> tuple[np.ndarray, np.ndarray]:
    """Each family's preferred point over ``[lo, hi]`` without the penetration cuts (:func:`_choose`
    on one piece, vectorised): its (primary, secondary) key, a lower bound of the exact one."""
    c_a, c_b = fam.c0 - target, fam.dc
    r_a, r_b = fam.r0 - r + 0j, fam.dr + 0j
    (p_a, p_b), (q_a, q_b) = ((r_a, r_b), (c_a, c_b)) if radius_first else ((c_a, c_b), (r_a, r_b))

    def argmin(a, b):
        bb = np.abs(b) ** 2
        flat = bb < 1e-30
        s = -(a * np.conj(b)).real / np.where(flat, 1.0, bb)
        return np.clip(s, fam.lo, fam.hi), flat

    s, flat = argmin(p_a, p_b)
    s2, _ = argmin(q_a, q_b)
    s = np.where(flat, s2, s)
    return np.abs(p_a + s * p_b), np.abs(q_a + s * q_b)


def _argmin(a: complex, b: complex, x: float, y: float) -> tuple[float, bool]:
    """The ``s`` in ``[x, y]`` minimising ``|a + s b|``, and whether it is constant there."""
    bb = abs(b) ** 2
    if bb < 1e-30:
        return x, True
    s = -(a * b.conjugate()).real / bb
    return min(max(s, x), y), False


def _choose(fam: _Families, k: int, pieces: list[tuple[float, float]], target: complex, r: float,
            radius_first: bool) -> tuple[float, float, float] | None:
    """The preferred ``s`` over ``pieces`` (module docstring): (primary, secondary, s)."""
    c_a, c_b = complex(fam.c0[k] - target), complex(fam.dc[k])
    r_a, r_b = complex(fam.r0[k] - r), complex(fam.dr[k])
    (p_a, p_b), (q_a, q_b) = ((r_a, r_b), (c_a, c_b)) if radius_first else ((c_a, c_b), (r_a, r_b))
    best = None
    for x, y in pieces:
        s, flat = _argmin(p_a, p_b, x, y)
        if flat:
            s, _ = _argmin(q_a, q_b, x, y)
        key = (abs(p_a + s * p_b), abs(q_a + s * q_b), s)
        if best is None or key < best:
            best = key
    return best


def _blocked(seg: _Segments, fam: _Families, ids: np.ndarray) -> list[list[tuple[float, float]]]:
    """Per family ``ids[m]``: the open intervals of ``s`` in ``[lo, hi]`` where a segment of its
    rows penetrates the disc at ``(c(s), r(s))``: ``g(s) = dist(c(s), seg) - r(s) + ptol < 0``,
    convex, so one interval each (its ends on the side of ``g >= 0``)."""
    rows = fam.rows[ids]
    valid = rows >= 0
    safe = np.where(valid, rows, 0)
    a, b = seg.p[safe], seg.q[safe]
    c0, dc = fam.c0[ids][:, None], fam.dc[ids][:, None]
    r0, dr, pt = fam.r0[ids][:, None], fam.dr[ids][:, None], fam.ptol[ids][:, None]
    lo = np.broadcast_to(fam.lo[ids][:, None], rows.shape).astype(float)
    hi = np.broadcast_to(fam.hi[ids][:, None], rows.shape).astype(float)

    def g(s: np.ndarray) -> np.ndarray:
        return point_segment_distance(c0 + s * dc, a, b) - (r0 + s * dr) + pt

    # golden section for the minimum of the convex g on [lo, hi]
    x, y = lo.copy(), hi.copy()
    phi = (math.sqrt(5.0) - 1.0) / 2.0
    u, v = y - phi * (y - x), x + phi * (y - x)
    gu, gv = g(u), g(v)
    for _ in range(GOLDEN_STEPS):
        left = gu < gv
        y = np.where(left, v, y)
        x = np.where(left, x, u)
        nu_, nv_ = np.where(left, y - phi * (y - x), v), np.where(left, u, x + phi * (y - x))
        gn = g(np.where(left, nu_, nv_))
        gu, gv = np.where(left, gn, gv), np.where(left, gu, gn)
        u, v = nu_, nv_
    mid = 0.5 * (x + y)
    m = np.where(gu < gv, u, v)
    m = np.where(g(m) < g(mid), m, mid)  # the bracket's least point seen

    def root(inside: np.ndarray, outside: np.ndarray) -> np.ndarray:
        """The end of the bracket [outside, inside] where g >= 0 (outside), bisected."""
        for _ in range(BISECT_STEPS):
            mid = 0.5 * (inside + outside)
            neg = g(mid) < 0
            inside, outside = np.where(neg, mid, inside), np.where(neg, outside, mid)
        return outside

    with np.errstate(invalid="ignore"):
        left_open = g(lo) < 0
        right_open = g(hi) < 0
        m = np.where(left_open, lo, np.where(right_open, hi, m))
        cut = valid & ((g(m) < 0) | left_open | right_open)
        b_lo = np.where(left_open, -np.inf, root(m, lo.copy()))
        b_hi = np.where(right_open, np.inf, root(m, hi.copy()))
    out = []
    for i in range(len(ids)):
        out.append([(float(p), float(q)) for p, q, c in zip(b_lo[i], b_hi[i], cut[i], strict=True) if c])
    return out


def solve_free_radius(problem: Problem, backend: Any, options: SolveOptions) -> BackendOutcome:
    """The free-radius answer of ``problem`` (a circle or cylinder whose ``object.free`` frees the
    radius, the centre too or not), each candidate pose decided by ``backend`` at that pose
    (module docstring)."""
    t0 = time.monotonic()
    obj = problem.object
    region = radius_region(problem)
    target, r_given = obj.center_c, float(obj.radius)
    wr = float(problem.free.radius)
    r_lo, r_hi = r_given - wr, r_given + wr
    radius_first = options.radius_first
    stop, budget = options.stop, options.work_budget
    chains, work = hand_chains(problem, region, stop, budget)
    seg = _Segments(chains)
    enumerated = all(ch.complete for ch in chains)
    stopped_by = "" if enumerated else ("time_limit" if stop.expired() else "budget")
    fam, used, cut = families(problem, region, seg, r_lo, r_hi, stop, None if budget is None else budget - work)
    work += used
    stopped_by = stopped_by or cut
    complete = not stopped_by and not problem.has_load
    primary, secondary = _lower_bounds(fam, target, r_given, radius_first)
    order = np.lexsort((secondary, primary))
    bounds = primary
    stats: dict[str, Any] = {"prefixes": len(seg.p), "families": dict(Counter(fam.how.tolist())),
                             "enumeration_time": time.monotonic() - t0}
    objective = options.objective
    nearest = objective == Objective.NEAREST
    sub_objective = Objective.FEASIBLE if nearest else objective
    heap: list[tuple[float, float, int, complex, float, str]] = []
    held: dict[tuple[int, int, int], list[tuple[complex, float]]] = {}  # the poses decided with a grasp, by tol cell
    found: list[tuple[float, float, Candidate]] = []
    decided = undecided = evaluated = 0
    nxt = 0
    tol = region.tol
    stop_at: float | None = None  # nearest: decide until the primary key passes the first grasp's + tol
    while True:
        lb = float(bounds[order[nxt]]) if nxt < len(order) else math.inf
        if stop_at is not None and lb > stop_at and (not heap or heap[0][0] > stop_at):
            break
        if heap and heap[0][0] <= lb:
            prim, sec, _n, c, r, how = heapq.heappop(heap)
            if stop_at is not None and prim > stop_at:
                break
            # a candidate within tol of one decided with a grasp adds nothing to nearest or
            # feasible; within tol of one without a grasp it is decided (their contacts, depths
            # and forces can differ by up to tol), and for the scored objectives always
            key = (math.floor(c.real / tol), math.floor(c.imag / tol), math.floor(r / tol))
            near = [x for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
                    for x in held.get((key[0] + dx, key[1] + dy, key[2] + dz), [])]
            if objective in (Objective.NEAREST, Objective.FEASIBLE) and any(
                    abs(x[0] - c) <= tol and abs(x[1] - r) <= tol for x in near):
                continue
            if stop.expired() or (budget is not None and work + POSE_WORK > budget):
                undecided += 1
                stopped_by = "time_limit" if stop.expired() else "budget"
                break
            work += POSE_WORK
            placed = moved(obj, c, radius=r)
            sub = problem.at(placed)
            sub_opts = replace(options, objective=sub_objective, verifier=Verifier(sub))  # max_solutions: as asked
            out = backend.solve(sub, sub_opts)
            decided += 1
            if out.candidates:
                held.setdefault(key, []).append((c, r))
                dist = pose_distance(obj, sub.object)
                found += [(prim, sec, replace(x, pose=placed, pose_distance=dist)) for x in out.candidates]
                if objective == Objective.FEASIBLE and len(found) >= options.max_solutions:
                    break
                if nearest and len(found) >= options.max_solutions and stop_at is None:
                    stop_at = prim + tol
            elif out.status != Status.INFEASIBLE:
                undecided += 1
            continue
        if nxt >= len(order):
            break
        if stop.expired():
            stopped_by = "time_limit"
            break
        ids = order[nxt:nxt + BATCH]
        nxt += len(ids)
        for k, blocked in zip(ids.tolist(), _blocked(seg, fam, ids), strict=True):
            evaluated += 1
            pieces = _free_pieces(float(fam.lo[k]), float(fam.hi[k]), blocked)
            got = _choose(fam, k, pieces, target, r_given, radius_first) if pieces else None
            if got is not None:
                s = got[2]
                heapq.heappush(heap, (got[0], got[1], k, complex(fam.c0[k] + s * fam.dc[k]),
                                      float(fam.r0[k] + s * fam.dr[k]), str(fam.how[k])))
    if stopped_by:
        complete = False
    if undecided and not stopped_by:
        stopped_by = "time_limit"
    if nearest and found:  # among primary keys equal within tol, the smaller secondary first
        found = [found[i] for i in nearest_order([(x[0], x[1]) for x in found], tol)]
    cands = [x[2] for x in found]
    stats.update({"families_evaluated": evaluated, "poses_decided": decided, "poses_undecided": undecided,
                  "work": work, "stopped_by": stopped_by, "wall_time": time.monotonic() - t0})
    message = (f"{len(fam.c0)} candidate famil(ies) of (centre, radius), {decided} pose(s) decided"
               + ("" if complete and not undecided else "; the search was cut short or is no proof (a load)"))
    if cands:
        status = Status.OPTIMAL if complete and not undecided else Status.FEASIBLE
        return BackendOutcome(status, cands, "free-radius", message, stats)
    if complete and not undecided:
        return BackendOutcome(Status.INFEASIBLE, [], "free-radius",
                              "no pose or radius of the region is graspable: " + message, stats)
    return BackendOutcome(Status.TIMEOUT, [], "free-radius", message, stats)
