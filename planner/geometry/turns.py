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
#: (row, vertex triple) cells per numpy call: 256 rows of a square, fewer of a polygon with more
#: vertices (the deadline is looked at between calls)
CELLS = 256 * 4 ** 3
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


def _feet_ok(w: np.ndarray, rot: np.ndarray, c: np.ndarray, nu: np.ndarray, t: np.ndarray, p: np.ndarray,
             length: np.ndarray, tol: float) -> np.ndarray:
    """The contact rule's feet: the support set (the vertices within ``tol`` of the least
    ``nu . x``) of the polygon turned by ``rot`` at ``c`` projects on the segment from ``p``
    (direction ``t``, ``length``) within ``tol``."""
    x = c[:, None] + rot[:, None] * w[None, :]
    d = _dot(nu[:, None], x)
    near = d <= d.min(axis=1, keepdims=True) + tol
    f = _dot(t[:, None], x - p[:, None])
    lo = np.where(near, f, np.inf).min(axis=1)
    hi = np.where(near, f, -np.inf).max(axis=1)
    return (hi >= -tol) & (lo <= length + tol)


def _cone_candidates(w: np.ndarray, nu: np.ndarray, spread: float, tol: float) -> np.ndarray:
    """Per direction ``nu`` (any shape) and vertex ``j`` (last axis): whether ``j`` can be a support
    vertex of ``nu`` (within ``tol``) with the polygon turned by at most ``spread`` either way:
    ``-nu`` within the vertex's cone of outward normals widened by ``spread`` and by the angle
    ``asin(tol / e)`` that the tolerance allows past an edge of length ``e`` (a superset)."""
    V = len(w)
    e = np.roll(w, -1) - w  # edge j from vertex j to j + 1 (counter-clockwise)
    o = -1j * e / np.abs(e)
    lo = np.angle(np.roll(o, 1))  # the previous edge's outward normal
    width = np.mod(np.angle(o) - lo, 2 * math.pi)
    # past its cone by delta, the vertex is e sin(delta) above its neighbour across an edge of
    # length e: within tol while sin(delta) <= tol / e
    ratio = tol / float(np.min(np.abs(e)))
    slack = spread + (math.pi if ratio >= 1.0 else math.asin(ratio) * (1.0 + 1e-9) + 1e-12)
    if np.all(width + 2 * slack >= 2 * math.pi):
        return np.ones((*np.shape(nu), V), dtype=bool)
    off = np.mod(np.angle(-np.asarray(nu))[..., None] - lo + slack, 2 * math.pi)
    return off <= width + 2 * slack


def vertex_triple_poses(w: np.ndarray, P: np.ndarray, T: np.ndarray, L: np.ndarray, tol: float,
                        keep=None, spread: float = math.pi, expired=None,
                        max_rows: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Every pose at which three vertices of the polygon (``w``: relative to its reference point
    at the given pose, counter-clockwise) lie on the lines of three segments (rows of ``P``,
    ``T``, ``L``: start, unit direction, length, shape ``(M, 3)``), each on either side, the
    vertex a support vertex of its line and its foot on the segment within ``tol``, the turn
    within ``spread`` of 0; ``keep(c, turn)`` (optional) a mask of the poses to return (the
    caller's box and range); ``expired()`` (optional) True stops it between chunks of rows.
    Returns ``(c, turn, row, degenerate)``: the reference points, the turns in ``(-pi, pi]``, the
    row of each, and how many (row, sides, vertices) left the angle free (a curve of poses: not
    enumerated), -1 when ``expired`` (or ``max_rows``, the most rows solved) stopped it (what was
    found is returned, but not all)."""
    V = len(w)
    J = np.array(list(itertools.product(range(V), repeat=3)), dtype=np.int64)  # vertex triples
    out_c, out_t, out_r = [], [], []
    degenerate = 0
    scale = 1.0 + float(np.max(np.abs(w)))
    rows = max(1, CELLS // len(J))
    for start in range(0, len(P), rows):
        if (expired is not None and expired()) or (max_rows is not None and min(start + rows, len(P)) > max_rows):
            degenerate = -1
            break
        p, t, length = P[start:start + rows], T[start:start + rows], L[start:start + rows]
        # collinear lines (an equation twice, when the vertex is the same)
        line = {(i, k): (np.abs(_cross(t[:, i], t[:, k])) <= DEGENERATE)
                & (np.abs(_cross(t[:, i], p[:, k] - p[:, i])) <= DEGENERATE * scale)
                for i, k in ((0, 1), (0, 2), (1, 2))}
        for sides in itertools.product((1.0, -1.0), repeat=3):
            nu = np.stack([sides[i] * 1j * t[:, i] for i in range(3)], axis=1)  # (m, 3)
            lam = np.stack([_cross(nu[:, 1], nu[:, 2]), _cross(nu[:, 2], nu[:, 0]), _cross(nu[:, 0], nu[:, 1])],
                           axis=1)
            cand = _cone_candidates(w, nu, spread, tol)  # (m, 3, V)
            valid = cand[:, 0, J[:, 0]] & cand[:, 1, J[:, 1]] & cand[:, 2, J[:, 2]]
            # three parallel lines: the centre is free along them, the angle fixed by two of them
            # (a flush edge or a width: the caller's candidate angles), no curve either
            valid &= (np.abs(lam).max(axis=1) > DEGENERATE)[:, None]
            rr, jj = np.nonzero(valid)
            if not len(rr):
                continue
            h = _dot(nu, p)  # (m, 3)
            ab = np.conj(nu[rr]) * w[J[jj]]  # (n, 3)
            a, b = ab.real, ab.imag
            A = (lam[rr] * a).sum(axis=1)
            B = -(lam[rr] * b).sum(axis=1)
            D = (lam[rr] * h[rr]).sum(axis=1)
            flat = (np.hypot(A, B) <= DEGENERATE * scale) & (np.abs(D) <= DEGENERATE * scale)
            # one vertex on two segments of one line (collinear phalanges) is one equation, not
            # two: no determined subset, and no curve of it to enumerate
            same = np.zeros(len(rr), dtype=bool)
            for (i, k), on in line.items():
                same |= on[rr] & (J[jj, i] == J[jj, k])
            degenerate += int((flat & ~same).sum())
            # the centre from the two equations whose normals are farthest from parallel
            k = np.argmax(np.abs(lam), axis=1)[rr]
            i1, i2 = (k + 1) % 3, (k + 2) % 3
            u, v = nu[rr, i1], nu[rr, i2]
            det = _cross(u, v)
            x1, x2, ok = cos_sin_roots(A, B, D)
            ok &= ~flat & ~same & (np.abs(det) > DEGENERATE)
            for theta in (x1, x2):
                sel = np.flatnonzero(ok)
                if not len(sel):
                    continue
                th = theta[sel]
                rot = np.exp(1j * th)
                r = h[rr[sel]] - (a[sel] * np.cos(th)[:, None] - b[sel] * np.sin(th)[:, None])  # (n, 3)
                r1, r2 = r[np.arange(len(sel)), i1[sel]], r[np.arange(len(sel)), i2[sel]]
                c = -1j * (r1 * v[sel] - r2 * u[sel]) / det[sel]
                turn = wrap_pi(th)
                good = np.abs(turn) <= spread + 1e-12
                if keep is not None:
                    good &= np.asarray(keep(c, turn), dtype=bool)
                for i in range(3):
                    x = c + rot * w[J[jj[sel], i]]
                    row = rr[sel]
                    good &= np.abs(_dot(nu[row, i], x) - h[row, i]) <= tol  # the third equation too
                idx = np.flatnonzero(good)
                for i in range(3):
                    if not len(idx):
                        break
                    row, rot_i = rr[sel[idx]], rot[idx]
                    idx = idx[_support_ok(w, rot_i, nu[row, i], J[jj[sel[idx]], i], tol)
                              & _feet_ok(w, rot_i, c[idx], nu[row, i], t[row, i], p[row, i], length[row, i], tol)]
                out_c.append(c[idx])
                out_t.append(turn[idx])
                out_r.append(rr[sel[idx]] + start)
    return poses_found(out_c, out_t, out_r, degenerate)


def poses_found(out_c: list, out_t: list, out_r: list, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The chunks of poses a triple solver found, as ``(c, turn, row, count)`` arrays."""
    if not out_c:
        return np.zeros(0, dtype=complex), np.zeros(0), np.zeros(0, dtype=np.int64), count
    return np.concatenate(out_c), np.concatenate(out_t), np.concatenate(out_r), count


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
