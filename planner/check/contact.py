"""The contact model of the planner: one place for contacts, their frames and the frictionless alpha LP.

docs/conventions.md, what a grasp is (rules 2 and 5) and section 7. Every backend, the verifier, the renderer and the
API use what is here; none re-derives a normal.

* **The contact rule** (:func:`touch`, vectorised): an extended phalanx is a contact when its
  segment is at distance ``r`` from the centre within ``tol`` and the foot of the perpendicular
  lies on it within ``tol``; the normal ``n = (C - p) / |C - p|`` is the direction of the force
  on the object. :func:`contact_candidates` applies it to a configuration.
* **The frame and the cone** of a contact: ``n``, the in-plane tangent ``t`` (``n`` turned by
  +90 degrees) and the axis ``e_z``; the force is ``alpha n + beta t + gamma e_z`` with
  ``sqrt(beta^2 + gamma^2) <= mu alpha``. The cones, the forces with friction and loads
  (``solve_forces``, ``forces_excluded``, ``settle``, ``load_margin``) are
  :mod:`planner.check.forces`, which builds on what is here.
* **Frictionless normals**: :func:`normal_wrench` (a normal known by its angle and height),
  :func:`wrench_matrix`, the alpha LP (:func:`solve_alphas`, :func:`alphas_excluded`) and the
  margin (:func:`grasp_margin`). The papers' model (no friction, no load) is this fast path, bit for bit.

The frictionless alpha LP:

    alpha in [0, 1],  sum alpha_c n_c = 0,  sum (p_c - C) x alpha_c n_c = 0,  max alpha = 1.

Margin (objective ``max_margin``): the largest eps such that every disturbance force w applied
at the object's centre, in the plane of the fingers, with |w|_inf <= eps (both components), can
be balanced by the contacts with some alpha in [0, 1] (forces and moments). It is an
L-infinity Ferrari-Canny epsilon on the force space; by convexity the four corners
w = eps (+-1, +-1) suffice, so it is one LP. Two antipodal contacts balance nothing off their
line: margin 0. No contacts: margin 0. It ignores friction and loads (docs/conventions.md, friction: use
:mod:`planner.check.quality`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..geometry import (
    arm_interval,
    contact_normal,
    normal_key_xy,
    proof_limit,
    search_limit,
    segment_phalanges,
    tangent,
    verifier_noise,
    widening,
)
from ..geometry.kinematics import junctions
from ..model.schema import Problem
from ..model.status import Status
from .lp import linprog_highs

Config = Mapping[str, tuple[Sequence[int], Sequence[int]]]


@dataclass(frozen=True)
class ContactCandidate:
    finger: str
    phalanx: int  # 1-based
    point: np.ndarray  # 3-D
    normal: np.ndarray  # 3-D, z = 0
    mu: float = 0.0  # Coulomb coefficient (docs/conventions.md, friction)
    #: 0: a point contact; 1, 2: the ends of a line contact (p1 nearer the phalanx's start), each
    #: with its own force; the two share the phalanx's modulus, alpha_1 + alpha_2 <= 1
    end: int = 0

    @property
    def tangent(self) -> np.ndarray:
        """The in-plane unit tangent: the normal turned by +90 degrees (geometry.tangent)."""
        return tangent(self.normal)


def contacts_of_touch(problem: Problem, finger, k: int, touch) -> list[ContactCandidate]:
    """A segment's verdict (planner.geometry.shapes.Touch) as contact candidates with their frames."""
    if not touch.contact:
        return []
    if problem.object.round:
        return [contact_from_foot(problem, finger, k, touch.points[0])]
    return contacts_on_section(problem, finger, k, touch.normal, touch.points)


def contacts_on_section(problem: Problem, finger, k: int, normal: complex,
                        points: Sequence[complex]) -> list[ContactCandidate]:
    """The contacts of phalanx ``k`` on a section other than a disc: its normal (the force's
    direction) and one point, or a line contact's two ends (``end`` 1 and 2)."""
    mu = problem.friction_of(finger)
    ends = (0,) if len(points) == 1 else (1, 2)
    n = np.array([normal.real, normal.imag, 0.0])
    return [ContactCandidate(finger.name, k, np.array([p.real, p.imag, finger.plane_z]), n.copy(), mu, e)
            for p, e in zip(points, ends, strict=True)]


def contact_from_foot(problem: Problem, finger, k: int, p: complex) -> ContactCandidate:
    """The contact of phalanx ``k`` whose foot (tangent point) is ``p``: its frame and mu."""
    n = contact_normal(problem.object.center_c, p)
    return ContactCandidate(finger.name, k, np.array([p.real, p.imag, finger.plane_z]),
                            np.array([n.real, n.imag, 0.0]), problem.friction_of(finger))


def contact_from_angle(problem: Problem, finger, angle: float, arm: float | None = None) -> ContactCandidate:
    """The contact of ``finger`` whose normal has the angle ``angle``: its point is at distance
    ``arm`` (default the radius: on the object's section) from the centre, in the finger's plane
    (the candidate searches know contacts by angle)."""
    obj = problem.object
    n = complex(math.cos(angle), math.sin(angle))
    p = obj.center_c - (obj.radius if arm is None else arm) * n
    return ContactCandidate(finger.name, 0, np.array([p.real, p.imag, finger.plane_z]),
                            np.array([n.real, n.imag, 0.0]), problem.friction_of(finger))


def contact_candidates(problem: Problem, config: Config) -> list[ContactCandidate]:
    """Every contact of a configuration (the section's contact rule, planner.geometry): one per
    touching phalanx, two for a line contact."""
    out: list[ContactCandidate] = []
    obj = problem.object
    section = obj.section
    for f in problem.hand.fingers:
        if f.name not in config or not problem.interacting(f):
            continue
        u, v = config[f.name]
        x = junctions(f, u, v)
        ks = segment_phalanges(f, u)
        if not ks:
            continue
        a, b = [x[k] for k in ks], [x[k + 1] for k in ks]
        if obj.round:  # the disc's one-segment path (the verifier's, bit for bit)
            for k, t in zip(ks, section.contacts(a, b, problem.tol), strict=True):
                out.extend(contacts_of_touch(problem, f, k + 1, t))
            continue
        ok, normal, p1, p2, line = section.arrays(np.array(a), np.array(b), problem.tol)  # the same rule
        for i in np.flatnonzero(ok).tolist():
            pts = (complex(p1[i]), complex(p2[i])) if line[i] else (complex(p1[i]),)
            out.extend(contacts_on_section(problem, f, ks[i] + 1, complex(normal[i]), pts))
    return out


def units(contacts: Sequence[ContactCandidate]) -> list[list[int]]:
    """The contacts grouped by phalanx: one index for a point contact, the two ends of a line
    contact together (they share the phalanx's modulus: ``alpha_1 + alpha_2 = alpha <= 1``)."""
    out: list[list[int]] = []
    for i, c in enumerate(contacts):
        if c.end == 2 and out and contacts[out[-1][0]].end == 1 and contacts[out[-1][0]].phalanx == c.phalanx \
                and contacts[out[-1][0]].finger == c.finger:
            out[-1].append(i)
        else:
            out.append([i])
    return out


def _pair_rows(groups: list[list[int]], n: int) -> np.ndarray:
    """``alpha_1 + alpha_2 <= 1`` for every line contact, as rows over ``n`` variables."""
    rows = [np.bincount(g, minlength=n).astype(float) for g in groups if len(g) == 2]
    return np.array(rows).reshape(len(rows), n)


def normal_wrench(angle: float, height: float, cylinder: bool) -> list[float]:
    """The :func:`wrench_matrix` column of a frictionless contact known by its normal's angle and
    its plane's height ``h`` above the object's centre (the candidate searches work with these).

    The in-plane part of ``p - C`` is parallel to the normal, so the moment is
    ``h e_z x n = h (-n_y, n_x, 0)``: rows (n_x, n_y) for a circle, (n_x, n_y, -h n_y, h n_x)
    for a cylinder.
    """
    nx, ny = math.cos(angle), math.sin(angle)
    if not cylinder:
        return [nx, ny]
    return [nx, ny, -height * ny, height * nx]


def wrench_matrix(problem: Problem, contacts: Sequence[ContactCandidate]) -> np.ndarray:
    """Rows: force x, force y, then the moment rows the object needs; one column per contact.

    A disc: frictionless normals point at the centre, so the z-moment vanishes (a circle: every
    moment vanishes; a cylinder: moment x, moment y). Other sections: the z-moment joins (a planar
    object: fx, fy, mz; an extruded one: fx, fy, mx, my, mz), docs/contract.md, convex objects.
    """
    c3 = np.array(problem.object.center_3d)
    obj = problem.object
    rows = frictionless_rows(problem)
    if not contacts:
        return np.zeros((len(rows), 0))
    if not obj.round:  # (p - C) x n with n in the plane: (-dz n_y, dz n_x, dx n_y - dy n_x), vectorised
        pts = np.array([c.point for c in contacts], dtype=float) - c3
        nrm = np.array([c.normal for c in contacts], dtype=float)
        m = np.stack([-pts[:, 2] * nrm[:, 1], pts[:, 2] * nrm[:, 0],
                      pts[:, 0] * nrm[:, 1] - pts[:, 1] * nrm[:, 0]], axis=1)
        return np.vstack([nrm[:, 0], nrm[:, 1], *(m[:, i - 3] for i in rows[2:])])
    cols = []
    for c in contacts:
        f = c.normal
        col = [f[0], f[1]]
        if obj.extruded:
            m = np.cross(c.point - c3, f)
            col += [m[0], m[1]]
        cols.append(col)
    return np.array(cols, dtype=float).T


def frictionless_rows(problem: Problem) -> list[int]:
    """The rows of the 6-D wrench that a frictionless balance uses (:func:`wrench_matrix`)."""
    obj = problem.object
    if obj.round:
        return [0, 1, 3, 4] if obj.extruded else [0, 1]
    return [0, 1, 3, 4, 5] if obj.extruded else [0, 1, 5]


def wrench_key(problem: Problem, contacts: Sequence[ContactCandidate]) -> tuple:
    """A key under which contact sets have the same wrenches, hence the same balance, margin and
    quality: frictionless on a disc, the normals (normal signature) and the planes' heights (a
    normal force's moment is ``h e_z x n``, whatever its point); with friction or on another
    section, the points too (a force's moment depends on its arm). Points rounded to 1e-12."""
    if problem.has_friction or not problem.object.round:
        items = [(*normal_key_xy(c.normal[0], c.normal[1]), *np.round(c.point, 12).tolist())
                 for c in contacts]
    else:
        items = [(*normal_key_xy(c.normal[0], c.normal[1]), round(float(c.point[2]), 12))
                 for c in contacts]
    return tuple(sorted(items))


def representative_arm(problem: Problem) -> tuple[float, float]:
    """``(d, w)``: the middle of :func:`planner.geometry.arm_interval` and its half-width. A
    relaxation puts a contact known only by its normal at arm ``d`` and widens by ``w``."""
    lo, hi = arm_interval(problem.object.radius, problem.tol)
    return 0.5 * (lo + hi), 0.5 * (hi - lo)


def exclusion_limit(problem: Problem, contacts: Sequence[ContactCandidate]) -> float:
    """The residual a proof that no forces balance these contacts must exclude: the verifier's
    bound with float noise (geometry.proof_limit) and the verifier's per-contact slack on alphas
    and cones (geometry.verifier_noise)."""
    c3 = np.array(problem.object.center_3d)
    mu = max((c.mu for c in contacts), default=0.0)
    arm = max((float(np.linalg.norm(c.point - c3)) for c in contacts), default=0.0)
    return proof_limit(problem) + verifier_noise(len(contacts), mu, arm)


def contact_widening(problem: Problem, contacts: Sequence[ContactCandidate], spread: Sequence[float],
                     arm_half: float) -> np.ndarray:
    """:func:`planner.geometry.widening` of these contacts (their mu, plane heights and arms):
    per contact ``(e_F, e_M)``, how far its force and moment blocks can move per unit alpha when
    its normal turns within ``spread`` and its arm within ``arm_half``."""
    cyl = problem.object.extruded
    c3 = np.array(problem.object.center_3d)
    mu = [c.mu for c in contacts]
    height = [float(c.point[2] - c3[2]) if cyl else 0.0 for c in contacts]
    arm = [float(np.hypot(*(c.point[:2] - c3[:2]))) for c in contacts]
    if not contacts:
        return np.zeros((0, 2))
    return widening(mu, height, arm, spread, arm_half, cyl)


def solve_alphas(problem: Problem, contacts: Sequence[ContactCandidate], check=None) -> np.ndarray | None:
    """Alphas in [0, 1] with equilibrium and max alpha = 1, or None if no alphas the verifier
    accepts exist (the two ends of a line contact share their phalanx's modulus: their sum is in
    [0, 1] and counts as its alpha).

    First the exact LP (sum alpha n = 0); when it has only alpha = 0, the verifier's tolerance
    is honoured too: it accepts |sum F| and |sum M| up to 10 tol, so near-balanced normals can
    still be a grasp. That case is decided by a conic problem (clarabel) per phalanx put at full
    modulus, after an LP screen (the L-inf residual bound is necessary for the 2-norm one).
    ``check()``, when given, is called before each conic problem (a deadline may stop it).
    """
    n = len(contacts)
    if n < 2:
        return None
    a = wrench_matrix(problem, contacts)
    groups = units(contacts)
    pairs = _pair_rows(groups, n)
    a_ub, b_ub = (pairs, np.ones(len(pairs))) if len(pairs) else (None, None)
    res = linprog_highs(-np.ones(n), a_ub=a_ub, b_ub=b_ub, a_eq=a, b_eq=np.zeros(a.shape[0]), bounds=[(0.0, 1.0)] * n)
    if res.status == 0 and res.x is not None and np.max(res.x) >= 1e-7:
        alpha = np.clip(res.x, 0.0, 1.0)
        alpha = alpha / (alpha.max() if not len(pairs) else max(float(alpha[g].sum()) for g in groups))
        alpha[alpha < 1e-12] = 0.0
        return alpha
    return _tolerant_alphas(a, search_limit(problem), check, groups)


def _blocks(a: np.ndarray) -> list[slice]:
    """Force rows, and the moment rows: each 2-norm is bounded separately."""
    return [slice(0, 2)] + ([slice(2, a.shape[0])] if a.shape[0] > 2 else [])


def _row_widening(a: np.ndarray, widen: np.ndarray | None) -> np.ndarray:
    """(rows, n): each row's widening per unit alpha (its block's column of ``widen``), or 0."""
    out = np.zeros(a.shape)
    if widen is not None:
        for k, b in enumerate(_blocks(a)):
            out[b] = widen[:, k][None, :]
    return out


def _screen(a: np.ndarray, c: list[int], limit: float, widen: np.ndarray | None = None,
            groups: list[list[int]] | None = None) -> int:
    """LP screen with the contacts ``c`` (a phalanx) at full modulus: every component within
    ``limit`` (plus its widening, :func:`widening`; necessary for the 2-norm rule). linprog
    status: 0 feasible, 2 infeasible, else undecided."""
    rows, n = a.shape
    bounds = [(0.0, 1.0)] * n
    e = _row_widening(a, widen)
    a_ub, b_ub = np.vstack([a - e, -a - e]), np.full(2 * rows, limit)
    pairs = _pair_rows(groups or [], n)
    if len(pairs):
        a_ub, b_ub = np.vstack([a_ub, pairs]), np.concatenate([b_ub, np.ones(len(pairs))])
    a_eq = b_eq = None
    if len(c) == 1:
        bounds[c[0]] = (1.0, 1.0)
    else:
        a_eq, b_eq = np.bincount(c, minlength=n).astype(float)[None, :], np.ones(1)
    return linprog_highs(np.zeros(n), a_ub=a_ub, b_ub=b_ub, a_eq=a_eq, b_eq=b_eq, bounds=bounds).status


def _screen_any(a: np.ndarray, limit: float, widen: np.ndarray | None = None,
                groups: list[list[int]] | None = None) -> int:
    """The relaxation of every :func:`_screen` at once: alphas in [0, 1] summing to at least 1
    (some phalanx at full modulus implies it), every component within ``limit``. Infeasible
    (status 2) means every screen is: one LP instead of one per phalanx."""
    rows, n = a.shape
    e = _row_widening(a, widen)
    a_ub = np.vstack([a - e, -a - e, -np.ones((1, n))])
    b_ub = np.concatenate([np.full(2 * rows, limit), [-1.0]])
    pairs = _pair_rows(groups or [], n)
    if len(pairs):
        a_ub, b_ub = np.vstack([a_ub, pairs]), np.concatenate([b_ub, np.ones(len(pairs))])
    return linprog_highs(np.zeros(n), a_ub=a_ub, b_ub=b_ub, bounds=[(0.0, 1.0)] * n).status


def _conic(a: np.ndarray, c: list[int], limit: float, widen: np.ndarray | None = None,
           groups: list[list[int]] | None = None) -> tuple[Status, np.ndarray | None]:
    """alpha in [0, 1] (a line contact's ends: their sum), the phalanx ``c`` at full modulus,
    each block's 2-norm <= limit (+ its widening), by clarabel: (OPTIMAL, x), (INFEASIBLE, None)
    on a certificate, else (TIMEOUT, None): a solver error or an inaccurate status proves nothing."""
    import cvxpy as cp

    x = cp.Variable(a.shape[1])
    cons = [x >= 0, x <= 1, (x[c[0]] == 1) if len(c) == 1 else (cp.sum(x[c]) == 1)]
    for g in groups or []:
        if len(g) == 2:
            cons.append(x[g[0]] + x[g[1]] <= 1)
    for k, b in enumerate(_blocks(a)):
        bound = limit if widen is None else limit + widen[:, k] @ x
        cons.append(cp.norm(a[b] @ x, 2) <= bound)
    prob = cp.Problem(cp.Minimize(0), cons)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:
        return Status.TIMEOUT, None
    if prob.status == cp.OPTIMAL and x.value is not None:
        return Status.OPTIMAL, np.asarray(x.value, dtype=float)
    return (Status.INFEASIBLE if prob.status == cp.INFEASIBLE else Status.TIMEOUT), None


def _tolerant_alphas(a: np.ndarray, limit: float, check=None,
                     groups: list[list[int]] | None = None) -> np.ndarray | None:
    """alpha in [0, 1] with some phalanx at 1, |force rows| and |moment rows| each <= limit (2-norm)."""
    groups = groups if groups is not None else [[i] for i in range(a.shape[1])]
    if len(groups) > 2 and _screen_any(a, limit, groups=groups) == 2:
        return None  # no phalanx can be at full modulus within the limit
    for c in groups:
        if _screen(a, c, limit, groups=groups) != 0:
            continue
        if check is not None:
            check()
        status, x = _conic(a, c, limit, groups=groups)
        if status == Status.OPTIMAL and x is not None:
            alpha = np.clip(x, 0.0, 1.0)
            if len(c) == 1:
                alpha[c[0]] = 1.0
            else:
                alpha[c] = alpha[c] / alpha[c].sum()
            for g in groups:
                if len(g) == 2 and alpha[g].sum() > 1.0:
                    alpha[g] = alpha[g] / alpha[g].sum()
            alpha[alpha < 1e-12] = 0.0
            if all(np.linalg.norm(a[b] @ alpha) <= limit * 1.05 for b in _blocks(a)):
                return alpha
    return None


def alphas_excluded(problem: Problem, contacts: Sequence[ContactCandidate], check=None,
                    widen: np.ndarray | None = None) -> bool:
    """True only when it is PROVEN that no alphas the verifier accepts exist for these contacts
    (with ``widen``, :func:`widening`: for every contact set within those bounds of them).

    :func:`solve_alphas` searches with a little margin inside the verifier's rule (residuals up
    to 9.5 tol), so its "none" is no proof; this asks the verifier's own rule, slightly widened
    (residual 2-norms up to 10 tol (1 + 1e-6) + 1e-9, some phalanx at 1): for every phalanx put at
    full modulus an LP screen (the L-inf bound) or the conic problem must say infeasible. A
    solver error or an inaccurate status is not a proof (False).
    """
    if not contacts:
        return True
    a = wrench_matrix(problem, contacts)
    limit = exclusion_limit(problem, contacts)
    groups = units(contacts)
    if len(groups) > 2 and _screen_any(a, limit, widen, groups) == 2:
        return True  # even the relaxation (alphas summing to 1 or more) misses the box
    for c in groups:
        if check is not None:
            check()
        screen = _screen(a, c, limit, widen, groups)
        if screen == 2:  # infeasible: even the L-inf box cannot be met with this phalanx at 1
            continue
        if screen != 0 or _conic(a, c, limit, widen, groups)[0] != Status.INFEASIBLE:
            return False
    return True


def planar_margins(normals: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """:func:`grasp_margin` in closed form where only the in-plane force balances (a circle,
    frictionless point contacts: two wrench rows), for many contact sets at once: ``normals``
    (H, m) complex unit normals, ``mask`` (H, m) which are contacts; returns (H,) margins.

    The forces alphas in [0, 1] can make are the zonotope ``Z = sum_i [0, n_i]``; the margin is
    the largest ``eps`` whose square ``[-eps, eps]^2`` (its four corners: the LP's) lies in
    ``Z``. A planar zonotope with two independent generators is the intersection of the
    half-planes ``w . p <= h(w) = sum_i max(0, w . n_i)`` over its edge normals ``w = +-i n_j``,
    and the square lies in such a half-plane iff ``eps (|w_x| + |w_y|) <= h(w)``: so
    ``eps = min_w h(w) / (|w_x| + |w_y|)``; parallel generators span a segment (margin 0), which
    the formula gives too (some ``h(w)`` is 0 up to round-off). Margins below 1e-12 are 0."""
    n = np.where(mask, normals, 0.0)
    w = np.concatenate([n * 1j, -n * 1j], axis=1)  # (H, 2m) edge normals
    wmask = np.concatenate([mask, mask], axis=1)
    dots = w.real[:, :, None] * n.real[:, None, :] + w.imag[:, :, None] * n.imag[:, None, :]
    h = np.maximum(dots, 0.0).sum(axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = h / (np.abs(w.real) + np.abs(w.imag))
    eps = np.where(wmask, ratio, np.inf).min(axis=1, initial=np.inf)
    eps = np.where(mask.sum(axis=1) >= 2, eps, 0.0)
    return np.where(eps > 1e-12, eps, 0.0)


def grasp_margin(problem: Problem, contacts: Sequence[ContactCandidate]) -> float:
    """The L-infinity force-space margin defined in the module docstring (in closed form,
    :func:`planar_margins`, when only the in-plane force balances; else its LP)."""
    n = len(contacts)
    if n == 0:
        return 0.0
    a = wrench_matrix(problem, contacts)
    if a.shape[0] == 2 and all(len(g) == 1 for g in units(contacts)):
        return float(planar_margins((a[0] + 1j * a[1])[None, :], np.ones((1, n), dtype=bool))[0])
    rows = a.shape[0]
    corners = [(1, 1), (1, -1), (-1, 1), (-1, -1)]
    # variables: eps, then one alpha block per corner
    nv = 1 + 4 * n
    a_eq = np.zeros((4 * rows, nv))
    for i, (wx, wy) in enumerate(corners):
        blk = slice(1 + i * n, 1 + (i + 1) * n)
        a_eq[i * rows : (i + 1) * rows, blk] = a
        a_eq[i * rows, 0] = wx
        a_eq[i * rows + 1, 0] = wy
    c = np.zeros(nv)
    c[0] = -1.0
    bounds = [(0.0, None)] + [(0.0, 1.0)] * (4 * n)
    pairs = _pair_rows(units(contacts), n)
    a_ub = b_ub = None
    if len(pairs):
        a_ub = np.zeros((4 * len(pairs), nv))
        for i in range(4):
            a_ub[i * len(pairs):(i + 1) * len(pairs), 1 + i * n:1 + (i + 1) * n] = pairs
        b_ub = np.ones(4 * len(pairs))
    res = linprog_highs(c, a_ub=a_ub, b_ub=b_ub, a_eq=a_eq, b_eq=np.zeros(4 * rows), bounds=bounds)
    if res.status != 0 or res.x is None:
        return 0.0
    eps = float(res.x[0])
    return eps if eps > 1e-12 else 0.0


def alphas_for(problem: Problem, config: Config) -> dict[str, list[float]] | None:
    """Per-finger alpha lists for a configuration, or None when it cannot be in equilibrium."""
    contacts = contact_candidates(problem, config)
    alpha = solve_alphas(problem, contacts)
    if alpha is None:
        return None
    out = {f.name: [0.0] * f.phalanges for f in problem.hand.fingers}
    for c, a in zip(contacts, alpha, strict=True):
        out[c.finger][c.phalanx - 1] = float(a)
    return out
