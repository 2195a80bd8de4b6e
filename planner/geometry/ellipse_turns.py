"""An ellipse under rotation (the free angle's geometry for an ellipse: planner.solve.free_angle):
the poses ``(c, turn)`` at which determined sets of contact equations hold exactly.

The ellipse has semi-axes ``A`` (along its angle ``phi``) and ``B``; turned by ``theta`` about its
centre ``c``, its least ``nu . x`` is ``nu . c - s_theta(nu)`` with the support function

    ``s_theta(nu)^2 = A^2 (nu . u)^2 + B^2 (nu . v)^2 = A0 + A1 cos 2 psi``,

``u, v`` its axes at ``phi + theta``, ``psi = arg(nu) - phi - theta``, ``A0 = (A^2 + B^2) / 2``,
``A1 = (A^2 - B^2) / 2`` (planner.geometry.shapes.EllipseSection._support). The line through
``p`` with unit normal ``nu`` on the ellipse's side touches it when ``nu . (c - p) = s_theta(nu)``:
linear in ``c``, not in ``theta``.

* **two antiparallel lines** ``d`` apart (:func:`width_turns`): ``2 s_theta(nu) = d``, so
  ``cos 2 psi = (d^2 / 4 - A0) / A1``: closed form, at most two turns per period ``pi``;
* **one line, the centre fixed** (:func:`single_contact_turns`): ``s_theta(nu) = nu . (c - p)``,
  the same closed form;
* **three lines** (:func:`ellipse_triple_poses`): the combination ``lambda`` with ``sum lambda_i
  nu_i = 0`` (``lambda_1 = nu_2 x nu_3`` and its turns) removes ``c``, leaving
  ``G(theta) = sum lambda_i (s_theta(nu_i) + nu_i . p_i) = 0``, of period ``pi``, without a closed
  form: its roots by the certified isolation :func:`isolate_roots`, with the bounds
  ``|s'| <= |A - B|``, ``|s''| <= |A^2 - B^2| / min(A, B)`` and ``|s'''| <= |A - B| (1 + 3
  max^2 / min^2)`` (docs/proofs.md, free angle of an ellipse), the centre then from two of the
  equations. ``G'`` is the moment of the balanced forces ``lambda_i nu_i``, so a frictionless
  grasp on three contacts is a double root of ``G``: the isolation resolves those too.

The contact rule's other conditions (the support point's foot on the segment, the third
equation, within ``tol``) are the verifier's (planner.geometry.shapes.EllipseSection.arrays),
applied to the candidates so that only poses where the rule can hold are returned.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np

from .plane import _cross, _dot
from .turns import poses_found

#: systems per numpy call of the root isolation (the deadline is looked at between calls)
SYSTEMS = 4096
#: the first cells of a system's turn range (each then halved until certified)
FIRST_CELLS = 16
#: a cell this narrow that is neither excluded nor certified monotone is a possible double root
#: (a tangency, or two roots closer than this): no proof
MIN_HALF_WIDTH = 1e-9
#: a system with more live cells than this at once is flat (G nearly 0 over a range): no proof
MAX_CELLS = 256
#: bisection steps of a certified simple root (to the last bit of a cell of width pi / 16)
BISECTIONS = 60
#: a combination this small (relative to one) leaves the angle free (three parallel lines)
DEGENERATE = 1e-12
#: lines this close to parallel (|sin|) are a pair of the width angles (planner.solve.free_chains.PARALLEL_SIN)
PARALLEL = 1e-9
#: float noise of one evaluation of G, relative to the sum of its terms' sizes
ROUNDING = 64 * np.finfo(float).eps


def wrap_half(x):
    """Angles into ``(-pi / 2, pi / 2]`` (an ellipse looks the same turned by ``pi``)."""
    y = np.mod(np.asarray(x, dtype=float) + 0.5 * math.pi, math.pi) - 0.5 * math.pi
    return np.where(y <= -0.5 * math.pi, y + math.pi, y)


def _dedupe(turns: np.ndarray) -> np.ndarray:
    turns = np.sort(wrap_half(turns))
    if not len(turns):
        return turns
    return turns[np.concatenate([[True], np.diff(turns) > 1e-12])]


def _coefficients(A: float, B: float) -> tuple[float, float]:
    return 0.5 * (A * A + B * B), 0.5 * (A * A - B * B)


def _support_turns(A: float, B: float, phi: float, nu: np.ndarray, value: np.ndarray, tol: float) -> np.ndarray:
    """The turns at which ``s_theta(nu) = value`` (arrays), kept where ``value`` lies within
    ``tol`` of the support function's range ``[min(A, B), max(A, B)]`` (clipped to it there)."""
    _A0, A1 = _coefficients(A, B)
    lo, hi = min(A, B), max(A, B)
    ok = (value >= lo - tol) & (value <= hi + tol)
    v = np.clip(value[ok], lo, hi)
    # cos 2 psi = k = (v^2 - A0) / A1, 2 psi = 2 atan2(sqrt(1 - k), sqrt(1 + k)) with 1 + k =
    # (v^2 - B^2) / A1 and 1 - k = (A^2 - v^2) / A1 as products (exact at a double root, where
    # acos would lose half the digits)
    half = np.arctan2(np.sqrt(np.maximum(0.0, (A - v) * (A + v) / A1)),
                      np.sqrt(np.maximum(0.0, (v - B) * (v + B) / A1)))
    base = np.angle(nu[ok]) - phi
    return _dedupe(np.concatenate([base - half, base + half]))


def width_turns(A: float, B: float, phi: float, normals: np.ndarray, gaps: np.ndarray, tol: float) -> np.ndarray:
    """The turns in ``(-pi / 2, pi / 2]`` at which the ellipse's width across ``normals[m]``
    (unit) is ``gaps[m]`` within ``tol``: ``2 s_theta(n) = d``. Sorted, each once (within 1e-12)."""
    normals, gaps = np.asarray(normals, dtype=complex), np.asarray(gaps, dtype=float)
    return _support_turns(A, B, phi, normals, 0.5 * gaps, 0.5 * tol)


def single_contact_turns(A: float, B: float, phi: float, centre: complex, P: np.ndarray, T: np.ndarray,
                         tol: float) -> np.ndarray:
    """The turns in ``(-pi / 2, pi / 2]`` at which the ellipse with its centre at ``centre``
    touches the line of a segment (starts ``P``, unit directions ``T``) on either side:
    ``s_theta(nu) = nu . (centre - p)``. Sorted, each once (within 1e-12)."""
    P, T = np.asarray(P, dtype=complex), np.asarray(T, dtype=complex)
    nu = np.concatenate([1j * T, -1j * T])
    value = _dot(nu, centre - np.concatenate([P, P]))
    return _support_turns(A, B, phi, nu, value, tol)


def _bisect(f: Callable, k: np.ndarray, a: np.ndarray, b: np.ndarray, which: int) -> np.ndarray:
    """Where component ``which`` of ``f(k, x)`` changes sign in ``[a, b]`` (it does at the
    ends), to the last bit."""
    fa = f(k, a)[which]
    for _ in range(BISECTIONS):
        mid = 0.5 * (a + b)
        fm = f(k, mid)[which]
        left = np.sign(fm) * np.sign(fa) <= 0  # the sign change in [a, mid]
        a, b, fa = np.where(left, a, mid), np.where(left, mid, b), np.where(left, fa, fm)
    return 0.5 * (a + b)


def _monotone_roots(f: Callable, k: np.ndarray, a: np.ndarray, b: np.ndarray,
                    noise: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The root of ``G_k`` in each ``[a, b]`` where it is monotone: where the computed signs at
    the ends differ (bisected), or at an end within the noise of 0."""
    ga, gb = f(k, a)[0], f(k, b)[0]
    change = np.sign(ga) * np.sign(gb) < 0
    end = ~change & ((np.abs(ga) <= noise[k]) | (np.abs(gb) <= noise[k]))
    x = _bisect(f, k[change], a[change], b[change], 0)
    x_end = np.where(np.abs(ga[end]) <= np.abs(gb[end]), a[end], b[end])
    return np.concatenate([k[change], k[end]]), np.concatenate([x, x_end])


def isolate_roots(f: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]],
                  systems: int, lo: float, hi: float, lip1, lip2, lip3, noise, near=None,
                  first: int = FIRST_CELLS, min_half: float = MIN_HALF_WIDTH,
                  max_cells: int = MAX_CELLS) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every root in ``[lo, hi]`` of each of ``systems`` smooth functions ``G_k``, certified:
    ``f(k, x)`` gives ``(G_k(x), G_k'(x), G_k''(x))`` (arrays), ``lip1[k]``, ``lip2[k]``,
    ``lip3[k]`` bound ``|G_k'|``, ``|G_k''|``, ``|G_k'''|`` on the range and ``noise[k]`` the
    rounding error of one evaluation (of each of the three); ``near[k]`` (default the noise):
    a critical point where ``|G|`` is at most this counts as a (double) root.

    Each system's range is cut into ``first`` cells and each cell ``[m - r, m + r]`` is
    * **excluded** when ``|G(m)|`` exceeds ``min(lip1 r, |G'| r + lip2 r^2 / 2, |G'| r + |G''|
      r^2 / 2 + lip3 r^3 / 6) + noise`` (Taylor: no root in it);
    * **monotone** when ``|G'(m)| > lip2 r + noise``: at most one root, which exists when the
      computed signs at its ends differ (or one end is within the noise of 0), bisected to the
      last bit;
    * **convex or concave** when ``|G''(m)| > lip3 r + noise``: ``G'`` is monotone, so ``G`` has
      at most one critical point there (bisected on ``G'``) and is monotone on either side of
      it: its roots are those of the two sides, and the critical point itself when ``|G|``
      there is at most ``near`` (a double root: a tangency);
    * else halved. A cell narrower than ``min_half`` that is none of these (a root of
      multiplicity three or more, or roots closer than that), and every cell of a system with
      more than ``max_cells`` live cells (``G`` flat over a range), is *unresolved*.

    Returns ``(root_system, root, unresolved_system, unresolved_mid)``: the certified roots (a
    root at a cell's end may come twice) and the midpoints of the unresolved cells (every root
    not among the certified ones lies in one of them)."""
    lip1, lip2, lip3, noise = (np.broadcast_to(np.asarray(x, dtype=float), (systems,))
                               for x in (lip1, lip2, lip3, noise))
    near = noise if near is None else np.broadcast_to(np.asarray(near, dtype=float), (systems,))
    edges = np.linspace(lo, hi, first + 1)
    sys = np.repeat(np.arange(systems), first)
    a = np.tile(edges[:-1], systems)
    b = np.tile(edges[1:], systems)
    roots_s, roots_x, bad_s, bad_x = [], [], [], []
    while len(sys):
        m, r = 0.5 * (a + b), 0.5 * (b - a)
        g, dg, ddg = f(sys, m)
        ag, adg, addg = np.abs(g), np.abs(dg), np.abs(ddg)
        bound = np.minimum(np.minimum(lip1[sys] * r, adg * r + 0.5 * lip2[sys] * r * r),
                           adg * r + 0.5 * addg * r * r + lip3[sys] * r ** 3 / 6.0)
        excluded = ag > bound + noise[sys]
        mono = ~excluded & (adg > lip2[sys] * r + noise[sys])
        bent = ~excluded & ~mono & (addg > lip3[sys] * r + noise[sys])
        if mono.any():
            ks, xs = _monotone_roots(f, sys[mono], a[mono], b[mono], noise)
            roots_s.append(ks)
            roots_x.append(xs)
        if bent.any():
            s_b, a_b, b_b = sys[bent], a[bent], b[bent]
            da, db = f(s_b, a_b)[1], f(s_b, b_b)[1]
            crit = np.sign(da) * np.sign(db) < 0
            ks, xs = _monotone_roots(f, s_b[~crit], a_b[~crit], b_b[~crit], noise)  # no critical point
            roots_s.append(ks)
            roots_x.append(xs)
            s_c, a_c, b_c = s_b[crit], a_b[crit], b_b[crit]
            x_c = _bisect(f, s_c, a_c, b_c, 1)
            for lo_c, hi_c in ((a_c, x_c), (x_c, b_c)):
                ks, xs = _monotone_roots(f, s_c, lo_c, hi_c, noise)
                roots_s.append(ks)
                roots_x.append(xs)
            double = np.abs(f(s_c, x_c)[0]) <= near[s_c]
            roots_s.append(s_c[double])
            roots_x.append(x_c[double])
        live = ~excluded & ~mono & ~bent
        sys, a, b, m, r = sys[live], a[live], b[live], m[live], r[live]
        if not len(sys):
            break
        count = np.bincount(sys, minlength=systems)
        tiny = (r < min_half) | (count[sys] > max_cells)
        if tiny.any():
            bad_s.append(sys[tiny])
            bad_x.append(m[tiny])
            sys, a, b, m = sys[~tiny], a[~tiny], b[~tiny], m[~tiny]
        sys = np.repeat(sys, 2)
        a, b = np.stack([a, m], axis=1).ravel(), np.stack([m, b], axis=1).ravel()
    empty_i, empty_f = np.zeros(0, dtype=np.int64), np.zeros(0)
    return (np.concatenate(roots_s) if roots_s else empty_i, np.concatenate(roots_x) if roots_x else empty_f,
            np.concatenate(bad_s) if bad_s else empty_i, np.concatenate(bad_x) if bad_x else empty_f)


def ellipse_triple_poses(A: float, B: float, phi: float, P: np.ndarray, T: np.ndarray, L: np.ndarray, tol: float,
                         keep=None, spread: float = math.pi, expired=None, max_rows: int | None = None,
                         box: tuple[complex, complex] | None = None
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Every pose at which the ellipse touches the lines of three segments (rows of ``P``, ``T``,
    ``L``: start, unit direction, length, shape ``(M, 3)``), each on either side, the support
    point's foot on the segment and the third equation within ``tol``, the turn within
    ``spread`` of 0 (``spread >= pi / 2``: every turn); ``box`` (optional, the corners of the
    centres' box) drops the sides at which no centre of it lies between ``min(A, B) - tol`` and
    ``max(A, B) + tol`` from the line (the support function's range); ``keep(c, turn)``
    (optional) a mask of the poses to return; ``expired()`` (optional) True stops it between
    chunks of rows. Triples with two parallel lines (``|sin| <= PARALLEL``) are left out: on a
    strictly convex section two parallel contacts are one line (one equation) or face each
    other across its width (a width angle, :func:`width_turns`, the caller's).

    Returns ``(c, turn, row, unresolved)`` as planner.geometry.turns.vertex_triple_poses does:
    ``unresolved`` counts the (row, sides) whose root isolation left a cell unresolved (a
    possible double root: not every pose is known; its cells' midpoints are returned too), -1
    when ``expired`` or ``max_rows`` stopped it."""
    A0, A1 = _coefficients(A, B)
    lo_s, hi_s = min(A, B), max(A, B)
    half = min(spread, 0.5 * math.pi)
    whole = spread >= 0.5 * math.pi
    ab2 = A * A * B * B
    # |s'| <= |A - B|, |s''| <= |A^2 - B^2| / min(A, B), |s'''| <= |A - B| (1 + 3 max^2 / min^2)
    # (docs/proofs.md, free angle of an ellipse)
    lip_s1, lip_s2 = abs(A - B), abs(A * A - B * B) / lo_s
    lip_s3 = abs(A - B) * (1.0 + 3.0 * (hi_s / lo_s) ** 2)
    out_c, out_t, out_r = [], [], []
    unresolved = 0
    rows = max(1, SYSTEMS // 8)
    for start in range(0, len(P), rows):
        if (expired is not None and expired()) or (max_rows is not None and start + rows > max_rows):
            unresolved = -1
            break
        p, t, length = P[start:start + rows], T[start:start + rows], L[start:start + rows]
        par = np.zeros(len(p), dtype=bool)
        for i, k in ((0, 1), (0, 2), (1, 2)):
            par |= np.abs(_cross(t[:, i], t[:, k])) <= PARALLEL
        rr_l, nu_l = [], []
        for sides in itertools.product((1.0, -1.0), repeat=3):
            nu = np.stack([sides[i] * 1j * t[:, i] for i in range(3)], axis=1)  # (m, 3)
            ok = ~par
            if box is not None:
                for i in range(3):  # nu . (c - p) over the box's corners against [lo_s, hi_s]
                    corners = np.stack([_dot(nu[:, i], complex(x, y) - p[:, i])
                                        for x in (box[0].real, box[1].real) for y in (box[0].imag, box[1].imag)])
                    ok &= (corners.max(axis=0) >= lo_s - 2 * tol) & (corners.min(axis=0) <= hi_s + 2 * tol)
            sel = np.flatnonzero(ok)
            rr_l.append(sel)
            nu_l.append(nu[sel])
        rr = np.concatenate(rr_l)
        if not len(rr):
            continue
        nu = np.concatenate(nu_l)
        pr = p[rr]
        lam = np.stack([_cross(nu[:, 1], nu[:, 2]), _cross(nu[:, 2], nu[:, 0]), _cross(nu[:, 0], nu[:, 1])], axis=1)
        hp = _dot(nu, pr)  # nu_i . p_i
        alpha = np.angle(nu) - phi
        K = (lam * hp).sum(axis=1)
        size = np.abs(lam).sum(axis=1)

        def f(k: np.ndarray, x: np.ndarray, lam=lam, alpha=alpha, K=K) -> tuple[np.ndarray, ...]:
            two = 2.0 * (alpha[k] - x[:, None])
            s = np.sqrt(np.maximum(A0 + A1 * np.cos(two), lo_s * lo_s))
            # s' = A1 sin 2 psi / s; s'' = h'' = rho - h with the radius of curvature A^2 B^2 / s^3
            return ((lam[k] * s).sum(axis=1) + K[k], (lam[k] * (A1 * np.sin(two) / s)).sum(axis=1),
                    (lam[k] * (ab2 / (s * s * s) - s)).sum(axis=1))

        noise = ROUNDING * (size * (hi_s + ab2 / lo_s ** 3) + (np.abs(lam * hp)).sum(axis=1) + np.abs(K))
        lo_t, hi_t = (-0.5 * math.pi, 0.5 * math.pi) if whole else (-half, half)
        # a critical point of G within tol of 0 is a (double) root: the equations hold within tol
        near = np.maximum(noise, tol * np.abs(lam).max(axis=1))
        ks, xs, bs, bx = isolate_roots(f, len(rr), lo_t, hi_t, size * lip_s1, size * lip_s2, size * lip_s3, noise,
                                       near)
        unresolved += len(np.unique(bs))
        k = np.concatenate([ks, bs])
        th = np.concatenate([xs, bx])
        if not len(k):
            continue
        # the centre from the two equations whose normals are farthest from parallel
        j = np.argmax(np.abs(lam[k]), axis=1)
        i1, i2 = (j + 1) % 3, (j + 2) % 3
        n_ = np.arange(len(k))
        u, v = nu[k, i1], nu[k, i2]
        det = _cross(u, v)
        two = 2.0 * (alpha[k] - th[:, None])
        s = np.sqrt(np.maximum(A0 + A1 * np.cos(two), lo_s * lo_s))
        r = s + hp[k]  # nu_i . c = s_i + nu_i . p_i
        c = -1j * (r[n_, i1] * v - r[n_, i2] * u) / det
        turn = wrap_half(th)
        good = np.abs(det) > DEGENERATE
        if not whole:
            good &= np.abs(turn) <= half + 1e-12
        if keep is not None:
            good &= np.asarray(keep(c, turn), dtype=bool)
        rot = np.exp(1j * (phi + th))
        for i in range(3):
            nui = nu[k, i]
            good &= np.abs(_dot(nui, c) - r[:, i]) <= tol  # the third equation too
            nl = nui * np.conj(rot)
            xs_ = c - (A * A * nl.real + 1j * B * B * nl.imag) / s[:, i] * rot  # the support point
            ti = t[rr[k], i]
            foot = _dot(ti, xs_ - p[rr[k], i])
            good &= (foot >= -tol) & (foot <= length[rr[k], i] + tol)
        idx = np.flatnonzero(good)
        out_c.append(c[idx])
        out_t.append(turn[idx])
        out_r.append(rr[k[idx]] + start)
    return poses_found(out_c, out_t, out_r, unresolved)
