"""Grasp quality (docs/conventions.md, friction): Ferrari-Canny epsilons, the hull volume and the load margin.

Wrenches are ``(F, M / R)``: forces and moments about the object's reference point, moments
divided by its size ``R`` (a circle's radius) so that the units agree. They are taken in the subspace of wrenches that
the object and the contact model allow (:func:`subspace`):

* a frictionless circle: ``(fx, fy)``;
* a circle with friction (some interacting finger has ``mu > 0``): ``(fx, fy, mz / r)``;
* a cylinder: the span of every primitive wrench that its finger planes can produce (at most
  6-D; e.g. one plane through the centre, frictionless: ``(fx, fy)``; several planes: the
  moments about x and y join).

Primitive wrenches of a contact (:func:`primitive_wrenches`, from :mod:`planner.check.contact`'s
frame): frictionless, the unit normal force; with friction the cone's edges at ``alpha = 1``:
the wedge's two edges ``n +- mu t`` in a plane, a cylinder's 3-D cone by 8 inscribed edges
``n + mu (cos k pi/4 t + sin k pi/4 e_z)`` (so the cylinder's values are lower bounds).

* ``epsilon_l1``: the radius of the largest origin-centred ball inside the convex hull of the
  union of every contact's primitives (total normal force at most 1); qhull
  (``scipy.spatial.ConvexHull``): the smallest facet offset.
* ``epsilon_linf``: the same for the Minkowski sum over contacts of ``conv({0} and that
  contact's primitives)`` (each normal force at most 1). It is built exactly and incrementally:
  after each summand only the vertices of the partial sum's hull are kept (a vertex of a
  Minkowski sum is a sum of vertices, so nothing is lost). When a partial sum would exceed
  :data:`LINF_MAX_POINTS` candidate points (per dimension) it is ``None`` with the reason in ``note`` (qhull in
  6-D is then too slow for a per-grasp measure), likewise if qhull fails (never a guess).
* ``volume``: the volume of the L1 hull in the subspace (0 when it is not full-dimensional).
* ``load_margin``: :func:`planner.check.forces.load_margin` (None without a load).

``epsilon = 0`` when the origin is not interior (no force closure in the subspace). Quality
depends on the contacts only (points, normals, mu), not on the forces a grasp carries; it is
invariant under moving and rotating the whole problem.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..model.schema import Problem
from .contact import ContactCandidate, contact_from_angle, units
from .forces import E_Z, load_margin

#: edges of the inscribed pyramid of a cylinder's 3-D friction cone
CONE_EDGES = 8
#: the incremental Minkowski sum gives up (epsilon_linf = None) beyond this many candidate points,
#: by dimension: qhull's cost grows steeply with it (6-D, this machine: 81 points 0.1 ms, 653
#: points 0.8 s, 1784 points 7 s), and quality is computed for every returned grasp
LINF_MAX_POINTS = {2: 200_000, 3: 200_000, 4: 20_000, 5: 2_000, 6: 700}
_RANK_RTOL = 1e-9
_FACET_EPS = 1e-12


def primitive_wrenches(problem: Problem, c: ContactCandidate) -> np.ndarray:
    """Rows: the 6-D scaled wrenches ``(F, M / r)`` of the contact's primitive forces."""
    return primitive_wrench_rows(problem, [c])


def primitive_counts(problem: Problem, contacts: Sequence[ContactCandidate]) -> np.ndarray:
    """How many primitive wrenches each contact has: 1 frictionless, the wedge's 2 in a plane,
    the cone's :data:`CONE_EDGES` on an extruded object."""
    rough = np.array([c.mu > 0 for c in contacts], dtype=bool)
    return np.where(rough, CONE_EDGES if problem.object.extruded else 2, 1).astype(np.int64)


def primitive_wrench_rows(problem: Problem, contacts: Sequence[ContactCandidate]) -> np.ndarray:
    """:func:`primitive_wrenches` of every contact, stacked in order (one array computation:
    a bound scores thousands of contact sets); contact ``i``'s rows are the
    :func:`primitive_counts` ``[i]`` after the earlier contacts'."""
    n = len(contacts)
    if not n:
        return np.zeros((0, 6))
    N = np.array([c.normal for c in contacts], dtype=float)
    T = np.array([c.tangent for c in contacts], dtype=float)
    P = np.array([c.point for c in contacts], dtype=float)
    mu = np.array([c.mu for c in contacts], dtype=float)
    rough = mu > 0
    if not problem.object.extruded:
        ks = [(1.0, 0.0), (-1.0, 0.0)]
    else:
        ks = [(math.cos(k * 2 * math.pi / CONE_EDGES), math.sin(k * 2 * math.pi / CONE_EDGES))
              for k in range(CONE_EDGES)]
    count = primitive_counts(problem, contacts)
    idx = np.repeat(np.arange(n), count)
    k = np.arange(len(idx)) - np.repeat(np.cumsum(count) - count, count)
    cos_k = np.array([a for a, _b in ks])[np.where(rough[idx], k, 0)]
    sin_k = np.array([b for _a, b in ks])[np.where(rough[idx], k, 0)]
    G = cos_k[:, None] * T[idx] + sin_k[:, None] * E_Z[None, :]
    F = np.where(rough[idx][:, None], N[idx] + mu[idx][:, None] * G, N[idx])
    arm = P[idx] - np.array(problem.object.center_3d)
    return np.hstack([F, np.cross(arm, F) / problem.object.size])


def subspace(problem: Problem) -> np.ndarray:
    """An orthonormal basis (6 x d, columns) of the wrench subspace of docs/conventions.md, friction
    and docs/contract.md, convex objects: a disc ``(fx, fy)`` frictionless, ``(fx, fy, mz / R)``
    with friction; another planar section ``(fx, fy, mz / R)``; an extruded object the span of
    the primitive wrenches its finger planes can produce."""
    eye = np.eye(6)
    obj = problem.object
    if not obj.extruded:
        return eye[:, [0, 1, 5]] if (problem.has_friction or not obj.round) else eye[:, [0, 1]]
    samples = []
    section = obj.section
    for f in problem.hand.fingers:
        if not problem.interacting(f):
            continue
        for k in range(12):  # the span over all normals is spanned by cos, sin and constants
            angle = 2 * math.pi * k / 12 + 0.1
            if obj.round:
                c = contact_from_angle(problem, f, angle)
            else:  # a contact with this normal, where the section is touched with it
                n = complex(math.cos(angle), math.sin(angle))
                p = section.boundary_point(n)
                c = ContactCandidate(f.name, 0, np.array([p.real, p.imag, f.plane_z]),
                                     np.array([n.real, n.imag, 0.0]), problem.friction_of(f))
            samples.append(primitive_wrenches(problem, c))
    if not samples:
        return eye[:, [0, 1]]
    m = np.vstack(samples).T
    u, s, _vt = np.linalg.svd(m, full_matrices=False)
    rank = int(np.sum(s > _RANK_RTOL * s[0]))
    return u[:, :rank]


def _hull(points: np.ndarray):
    """qhull's hull of full-dimensional points, or None. Minkowski sums are nearly degenerate
    (many coplanar points): when qhull's exact merging fails, its joggled mode ``QJ`` is used
    (input perturbed by about 1e-11 relative: the facet offsets move by as much)."""
    from scipy.spatial import ConvexHull, QhullError

    for opts in (None, "QJ"):
        try:
            return ConvexHull(points) if opts is None else ConvexHull(points, qhull_options=opts)
        except QhullError:
            continue
    return None


def _full_dimensional(points: np.ndarray) -> bool:
    d = points.shape[1]
    return points.shape[0] > d and np.linalg.matrix_rank(points - points.mean(axis=0), tol=1e-10) == d


def _polygon(points: np.ndarray) -> np.ndarray:
    """The vertices of the convex hull of 2-D points, counter-clockwise (Andrew's monotone
    chain; collinear points dropped); fewer than 3 when they are collinear."""
    keyed = {tuple(k): tuple(p) for k, p in zip(np.round(points, 12).tolist(), points.tolist(), strict=True)}
    pts = [keyed[k] for k in sorted(keyed)]  # duplicates (to 1e-12) dropped, the values kept exact
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)

    def chain(seq):
        out: list[tuple[float, float]] = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = chain(pts), chain(reversed(pts))
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def _polygon_radius(points: np.ndarray) -> tuple[float, float]:
    """(epsilon, area) of the hull of 2-D points around the origin."""
    v = _polygon(points)
    if v.shape[0] < 3:
        return 0.0, 0.0
    w = np.roll(v, -1, axis=0)
    edge = w - v
    cross = v[:, 0] * w[:, 1] - v[:, 1] * w[:, 0]  # twice the signed area of (0, v_i, v_i+1)
    dist = cross / np.hypot(edge[:, 0], edge[:, 1])  # the origin's distance to each edge, inside > 0
    eps = float(dist.min())
    return (eps if eps > _FACET_EPS else 0.0), float(0.5 * cross.sum())


def _hull_radius(points: np.ndarray) -> tuple[float, float] | None:
    """(epsilon, volume) of the hull of ``points`` (rows, d columns) around the origin; None
    when qhull fails (never a guessed value)."""
    if points.shape[1] == 2:
        return _polygon_radius(points)
    if not _full_dimensional(points):
        return 0.0, 0.0
    hull = _hull(points)
    if hull is None:
        return None
    offsets = -hull.equations[:, -1]  # unit normals: a.x + b <= 0 inside, distance to origin -b
    eps = float(offsets.min())
    return (eps if eps > _FACET_EPS else 0.0), float(hull.volume)


def _minkowski_vertices(parts: list[np.ndarray], d: int) -> tuple[np.ndarray | None, str]:
    acc = np.zeros((1, d))
    for p in parts:
        summand = np.vstack([np.zeros((1, d)), p])
        cand = (acc[:, None, :] + summand[None, :, :]).reshape(-1, d)
        cap = LINF_MAX_POINTS.get(d, 700)
        if cand.shape[0] > cap:
            return None, (f"epsilon_linf: a partial Minkowski sum has {cand.shape[0]} candidate points "
                          f"(> {cap} in {d}-D, where qhull's time grows steeply); not computed")
        if d == 2:
            cand = _polygon(cand)
        else:
            cand = np.unique(np.round(cand, 12), axis=0)
            hull = _hull(cand) if _full_dimensional(cand) else None
            if hull is not None:
                cand = cand[hull.vertices]
        acc = cand
    return acc, ""


def epsilon_l1(problem: Problem, contacts: Sequence[ContactCandidate], failed: float = 0.0,
               basis: np.ndarray | None = None) -> float:
    """The ``epsilon_l1`` of :func:`quality` alone (the ``max_quality`` objective's score);
    ``failed`` when qhull fails (a grasp's score: 0; an upper bound's: inf). ``basis``: the
    problem's :func:`subspace` when the caller has it."""
    if not contacts:
        return 0.0
    basis = subspace(problem) if basis is None else basis
    got = _hull_radius(primitive_wrench_rows(problem, contacts) @ basis)
    return failed if got is None else got[0]


def quality(problem: Problem, contacts: Sequence[ContactCandidate]) -> dict[str, Any]:
    """The ``quality`` object of docs/conventions.md, friction for a grasp's contacts."""
    basis = subspace(problem)
    d = basis.shape[1]
    # a line contact's two ends share their phalanx's modulus: one summand of the Minkowski sum
    rows = primitive_wrench_rows(problem, contacts) @ basis
    per = np.concatenate([[0], np.cumsum(primitive_counts(problem, contacts))])
    parts = [np.vstack([rows[per[i]:per[i + 1]] for i in g]) for g in units(contacts)]
    note = ""
    eps1: float | None = 0.0
    vol: float | None = 0.0
    epsinf: float | None = 0.0
    if parts:
        l1 = _hull_radius(np.vstack(parts))
        eps1, vol = (None, None) if l1 is None else l1
        verts, note = _minkowski_vertices(parts, d)
        linf = None if verts is None else _hull_radius(verts)
        epsinf = None if linf is None else linf[0]
        if verts is not None and linf is None:
            note = "epsilon_linf: qhull failed on the Minkowski sum; not computed"
        if l1 is None:
            note = "qhull failed on the primitive wrenches; not computed"
    out: dict[str, Any] = {"epsilon_l1": eps1, "epsilon_linf": epsinf, "volume": vol,
                           "load_margin": load_margin(problem, contacts), "dimension": d}
    if note:
        out["note"] = note
    return out
