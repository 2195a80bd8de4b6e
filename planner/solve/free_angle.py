"""Free angle (docs/contract.md, free pose; docs/proofs.md, free angle): a polygon's or prism's
angle planned with its centre, ``|wrap(phi' - phi)| <= wa``; an ellipse's or elliptic cylinder's
(``a != b``) by the same search, its candidates from planner.geometry.ellipse_turns (no flush
angle; the width and single-contact angles in closed form; the three-contact poses by a
certified root isolation: docs/proofs.md, free angle of an ellipse).

**Candidates.** A pose ``(c, theta)`` has three unknowns; a grasp's pose solves a determined
subset of its contacts' equations exactly (the contract's definition, as at a fixed angle):

* an edge flush with a phalanx fixes the angle to the phalanx's heading: every (heading of a
  segment of a reachable configuration near the region, edge, side) gives one angle
  (:meth:`planner.geometry.shapes.PolygonSection.flush_turns`);
* two vertices on antiparallel lines ``d`` apart fix the angle by the width across them
  (:func:`planner.geometry.turns.width_turns`), the centre then on a segment between them;
* three vertex contacts fix the pose (:func:`planner.geometry.turns.vertex_triple_poses`:
  ``A cos theta + B sin theta = D``, the centre from two of the equations);
* the given angle is one more candidate angle; with the centre fixed (a zero box) one vertex
  contact fixes the angle (:func:`planner.geometry.turns.single_contact_turns`).

With friction or a load the same candidates are searched. Each candidate angle is solved
exactly by the fixed-angle free-centre search
(planner.solve.free_pose.solve_centre: its pair poses and families, each decided by the exact
fixed-pose method); each triple pose is decided by the fixed-pose method at that pose. Nearest
first by a lower bound of the distance (``R |turn|`` for an angle, the distance for a pose); for
``nearest`` nothing whose bound is farther than the grasps found. The hand's configurations are
enumerated once: they depend on the region's box and the section's size and inner radius about
its reference point, which a turn does not change.

**What is proven.** Every grasp returned is exact at its pose and is verified by the facade at
the problem (its ``pose`` check: the angle in range). Frictionless and load-free, the graspable
poses' determined subsets are those three kinds (one contact set's normals must span 0: three
lines not all parallel, or two antiparallel), so when the enumeration and every decision are
complete ``nearest`` is ``optimal`` and no grasp is ``infeasible``. With friction or a load two
contacts (or one) leave a curve of poses whose nearest point none of them need be: ``feasible``
at best (``stopped_by: "angle"``), nothing found ``timeout`` -- unless no segment of any
configuration comes within the object's reach of the box (no contact at any angle:
``infeasible``). Triples beyond :data:`MAX_TRIPLES` lines, antiparallel pairs beyond
:data:`MAX_PAIRS`, a triple that leaves the angle free, a box of zero width on one axis only, a
deadline or the work budget: no proof either (``stats.not_enumerated``, ``stats.stopped_by``).
``feasible`` is ``optimal`` once found.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from itertools import combinations
from typing import Any

import numpy as np

from ..check.verify import Verifier
from ..geometry import ellipse_turns
from ..geometry.bounds import residual_limit
from ..geometry.plane import segment_segment_distance
from ..geometry.turns import single_contact_turns, vertex_triple_poses, width_turns
from ..model.methods import Objective
from ..model.pose import moved, pose_distance, reference_point, turn_allowed
from ..model.schema import POSE_WORK, FreeRegion, Problem
from ..model.status import Status
from .backends.base import BackendOutcome, SolveOptions
from .free_chains import PARALLEL_SIN, Chains, Region, _frames, hand_chains, region_of, seg_box_distance

#: turns this close are one candidate angle
TURN_EPS = 1e-12
#: the most line triples (of one configuration) the three-vertex poses are solved for; beyond
#: it they are not, and the answer is no proof
MAX_TRIPLES = 200_000
#: the most antiparallel segment pairs whose widths give candidate angles (beyond: no proof)
MAX_PAIRS = 1_000_000
#: a line triple's three-vertex poses count one unit of work per this many vertex triples
TRIPLE_CELLS = 64
#: the three-vertex poses take at most this share of the time left (the candidate angles the rest)
TRIPLE_SHARE = 0.5
#: the first ring of the nearest-first search is this fraction of the region's farthest pose
#: distance; each next ring is twice as wide
RING_SPLIT = 8
#: three-vertex poses this close (relative to the object's size) are one pose
SAME_POSE = 1e-9
#: an ellipse's line triple (its eight choices of sides, each a certified root isolation:
#: planner.geometry.ellipse_turns) counts this much work
ELLIPSE_TRIPLE_WORK = 2


@dataclass
class _Item:
    bound: float  # a lower bound of the distance of every pose it stands for
    turn: float
    center: complex | None = None  # a pose (three vertex contacts); None: an angle (its centre search)


def _near(chains: list[Chains]) -> list[np.ndarray]:
    return [np.flatnonzero(ch.near) if ch.near is not None else np.zeros(0, dtype=np.int64) for ch in chains]


def flush_turns(problem: Problem, chains: list[Chains]) -> np.ndarray:
    """The turns that lay an edge flush with a segment near the region (each heading once); an
    ellipse has no edge."""
    if problem.object.section.kind != "polygon":
        return np.zeros(0)
    heads = [ch.q[ids] - ch.p[ids] for ch, ids in zip(chains, _near(chains), strict=True) if len(ids)]
    if not heads:
        return np.zeros(0)
    ang = np.sort(np.angle(np.concatenate(heads)))
    ang = ang[np.concatenate([[True], np.diff(ang) > TURN_EPS])]  # each heading once, unrounded
    return problem.object.section.flush_turns(np.exp(1j * ang))


def single_turns(problem: Problem, chains: list[Chains]) -> np.ndarray:
    """The turns at which a vertex (an ellipse: the ellipse) touches the line of a segment near
    the region, the reference point at the given one (a fixed centre: one equation fixes the
    angle)."""
    sec = problem.object.section
    P = np.concatenate([ch.p[ids] for ch, ids in zip(chains, _near(chains), strict=True)] or [np.zeros(0, complex)])
    Q = np.concatenate([ch.q[ids] for ch, ids in zip(chains, _near(chains), strict=True)] or [np.zeros(0, complex)])
    if not len(P):
        return np.zeros(0)
    T, _N, _L = _frames(P, Q)
    if sec.kind == "ellipse":
        return ellipse_turns.single_contact_turns(sec.a, sec.b, sec.angle, complex(sec.center), P, T, problem.tol)
    return single_contact_turns(sec.vertices - sec.center, complex(sec.center), P, T, problem.tol)


def _near_ancestors(ch: Chains, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ancestor table of the near segments ``ids`` of one chain (row ``m``: segment
    ``ids[m]``'s ancestors, -1 past the root), and which of its entries are near segments too."""
    mask = np.zeros(len(ch), dtype=bool)
    mask[ids] = True
    table = ch.ancestor_table()[ids]
    return table, (table >= 0) & mask[np.maximum(table, 0)]


def _chain_pairs(chains: list[Chains], across: bool = True, cap: int | None = None,
                 max_sin: float | None = None) -> list[tuple[int, np.ndarray, int, np.ndarray]] | None:
    """The pairs of near segments one configuration can hold at once, per pair of chains:
    ``(x, ids_x, y, ids_y)``, row ``m`` a pair; in one chain a segment and an ancestor, of two
    chains (``across``) every near segment of one with every near segment of the other -- with
    ``max_sin`` only those whose directions are that close to parallel or antiparallel (``|sin|
    <= max_sin``; a superset: the caller's exact test follows). None when there are more than
    ``cap`` (counted before any is built)."""
    near = _near(chains)
    windows = [(x, y, _Window(chains, near, x, y, max_sin)) for x, y in
               (combinations(range(len(chains)), 2) if across else ()) if len(near[x]) and len(near[y])]
    if cap is not None:
        count = sum(int(((ch.ancestor_table()[ids][:, 1:] >= 0)).sum()) for ch, ids in zip(chains, near, strict=True))
        count += sum(win.count for _x, _y, win in windows)
        if count > cap:
            return None
    out = []
    for ci, (ch, ids) in enumerate(zip(chains, near, strict=True)):
        if not len(ids):
            continue
        table, ok = _near_ancestors(ch, ids)
        for a in range(1, table.shape[1]):
            out.append((ci, ids[ok[:, a]], ci, table[ok[:, a], a]))
    for x, y, win in windows:
        ia, ib = win.pairs()
        out.append((x, ia, y, ib))
    return out


class _Window:
    """The near segments of chains ``x`` and ``y`` whose directions (mod pi) are within
    ``asin(max_sin)`` (widened for rounding) of each other (``max_sin`` None, or a window of a
    quarter turn or more: every pair): counted first, built on :meth:`pairs`."""

    def __init__(self, chains: list[Chains], near: list[np.ndarray], x: int, y: int, max_sin: float | None) -> None:
        self.ix, self.iy = near[x], near[y]
        delta = math.inf if max_sin is None else math.asin(min(1.0, max_sin)) * (1.0 + 1e-6) + 1e-12
        self.every = delta >= 0.25 * math.pi
        if self.every:
            self.count = len(self.ix) * len(self.iy)
            return

        def heading(ch: Chains, ids: np.ndarray) -> np.ndarray:
            return np.mod(np.angle(ch.q[ids] - ch.p[ids]), math.pi)

        ax, ay = heading(chains[x], self.ix), heading(chains[y], self.iy)
        order = np.argsort(ay, kind="stable")
        ays = ay[order]
        ext = np.concatenate([ays - math.pi, ays, ays + math.pi])  # a window of width < pi meets each once
        self.idx = np.concatenate([order, order, order])
        self.lo = np.searchsorted(ext, ax - delta, side="left")
        self.counts = np.searchsorted(ext, ax + delta, side="right") - self.lo
        self.count = int(self.counts.sum())

    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        if self.every:
            return np.repeat(self.ix, len(self.iy)), np.tile(self.iy, len(self.ix))
        counts = self.counts
        offsets = np.arange(self.count) - np.repeat(np.cumsum(counts) - counts, counts)
        return np.repeat(self.ix, counts), self.iy[self.idx[np.repeat(self.lo, counts) + offsets]]


def _close(region: Region, a: Chains, ia: np.ndarray, b: Chains, ib: np.ndarray) -> np.ndarray:
    """Two segments that can both touch the object: no farther apart than its diameter and the
    contact slack on both sides (twice the region's reach)."""
    return segment_segment_distance(a.p[ia], a.q[ia], b.p[ib], b.q[ib]) <= 2.0 * region.reach


def antiparallel_turns(problem: Problem, region: Region, chains: list[Chains]) -> tuple[np.ndarray | None, int]:
    """The turns at which the section's width across two parallel segments of one configuration
    equals their lines' distance (None: more pairs than :data:`MAX_PAIRS`), and how many pairs
    that can touch the object together are nearly but not exactly parallel: two contacts on lines
    off antiparallel by ``|sin| <= 2 residual_limit`` can balance within the verifier's band (their
    force residual is at least ``|sin|``) on a curve of poses that no three equations fix, so
    such a pair leaves the proof incomplete."""
    sec = problem.object.section
    near_limit = 2.0 * residual_limit(problem)  # 2: several contacts on a line, one alpha 1
    pairs = _chain_pairs(chains, cap=MAX_PAIRS, max_sin=near_limit)
    if pairs is None:
        return None, 0
    normals, gaps = [], []
    near = 0
    for x, ia, y, ib in pairs:
        A, B = chains[x], chains[y]
        ta, na, _la = _frames(A.p[ia], A.q[ia])
        tb, _nb, _lb = _frames(B.p[ib], B.q[ib])
        sin = np.abs((np.conj(ta) * tb).imag)
        almost = (sin > PARALLEL_SIN) & (sin <= near_limit)
        if almost.any():
            near += int(np.count_nonzero(_close(region, A, ia[almost], B, ib[almost])))
        par = sin <= PARALLEL_SIN
        if not par.any():
            continue
        ia, ib, na = ia[par], ib[par], na[par]
        gap = np.abs((np.conj(na) * (B.p[ib] - A.p[ia])).real)
        keep = (gap > problem.tol) & _close(region, A, ia, B, ib)
        normals.append(na[keep])
        gaps.append(gap[keep])
    if not normals or not sum(len(g) for g in gaps):
        return np.zeros(0), near
    n, d = np.concatenate(normals), np.concatenate(gaps)
    # one (direction, gap) once: the two rounded numbers as a pair (one number made of both
    # merged different pairs and lost their widths' angles)
    key = np.stack([np.round(np.mod(np.angle(n), math.pi), 12), np.round(d, 12)], axis=1)
    _u, first = np.unique(key, axis=0, return_index=True)
    if sec.kind == "ellipse":
        return ellipse_turns.width_turns(sec.a, sec.b, sec.angle, n[first], d[first], problem.tol), near
    return width_turns(sec.vertices - sec.center, n[first], d[first], problem.tol), near


def _line_triples(region: Region, chains: list[Chains]) -> tuple[np.ndarray, np.ndarray] | None:
    """Every three segments near the region that one configuration of the hand can hold at once
    (in one finger's chain, or spread over two or three fingers), each two close enough to touch
    the object together, as (chain ids, segment ids) arrays of shape ``(M, 3)``; None beyond
    :data:`MAX_TRIPLES` (counted before the closeness filter)."""
    near = _near(chains)
    n = len(chains)
    pairs = _chain_pairs(chains, across=False)
    within = []
    for ci, (ch, ids) in enumerate(zip(chains, near, strict=True)):
        if not len(ids):
            continue
        table, ok = _near_ancestors(ch, ids)
        for a, b in combinations(range(1, table.shape[1]), 2):
            both = ok[:, a] & ok[:, b]
            within.append((np.full((int(both.sum()), 3), ci),
                           np.stack([ids[both], table[both, a], table[both, b]], axis=1)))
    count = sum(len(t[1]) for t in within)
    count += sum(len(ia) * len(near[y]) for x, ia, _x, _ib in pairs for y in range(n) if y != x)
    count += sum(len(near[x]) * len(near[y]) * len(near[z]) for x, y, z in combinations(range(n), 3))
    if count > MAX_TRIPLES:
        return None
    triples = within
    for x, ia, _x, ib in pairs:
        for y in range(n):
            if y == x or not len(ia) or not len(near[y]):
                continue
            k = len(near[y])
            triples.append((np.tile([x, x, y], (len(ia) * k, 1)),
                            np.stack([np.repeat(ia, k), np.repeat(ib, k), np.tile(near[y], len(ia))], axis=1)))
    for x, y, z in combinations(range(n), 3):
        grid = np.array(np.meshgrid(near[x], near[y], near[z], indexing="ij")).reshape(3, -1).T
        triples.append((np.tile([x, y, z], (len(grid), 1)), grid))
    if not triples:
        return np.zeros((0, 3), dtype=np.int64), np.zeros((0, 3), dtype=np.int64)
    cid, sid = np.concatenate([t[0] for t in triples]), np.concatenate([t[1] for t in triples])
    keep = np.ones(len(cid), dtype=bool)
    for i, j in ((0, 1), (0, 2), (1, 2)):
        for x in range(n):
            for y in range(n):
                m = keep & (cid[:, i] == x) & (cid[:, j] == y)
                if m.any():
                    keep[m] = _close(region, chains[x], sid[m, i], chains[y], sid[m, j])
    return cid[keep], sid[keep]


def triple_poses(problem: Problem, region: Region, chains: list[Chains], stop: Any, work: int,
                 budget: int | None, limit: float | None = None) -> tuple[list[_Item], str, int, str]:
    """The poses in the region (box and angle range) at which three vertices (an ellipse: the
    ellipse) lie on the lines of three segments of one configuration
    (:func:`planner.geometry.turns.vertex_triple_poses`,
    :func:`planner.geometry.ellipse_turns.ellipse_triple_poses`), why that list is not every one
    ("": it is), the work counted so far, and what cut it short ("budget", "time_limit"; "":
    nothing). ``limit``: only the poses within that pose distance."""
    obj = problem.object
    sec = obj.section
    what = "three-contact" if sec.kind == "ellipse" else "three-vertex"
    lines = _line_triples(region, chains)
    if lines is None:
        return [], f"more than {MAX_TRIPLES} line triples: the {what} poses were not enumerated", work, ""
    cid, sid = lines
    if not len(cid):
        return [], "", work, ""
    P = np.zeros(cid.shape, dtype=complex)
    Q = np.zeros(cid.shape, dtype=complex)
    for ci, ch in enumerate(chains):
        at = cid == ci
        P[at], Q[at] = ch.p[sid[at]], ch.q[sid[at]]
    T, _N, L = _frames(P, Q)
    free = obj.free

    target = reference_point(obj)

    def keep(c: np.ndarray, turn: np.ndarray) -> np.ndarray:
        in_range = np.ones(len(turn), dtype=bool) if free.any_angle else np.abs(turn) <= free.angle + problem.tol
        if limit is not None:
            # a superset (1e-9 relative): a pose's bound is its distance computed once more, in
            # _Item, and one on the ring's edge must be in this ring's list or in the next's
            in_range &= np.hypot(np.abs(c - target), obj.size * turn) <= limit * (1.0 + 1e-9)
        return region.contains(c) & in_range

    spread = math.pi if free.any_angle else min(math.pi, free.angle + problem.tol)
    if limit is not None:
        spread = min(spread, limit / obj.size + problem.tol)
    # the work: a line triple counts one per TRIPLE_CELLS of its vertex triples (an ellipse's
    # ELLIPSE_TRIPLE_WORK); at most TRIPLE_SHARE of the work and the time left, so that the
    # candidate angles are still decided
    if sec.kind == "ellipse":
        weight = ELLIPSE_TRIPLE_WORK

        def solve(*args: Any) -> tuple:
            return ellipse_turns.ellipse_triple_poses(sec.a, sec.b, sec.angle, *args, box=(region.lo, region.hi))
    else:
        w = sec.vertices - sec.center
        weight = max(1, len(w) ** 3 // TRIPLE_CELLS)

        def solve(*args: Any) -> tuple:
            return vertex_triple_poses(w, *args)
    max_rows = None if budget is None else int(TRIPLE_SHARE * max(0, budget - work)) // weight
    share = time.monotonic() + TRIPLE_SHARE * max(0.0, stop.remaining())
    c, turn, _row, degenerate = solve(P, T, L, problem.tol, keep, spread,
                                      lambda: stop.expired() or time.monotonic() > share, max_rows)
    work += weight * (len(P) if degenerate >= 0 or max_rows is None else min(len(P), max_rows))
    cut = "" if degenerate >= 0 else ("budget" if max_rows is not None and time.monotonic() <= share else "time_limit")
    items = [_Item(math.hypot(abs(complex(x) - target), obj.size * float(t)), float(t), complex(x))
             for x, t in zip(c, turn, strict=True)]
    # one pose once: the same three vertices on the same three lines, reached by several
    # configurations (equal to round-off; poses merely within tol of each other can differ in
    # which contacts, feet and depths the verifier sees, so both are decided)
    items.sort(key=lambda it: (it.bound, it.turn))
    same = SAME_POSE * max(1.0, obj.size)
    out: list[_Item] = []
    for it in items:
        if not any(abs(it.center - o.center) <= same and obj.size * abs(it.turn - o.turn) <= same
                   for o in out[-8:]):
            out.append(it)
    if cut:
        return out, f"the {'work budget' if cut == 'budget' else 'deadline'} came before every {what} pose " \
            "was solved", work, cut
    if degenerate and sec.kind == "ellipse":
        return out, f"{degenerate} three-contact system(s) with a root that the certified isolation did not " \
            "resolve (a possible double root)", work, ""
    return out, "" if degenerate == 0 else f"{degenerate} {what} system(s) leave the angle free", work, ""


def at_turn(problem: Problem, turn: float, center: complex | None = None) -> Problem:
    """The problem with its object turned by ``turn`` about its reference point (moved to
    ``center``: a fixed pose), else the centre box kept (a zero box: the fixed pose)."""
    obj = problem.object
    placed = problem.at(moved(obj, reference_point(obj) if center is None else center,
                              angle=float(obj.angle) + turn))
    wx, wy = obj.free.half_widths
    if center is not None or (wx, wy) == (0.0, 0.0):
        return placed
    return placed.model_copy(update={"object": placed.object.model_copy(update={"free": FreeRegion(center=(wx, wy))})})


def solve_free_angle(problem: Problem, backend: Any, options: SolveOptions,
                     centre_search: Callable[..., BackendOutcome]) -> BackendOutcome:
    """The free pose of a polygon or prism with a free angle (module docstring); each candidate
    angle's centre by ``centre_search`` (planner.solve.free_pose.solve_centre).

    For ``nearest`` and ``feasible``, in rings of pose distance about the given pose, each twice
    as wide: a ring's candidates (the box cut to its distance about the given reference point,
    the angle range to it over ``R``) are every candidate within that distance, decided nearest
    first; the search ends once the grasps found are no farther than the ring (nothing outside
    it can be nearer) or the region is whole. The other objectives: the whole region at once."""
    t0 = time.monotonic()
    obj = problem.object
    tol = problem.tol
    stop, budget = options.stop, options.work_budget
    region = region_of(problem)
    chains, work = hand_chains(problem, region, stop, budget)
    complete = all(ch.complete for ch in chains)
    reaches = any(len(ids) for ids in _near(chains))
    provable = problem.frictionless and complete
    turns = [0.0, *(float(t) for t in flush_turns(problem, chains))]
    gap = "" if problem.frictionless else "with friction or a load the angle is not searched between its candidates"
    wx, wy = obj.free.half_widths
    if (wx == 0.0) != (wy == 0.0):
        gap = gap or "a centre box of zero width on one axis: its two-contact poses are not enumerated"
    elif wx == 0.0:  # the centre fixed: one vertex contact fixes the angle
        turns += [float(t) for t in single_turns(problem, chains)]
    objective = options.objective
    sub_objective = Objective.FEASIBLE if objective == Objective.NEAREST else objective
    found: list = []
    stopped_by = "" if complete else ("time_limit" if stop.expired() else "budget")
    n = {"decided": 0, "undecided": 0, "pruned": 0, "left": 0, "angles": 0, "poses": 0}
    seen: list[float] = []  # the angles decided (each once, over every ring)
    family_left = False  # an angle's centre search left a family undecided (its stopped_by "family")

    def enough() -> bool:
        return objective == Objective.FEASIBLE and len(found) >= options.max_solutions

    def limit() -> float | None:
        """The pose distance beyond which nothing can enter the answer (None: no such bound)."""
        # grasps at one pose (several controls, perhaps one solution) count once: a bound no
        # nearer than the max_solutions-th solution's
        dists = sorted({c.pose_distance for c in found})
        if objective != Objective.NEAREST or len(dists) < options.max_solutions:
            return None
        return dists[options.max_solutions - 1] + tol

    def decide(angles: list[float], poses: list[_Item], after: float, within: float) -> None:
        """The candidates not decided yet whose bound is at most ``within``, nearest first: the
        angles not decided in an earlier ring (a width angle can first appear in a wider one), the
        poses farther than ``after`` (a pose's bound is its distance: the earlier rings had it)."""
        nonlocal work, stopped_by, family_left
        angles = sorted({t for t in angles if abs(t) > TURN_EPS and turn_allowed(obj, t, tol)} | {0.0})
        kept = [t for i, t in enumerate(angles) if (i == 0 or t - angles[i - 1] > TURN_EPS)
                and obj.size * abs(t) <= within and not any(abs(t - u) <= TURN_EPS for u in seen)]
        seen.extend(kept)
        poses = [it for it in poses if after < it.bound <= within]
        n["angles"] += len(kept)
        n["poses"] += len(poses)
        items = sorted([_Item(obj.size * abs(t), t) for t in kept] + poses, key=lambda it: (it.bound, abs(it.turn)))
        for k, item in enumerate(items):
            bound = limit()
            if bound is not None and item.bound > bound:
                n["pruned"] += len(items) - k  # farther than the grasps found
                return
            if stop.expired() or (budget is not None and work + POSE_WORK > budget):
                stopped_by = stopped_by or ("time_limit" if stop.expired() else "budget")
                n["left"] += len(items) - k
                return
            sub = at_turn(problem, item.turn, item.center)
            if sub.free is None:  # a pose: its fixed-pose decision
                work += POSE_WORK
                out = backend.solve(sub, replace(options, objective=sub_objective, verifier=Verifier(sub)))
                placed_of = {id(c): moved(sub.object, reference_point(sub.object)) for c in out.candidates}
                # decided: none there, or a grasp (for the best-of objectives: the proven best there)
                ok = out.status == Status.INFEASIBLE or (bool(out.candidates) and (
                    sub_objective == Objective.FEASIBLE or out.status == Status.OPTIMAL))
            else:
                out = centre_search(sub, backend, options, chains, work)
                work = int(out.stats.get("work", work))
                placed_of = {id(c): c.pose for c in out.candidates}
                ok = out.status in (Status.OPTIMAL, Status.INFEASIBLE)
                if not ok and out.stats.get("stopped_by") in ("budget", "time_limit"):
                    stopped_by = stopped_by or out.stats["stopped_by"]
                elif not ok and out.stats.get("stopped_by") == "family":
                    family_left = True  # the angle's families: not a proof (free_pose)
            n["decided"] += ok
            n["undecided"] += not ok
            for c in out.candidates:
                placed = placed_of[id(c)]
                found.append(replace(c, pose=placed, pose_distance=pose_distance(obj, problem.at(placed).object)))
            if enough():
                return

    # rings of pose distance about the given pose, each twice as wide, the first RING_SPLIT-th
    # of the farthest (nearest and feasible; the other objectives: the whole region at once)
    farthest = math.hypot(wx, wy, obj.size * (math.pi if obj.free.any_angle else min(math.pi, obj.free.angle)))
    reach = farthest / RING_SPLIT if objective in (Objective.NEAREST, Objective.FEASIBLE) else math.inf
    after = -math.inf
    while True:
        whole = reach >= farthest
        bound = math.inf if whole else reach
        inner = region if whole else _cut(region, reference_point(obj), bound)
        inner_chains = chains if whole else _near_to(inner, chains)
        wide, near = antiparallel_turns(problem, inner, inner_chains)
        if wide is None:
            gap = gap or f"more than {MAX_PAIRS} antiparallel pairs: their widths' angles were not enumerated"
        elif near:
            gap = gap or (f"{near} pair(s) of segments nearly antiparallel (within the residual bound): "
                          "their two-contact poses form curves that were not enumerated")
        poses, why, work, cut = triple_poses(problem, inner, inner_chains, stop, work, budget,
                                             None if whole else bound)
        gap = gap or why
        stopped_by = stopped_by or cut
        decide([*turns, *(float(t) for t in (wide if wide is not None else ()))], poses, after, bound)
        best = limit()
        if cut and not n["left"] and not enough():
            # the three-vertex poses cut short (no proof): the farther angles still get what is left
            decide([*turns, *(float(t) for t in (wide if wide is not None else ()))], [], bound, math.inf)
        if whole or enough() or n["left"] or cut or (best is not None and best <= bound):
            break  # the answer, or every candidate farther than the grasps found (or no time left)
        after, reach = bound, 2.0 * reach
    provable &= not gap
    proven = provable and not n["undecided"] and not n["left"] and not stopped_by
    stats: dict[str, Any] = {"prefixes": sum(len(c) for c in chains), "candidate_angles": n["angles"],
                             "candidate_poses": n["poses"], "decided": n["decided"], "undecided": n["undecided"],
                             "pruned": n["pruned"], "left": n["left"], "work": work, "proof": proven,
                             "wall_time": time.monotonic() - t0}
    ellipse = obj.section.kind == "ellipse"
    message = (f"{n['angles']} candidate angle(s) (the given one, {'' if ellipse else 'flush edges, '}widths) and "
               f"{n['poses']} {'three-contact' if ellipse else 'three-vertex'} pose(s), {n['decided']} decided")
    inner = ("an angle's segment of centres whose nearest free point holds no grasp (one farther along it "
             "may)") if family_left else ""
    why = "" if proven else f"; {gap or inner or 'the search was cut short'}: not a proof"
    stats["not_enumerated"] = gap
    stats["stopped_by"] = "" if proven else (stopped_by or ("family" if inner else "angle"))
    if found:
        found.sort(key=lambda c: c.pose_distance)
        if objective == Objective.FEASIBLE or proven:
            return BackendOutcome(Status.OPTIMAL, found, "free-pose", message, {**stats, "stopped_by": ""})
        return BackendOutcome(Status.FEASIBLE, found, "free-pose", message + why, stats)
    if proven or (complete and not reaches):
        return BackendOutcome(Status.INFEASIBLE, [], "free-pose", "no pose of the region is graspable at any angle "
                              "of its range: " + message, {**stats, "stopped_by": ""})
    return BackendOutcome(Status.TIMEOUT, [], "free-pose", message + why, stats)


def _cut(region: Region, target: complex, bound: float) -> Region:
    """The region's box cut to the square of half-width ``bound`` about ``target``."""
    lo = complex(max(region.lo.real, target.real - bound), max(region.lo.imag, target.imag - bound))
    hi = complex(min(region.hi.real, target.real + bound), min(region.hi.imag, target.imag + bound))
    return replace(region, lo=lo, hi=complex(max(hi.real, lo.real), max(hi.imag, lo.imag)))


def _near_to(region: Region, chains: list[Chains]) -> list[Chains]:
    """The chains with only their segments near ``region`` marked near (a smaller box than theirs)."""
    out = []
    for ch in chains:
        near = None if ch.near is None else ch.near & (seg_box_distance(region, ch.p, ch.q) <= region.reach)
        out.append(replace(ch, near=near))
    return out
