"""The papers' theory as functions (seed 000 Sections 4-6; seed 001 Section 4.1;
docs/conventions.md, the papers' results).

Everything here is built on :mod:`planner.geometry.kinematics` (junctions, lengths, directions),
:mod:`planner.geometry` (lines, feet, self-intersection) and
:mod:`planner.check.verify` (the grasp verifier): the theory constructs, the verifier judges.

Conventions are docs/conventions.md's: directions ``d_k = exp(i (heading - s omega m_k))`` with ``s = +1`` for
``curl = "cw"``; lengths ``scale rho^-k`` (geometric) or ``scale F_k rho^-k`` (fibonacci).

Public functions
----------------
j_omega, is_rhombus, threshold_rho, primary_exists, prop17_alphas
    seed 000 eq. (20), Theorem 15 eq. (21), Example 16, Proposition 17 eq. (33).
primary_controls, primary_circle, primary_report, circle_problem, with_phalanges
    the primary grasping configuration and the primary grasped circle of any finger.
prepend_map, self_similar_family
    Proposition 19 / Remark 20 with the corrected prepend map of docs/conventions.md, the papers' results.
reachable_endpoints, asymptotic_hull
    the reachable set R_K and the convex hull of R_infinity (Lemma 12, seed 001 Section 4.1).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import product
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull

from .check.verify import verify
from .geometry import foot_parameter, line_intersection, point_line_distance, self_intersections
from .geometry.kinematics import (
    all_controls,
    junctions,
    junctions_batch,
    orientation_period,
    phalanx_directions,
    phalanx_lengths,
)
from .model.schema import Finger, Problem

#: relative slack for "omega J == pi" (seed 000 eq. 20 at the rhombus case)
_ANGLE_EPS = 1e-9


# --------------------------------------------------------------------------------------------
# eq. (20), (21), (33)
# --------------------------------------------------------------------------------------------


#: J_omega beyond this is refused (no finger of <= 40 phalanges gets near it, and the
#: constructions below would allocate J phalanges)
MAX_J = 1_000_000


def _check_omega(omega: float) -> float:
    omega = float(omega)
    if not 0.0 < omega < math.pi:
        raise ValueError(f"omega must be in (0, pi) (got {omega})")
    return omega


def j_omega(omega: float) -> int:
    """The integer J_omega of seed 000 eq. (20).

    Parameters
    ----------
    omega : float
        Rotation angle, ``0 < omega < pi``.

    Returns
    -------
    int
        The smallest integer J with ``omega (J - 1) < pi <= omega J``. A product ``omega J``
        within a relative ``1e-9`` of pi counts as equal to pi, so ``pi/2 -> 2``,
        ``pi/3 -> 3`` (not 4 from rounding), ``2 pi/3 -> 2`` (Example 14), ``2 pi/5 -> 3``.
    """
    x = math.pi / _check_omega(omega)
    if x > MAX_J:
        raise ValueError(f"omega = {omega:.3g} is too small: J_omega = pi/omega > {MAX_J} phalanges")
    n = round(x)
    if abs(x - n) <= _ANGLE_EPS * x:
        return int(n)
    return int(math.ceil(x))


def is_rhombus(omega: float) -> bool:
    """Whether ``omega J_omega == pi`` (seed 000 Figure 4.B: the chain is parallel to phalanx 1)."""
    return abs(omega * j_omega(omega) - math.pi) <= _ANGLE_EPS * math.pi


def threshold_rho(omega: float) -> float:
    """Theorem 15, eq. (21): ``2 + tan(omega (J - 1) / 2) cot(omega / 2)``.

    A primary grasped circle (geometric law) exists iff ``rho`` is strictly below this value
    (Example 16: 3 for ``omega = 2 pi/3``, ``2 G + 3`` for ``omega = 2 pi/5``).
    """
    omega = _check_omega(omega)
    j = j_omega(omega)
    return 2.0 + math.tan(omega * (j - 1) / 2.0) / math.tan(omega / 2.0)


def primary_exists(rho: float, omega: float) -> bool:
    """Theorem 15: ``rho < threshold_rho(omega)`` (strict; geometric law)."""
    return float(rho) < threshold_rho(omega)


def prop17_alphas(omega: float) -> tuple[float, float, float]:
    """Proposition 17, eq. (33): ``(t, -t sin(omega J)/sin(omega), t sin((J-1) omega)/sin(omega))``.

    ``t`` is the paper's normalisation, applied here as "divide by the largest", so the result is
    in ``[0, 1]`` with maximum 1 (docs/conventions.md, what a grasp is, rule 5). Order: phalanx 1, phalanx J, chain
    contact. ``omega = 2 pi/3 -> (1, 1, 1)``; rhombus case ``omega J = pi -> (1, 0, 1)``.
    """
    omega = _check_omega(omega)
    j = j_omega(omega)
    s = math.sin(omega)
    raw = [1.0, -math.sin(omega * j) / s, math.sin((j - 1) * omega) / s]
    if is_rhombus(omega):
        raw[1] = 0.0
    top = max(raw)
    out = [max(0.0, a / top) for a in raw]
    # snap rounding noise (e.g. sin(4 pi/3)/sin(2 pi/3) = -0.9999999999999997)
    return tuple(1.0 if abs(a - 1) < 1e-12 else 0.0 if a < 1e-12 else a for a in out)  # type: ignore[return-value]


# --------------------------------------------------------------------------------------------
# primary grasped circle (Theorem 15, Proposition 17)
# --------------------------------------------------------------------------------------------


def primary_controls(omega: float, k: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """The primary configuration of docs/conventions.md, the papers' results with K = ``k`` phalanges.

    ``u_1 = 1, u_j = 0 (1 < j < J), u_j = 1 (J <= j <= K)``; ``v_j = 1 (j <= J + 1)``, else 0.
    """
    j = j_omega(omega)
    u = tuple(1 if (i == 1 or i >= j) else 0 for i in range(1, k + 1))
    v = tuple(1 if i <= j + 1 else 0 for i in range(1, k + 1))
    return u, v


@dataclass(frozen=True)
class PrimaryCircle:
    """The primary grasped circle of a finger and its minimal grasping configuration.

    Attributes
    ----------
    exists : bool
        Whether the circle is grasped by the primary configuration for some K (geometric law:
        Theorem 15; other laws: the construction, with the lengths available).
    J, threshold_rho, rhombus :
        ``J_omega`` (eq. 20), eq. (21), and whether ``omega J = pi``.
    center, radius :
        The circle tangent to the lines of phalanx 1, phalanx J and the chain from J + 1
        (in the finger's plane, complex centre). Defined even when ``exists`` is False.
    tangent_lengths :
        ``(|x_1 - C_1|, |x_J - C_J|)``: the equal tangent lengths from x_1 and from x_J.
    min_phalanges : int | None
        Smallest K for which the chain tangent point lies on the chain.
    contacts : tuple[int, int, int] | None
        1-based contact phalanges: 1, J and the chain phalanx holding the tangent point.
    alphas : tuple[float, float, float]
        Proposition 17 force moduli on ``contacts``.
    u, v, alpha : tuple
        The minimal configuration (K = min_phalanges) with its alphas (empty if none).
    self_intersections : tuple[tuple[int, int], ...]
        Pairs of phalanges of the minimal configuration that meet (``collision``).
    message : str
        Why the circle does not exist / is not a grasp, else "".
    """

    exists: bool
    J: int
    threshold_rho: float
    rhombus: bool
    center: complex | None
    radius: float | None
    tangent_lengths: tuple[float, float] | None
    min_phalanges: int | None
    contacts: tuple[int, int, int] | None
    alphas: tuple[float, float, float]
    u: tuple[int, ...]
    v: tuple[int, ...]
    alpha: tuple[float, ...]
    self_intersections: tuple[tuple[int, int], ...]
    message: str

    @property
    def self_intersects(self) -> bool:
        return bool(self.self_intersections)

    def controls(self, k: int, omega: float) -> tuple[tuple[int, ...], tuple[int, ...], tuple[float, ...]]:
        """The primary configuration with ``k >= min_phalanges`` phalanges and its alphas."""
        if not self.exists or self.min_phalanges is None or self.contacts is None:
            raise ValueError("no primary grasped circle: " + self.message)
        if k < self.min_phalanges:
            raise ValueError(f"the primary circle needs K >= {self.min_phalanges} (got {k})")
        u, v = primary_controls(omega, k)
        alpha = [0.0] * k
        for ph, a in zip(self.contacts, self.alphas, strict=True):
            alpha[ph - 1] = a
        return u, v, tuple(alpha)


def with_phalanges(finger: Finger, k: int) -> Finger:
    """The same finger with K = ``k`` (an explicit length list is truncated; it cannot grow)."""
    update: dict[str, Any] = {"phalanges": k}
    if isinstance(finger.lengths, list):
        if k > len(finger.lengths):
            raise ValueError(f"an explicit length list of {len(finger.lengths)} entries cannot give K = {k}")
        update["lengths"] = finger.lengths[:k]
    return finger.model_copy(update=update)


def _available_lengths(finger: Finger) -> np.ndarray:
    """Lengths l_1, l_2, ... as far as the law allows the chain to continue.

    Geometric: 4096 terms (they underflow long before); fibonacci: 1024 terms (F_k stays finite);
    an explicit list: the K given.
    """
    if isinstance(finger.lengths, list):
        return phalanx_lengths(finger)
    return phalanx_lengths(finger, 1024 if finger.lengths == "fibonacci" else 4096)


def primary_circle(finger: Finger, tol: float | None = None) -> PrimaryCircle:
    """The primary grasped circle of ``finger`` (seed 000 Section 6.1, Theorem 15, Prop. 17).

    The configuration is docs/conventions.md, the papers' results's (:func:`primary_controls`). Its junctions come from
    :func:`planner.geometry.kinematics.junctions`, so any base, heading, curl, scale and length law is
    handled by the same construction: the centre is the intersection of the interior angle
    bisectors at ``x_1`` (between ``-d_1`` and ``d_J``) and at ``x_J`` (between ``-d_J`` and
    ``d_{J+1}``); this covers the triangle and the rhombus case (``omega J = pi``) alike.

    Parameters
    ----------
    finger : Finger
        Any finger. Its ``phalanges`` only matters for an explicit length list.
    tol : float, optional
        A tangent point within ``tol`` beyond a tip still counts as on the phalanx (a tangent
        point exactly at a tip, e.g. ``omega = 2 pi/3, rho = 2`` at the tip of phalanx 3, is a
        contact). Default ``1e-9 l_1``: floating-point noise, far inside the verifier's 1e-6.

    Returns
    -------
    PrimaryCircle
    """
    omega, rho = finger.omega, finger.rho
    j = j_omega(omega)
    thr = threshold_rho(omega)
    rhombus = is_rhombus(omega)
    alphas = prop17_alphas(omega)
    lengths = _available_lengths(finger)
    if tol is None:
        tol = 1e-9 * float(lengths[0])

    def result(exists: bool, message: str, **kw: Any) -> PrimaryCircle:
        base = {"center": None, "radius": None, "tangent_lengths": None, "min_phalanges": None, "contacts": None,
                    "u": (), "v": (), "alpha": (), "self_intersections": ()}
        base.update(kw)
        return PrimaryCircle(exists=exists, J=j, threshold_rho=thr, rhombus=rhombus, alphas=alphas,
                             message=message, **base)

    if len(lengths) < j + 1:
        return result(False, f"the primary configuration needs at least J + 1 = {j + 1} phalanges "
                             f"(an explicit length list has {len(lengths)})")

    # junctions and directions of the primary configuration with K = J + 1
    u, v = primary_controls(omega, j + 1)
    trial = with_phalanges(finger, j + 1)
    x = junctions(trial, u, v)
    d = phalanx_directions(trial, v)
    x1, xj = x[1], x[j]
    d1, dj, dc = d[0], d[j - 1], d[j]
    center = line_intersection(x1, dj - d1, xj, dc - dj)
    if center is None:  # cannot happen for 0 < omega < pi: bisectors of a convex corner pair
        return result(False, "degenerate bisectors")
    radius = float(point_line_distance(center, x[0], x1))
    t1 = float(foot_parameter(center, x1, x1 - d1))  # distance from x_1 back along phalanx 1
    tj = float(foot_parameter(center, xj, xj + dc))  # distance along the chain from x_J
    geo = {"center": complex(center), "radius": radius, "tangent_lengths": (t1, tj)}

    if t1 > float(lengths[0]) + tol:
        return result(False, f"the tangent point on phalanx 1 lies {t1 - lengths[0]:.3g} beyond x_0", **geo)
    if finger.lengths == "geometric" and not primary_exists(rho, omega):
        return result(False, f"Theorem 15: rho = {rho} >= {thr} for omega = {omega}: the chain "
                             f"(total length < {lengths[j - 1] / (rho - 1):.6g}) never reaches the "
                             f"tangent point at {tj:.6g} from x_J", **geo)
    chain = np.cumsum(lengths[j:])
    reach = np.nonzero(chain >= tj - tol)[0]
    if len(reach) == 0:
        return result(False, f"the chain (total length {chain[-1]:.6g}) never reaches the tangent point "
                             f"at {tj:.6g} from x_J", **geo)
    kmin = j + 1 + int(reach[0])
    contacts = (1, j, kmin)
    u, v = primary_controls(omega, kmin)
    alpha = [0.0] * kmin
    for ph, a in zip(contacts, alphas, strict=True):
        alpha[ph - 1] = a
    bad = tuple(self_intersections(with_phalanges(finger, kmin), u, v))
    msg = f"the primary configuration self-intersects (phalanges {bad})" if bad else ""
    return result(True, msg, min_phalanges=kmin, contacts=contacts, u=u, v=v, alpha=tuple(alpha),
                  self_intersections=bad, **geo)


def circle_problem(fingers: Sequence[Finger], center: complex, radius: float, z: float | None = None,
                   tol: float = 1e-6, name: str = "theory") -> Problem:
    """A :class:`Problem` holding ``fingers`` and the circle (plane of the first finger by default)."""
    z = fingers[0].plane_z if z is None else z
    return Problem.model_validate({
        "name": name,
        "hand": {"fingers": [f.model_dump() for f in fingers]},
        "object": {"shape": "circle", "center": [center.real, center.imag], "radius": radius, "z": z},
        "options": {"tolerance": tol},
    })


def primary_report(finger: Finger) -> dict[str, Any]:
    """JSON-ready summary of :func:`primary_circle` (what ``grasp-planner primary`` prints).

    Keys: ``exists`` (Theorem 15 for the geometric law; the construction otherwise),
    ``threshold_rho``, ``J``, ``min_phalanges``, ``rhombus``, ``lengths``; when it exists also
    ``circle`` (``center`` [x, y], ``radius``, ``z``), ``contacts``, ``alphas``,
    ``self_intersects`` and ``grasp`` (``{"fingers": [{name, u, v, alpha}]}`` for the finger's
    own K when ``K >= min_phalanges`` and that configuration is a valid grasp per
    :func:`planner.check.verify.verify`, else ``None``) with a ``message``.
    """
    pc = primary_circle(finger)
    out: dict[str, Any] = {
        "finger": finger.name,
        "lengths": finger.lengths if isinstance(finger.lengths, str) else "explicit",
        "exists": pc.exists,
        "threshold_rho": pc.threshold_rho,
        "J": pc.J,
        "rhombus": pc.rhombus,
        "min_phalanges": pc.min_phalanges,
    }
    if not pc.exists:
        out.update(grasp=None, message=pc.message)
        return out
    assert pc.center is not None and pc.radius is not None
    out["circle"] = {"center": [pc.center.real, pc.center.imag], "radius": pc.radius, "z": finger.plane_z}
    out["contacts"] = list(pc.contacts or ())
    out["alphas"] = list(pc.alphas)
    k = finger.phalanges
    if k < (pc.min_phalanges or 0):
        out.update(self_intersects=pc.self_intersects, grasp=None,
                   message=f"the finger has K = {k} phalanges; the primary grasp needs {pc.min_phalanges}")
        return out
    u, v, alpha = pc.controls(k, finger.omega)
    bad = self_intersections(finger, u, v)
    out["self_intersects"] = bool(bad)
    grasp = {"fingers": [{"name": finger.name, "u": list(u), "v": list(v), "alpha": list(alpha)}]}
    report = verify(circle_problem([finger], pc.center, pc.radius), grasp)
    if bad:
        out.update(grasp=None, message=f"the primary configuration with K = {k} self-intersects "
                                       f"(phalanges {bad}): not a grasp")
    elif not report.valid:
        out.update(grasp=None, message="the primary configuration is not a valid grasp: "
                                       + "; ".join(x.message for x in report.violations))
    else:
        out.update(grasp=grasp, message=f"primary grasp with K = {k} (minimal K = {pc.min_phalanges})")
    return out


# --------------------------------------------------------------------------------------------
# Proposition 19 / Remark 20: prepending control pairs
# --------------------------------------------------------------------------------------------


def prepend_map(finger: Finger, u: int, v: int, x: complex | np.ndarray) -> complex | np.ndarray:
    """docs/conventions.md, the papers' results's prepend map (the corrected seed 000 eq. 34-35; geometric law only).

    Prepending the control pair ``(u, v)`` to a configuration maps each of its junctions by

        x -> x_0 + e^{-i s v omega} (u scale e^{i heading} + (x - x_0)) / rho,

    (old junction k becomes junction k + 1 of the longer configuration). Several pairs
    ``d_1, ..., d_n`` compose as ``g_{d_1} o ... o g_{d_n}``.
    """
    if finger.lengths != "geometric":
        raise ValueError("the prepend map is the geometric law's self-similarity (lengths='geometric')")
    x0 = finger.base_c
    rot = np.exp(-1j * finger.sign * v * finger.omega)
    return x0 + rot * (u * finger.scale * np.exp(1j * finger.heading) + (x - x0)) / finger.rho


@dataclass(frozen=True)
class Child:
    """One circle of the self-similar family and its verified grasp."""

    prefix: tuple[tuple[int, int], ...]  # the prepended (u, v) pairs, first phalanx first
    center: complex
    radius: float
    u: tuple[int, ...]
    v: tuple[int, ...]
    alpha: tuple[float, ...]
    finger: Finger


def self_similar_family(finger: Finger, u: Sequence[int], v: Sequence[int], alpha: Sequence[float],
                        center: complex, radius: float, depth: int, tol: float = 1e-6) -> list[Child]:
    """Proposition 19 / Remark 20: circles obtained by prepending 1..depth control pairs.

    For every prefix ``p_1..p_n`` (``n = 1..depth``, each ``p in {0,1}^2``) the circle is mapped
    by ``g_{p_1} o ... o g_{p_n}`` (:func:`prepend_map`, radius ``/ rho`` per step); the child
    grasp is ``prefix + (u, v)`` with ``alpha = 0`` on the prefix, on the same finger with
    ``K + n`` phalanges. Each child is checked with :func:`planner.check.verify.verify` at ``tol``;
    only valid ones are returned (Remark 20: all of them when ``2 <= rho < 3, omega = 2 pi/3``).
    """
    if finger.lengths != "geometric":
        raise ValueError("self-similarity holds for the geometric law only")
    if len(u) != len(v) or len(u) != len(alpha):
        raise ValueError("u, v and alpha must have the same length")
    out: list[Child] = []
    for n in range(1, depth + 1):
        child_finger = with_phalanges(finger, len(u) + n)
        for prefix in product(((0, 0), (0, 1), (1, 0), (1, 1)), repeat=n):
            c = complex(center)
            for pu, pv in reversed(prefix):
                c = complex(prepend_map(finger, pu, pv, c))
            r = radius / finger.rho**n
            cu = tuple(p[0] for p in prefix) + tuple(int(b) for b in u)
            cv = tuple(p[1] for p in prefix) + tuple(int(b) for b in v)
            ca = (0.0,) * n + tuple(float(a) for a in alpha)
            grasp = {"fingers": [{"name": finger.name, "u": list(cu), "v": list(cv), "alpha": list(ca)}]}
            if verify(circle_problem([child_finger], c, r, tol=tol), grasp).valid:
                out.append(Child(tuple(prefix), c, r, cu, cv, ca, child_finger))
    return out


# --------------------------------------------------------------------------------------------
# reachable sets
# --------------------------------------------------------------------------------------------


def reachable_endpoints(finger: Finger, k: int) -> np.ndarray:
    """All 4^K endpoints x_K (seed 000 R_K, eq. 12), in :func:`kinematics.all_controls` order.

    Vectorised by splitting the phalanges into a head and a tail: ``x_K = x_0 + a_p +
    e^{-i s omega m_p} b_q`` over every head pattern p and tail pattern q, so memory is one
    complex per endpoint (K <= 12: 16.8 M points).
    """
    if not 0 <= k <= 12:
        raise ValueError("reachable_endpoints enumerates 4^K endpoints: K must be 0..12")
    if k == 0:
        return np.array([finger.base_c])
    k1 = k // 2
    k2 = k - k1
    lengths = phalanx_lengths(finger, k)
    uh, vh = all_controls(k1)
    head = junctions_batch(finger, uh, vh)[:, -1]  # includes x_0
    m_head = vh.sum(axis=1)
    ut, vt = all_controls(k2)
    tail = np.sum(ut * lengths[k1:] * phalanx_directions(finger, vt), axis=1)  # from orientation 0
    rot = np.exp(-1j * finger.sign * finger.omega * m_head)
    return (head[:, None] + rot[:, None] * tail[None, :]).reshape(-1)


@dataclass(frozen=True)
class AsymptoticHull:
    """Convex hull of the asymptotic reachable set R_infinity (seed 000 Lemma 12, seed 001 Thm. 8).

    Attributes
    ----------
    vertices : np.ndarray
        Complex vertices, counter-clockwise, starting at the one of largest real part.
    controls : tuple
        For each vertex the maximising controls ``(u, v)`` over the truncation N.
    truncation : int
        N: phalanges beyond N are dropped.
    error_bound : float
        Upper bound on sum_{k > N} l_k: every vertex and support value is exact within it.
    edge_gap : float
        Largest excess of the support function over the polygon in the edge normals after
        refinement (0 up to rounding: no vertex is missing).
    """

    vertices: np.ndarray
    controls: tuple[tuple[tuple[int, ...], tuple[int, ...]], ...]
    truncation: int
    error_bound: float
    edge_gap: float


def _truncation(finger: Finger, rel: float) -> tuple[int, float]:
    """(N, bound on the tail sum_{k > N} l_k) with the bound below ``rel * scale``."""
    rho, scale = finger.rho, finger.scale
    if finger.lengths == "geometric":
        tail = lambda n: scale * rho ** (-n) / (rho - 1.0)  # noqa: E731
    elif finger.lengths == "fibonacci":
        phi = (1 + math.sqrt(5)) / 2
        if rho <= phi:
            raise ValueError(f"the fibonacci finger's asymptotic set is bounded only for rho > phi (got {rho})")
        # F_k <= phi^(k-1): sum_{k>N} F_k rho^-k <= phi^N rho^-(N+1) / (1 - phi/rho)
        tail = lambda n: scale * (phi / rho) ** n / rho / (1.0 - phi / rho)  # noqa: E731
    else:
        raise ValueError("the asymptotic set needs a length law ('geometric' or 'fibonacci')")
    n = 1
    while tail(n) >= rel * scale:
        n += 1
        if n > 100000:
            raise ValueError("rho too close to its lower limit: truncation beyond 100000 phalanges")
    return n, tail(n)


def _support_maximisers(finger: Finger, lengths: np.ndarray, theta: np.ndarray, period: int | None):
    """Exact DP over the orientation state m for the support function in directions ``theta``.

    Maximises ``sum_k u_k l_k cos(phi_{m_k} - theta)`` with ``phi_m = heading - s omega m``; the
    state is m (mod ``period`` when omega is a rational multiple of 2 pi). Returns the maximising
    (U, V) of shape (len(theta), N).
    """
    n = len(lengths)
    n_states = period if period is not None else n + 1
    m = np.arange(n_states)
    phi = finger.heading - finger.sign * finger.omega * m
    cosines = np.cos(phi[None, :] - theta[:, None])  # (D, S)
    gain = np.maximum(cosines, 0.0)  # u_k = 1 iff the phalanx points into the half-plane
    nxt = (m + 1) % n_states if period is not None else np.minimum(m + 1, n_states - 1)
    value = np.zeros((len(theta), n_states))
    choice = np.zeros((n, len(theta), n_states), dtype=bool)  # v_k given m_{k-1}
    for k in range(n - 1, -1, -1):
        stay = lengths[k] * gain + value  # v_k = 0: phalanx k has orientation m
        turn = lengths[k] * gain[:, nxt] + value[:, nxt]
        choice[k] = turn > stay
        value = np.where(choice[k], turn, stay)
    d = len(theta)
    state = np.zeros(d, dtype=np.int64)
    rows = np.arange(d)
    U = np.zeros((d, n), dtype=np.int8)
    V = np.zeros((d, n), dtype=np.int8)
    for k in range(n):
        vk = choice[k, rows, state]
        state = np.where(vk, nxt[state], state)
        V[:, k] = vk
        U[:, k] = cosines[rows, state] > 0
    return U, V


def asymptotic_hull(finger: Finger, directions: int = 720, rel_tail: float = 1e-15,
                    merge: float = 1e-9) -> AsymptoticHull:
    """Vertices of conv(R_infinity) of ``finger`` (its base, heading, curl, scale and law).

    Method: the support function ``h(theta) = max sum_k u_k l_k cos(angle_k - theta)`` is
    computed exactly (dynamic programming over the orientation count ``m``, mod q when
    ``omega = 2 pi p / q``) with the phalanges truncated at N, where the tail
    ``sum_{k>N} l_k < rel_tail * scale``. The maximiser in each of ``directions`` directions is
    a hull vertex; the hull of the maximisers is then refined: in the outer normal of each edge
    the support is recomputed and a maximiser beyond the edge is added, until none is
    (``edge_gap``). Vertices closer than ``merge * scale`` are merged.

    Checks: seed 000 Lemma 12 (omega = 2 pi/3, geometric: four vertices) and seed 001
    Section 4.1 (five vertices, fibonacci with ``scale = rho``) in ``tests/test_theory.py``.
    """
    n, bound = _truncation(finger, rel_tail)
    lengths = phalanx_lengths(finger, n)
    if not np.all(np.isfinite(lengths)):
        raise ValueError(f"rho = {finger.rho} needs {n} phalanges: the lengths overflow")
    period = orientation_period(finger.omega)
    # the DP stores one choice per (phalanx, direction, state): cap it near 2e8; the edge
    # refinement below recovers any vertex the coarser first sweep misses
    states = period if period is not None else n + 1
    directions = max(16, min(directions, int(2e8 // (n * states))))
    eps = merge * finger.scale
    x0 = finger.base_c

    def points(theta: np.ndarray):
        U, V = _support_maximisers(finger, lengths, theta, period)
        pts = x0 + np.sum(U * lengths * phalanx_directions(finger, V), axis=1)
        return pts, U, V

    theta = 2 * math.pi * (np.arange(directions) + 0.5) / directions + 1e-3
    pts, U, V = points(theta)
    pool_p = list(pts)
    pool_c = [(tuple(U[i]), tuple(V[i])) for i in range(len(pts))]

    def hull_of(pool_p, pool_c):
        # merge near-duplicates, keep the first controls seen
        keep_p: list[complex] = []
        keep_c: list = []
        for p, c in zip(pool_p, pool_c, strict=True):
            if all(abs(p - q) > eps for q in keep_p):
                keep_p.append(p)
                keep_c.append(c)
        arr = np.array(keep_p)
        if len(arr) < 3:
            return arr, keep_c
        hull = ConvexHull(np.column_stack([arr.real, arr.imag]))
        idx = list(hull.vertices)  # counter-clockwise in 2-D
        return arr[idx], [keep_c[i] for i in idx]

    verts, ctrl = hull_of(pool_p, pool_c)
    gap = 0.0
    for _ in range(50):
        if len(verts) < 3:
            break
        a, b = verts, np.roll(verts, -1)
        normal = (b - a) * -1j  # outward for a counter-clockwise polygon
        normal = normal / np.abs(normal)
        theta = np.angle(normal)
        new_p, new_u, new_v = points(theta)
        excess = ((np.conj(normal) * (new_p - a)).real)
        gap = float(max(excess.max(), 0.0))
        out = excess > eps
        if not out.any():
            break
        pool_p = list(verts) + list(new_p[out])
        pool_c = ctrl + [(tuple(new_u[i]), tuple(new_v[i])) for i in np.nonzero(out)[0]]
        verts, ctrl = hull_of(pool_p, pool_c)
    start = int(np.lexsort((verts.imag, -verts.real))[0]) if len(verts) else 0
    verts = np.roll(verts, -start)
    ctrl = ctrl[start:] + ctrl[:start]
    return AsymptoticHull(vertices=verts, controls=tuple(ctrl), truncation=n, error_bound=bound, edge_gap=gap)
