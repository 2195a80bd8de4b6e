"""Bounds that proofs use, and the residual limits the verifier applies.

* **Residual limits**: :func:`residual_limit` (the verifier's bound on the force and moment
  residuals), :func:`proof_limit` (that bound widened by float noise: what a proof of "no
  forces" must exclude) and :func:`search_limit` (a little inside it: what a search aims at, so
  that its answers pass the verifier).
* **Normal signatures**: contacts grouped by their rounded normals (:func:`normal_signature`,
  one key format for every backend) and the spread of a group's members about its
  representative (:func:`normal_spread`).
* **Widening** (:func:`widening`): how far a contact's wrench moves when its normal turns within
  a spread and its arm within the contact rule's band (planner.geometry.disc.arm_interval); a
  relaxation or a proof widened by it holds for every member of a group and every arm.
* **The half-plane test** (:func:`balanced`, :func:`sector_of`) and its relaxation with
  friction and loads (:class:`EquilibriumTest`): frictionless forces ``alpha n`` balance iff
  the normals do not lie in an open half plane.

The arguments are in docs/proofs.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .disc import arm_interval

if TYPE_CHECKING:
    from ..model.schema import Problem

TWO_PI = 2.0 * math.pi


# -- residual limits ---------------------------------------------------------------------------

#: relative and absolute float slack a proof adds to the verifier's residual bound
PROOF_RTOL = 1e-6
PROOF_ATOL = 1e-9
#: the verifier checks alphas (in [0, 1], the largest 1) and the friction cones up to this float
#: noise, per contact, not up to the geometric tolerance
ALPHA_EPS = 1e-9


def residual_limit(problem: Problem) -> float:
    """The verifier's bound on each of ``|sum F + force|`` and ``|sum M + moment|``: ``10 tol``
    without a load; with one, ``1e-6 (1 + |force| + |moment|)`` whatever ``tol`` is (a load is
    carried by the contacts, not absorbed by the tolerance)."""
    if problem.has_load:
        load = problem.options.load
        return 1e-6 * (1.0 + float(np.linalg.norm(load.force)) + float(np.linalg.norm(load.moment)))
    return 10.0 * problem.tol


def proof_limit(problem: Problem) -> float:
    """:func:`residual_limit` widened by float noise: a proof that no forces balance must exclude
    every residual up to this, so that rounding never turns a grasp into a false proof."""
    return residual_limit(problem) * (1.0 + PROOF_RTOL) + PROOF_ATOL


def verifier_noise(count: int, mu: float, arm: float) -> float:
    """How far the verifier's per-contact slack (:data:`ALPHA_EPS` on an alpha's range and on its
    cone) can move the residuals of ``count`` contacts with friction up to ``mu`` at distances up
    to ``arm`` from the centre: a verified force moves by at most ``ALPHA_EPS (2 + mu)`` when
    clipped into ``[0, 1]`` and its exact cone, its moment by that times its arm. A proof over
    exact alphas and cones adds this to :func:`proof_limit`."""
    return count * ALPHA_EPS * (2.0 + mu) * max(1.0, arm)


def search_limit(problem: Problem) -> float:
    """What a force search aims at, inside :func:`residual_limit` so that its answers pass the
    verifier after rounding: 0.95 of it without a load (9.5 tol), 0.9 with one."""
    return residual_limit(problem) * (0.9 if problem.has_load else 0.95)


# -- normal signatures -------------------------------------------------------------------------

#: decimals of a contact normal's components in a normal signature (the key of a group)
SIGNATURE_DECIMALS = 9


def normal_key_xy(x: float, y: float) -> tuple[float, float]:
    """The rounded components of a unit contact normal: the one key format of groups."""
    return (round(float(x), SIGNATURE_DECIMALS) + 0.0, round(float(y), SIGNATURE_DECIMALS) + 0.0)


def normal_key(angle: float) -> tuple[float, float]:
    """:func:`normal_key_xy` of the normal with this angle."""
    return normal_key_xy(math.cos(angle), math.sin(angle))


def signature_order(angles) -> np.ndarray:
    """The indices that sort a contact set's normal angles by :func:`normal_key`."""
    keys = [normal_key(float(a)) for a in np.asarray(angles, dtype=float).ravel()]
    return np.array(sorted(range(len(keys)), key=keys.__getitem__), dtype=int)


def normal_signature(angles) -> tuple[tuple[float, float], ...]:
    """The multiset of a contact set's normals, rounded (:func:`normal_key`), as a sorted tuple:
    configurations with the same signature form one group."""
    return tuple(sorted(normal_key(float(a)) for a in np.asarray(angles, dtype=float).ravel()))


def normal_spread(rep, members) -> np.ndarray:
    """Per contact of a group's representative (angles ``rep``, in signature order), the largest
    distance ``|n_m - n_rep|`` between its unit normal and the same contact's normal in any
    member (``members``: angle arrays of the same signature, any order; vectorised over the
    members). Rounding makes members of one group differ by up to about ``1e-9``; a proof over
    the group widens by this."""
    rep = np.asarray(rep, dtype=float)
    if rep.size == 0 or len(members) == 0:
        return np.zeros(rep.size)
    m = np.array([np.asarray(x, dtype=float) for x in members]).reshape(len(members), rep.size)
    # each member in signature order (the keys of normal_key: rounded cos, then rounded sin)
    order = np.lexsort((np.round(np.sin(m), SIGNATURE_DECIMALS), np.round(np.cos(m), SIGNATURE_DECIMALS)), axis=-1)
    m = np.take_along_axis(m, order, axis=1)
    return np.max(2.0 * np.abs(np.sin(0.5 * (m - rep))), axis=0)


def widening(mu, height, arm, spread, arm_half: float, cylinder: bool) -> np.ndarray:
    """Per contact, bounds ``(e_F, e_M)`` per unit of its normal force on how far the 2-norms of
    its force block and of its moment block can move when its normal turns by up to ``spread``
    (``|n' - n|``, :func:`normal_spread`) and its arm (``|p - C|`` in the plane, ``arm``) by up to
    ``arm_half``, for any forces in its cone (``|beta|, |gamma| <= mu alpha``); ``height`` is
    the contact plane's height above the object's centre. Arrays broadcast.

    With ``F = alpha n + beta t + gamma e_z`` applied at ``p - C = -d n + h e_z`` the moment is
    ``M = -d beta e_z + d gamma t + h alpha t - h beta n``, so ``|dF| <= alpha delta (1 + mu)``
    and ``|dM| <= alpha (mu w + [cylinder] mu (w + d delta) + |h| delta (1 + mu))``. A balance
    row widened by ``sum e alpha`` holds for every member of a group and every arm in the band.
    """
    mu, h, d, delta = (np.asarray(x, dtype=float) for x in (mu, height, arm, spread))
    e_f = delta * (1.0 + mu)
    e_m = mu * arm_half + (mu * (arm_half + d * delta) if cylinder else 0.0) + np.abs(h) * delta * (1.0 + mu)
    return np.stack(np.broadcast_arrays(e_f, e_m), axis=-1)


# -- the half-plane test -----------------------------------------------------------------------

#: angular slack (rad) of the half-plane test: normals whose largest gap is <= pi + GAP_EPS are
#: handed to the LP, which decides; a filter, so it errs on the side of "maybe balanced"
GAP_EPS = 1e-7


def gap_eps(tol: float) -> float:
    """Angular slack of the half-plane test: the verifier accepts force residuals up to 10 tol,
    so normals that miss spanning the plane by about that angle can still balance; the prune
    must not reject them (the LP decides)."""
    return max(GAP_EPS, 30.0 * tol)


@dataclass(frozen=True)
class EquilibriumTest:
    """The half-plane relaxation of a problem's balance (docs/conventions.md), sound for
    friction and loads.

    Forces ``alpha n + beta t (+ gamma e_z)`` in a cone of half angle ``phi = atan(mu)`` have
    in-plane directions within ``phi`` of the normal, so a gap between normal angles shrinks by
    at most ``2 phi``: the test on the normals with the slack ``eps + 2 phi`` is necessary. A
    load adds the direction of its in-plane force as one more point (``sum F + L = r`` is a
    positive combination of the forces and the load). Its residual bound ``e_L`` is absolute
    (forces are not normalised), so the slack comes from a lower bound ``M`` of the total size
    of those in-plane vectors: directions inside an arc narrower than ``pi - e`` sum to at least
    ``M sin(e / 2)``, which must stay below ``e_L``; ``M = |L_xy| + max((|L_z| - e_L) / mu,
    (|L_mz| - e_L) / ((r + tol) mu))`` (an axial force or a twist needs normal forces of at
    least that total; ``r + tol`` is the longest arm a contact can have, geometry.arm_interval);
    on a section other than a disc every force twists, at an arm of at most ``R + tol``, so the
    twist's term is ``(|L_mz| - e_L) / (R + tol)``.
    When ``e_L / M >= 1`` nothing is pruned (``prune = False``).
    """

    eps: float
    load_angle: float | None
    prune: bool
    min_contacts: int  # fewest contacts of a grasp: 2 without a load, 1 with one

    @staticmethod
    def of(problem: Problem) -> EquilibriumTest:
        mus = [problem.friction_of(f) for f in problem.hand.fingers if problem.interacting(f)] or [0.0]
        mu = max(mus)
        phi2 = 2.0 * math.atan(mu)
        if not problem.has_load:
            return EquilibriumTest(gap_eps(problem.tol) + phi2, None, True, 2)
        load = problem.options.load.vector
        e_l = residual_limit(problem)
        lxy = math.hypot(load[0], load[1])
        extra = 0.0
        obj = problem.object
        if mu > 0 and obj.round:
            # a twist is carried by tangential forces at arms of at most arm_interval's upper end
            arm = arm_interval(obj.radius, problem.tol)[1]
            extra = max(0.0, (abs(load[2]) - e_l) / mu, (abs(load[5]) - e_l) / (arm * mu))
        elif not obj.round:
            # any in-plane force twists at an arm of at most R + tol: |mz| <= (R + tol) sum |F_xy|
            extra = max(0.0, (abs(load[5]) - e_l) / (obj.size + problem.tol))
            if mu > 0:
                extra = max(extra, (abs(load[2]) - e_l) / mu)
        bound = lxy + extra
        angle = math.atan2(load[1], load[0]) if lxy > 0 else None
        if bound <= 0 or e_l / bound >= 1.0:
            return EquilibriumTest(math.pi, angle, False, 1)
        return EquilibriumTest(2.0 * math.asin(e_l / bound) + GAP_EPS + phi2, angle, True, 1)

    def with_load(self, angles: np.ndarray) -> np.ndarray:
        """Rows of angles with the load's direction appended as one more column."""
        a = np.asarray(angles, dtype=float)
        if a.ndim == 1:
            a = a[None, :]
        if self.load_angle is None:
            return a
        return np.concatenate([a, np.full((a.shape[0], 1), self.load_angle)], axis=1)

    def holds(self, angles: np.ndarray, arc_center=None, arc_half=None) -> np.ndarray:
        """Row-wise: may these normals (and arcs) balance? (always True when not pruning)"""
        a = self.with_load(angles)
        if not self.prune:
            return np.ones(a.shape[0], dtype=bool)
        return balanced(a, arc_center, arc_half, eps=self.eps)




def balanced(angles: np.ndarray, arc_center: np.ndarray | None = None, arc_half: np.ndarray | None = None,
             eps: float = GAP_EPS) -> np.ndarray:
    """Row-wise: are the directions not contained in an open half plane?

    ``angles`` has shape (T, n) (NaN = no direction). Optionally each row also owns the closed arc
    of directions ``arc_center +- arc_half`` (NaN half = no arc, half >= pi = every direction).
    A finite set of unit normals admits ``alpha >= 0``, not all 0, with ``sum alpha n = 0`` iff
    it does not lie in an open half plane, i.e. iff the largest angular gap between consecutive
    directions is <= pi. Gaps inside the arc are covered.
    """
    a = np.mod(np.asarray(angles, dtype=float), TWO_PI)
    if a.ndim == 1:
        a = a[None, :]
    t = a.shape[0]
    full = np.zeros(t, dtype=bool)
    use_arc = arc_center is not None and arc_half is not None
    if use_arc:
        h = np.asarray(arc_half, dtype=float)
        has = ~np.isnan(h)
        full = has & (h >= math.pi)
        part = has & ~full
        c = np.where(part, arc_center, np.nan)
        hh = np.where(part, h, np.nan)
        e1 = np.mod(c - hh, TWO_PI)
        e2 = np.mod(c + hh, TWO_PI)
        a = np.concatenate([a, e1[:, None], e2[:, None]], axis=1)
    n = a.shape[1]
    if n == 0:
        return full
    p = np.sort(a, axis=1)
    cnt = np.sum(~np.isnan(p), axis=1)
    rows = np.arange(t)
    last = p[rows, np.maximum(cnt - 1, 0)]
    wrap = p[:, 0] + TWO_PI - last
    if n > 1:
        diffs = p[:, 1:] - p[:, :-1]
        valid = np.arange(1, n)[None, :] < cnt[:, None]
        diffs = np.where(valid, diffs, 0.0)
    else:
        diffs = np.zeros((t, 0))
    if use_arc:
        def covered(mid: np.ndarray, cc: np.ndarray, hw: np.ndarray) -> np.ndarray:
            dist = np.abs(np.mod(mid - cc + math.pi, TWO_PI) - math.pi)
            return dist < hw

        if n > 1:
            mids = p[:, :-1] + 0.5 * diffs
            diffs = np.where(covered(mids, c[:, None], hh[:, None]), 0.0, diffs)
        wrap = np.where(covered(last + 0.5 * wrap, c, hh), 0.0, wrap)
    maxgap = np.maximum(diffs.max(axis=1) if n > 1 else 0.0, wrap)
    return full | ((cnt >= 1) & (maxgap <= math.pi + eps))


def sector_of(angles: np.ndarray) -> tuple[float, float, bool]:
    """(lo, width, balanced) of a set of directions: the smallest arc ``[lo, lo + width]``
    containing them (width < pi unless balanced)."""
    a = np.sort(np.mod(np.asarray(angles, dtype=float), TWO_PI))
    if a.size == 0:
        return 0.0, 0.0, False
    gaps = np.empty(a.size)
    gaps[:-1] = a[1:] - a[:-1]
    gaps[-1] = a[0] + TWO_PI - a[-1]
    i = int(np.argmax(gaps))
    lo = a[(i + 1) % a.size]
    width = TWO_PI - gaps[i]
    return float(lo), float(width), bool(gaps[i] <= math.pi + GAP_EPS)


