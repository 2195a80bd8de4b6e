"""Contacts of a configuration, the alpha LP and the grasp margin (SPEC section 3, rules 2 and 5).

A *configuration* is the controls of every finger: ``{name: (u, v)}``. Its contacts are found
geometrically with the same rule as the verifier; the force moduli are then an LP:

    alpha in [0, 1],  sum alpha_c n_c = 0,  sum (p_c - C) x alpha_c n_c = 0,  max alpha = 1.

Margin (objective ``max_margin``): the largest eps such that every disturbance force w applied
at the object's centre, in the plane of the fingers, with |w|_inf <= eps (both components), can
be balanced by the contacts with some alpha in [0, 1] (forces and moments). It is an
L-infinity Ferrari-Canny epsilon on the force space; by convexity the four corners
w = eps (+-1, +-1) suffice, so it is one LP. Two antipodal contacts balance nothing off their
line: margin 0. No contacts: margin 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ._lp_small import linprog_highs
from .geometry import foot_parameter, point_segment_distance
from .kinematics import junctions
from .schema import Problem

Config = Mapping[str, tuple[Sequence[int], Sequence[int]]]


@dataclass(frozen=True)
class ContactCandidate:
    finger: str
    phalanx: int  # 1-based
    point: np.ndarray  # 3-D
    normal: np.ndarray  # 3-D, z = 0


def contact_candidates(problem: Problem, config: Config) -> list[ContactCandidate]:
    """Every extended phalanx that touches the object within tolerance (SPEC section 3, rule 2)."""
    tol = problem.tol
    obj = problem.object
    center = obj.center_c
    out: list[ContactCandidate] = []
    for f in problem.hand.fingers:
        if f.name not in config or not problem.interacting(f):
            continue
        u, v = config[f.name]
        x = junctions(f, u, v)
        for k in range(f.phalanges):
            if not u[k]:
                continue
            a, b = x[k], x[k + 1]
            dist = float(point_segment_distance(center, a, b))
            if abs(dist - obj.radius) > tol:
                continue
            length = abs(b - a)
            t = float(foot_parameter(center, a, b))
            if not (-tol <= t * length <= length + tol):
                continue
            p = a + t * (b - a)
            if abs(center - p) == 0:  # no normal (the verifier's rule too)
                continue
            n = (center - p) / abs(center - p)
            out.append(
                ContactCandidate(
                    f.name, k + 1, np.array([p.real, p.imag, f.plane_z]), np.array([n.real, n.imag, 0.0])
                )
            )
    return out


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
    """Rows: force x, force y, and (cylinder only) moment x, moment y; one column per contact.

    Frictionless normals lie in the planes and point at the axis, so the z-moment vanishes; for a
    circle every moment vanishes (SPEC section 3).
    """
    c3 = np.array(problem.object.center_3d)
    cols = []
    for c in contacts:
        f = c.normal
        col = [f[0], f[1]]
        if problem.object.shape == "cylinder":
            m = np.cross(c.point - c3, f)
            col += [m[0], m[1]]
        cols.append(col)
    if not cols:
        return np.zeros((2 if problem.object.shape == "circle" else 4, 0))
    return np.array(cols, dtype=float).T


def solve_alphas(problem: Problem, contacts: Sequence[ContactCandidate], check=None) -> np.ndarray | None:
    """Alphas in [0, 1] with equilibrium and max alpha = 1, or None if no alphas the verifier
    accepts exist.

    First the exact LP (sum alpha n = 0); when it has only alpha = 0, the verifier's tolerance
    is honoured too: it accepts |sum F| and |sum M| up to 10 tol, so near-balanced normals can
    still be a grasp. That case is decided by a conic problem (clarabel) per contact put at full
    modulus, after an LP screen (the L-inf residual bound is necessary for the 2-norm one).
    ``check()``, when given, is called before each conic problem (a deadline may stop it).
    """
    n = len(contacts)
    if n < 2:
        return None
    a = wrench_matrix(problem, contacts)
    res = linprog_highs(-np.ones(n), a_eq=a, b_eq=np.zeros(a.shape[0]), bounds=[(0.0, 1.0)] * n)
    if res.status == 0 and res.x is not None and np.max(res.x) >= 1e-7:
        alpha = np.clip(res.x, 0.0, 1.0)
        alpha = alpha / alpha.max()
        alpha[alpha < 1e-12] = 0.0
        return alpha
    return _tolerant_alphas(a, 9.5 * problem.tol, check)


def _blocks(a: np.ndarray) -> list[slice]:
    """Force rows, and (cylinder) moment rows: each 2-norm is bounded separately."""
    return [slice(0, 2)] + ([slice(2, 4)] if a.shape[0] == 4 else [])


def _screen(a: np.ndarray, c: int, limit: float) -> int:
    """LP screen with contact c at full modulus: every component within ``limit`` (necessary for
    the 2-norm rule). linprog status: 0 feasible, 2 infeasible, else undecided."""
    rows, n = a.shape
    bounds = [(0.0, 1.0)] * n
    bounds[c] = (1.0, 1.0)
    return linprog_highs(np.zeros(n), a_ub=np.vstack([a, -a]), b_ub=np.full(2 * rows, limit), bounds=bounds).status


def _conic(a: np.ndarray, c: int, limit: float) -> tuple[str, np.ndarray | None]:
    """alpha in [0, 1], alpha_c = 1, each block's 2-norm <= limit, by clarabel: (cvxpy status, x);
    ("error", None) when the solver fails."""
    import cvxpy as cp

    x = cp.Variable(a.shape[1])
    cons = [x >= 0, x <= 1, x[c] == 1] + [cp.norm(a[b] @ x, 2) <= limit for b in _blocks(a)]
    prob = cp.Problem(cp.Minimize(0), cons)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:
        return "error", None
    return prob.status, (None if x.value is None else np.asarray(x.value, dtype=float))


def _tolerant_alphas(a: np.ndarray, limit: float, check=None) -> np.ndarray | None:
    """alpha in [0, 1] with some alpha_c = 1, |force rows| and |moment rows| each <= limit (2-norm)."""
    import cvxpy as cp

    for c in range(a.shape[1]):
        if _screen(a, c, limit) != 0:
            continue
        if check is not None:
            check()
        status, x = _conic(a, c, limit)
        if status == cp.OPTIMAL and x is not None:
            alpha = np.clip(x, 0.0, 1.0)
            alpha[c] = 1.0
            alpha[alpha < 1e-12] = 0.0
            if all(np.linalg.norm(a[b] @ alpha) <= limit * 1.05 for b in _blocks(a)):
                return alpha
    return None


def alphas_excluded(problem: Problem, contacts: Sequence[ContactCandidate], check=None) -> bool:
    """True only when it is PROVEN that no alphas the verifier accepts exist for these contacts.

    :func:`solve_alphas` searches with a little margin inside the verifier's rule (residuals up
    to 9.5 tol), so its "none" is no proof; this asks the verifier's own rule, slightly widened
    (residual 2-norms up to 10 tol (1 + 1e-6) + 1e-9, some alpha = 1): for every contact put at
    full modulus an LP screen (the L-inf bound) or the conic problem must say infeasible. A
    solver error or an inaccurate status is not a proof (False).
    """
    import cvxpy as cp

    if not contacts:
        return True
    a = wrench_matrix(problem, contacts)
    limit = 10.0 * problem.tol * (1.0 + 1e-6) + 1e-9
    for c in range(a.shape[1]):
        if check is not None:
            check()
        screen = _screen(a, c, limit)
        if screen == 2:  # infeasible: even the L-inf box cannot be met with this contact at 1
            continue
        if screen != 0 or _conic(a, c, limit)[0] != cp.INFEASIBLE:
            return False
    return True


def grasp_margin(problem: Problem, contacts: Sequence[ContactCandidate]) -> float:
    """The L-infinity force-space margin defined in the module docstring."""
    n = len(contacts)
    if n == 0:
        return 0.0
    a = wrench_matrix(problem, contacts)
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
    res = linprog_highs(c, a_eq=a_eq, b_eq=np.zeros(4 * rows), bounds=bounds)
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
