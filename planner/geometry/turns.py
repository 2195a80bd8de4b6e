"""A convex polygon under rotation (the free angle's geometry: planner.solve.free_angle): the
poses ``(c, turn)`` at which determined sets of contact equations hold exactly.

The polygon's vertices relative to its reference point at the given pose are ``w_j``; turned by
``theta`` about that point and moved there, vertex ``j`` is at ``c + e^{i theta} w_j``. A vertex
on the line through ``p`` of direction ``t``, the polygon on its ``nu`` side (``nu = +-i t``), is
``nu . (c + e^{i theta} w) = nu . p``: linear in ``c`` and in ``(cos theta, sin theta)``, as
``nu . c + a cos theta - b sin theta = h`` with ``a + i b = conj(nu) w`` and ``h = nu . p``.

* **three vertex contacts** (:func:`vertex_triple_poses`): the combination ``lambda`` with
  ``sum lambda_i nu_i = 0`` (``lambda_1 = nu_2 x nu_3`` and its turns) removes ``c``, leaving
  ``A cos theta + B sin theta = D``: at most two angles, each with its centre from two of the
  equations;
* **two vertices on antiparallel lines** ``d`` apart (:func:`width_turns`): the polygon's width
  across them is ``d``, ``n . e^{i theta} (w_k - w_l) = d``, the same closed form.

The contact rule's other conditions (the vertex is a support vertex of its line, its foot on the
segment, within ``tol``) are the verifier's (planner.geometry.shapes.PolygonSection.arrays),
applied here to the candidates so that only poses where the rule can hold are returned.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

#: rows per numpy call
ROWS = 256
#: a combination this small (relative to the lines' scale) leaves the angle free: a curve of
#: poses, not isolated ones (the caller proves nothing then)
DEGENERATE = 1e-12
#: ``|D| / rho`` this close to 1 is a double root (the equation's error there: ``rho`` times it)
TANGENT = 1e-12


def _cross(u, v):
    return (np.conj(u) * v).imag


def _dot(u, v):
    return (np.conj(u) * v).real


def cos_sin_roots(A, B, D) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The angles with ``A cos x + B sin x = D`` (arrays): ``atan2(B, A) +- acos(D / rho)``,
    ``rho = hypot(A, B)``, and where they exist (``|D| <= rho``, ``rho > 0``; within
    :data:`TANGENT`, a double root)."""
    rho = np.hypot(A, B)
    ok = (rho > 0) & (np.abs(D) <= rho * (1.0 + TANGENT))
    base = np.arctan2(B, A)
    x = np.clip(D / np.where(rho > 0, rho, 1.0), -1.0, 1.0)
    # a double root (the line tangent to the circle): acos is ill-conditioned there (an error of
    # sqrt(eps) in the angle), the root itself is not
    x = np.where(np.abs(x) >= 1.0 - TANGENT, np.sign(x), x)
    off = np.arccos(x)
    return base + off, base - off, ok


def wrap_pi(x):
    """Angles into ``(-pi, pi]``."""
    y = np.mod(np.asarray(x, dtype=float) + math.pi, 2 * math.pi) - math.pi
    return np.where(y <= -math.pi, y + 2 * math.pi, y)


def _support_ok(w: np.ndarray, rot: np.ndarray, nu: np.ndarray, j: np.ndarray, tol: float) -> np.ndarray:
    """Vertex ``j`` of the polygon turned by ``rot`` (unit complex) is within ``tol`` of its least
    ``nu . x`` (the contact rule's support set)."""
    d = _dot(nu[:, None], rot[:, None] * w[None, :])
    return d[np.arange(len(j)), j] <= d.min(axis=1) + tol


def vertex_triple_poses(w: np.ndarray, P: np.ndarray, T: np.ndarray, L: np.ndarray, tol: float,
                        keep=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Every pose at which three vertices of the polygon (``w``: relative to its reference point
    at the given pose) lie on the lines of three segments (rows of ``P``, ``T``, ``L``: start,
    unit direction, length, shape ``(M, 3)``), each on either side, the vertex a support vertex
    of its line and its foot on the segment within ``tol``; ``keep(c, turn)`` (optional) a mask
    of the poses to return (the caller's box and range). Returns ``(c, turn, row, degenerate)``:
    the reference points, the turns in ``(-pi, pi]``, the row of each, and how many (row, sides,
    vertices) left the angle free (a curve of poses: not enumerated)."""
    V = len(w)
    J = np.array(list(itertools.product(range(V), repeat=3)), dtype=np.int64)  # vertex triples
    out_c, out_t, out_r = [], [], []
    degenerate = 0
    scale = 1.0 + float(np.max(np.abs(w)))
    for start in range(0, len(P), ROWS):
        p, t, length = P[start:start + ROWS], T[start:start + ROWS], L[start:start + ROWS]
        m = len(p)
        for sides in itertools.product((1.0, -1.0), repeat=3):
            nu = np.stack([sides[i] * 1j * t[:, i] for i in range(3)], axis=1)  # (m, 3)
            lam = np.stack([_cross(nu[:, 1], nu[:, 2]), _cross(nu[:, 2], nu[:, 0]), _cross(nu[:, 0], nu[:, 1])],
                           axis=1)
            h = _dot(nu, p)  # (m, 3)
            ab = np.conj(nu)[:, None, :] * w[J][None, :, :]  # (m, V^3, 3)
            a, b = ab.real, ab.imag
            A = (lam[:, None, :] * a).sum(axis=2)
            B = -(lam[:, None, :] * b).sum(axis=2)
            D = np.broadcast_to((lam * h).sum(axis=1)[:, None], A.shape)
            flat = (np.hypot(A, B) <= DEGENERATE * scale) & (np.abs(D) <= DEGENERATE * scale)
            # one vertex on two segments of one line (collinear phalanges) is one equation, not
            # two: no determined subset, and no curve of it to enumerate
            same = np.zeros(A.shape, dtype=bool)
            for i, k in ((0, 1), (0, 2), (1, 2)):
                line = (np.abs(_cross(t[:, i], t[:, k])) <= DEGENERATE) & (
                    np.abs(_cross(t[:, i], p[:, k] - p[:, i])) <= DEGENERATE * scale)
                same |= line[:, None] & (J[:, i] == J[:, k])[None, :]
            # three parallel lines: the centre is free along them, the angle fixed by two of them
            # (a flush edge or a width: the caller's candidate angles), no curve either
            same |= (np.abs(lam).max(axis=1) <= DEGENERATE)[:, None]
            flat |= same
            degenerate += int((flat & ~same).sum())
            # the centre from the two equations whose normals are farthest from parallel
            k = np.argmax(np.abs(lam), axis=1)
            i1, i2 = (k + 1) % 3, (k + 2) % 3
            rows = np.arange(m)
            u, v = nu[rows, i1], nu[rows, i2]
            det = _cross(u, v)
            roots = cos_sin_roots(A, B, D)
            ok = roots[2] & ~flat & (np.abs(det)[:, None] > DEGENERATE)
            for theta in roots[:2]:
                rr, jj = np.nonzero(ok)
                if not len(rr):
                    continue
                th = theta[rr, jj]
                rot = np.exp(1j * th)
                r = h[rr] - (a[rr, jj] * np.cos(th)[:, None] - b[rr, jj] * np.sin(th)[:, None])  # (n, 3)
                r1, r2 = r[np.arange(len(rr)), i1[rr]], r[np.arange(len(rr)), i2[rr]]
                c = -1j * (r1 * v[rr] - r2 * u[rr]) / det[rr]
                turn = wrap_pi(th)
                good = np.ones(len(rr), dtype=bool) if keep is None else np.asarray(keep(c, turn), dtype=bool)
                for i in range(3):
                    x = c + rot * w[J[jj, i]]
                    nui = nu[rr, i]
                    good &= np.abs(_dot(nui, x) - h[rr, i]) <= tol  # the third equation too
                    f = _dot(t[rr, i], x - p[rr, i])
                    good &= (f >= -tol) & (f <= length[rr, i] + tol)
                sel = np.flatnonzero(good)
                for i in range(3):
                    if not len(sel):
                        break
                    sel = sel[_support_ok(w, rot[sel], nu[rr[sel], i], J[jj[sel], i], tol)]
                out_c.append(c[sel])
                out_t.append(turn[sel])
                out_r.append(rr[sel] + start)
    if not out_c:
        return np.zeros(0, dtype=complex), np.zeros(0), np.zeros(0, dtype=np.int64), degenerate
    return np.concatenate(out_c), np.concatenate(out_t), np.concatenate(out_r), degenerate


def width_turns(w: np.ndarray, normals: np.ndarray, gaps: np.ndarray, tol: float) -> np.ndarray:
    """The turns in ``(-pi, pi]`` at which the polygon's width across ``normals[m]`` (unit) is
    ``gaps[m]`` within ``tol``: two vertices ``k, l`` with ``n . e^{i theta} (w_k - w_l) = d``,
    kept where they are the width's extremes. Sorted, each once (within 1e-12)."""
    V = len(w)
    K, Lv = np.nonzero(~np.eye(V, dtype=bool))
    out = []
    for start in range(0, len(normals), ROWS):
        n, d = normals[start:start + ROWS], gaps[start:start + ROWS]
        ab = np.conj(n)[:, None] * (w[K] - w[Lv])[None, :]  # (m, pairs)
        x1, x2, ok = cos_sin_roots(ab.real, -ab.imag, np.broadcast_to(d[:, None], ab.shape))
        for th in (x1, x2):
            rr, kk = np.nonzero(ok)
            rot = np.exp(1j * th[rr, kk])
            proj = _dot(n[rr][:, None], rot[:, None] * w[None, :])
            width = proj.max(axis=1) - proj.min(axis=1)
            out.append(th[rr, kk][np.abs(width - d[rr]) <= tol])
    if not out:
        return np.zeros(0)
    turns = np.sort(wrap_pi(np.concatenate(out)))
    if not len(turns):
        return turns
    return turns[np.concatenate([[True], np.diff(turns) > 1e-12])]


def single_contact_turns(w: np.ndarray, centre: complex, P: np.ndarray, T: np.ndarray, tol: float) -> np.ndarray:
    """The turns in ``(-pi, pi]`` at which a vertex of the polygon with its reference point at
    ``centre`` lies on the line of a segment (starts ``P``, unit directions ``T``), on either
    side, as a support vertex of it: ``a cos theta - b sin theta = nu . p - nu . centre``. Sorted,
    each once (within 1e-12)."""
    out = []
    for side in (1.0, -1.0):
        nu = side * 1j * np.asarray(T, dtype=complex)
        ab = np.conj(nu)[:, None] * w[None, :]  # (m, V)
        rhs = _dot(nu, np.asarray(P, dtype=complex) - centre)
        x1, x2, ok = cos_sin_roots(ab.real, -ab.imag, np.broadcast_to(rhs[:, None], ab.shape))
        for th in (x1, x2):
            rr, jj = np.nonzero(ok)
            rot = np.exp(1j * th[rr, jj])
            j_ok = _support_ok(w, rot, nu[rr], jj, tol)
            out.append(th[rr, jj][j_ok])
    turns = np.sort(wrap_pi(np.concatenate(out))) if out else np.zeros(0)
    if not len(turns):
        return turns
    return turns[np.concatenate([[True], np.diff(turns) > 1e-12])]
