"""Forces with friction and loads: the cones, the wrench rows, the conic problem (clarabel).

docs/conventions.md, friction. A contact (:class:`planner.check.contact.ContactCandidate`) carries
the force ``alpha n + beta t + gamma e_z`` with ``sqrt(beta^2 + gamma^2) <= mu alpha`` (a ray for
``mu = 0``, the planar wedge ``|beta| <= mu alpha`` for a circle, a second-order cone for a cylinder).

* **Wrenches**: :func:`wrench_rows` (the rows the object's balance uses), :func:`component_directions`
  and :func:`wrench_of` (forces and moments about the object's centre of each force component).
* **Forces**: :func:`solve_forces` (forces in the cones that balance the load within the
  verifier's rule, or None), :func:`forces_excluded` (the proof that none exist), :func:`settle`
  (the two together), :func:`load_margin` and :func:`split_forces` (a grasp's per-finger lists).
  The papers' model (no friction, no load, a disc) keeps its own fast path, the alpha LP of
  :mod:`planner.check.contact`, bit for bit; friction and loads are conic problems solved by clarabel.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..geometry import residual_limit, search_limit
from ..model.schema import Problem
from ..model.status import Status
from .contact import (
    ContactCandidate,
    _screen_any,
    alphas_excluded,
    exclusion_limit,
    solve_alphas,
    units,
    wrench_matrix,
)
from .lp import box_excluded

E_Z = np.array([0.0, 0.0, 1.0])


def wrench_rows(problem: Problem) -> list[int]:
    """The rows of the 6-D wrench ``(fx, fy, fz, mx, my, mz)`` that the object's balance uses: a
    circle is planar, ``(fx, fy, mz)``; a cylinder all six."""
    return [0, 1, 2, 3, 4, 5] if problem.object.extruded else [0, 1, 5]


def component_directions(problem: Problem, c: ContactCandidate) -> list[np.ndarray]:
    """The unit force directions whose coefficients a contact carries: ``n`` (alpha), and with
    friction ``t`` (beta) and, on a cylinder, ``e_z`` (gamma)."""
    dirs = [np.asarray(c.normal, dtype=float)]
    if c.mu > 0:
        dirs.append(c.tangent)
        if problem.object.extruded:
            dirs.append(E_Z)
    return dirs


def wrench_of(problem: Problem, point: np.ndarray, force: np.ndarray) -> np.ndarray:
    """The 6-D wrench (force, moment about the object's centre) of ``force`` applied at ``point``."""
    arm = np.asarray(point, dtype=float) - np.array(problem.object.center_3d)
    force = np.asarray(force, dtype=float)
    return np.concatenate([force, np.cross(arm, force)])


def load_rows(problem: Problem) -> np.ndarray:
    return np.asarray(problem.options.load.vector, dtype=float)[wrench_rows(problem)]


@dataclass
class _Columns:
    """The force components of a contact set as LP/conic columns."""

    w: np.ndarray  # (rows, ncols): wrench rows of each component
    alpha: list[int]  # column of each contact's alpha
    tang: list[list[int]]  # columns of each contact's beta (, gamma)
    mu: list[float]
    blocks: list[list[int]]  # row indices of the force block and of the moment block
    groups: list[list[int]]  # contacts by phalanx (contact.units): a line contact's two ends share alpha <= 1


def _columns(problem: Problem, contacts: Sequence[ContactCandidate]) -> _Columns:
    rows = wrench_rows(problem)
    cols: list[np.ndarray] = []
    alpha: list[int] = []
    tang: list[list[int]] = []
    for c in contacts:
        ids = []
        for d in component_directions(problem, c):
            ids.append(len(cols))
            cols.append(wrench_of(problem, c.point, d)[rows])
        alpha.append(ids[0])
        tang.append(ids[1:])
    w = np.array(cols, dtype=float).T if cols else np.zeros((len(rows), 0))
    nf = 2 if len(rows) == 3 else 3
    blocks = [list(range(nf)), list(range(nf, len(rows)))]
    return _Columns(w, alpha, tang, [c.mu for c in contacts], blocks, units(contacts))


def _conic_forces(cols: _Columns, rhs: np.ndarray, *, lim: float | None = None, fix: int | None = None,
           objective: str = "none", scale: np.ndarray | None = None,
           widen: np.ndarray | None = None) -> tuple[Status, np.ndarray | None]:
    """One clarabel problem over the force components (alphas in [0, 1], each contact in its cone).

    ``lim is None``: the balance ``W x (+ s scale) = rhs`` exactly; else each block's 2-norm of
    ``W x - rhs`` at most ``lim`` (plus ``sum_c widen[c, block] alpha_c`` with ``widen``).
    ``fix``: that phalanx's alpha is 1 (an index of ``cols.groups``; a line contact's two ends
    sum to it). ``scale``: an extra column
    ``s >= 0`` (the load margin). ``objective``: ``max_alpha`` / ``min_alpha`` (sum of alphas),
    ``max_s`` or ``none``. Returns (Status, x): OPTIMAL (solved), INFEASIBLE (only on a primal
    infeasibility certificate) or TIMEOUT (any other clarabel status: no answer, no proof).
    """
    import clarabel
    import scipy.sparse as sp

    w = cols.w
    nrow, nx = w.shape
    ns = nx + (1 if scale is not None else 0)
    a_rows: list[np.ndarray] = []
    b_vals: list[float] = []
    cones: list[Any] = []

    def row(coefs: dict[int, float], b: float) -> None:
        r = np.zeros(ns)
        for k, v in coefs.items():
            r[k] += v
        a_rows.append(r)
        b_vals.append(b)

    zero = 0
    if lim is None:
        for i in range(nrow):
            r = np.zeros(ns)
            r[:nx] = w[i]
            if scale is not None:
                r[nx] = scale[i]
            a_rows.append(r)
            b_vals.append(float(rhs[i]))
        zero += nrow
    if fix is not None:
        row({cols.alpha[ci]: 1.0 for ci in cols.groups[fix]}, 1.0)
        zero += 1
    if zero:
        cones.append(clarabel.ZeroConeT(zero))
    nonneg = 0
    paired = {ci for g in cols.groups if len(g) == 2 for ci in g}
    for ci, a in enumerate(cols.alpha):
        row({a: -1.0}, 0.0)
        nonneg += 1
        if ci not in paired:
            row({a: 1.0}, 1.0)
            nonneg += 1
        if len(cols.tang[ci]) == 1:  # the planar wedge |beta| <= mu alpha
            b_ = cols.tang[ci][0]
            row({a: -cols.mu[ci], b_: 1.0}, 0.0)
            row({a: -cols.mu[ci], b_: -1.0}, 0.0)
            nonneg += 2
    for g in cols.groups:
        if len(g) == 2:  # a line contact: alpha_1 + alpha_2 <= 1
            row({cols.alpha[g[0]]: 1.0, cols.alpha[g[1]]: 1.0}, 1.0)
            nonneg += 1
    if scale is not None:
        row({nx: -1.0}, 0.0)
        nonneg += 1
    cones.append(clarabel.NonnegativeConeT(nonneg))
    for ci, a in enumerate(cols.alpha):
        if len(cols.tang[ci]) == 2:  # (mu alpha, beta, gamma) in the second-order cone
            row({a: -cols.mu[ci]}, 0.0)
            for b_ in cols.tang[ci]:
                row({b_: -1.0}, 0.0)
            cones.append(clarabel.SecondOrderConeT(3))
    if lim is not None:
        for k, blk in enumerate(cols.blocks):
            if not blk:
                continue
            row({} if widen is None else {a: -float(widen[ci, k]) for ci, a in enumerate(cols.alpha)}, lim)
            for i in blk:
                r = np.zeros(ns)
                r[:nx] = -w[i]
                a_rows.append(r)
                b_vals.append(-float(rhs[i]))
            cones.append(clarabel.SecondOrderConeT(1 + len(blk)))
    q = np.zeros(ns)
    if objective in ("max_alpha", "min_alpha"):
        q[cols.alpha] = -1.0 if objective == "max_alpha" else 1.0
    elif objective == "max_s":
        q[nx] = -1.0
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(sp.csc_matrix((ns, ns)), q, sp.csc_matrix(np.array(a_rows)),
                                    np.array(b_vals), cones, settings)
    sol = solver.solve()
    if sol.status == clarabel.SolverStatus.Solved:
        return Status.OPTIMAL, np.asarray(sol.x, dtype=float)
    if sol.status == clarabel.SolverStatus.PrimalInfeasible:
        return Status.INFEASIBLE, None
    return Status.TIMEOUT, None


def _tidy(cols: _Columns, x: np.ndarray, normalise: bool) -> np.ndarray:
    """Forces ``(n, 3)`` = (alpha, beta, gamma) from a conic solution: alphas clipped to [0, 1]
    (the largest scaled to 1 when ``normalise``), tangential parts projected into their cones."""
    n = len(cols.alpha)
    out = np.zeros((n, 3))
    for ci, a in enumerate(cols.alpha):
        out[ci, 0] = x[a]
        for k, b_ in enumerate(cols.tang[ci]):
            out[ci, 1 + k] = x[b_]
    out[:, 0] = np.clip(out[:, 0], 0.0, None)
    top = max(float(out[g, 0].sum()) for g in cols.groups) if n else 0.0
    if normalise and top > 0:
        out /= top
    out[:, 0] = np.clip(out[:, 0], 0.0, 1.0)
    for g in cols.groups:
        total = float(out[g, 0].sum())
        if len(g) == 2 and total > 1.0:
            out[g] /= total
    for ci in range(n):
        cap = cols.mu[ci] * out[ci, 0]
        norm = float(np.hypot(out[ci, 1], out[ci, 2]))
        if norm > cap:
            out[ci, 1:] *= cap / norm if norm > 0 else 0.0
    out[np.abs(out) < 1e-12] = 0.0
    return out


def force_residuals(problem: Problem, contacts: Sequence[ContactCandidate], forces: np.ndarray) -> tuple[float, float]:
    """|sum F + force| and |sum M + moment| of given contact forces (docs/conventions.md, friction)."""
    total = np.asarray(problem.options.load.vector, dtype=float).copy()
    for c, (a, b, g) in zip(contacts, forces, strict=True):
        total += wrench_of(problem, c.point, a * np.asarray(c.normal) + b * c.tangent + g * E_Z)
    return float(np.linalg.norm(total[:3])), float(np.linalg.norm(total[3:]))


def _within(problem: Problem, contacts: Sequence[ContactCandidate], forces: np.ndarray) -> bool:
    lim = residual_limit(problem)
    fr, mr = force_residuals(problem, contacts, forces)
    return fr <= lim and mr <= lim


def solve_forces(problem: Problem, contacts: Sequence[ContactCandidate], check=None) -> np.ndarray | None:
    """Forces ``(n, 3)`` = (alpha, beta, gamma) per contact in their cones that the verifier
    accepts (docs/conventions.md, friction), or None when none were found.

    The papers' model on a disc uses :func:`solve_alphas` (beta = gamma = 0); everything else the conic
    path (clarabel; frictionless on another section: alphas only, with the moment rows). Without a load:
    the exact balance maximising the alphas (normalised to a largest alpha of 1), else the
    verifier's tolerance per contact at full modulus; with a load: the exact balance with the
    smallest total normal force, else within 0.9 of the residual bound.
    """
    n = len(contacts)
    if problem.frictionless and problem.object.round:
        alpha = solve_alphas(problem, contacts, check)
        return None if alpha is None else np.column_stack([alpha, np.zeros(n), np.zeros(n)])
    if n == 0:
        return None
    cols = _columns(problem, contacts)
    if problem.has_load:
        rhs = -load_rows(problem)
        for lim in (None, search_limit(problem)):
            if check is not None:
                check()
            status, x = _conic_forces(cols, rhs, lim=lim, objective="min_alpha")
            if status == Status.OPTIMAL and x is not None:
                f = _tidy(cols, x, normalise=False)
                if _within(problem, contacts, f):
                    return f
        return None
    if n < 2:
        return None  # one contact balances nothing: its force has |F| >= alpha = 1
    rhs = np.zeros(cols.w.shape[0])
    status, x = _conic_forces(cols, rhs, objective="max_alpha")
    if status == Status.OPTIMAL and x is not None and max(x[a] for a in cols.alpha) >= 1e-7:
        f = _tidy(cols, x, normalise=True)
        if _within(problem, contacts, f):
            return f
    for c, g in enumerate(cols.groups):
        if check is not None:
            check()
        status, x = _conic_forces(cols, rhs, lim=search_limit(problem), fix=c)
        if status == Status.OPTIMAL and x is not None:
            f = _tidy(cols, x, normalise=False)
            if len(g) == 1:
                f[g[0], 0] = 1.0
            elif f[g, 0].sum() > 0:
                f[g, 0] /= f[g, 0].sum()
            if _within(problem, contacts, f):
                return f
    return None


def forces_excluded(problem: Problem, contacts: Sequence[ContactCandidate], check=None,
                    widen: np.ndarray | None = None) -> bool:
    """True only when it is PROVEN that no forces the verifier accepts exist for these contacts
    (the verifier's rule slightly widened; only a primal infeasibility certificate counts).

    ``widen`` (:func:`widening`) makes it a proof for every contact set whose normals and arms
    are within those bounds of these: a whole group of configurations at once."""
    if problem.frictionless and problem.object.round:
        return alphas_excluded(problem, contacts, check, widen)
    lim = exclusion_limit(problem, contacts)
    if not contacts:
        load = np.asarray(problem.options.load.vector, dtype=float)
        return bool(np.linalg.norm(load[:3]) > lim or np.linalg.norm(load[3:]) > lim) if problem.has_load else True
    cols = _columns(problem, contacts)
    if problem.has_load:
        if check is not None:
            check()
        rhs = -load_rows(problem)
        return box_excluded(cols, rhs, lim, None, widen) or \
            _conic_forces(cols, rhs, lim=lim, widen=widen)[0] == Status.INFEASIBLE
    rhs = np.zeros(cols.w.shape[0])
    for c in range(len(cols.groups)):
        if check is not None:
            check()
        if not box_excluded(cols, rhs, lim, c, widen) and \
                _conic_forces(cols, rhs, lim=lim, fix=c, widen=widen)[0] != Status.INFEASIBLE:
            return False
    return True


def settle(problem: Problem, contacts: Sequence[ContactCandidate], check=None) -> tuple[np.ndarray | None, bool]:
    """``(forces, True)`` when :func:`solve_forces` finds forces the verifier accepts, else
    ``(None, proven)``: whether :func:`forces_excluded` proves that none exist. Frictionless on a
    section other than a disc (moments that normals through no common point make), most
    configurations that a search hands over fail the moments: one LP relaxation of the whole
    rule decides them first (:func:`_screen_any`, infeasible: a proof, at the exclusion limit)."""
    if problem.frictionless and not problem.object.round and contacts:
        groups = units(contacts)
        if len(groups) > 2 and _screen_any(wrench_matrix(problem, contacts), exclusion_limit(problem, contacts),
                                           None, groups) == 2:
            return None, True
    forces = solve_forces(problem, contacts, check)
    if forces is not None:
        return forces, True
    return None, forces_excluded(problem, contacts, check)


def load_margin(problem: Problem, contacts: Sequence[ContactCandidate]) -> float | None:
    """The largest ``s`` such that forces within the limits (alpha <= 1, the exact cones) balance
    ``s`` times the load exactly; None without a load (docs/conventions.md, friction)."""
    if not problem.has_load:
        return None
    if not contacts:
        return 0.0
    cols = _columns(problem, contacts)
    status, x = _conic_forces(cols, np.zeros(cols.w.shape[0]), objective="max_s", scale=load_rows(problem))
    if status != Status.OPTIMAL or x is None:
        return 0.0
    s = float(x[-1])
    return s if s > 1e-9 else 0.0


def split_forces(problem: Problem, contacts: Sequence[ContactCandidate], forces: np.ndarray
                 ) -> tuple[dict[str, list[float]], dict[str, list[list[float]]], dict[str, list[Any]]]:
    """Contact forces as the per-finger lists of a grasp: ``alpha``, ``tangential`` and ``ends``
    (a line contact's two end forces ``[alpha, beta, gamma]``, whose sums are its phalanx's
    alpha and tangential; None elsewhere)."""
    alphas = {f.name: [0.0] * f.phalanges for f in problem.hand.fingers}
    tang = {f.name: [[0.0, 0.0] for _ in range(f.phalanges)] for f in problem.hand.fingers}
    ends: dict[str, list[Any]] = {f.name: [None] * f.phalanges for f in problem.hand.fingers}
    for g in units(contacts):
        c = contacts[g[0]]
        parts = [[float(x) for x in forces[i]] for i in g]
        if len(g) == 1:
            alphas[c.finger][c.phalanx - 1] = parts[0][0]
            tang[c.finger][c.phalanx - 1] = [parts[0][1], parts[0][2]]
        else:
            alphas[c.finger][c.phalanx - 1] = parts[0][0] + parts[1][0]
            tang[c.finger][c.phalanx - 1] = [parts[0][1] + parts[1][1], parts[0][2] + parts[1][2]]
            ends[c.finger][c.phalanx - 1] = parts
    return alphas, tang, ends
