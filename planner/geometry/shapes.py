"""Convex sections beyond the disc: convex polygons and ellipses (docs/contract.md, convex objects).

A section is the object as the rules see it in one plane. It is a small set of functions that
every caller uses (the verifier, the searches, the brute force, the renderer):

* ``depth(a, b)``: how far segments enter the section (the largest distance from a point of the
  segment to the outside; 0 when it does not enter), and ``penetrates`` (depth above ``tol``);
* ``arrays(a, b, tol)``: the contact rule over arrays of segments: whether each is a contact, its
  normal (the unit direction of the force on the object), the two ends of its contact interval
  (equal for a point contact) and whether it is a line contact;
* ``contacts(a, b, tol)``: the same rule per segment, as :class:`Touch` records with the reason
  a segment is no contact (the verifier's report);
* ``distance_lower(p)``: a lower bound of the distance from points to the section (the reach
  prunes), ``boundary_point(n)`` (where a contact with normal ``n`` touches) and the reference
  point ``center`` and size ``size`` (``R = max |x - C|``).

The contact rule for an extended phalanx ``S = [a, b]`` with unit normal ``nu`` (either side):
``h = min over x in O of nu . (x - a)``, the support set ``sigma`` the points of ``O`` where that
minimum is reached (for a polygon every vertex within ``tol`` of it); ``S`` is a contact on side
``nu`` when ``|h| <= tol``, ``depth(S) <= tol`` and the projection of ``sigma`` onto the line comes
within ``tol`` of ``S``. One support point: a point contact at its projection. Several (a polygon
edge flush with the phalanx): a line contact, two point contacts at the ends of the projection
of ``sigma`` clipped to ``S``. The side chosen is the one with the smaller ``|h|`` (both sides
can only be within ``tol`` when the object is thinner than ``2 tol``, which the schema rejects).
The arguments (why each formula is exact) are in docs/proofs.md, convex objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .plane import _cross, _dot, modulus, point_segment_distance

#: golden-section steps of the ellipse's general depth (the concave distance along a chord) and
#: bisection steps of the distance from a point to an ellipse: both reach double precision
GOLDEN_STEPS = 70
BISECTION_STEPS = 120
NEWTON_STEPS = 8


@dataclass(frozen=True)
class Touch:
    """The contact rule's verdict on one segment."""

    contact: bool
    normal: complex | None  # unit direction of the force on the object (None: no contact)
    points: tuple[complex, ...]  # the contact point, or a line contact's two ends (p1 nearer a)
    depth: float  # how far the segment enters the section
    clearance: float  # dist(S, O) when they are disjoint, else -depth
    penetrating: bool  # the no-penetration rule is broken (depth above tol)
    miss: tuple[str, float] = ("", 0.0)  # why no contact: ("not_tangent", |h| or gap) / ("foot_outside", beyond)

    @property
    def line(self) -> bool:
        return len(self.points) == 2


def _as_arrays(a, b) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    a = np.asarray(a, dtype=complex)
    b = np.asarray(b, dtype=complex)
    a, b = np.broadcast_arrays(a, b)
    return a.ravel(), b.ravel(), a.shape


def _touches(section, a, b, tol: float) -> list[Touch]:
    """:meth:`contacts` of a polygon or an ellipse, read off its array rule (one rule)."""
    a1, b1, _shape = _as_arrays(a, b)
    if a1.size == 0:
        return []
    ok, normal, p1, p2, line, depth, miss_kind, miss_amount = section.arrays(a1, b1, tol, full=True)
    clear = section.clearance(a1, b1, depth)
    out = []
    for i in range(a1.size):
        pts = (complex(p1[i]), complex(p2[i])) if line[i] else (complex(p1[i]),)
        out.append(Touch(bool(ok[i]), complex(normal[i]) if ok[i] else None, pts if ok[i] else (),
                         float(depth[i]), float(clear[i]), bool(depth[i] > tol),
                         ("", 0.0) if ok[i] else (str(miss_kind[i]), float(miss_amount[i]))))
    return out


class PolygonSection:
    """A convex polygon, vertices counter-clockwise (complex), as the contact rules see it."""

    round = False
    kind = "polygon"

    def __init__(self, vertices) -> None:
        v = np.asarray(vertices, dtype=complex).ravel()
        self.vertices = v
        w = np.roll(v, -1)
        e = w - v
        self.edge_length = modulus(e)
        self.outward = -1j * e / self.edge_length  # edges turned by -90 degrees: outward for CCW
        self.offset = _dot(self.outward, v)  # n_i . x <= offset_i inside
        self.center = polygon_centroid(v)
        self.size = float(np.max(modulus(v - self.center)))
        # the smallest width (the schema requires it above 2 tol)
        self.width = float(np.min(np.max(self.offset[:, None] - _dot(self.outward[:, None], v[None, :]), axis=1)))

    # -- depth ------------------------------------------------------------------------------

    def _inner(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``max over t in [0, 1] of min_i (offset_i - n_i . x(t))``, x(t) = a + t (b - a): the
        1-D LP whose positive part is the depth (negative: the segment misses the polygon).

        By Helly's theorem in one dimension, the intervals ``{t : g_i(t) >= z}`` and ``[0, 1]``
        share a point iff every two of them do, so the optimum is the smallest of the pairs'
        optima: an increasing and a decreasing line meet at their crossing (same-sign pairs
        are unbounded), a line with ``[0, 1]`` at its larger end value. Exact, O(N^2) per segment,
        evaluated only where the segment meets the polygon's closure (Cyrus-Beck clip)."""
        n = self.outward
        p = self.offset[None, :] - _dot(n[None, :], a[:, None])  # g_i(0)
        q = _dot(n[None, :], (b - a)[:, None])  # g_i(t) = p - t q
        end = np.maximum(p, p - q).min(axis=1)  # each line with [0, 1]
        out = end.copy()
        # a line negative over all of [0, 1] makes the optimum negative (no depth): only the other
        # rows need the crossing pairs
        rows = np.nonzero(end > 0.0)[0]
        if rows.size == 0:
            return out
        with np.errstate(divide="ignore", invalid="ignore"):
            for s in range(0, rows.size, 512):
                r = rows[s:s + 512]
                pr, qr = p[r], q[r]
                inc = qr < 0  # g increasing
                dec = qr > 0
                pi_, qi = pr[:, :, None], qr[:, :, None]
                pj, qj = pr[:, None, :], qr[:, None, :]
                t = (pi_ - pj) / (qi - qj)
                val = pi_ - t * qi
                pair = inc[:, :, None] & dec[:, None, :]
                val = np.where(pair, val, np.inf)
                out[r] = np.minimum(out[r], val.reshape(r.size, -1).min(axis=1))
        return out

    def depth(self, a, b) -> np.ndarray:
        a1, b1, shape = _as_arrays(a, b)
        return np.maximum(0.0, self._inner(a1, b1)).reshape(shape)

    def penetrates(self, a, b, tol: float) -> np.ndarray:
        return self.depth(a, b) > tol

    # -- the contact rule ---------------------------------------------------------------------

    def arrays(self, a, b, tol: float, full: bool = False):
        """The contact rule over segments: ``(contact, normal, p1, p2, line)`` (arrays), with
        ``full`` also ``depth`` and the miss reasons (kind, amount) of every segment. A segment of
        length 0 (a retracted phalanx in a batch) is no contact."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self._arrays(a, b, tol, full)

    def _arrays(self, a, b, tol: float, full: bool):
        a1, b1, shape = _as_arrays(a, b)
        d = b1 - a1
        length = modulus(d)
        u = d / length
        rel = self.vertices[None, :] - a1[:, None]
        c = _cross(u[:, None], rel)  # signed distance of each vertex from the line, + on the left (i u)
        hp = c.min(axis=1)
        hm = -c.max(axis=1)
        side = np.where(np.abs(hp) <= np.abs(hm), 1.0, -1.0)
        h = np.where(side > 0, hp, hm)
        sigma = side[:, None] * c <= h[:, None] + tol
        t = _dot(u[:, None], rel)
        tmin = np.where(sigma, t, np.inf).min(axis=1)
        tmax = np.where(sigma, t, -np.inf).max(axis=1)
        within = (tmax >= -tol) & (tmin <= length + tol)
        # |h| <= tol implies depth <= tol (the polygon lies beyond -tol of the line: every point of
        # the line is within -h of its outside), so the rule's depth condition needs no computation
        ok = (np.abs(h) <= tol) & within
        lo = np.maximum(tmin, 0.0)
        hi = np.minimum(tmax, length)
        line = ok & (hi > lo)
        tp = np.where(tmax < 0.0, tmax, np.where(tmin > length, tmin, lo))
        p1 = a1 + np.where(line, lo, tp) * u
        p2 = a1 + np.where(line, hi, tp) * u
        normal = side * 1j * u
        res = [x.reshape(shape) for x in (ok, normal, p1, p2, line)]
        if not full:
            return tuple(res)
        depth = np.maximum(0.0, self._inner(a1, b1))
        tangent_ok = np.abs(h) <= tol
        kind = np.where(tangent_ok & ~within, "foot_outside", "not_tangent")
        beyond = np.maximum(-tmax, tmin - length)
        amount = np.where(tangent_ok & ~within, beyond, np.abs(h))
        return (*res, depth.reshape(shape), kind.reshape(shape), amount.reshape(shape))

    def contacts(self, a, b, tol: float) -> list[Touch]:
        return _touches(self, a, b, tol)

    def clearance(self, a, b, depth=None) -> np.ndarray:
        """dist(S, O) for segments that miss the polygon, else ``-depth``."""
        a1, b1, shape = _as_arrays(a, b)
        inner = self._inner(a1, b1)
        v, w = self.vertices, np.roll(self.vertices, -1)
        gap = segment_polygon_distance(a1, b1, v, w)
        dep = np.maximum(0.0, inner) if depth is None else np.asarray(depth).ravel()
        return np.where(inner > 0.0, -dep, gap).reshape(shape)

    # -- bounds -------------------------------------------------------------------------------

    @staticmethod
    def contact_slack(tol: float) -> float:
        """How far a contact phalanx can be from the polygon: its line within ``tol`` of the
        support value, a support vertex up to ``2 tol`` from the line and its projection up to
        ``tol`` past the segment's end: ``sqrt(5) tol`` (the reach prunes use it)."""
        return math.sqrt(5.0) * tol

    def distance_lower(self, p) -> np.ndarray:
        """A lower bound of the distance from points to the polygon: the largest signed distance
        to an edge's line (0 inside)."""
        p = np.asarray(p, dtype=complex)
        s = _dot(self.outward.reshape((1,) * p.ndim + (-1,)), p[..., None]) - self.offset
        return np.maximum(0.0, s.max(axis=-1))

    def boundary_point(self, normal: complex) -> complex:
        """Where a contact whose force has direction ``normal`` touches: the vertex minimising
        ``normal . x`` (the first of an edge perpendicular to it)."""
        return complex(self.vertices[int(np.argmin(_dot(normal, self.vertices)))])

    @property
    def inner_radius(self) -> float:
        """The largest disc about the centroid inside the polygon (its nearest edge line)."""
        return float(np.min(self.offset - _dot(self.outward, self.center)))

    def flush_turns(self, headings) -> np.ndarray:
        """The turns (radians in ``(-pi, pi]``, about any point) that lay an edge of the polygon
        flush with a line of direction ``headings[k]`` (unit complex), the polygon on either side
        of it: edge ``i`` turned by ``theta`` lies along the line with the polygon on its ``nu``
        side (``nu = +-i t``) when its outward normal turns into ``-nu``. Every (heading, side,
        edge) once, sorted, duplicates within 1e-12 dropped."""
        t = np.asarray(headings, dtype=complex).ravel()
        nu = np.concatenate([1j * t, -1j * t])
        turns = np.angle(-nu[:, None] / self.outward[None, :]).ravel()
        turns = np.where(turns <= -math.pi, turns + 2 * math.pi, turns)
        turns = np.sort(turns)
        if not len(turns):
            return turns
        keep = np.concatenate([[True], np.diff(turns) > 1e-12])
        return turns[keep]

    def support(self, nu, t, tol: float):
        """For unit directions ``nu`` (arrays): ``s = min over the polygon of nu . x`` and the range
        ``[lo, hi]`` of ``t . x`` over its support set, the vertices within ``tol`` of ``s`` (the
        contact rule's: an edge flush with the line gives a range)."""
        nu, t = np.asarray(nu)[..., None], np.asarray(t)[..., None]
        dots = _dot(nu, self.vertices)
        s = dots.min(axis=-1)
        near = dots <= s[..., None] + tol
        proj = _dot(t, self.vertices)
        return s, np.where(near, proj, np.inf).min(axis=-1), np.where(near, proj, -np.inf).max(axis=-1)


def segment_polygon_distance(a, b, v, w) -> np.ndarray:
    """The distance between segments ``[a, b]`` (arrays) and the boundary edges ``[v_i, w_i]``."""
    a, b = a[:, None], b[:, None]
    dist = np.minimum(np.minimum(point_segment_distance(a, v[None, :], w[None, :]),
                                 point_segment_distance(b, v[None, :], w[None, :])),
                      np.minimum(point_segment_distance(v[None, :], a, b),
                                 point_segment_distance(w[None, :], a, b)))
    return dist.min(axis=1)


def polygon_centroid(v) -> complex:
    """The area centroid of a simple polygon (complex vertices, either orientation)."""
    v = np.asarray(v, dtype=complex)
    w = np.roll(v, -1)
    cr = _cross(v, w)
    area = 0.5 * float(cr.sum())
    cx = float(np.sum((v.real + w.real) * cr)) / (6.0 * area)
    cy = float(np.sum((v.imag + w.imag) * cr)) / (6.0 * area)
    return complex(cx, cy)


class EllipseSection:
    """An ellipse ``C + R(phi) (A cos s, B sin s)`` (``A, B > 0``) as the contact rules see it.

    Strictly convex: every support set is one point, so every contact is a point contact."""

    round = False
    kind = "ellipse"

    def __init__(self, center: complex, semi_axes: tuple[float, float], angle: float) -> None:
        self.center = complex(center)
        self.a, self.b = float(semi_axes[0]), float(semi_axes[1])
        self.angle = float(angle)
        self.rot = complex(math.cos(angle), math.sin(angle))  # local -> world
        self.size = max(self.a, self.b)
        self.small = min(self.a, self.b)
        self.width = 2.0 * self.small
        #: the smallest radius of curvature: a disc this small rolls freely inside (Blaschke)
        self.rho_min = self.small * self.small / self.size

    def _local(self, z):
        return (np.asarray(z, dtype=complex) - self.center) * self.rot.conjugate()

    def _support(self, nu):
        """``(s, x*)`` for unit directions ``nu``: ``min over E of nu . x = nu . C - s`` at ``x*``."""
        nl = np.asarray(nu) * self.rot.conjugate()
        ex, ey = self.a * self.a * nl.real, self.b * self.b * nl.imag
        s = np.sqrt(ex * nl.real + ey * nl.imag)
        return s, self.center - (ex + 1j * ey) / s * self.rot

    def gauge(self, z) -> np.ndarray:
        """``sqrt((x/A)^2 + (y/B)^2)`` in the ellipse's frame (< 1 inside)."""
        q = self._local(z)
        return np.hypot(q.real / self.a, q.imag / self.b)

    def point_distance(self, z) -> np.ndarray:
        """The exact distance from points to the ellipse's boundary (inside or outside), by the
        robust bisection of D. Eberly ("Distance from a point to an ellipse"), vectorised."""
        q = self._local(z)
        swap = self.a < self.b
        e0, e1 = (self.b, self.a) if swap else (self.a, self.b)
        y0 = np.abs(q.imag if swap else q.real)
        y1 = np.abs(q.real if swap else q.imag)
        y0, y1 = np.broadcast_arrays(y0, y1)
        y0, y1 = y0.astype(float).ravel(), y1.astype(float).ravel()
        x0 = np.zeros_like(y0)
        x1 = np.zeros_like(y1)
        pos = y1 > 0
        if np.any(pos):
            # Eberly's root in the shifted variable sigma = s + 1 > 0, bisected geometrically
            # while its bracket spans more than a factor 4 and then arithmetically, so that a
            # point near the major axis (sigma tiny) keeps full relative precision
            z0, z1 = y0[pos] / e0, y1[pos] / e1
            g = z0 * z0 + z1 * z1 - 1.0
            d0 = (e0 - e1) * (e0 + e1) / (e1 * e1)  # r0 - 1, without cancellation
            r0 = 1.0 + d0
            n0 = r0 * z0
            lo = z1.copy()
            hi = np.where(g < 0, 1.0, np.hypot(n0, z1))
            hi = np.maximum(hi, lo)
            for _ in range(BISECTION_STEPS):  # until the bracket is within 1e-3 (relative)
                wide = hi - lo > 1e-3 * hi  # each row stops at its own bracket, whatever else is batched
                if not np.any(wide):
                    break
                mid = np.where(hi > 4.0 * lo, np.sqrt(lo * hi), 0.5 * (lo + hi))
                ra, rb = n0 / (mid + d0), z1 / mid
                gs = ra * ra + rb * rb - 1.0
                lo = np.where(wide & (gs > 0), mid, lo)
                hi = np.where(wide & ~(gs > 0), mid, hi)
            # Newton from the left end: G is convex and decreasing in sigma, so its iterates stay
            # left of the root and converge to it monotonically (quadratically from this close)
            for _ in range(NEWTON_STEPS):
                ra, rb = n0 / (lo + d0), z1 / lo
                gs = ra * ra + rb * rb - 1.0
                dg = -2.0 * (ra * ra / (lo + d0) + rb * rb / lo)
                step = np.where(gs > 0, -gs / dg, 0.0)
                lo = np.minimum(lo + step, hi)
            hi = lo
            sig = 0.5 * (lo + hi)
            on = g == 0.0
            x0[pos] = np.where(on, y0[pos], r0 * y0[pos] / (sig + d0))
            x1[pos] = np.where(on, y1[pos], y1[pos] / sig)
        zero = ~pos
        if np.any(zero):
            numer, denom = e0 * y0[zero], e0 * e0 - e1 * e1
            inside_axis = numer < denom
            xd = np.where(inside_axis, e0 * numer / np.where(denom > 0, denom, 1.0), e0)
            xd = np.minimum(xd, e0)
            x0[zero] = xd
            x1[zero] = np.where(inside_axis, e1 * np.sqrt(np.maximum(0.0, 1.0 - (xd / e0) ** 2)), 0.0)
        dist = np.hypot(x0 - y0, x1 - y1)
        return dist.reshape(np.shape(q))

    def _chord(self, a1, b1):
        """The parameters ``t0 <= t1`` where the line ``a + t (b - a)`` crosses the ellipse (NaN
        when it misses or only touches)."""
        qa, qd = self._local(a1), (b1 - a1) * self.rot.conjugate()
        ax, ay, dx, dy = qa.real / self.a, qa.imag / self.b, qd.real / self.a, qd.imag / self.b
        al = dx * dx + dy * dy
        be = 2.0 * (ax * dx + ay * dy)
        ga = ax * ax + ay * ay - 1.0
        disc = be * be - 4.0 * al * ga
        with np.errstate(invalid="ignore"):
            sq = np.sqrt(np.where(disc > 0, disc, np.nan))
        return (-be - sq) / (2.0 * al), (-be + sq) / (2.0 * al)

    def _inside_distance(self, z) -> np.ndarray:
        return np.where(self.gauge(z) < 1.0, self.point_distance(z), 0.0)

    def _depth(self, a1, b1, u, length, kk, s, tf):
        """Depth of segments (flat arrays) given their unit direction, the line's offset ``kk``
        (``|cross(u, C - a)|``), the support value ``s`` and the foot ``tf`` of the support
        point nearer the line (arc length from ``a``)."""
        out = np.zeros(a1.shape)
        t0, t1 = self._chord(a1, b1)
        lo, hi = np.maximum(t0, 0.0), np.minimum(t1, 1.0)
        meets = np.isfinite(t0) & (lo < hi)
        delta = s - kk  # how deep the line cuts the ellipse (<= 0: it misses)
        # a line at most delta deep: no point of it is deeper than delta (the parallel support line)
        todo = meets & (delta > 0)
        # delta <= rho_min: the deepest point of the line is the foot of the support point (a disc
        # of radius delta tangent there lies inside, Blaschke's rolling theorem), at depth delta;
        # the distance is concave along the line, so a sub-segment's deepest point is its point
        # nearest that foot
        smooth = todo & (delta <= self.rho_min)
        tfn = tf / length
        at_foot = smooth & (tfn >= lo) & (tfn <= hi)
        out[at_foot] = delta[at_foot]
        ends = smooth & ~at_foot
        if np.any(ends):
            te = np.clip(tfn[ends], lo[ends], hi[ends])
            pts = a1[ends] + te * (b1[ends] - a1[ends])
            out[ends] = self._inside_distance(pts)
        rough = todo & ~smooth
        if np.any(rough):
            # a deep cut: the distance is concave along the chord, so when it still rises at the
            # segment's inner end (or falls from its start) that end is the deepest point, up to
            # the step's length (1e-12 of the object's size); else maximise it (golden section)
            idx = np.nonzero(rough)[0]
            x0, x1 = lo[idx], hi[idx]
            aa, dd = a1[idx], b1[idx] - a1[idx]
            step = np.minimum(1e-12 * self.size / length[idx], 0.5 * (x1 - x0))
            f_hi, f_him = self._inside_distance(aa + x1 * dd), self._inside_distance(aa + (x1 - step) * dd)
            f_lo, f_lop = self._inside_distance(aa + x0 * dd), self._inside_distance(aa + (x0 + step) * dd)
            at_hi, at_lo = f_hi >= f_him, f_lo >= f_lop
            out[idx] = np.where(at_hi & at_lo, np.maximum(f_hi, f_lo), np.where(at_hi, f_hi, f_lo))
            inner = ~(at_hi | at_lo)
            rough = np.zeros(rough.shape, dtype=bool)
            rough[idx[inner]] = True
        if np.any(rough):  # the deepest point inside the segment: maximise the concave distance
            x0, x1 = lo[rough], hi[rough]
            aa, dd = a1[rough], b1[rough] - a1[rough]
            g = 0.5 * (math.sqrt(5.0) - 1.0)
            c1, c2 = x1 - g * (x1 - x0), x0 + g * (x1 - x0)
            f1, f2 = self._inside_distance(aa + c1 * dd), self._inside_distance(aa + c2 * dd)
            for _ in range(GOLDEN_STEPS):
                right = f1 < f2  # the maximum lies in [c1, x1], else in [x0, c2]
                x0 = np.where(right, c1, x0)
                x1 = np.where(right, x1, c2)
                c1, c2 = np.where(right, c2, x1 - g * (x1 - x0)), np.where(right, x0 + g * (x1 - x0), c1)
                fnew = self._inside_distance(aa + np.where(right, c2, c1) * dd)
                f1, f2 = np.where(right, f2, fnew), np.where(right, fnew, f1)
            out[rough] = np.maximum(f1, f2)
        return out

    def _frame(self, a1, b1):
        d = b1 - a1
        length = modulus(d)
        u = d / length
        k = _cross(u, self.center - a1)  # offset of the centre from the line, + on the left
        side = np.where(k >= 0, 1.0, -1.0)
        nu = side * 1j * u
        s, xs = self._support(nu)
        tf = _dot(u, xs - a1)
        return d, length, u, k, side, nu, s, xs, tf

    def depth(self, a, b) -> np.ndarray:
        a1, b1, shape = _as_arrays(a, b)
        with np.errstate(invalid="ignore", divide="ignore"):
            _d, length, u, k, _side, _nu, s, _xs, tf = self._frame(a1, b1)
            return np.nan_to_num(self._depth(a1, b1, u, length, np.abs(k), s, tf), nan=0.0).reshape(shape)

    def penetrates(self, a, b, tol: float) -> np.ndarray:
        """``depth > tol``, with sound screens first: a line at most ``tol`` deep cannot be deeper
        anywhere; the distance to the outside at a point of gauge ``g`` lies in
        ``[(1 - g) B, (1 - g) A]`` (``B <= A`` the semi-axes: the ellipse scaled by ``g`` about its
        centre and a disc of radius ``(1 - g) B`` fit inside), so the segment's smallest gauge
        decides unless ``tol`` falls between the two bounds; only then the exact depth."""
        a1, b1, shape = _as_arrays(a, b)
        out = np.zeros(a1.shape, dtype=bool)
        with np.errstate(invalid="ignore", divide="ignore"):
            _d, length, u, k, _side, _nu, s, _xs, tf = self._frame(a1, b1)
            cand = (s - np.abs(k)) > tol
            if np.any(cand):
                gmin = self._min_gauge(a1[cand], b1[cand])
                lo_b, hi_b = (1.0 - gmin) * self.small, (1.0 - gmin) * self.size
                sure = lo_b > tol * (1.0 + 1e-9)
                maybe = ~sure & (hi_b > tol * (1.0 - 1e-9))
                res = sure.copy()
                if np.any(maybe):
                    idx = np.nonzero(cand)[0][maybe]
                    res[maybe] = self._depth(a1[idx], b1[idx], u[idx], length[idx], np.abs(k[idx]), s[idx],
                                             tf[idx]) > tol
                out[cand] = res
        return out.reshape(shape)

    def _min_gauge(self, a1, b1) -> np.ndarray:
        """The smallest gauge over each segment (a quadratic in the segment's parameter)."""
        qa, qd = self._local(a1), (b1 - a1) * self.rot.conjugate()
        ax, ay, dx, dy = qa.real / self.a, qa.imag / self.b, qd.real / self.a, qd.imag / self.b
        dd = dx * dx + dy * dy
        t = np.clip(np.where(dd > 0, -(ax * dx + ay * dy) / np.where(dd > 0, dd, 1.0), 0.0), 0.0, 1.0)
        return np.hypot(ax + t * dx, ay + t * dy)

    def arrays(self, a, b, tol: float, full: bool = False):
        with np.errstate(invalid="ignore", divide="ignore"):
            return self._arrays(a, b, tol, full)

    def _arrays(self, a, b, tol: float, full: bool):
        a1, b1, shape = _as_arrays(a, b)
        _d, length, u, k, _side, nu, s, _xs, tf = self._frame(a1, b1)
        h = np.abs(k) - s  # min over E of nu . (x - a), on the centre's side
        within = (tf >= -tol) & (tf <= length + tol)
        # |h| <= tol implies depth <= tol (a convex object beyond -tol of the line leaves every point
        # of it within -h of the outside): the rule's depth condition needs no computation
        ok = (np.abs(h) <= tol) & within
        p = a1 + tf * u
        line = np.zeros(a1.shape, dtype=bool)
        res = [x.reshape(shape) for x in (ok, nu, p, p, line)]
        if not full:
            return tuple(res)
        depth = self._depth(a1, b1, u, length, np.abs(k), s, tf)
        tangent_ok = np.abs(h) <= tol
        kind = np.where(tangent_ok & ~within, "foot_outside", "not_tangent")
        amount = np.where(tangent_ok & ~within, np.maximum(-tf, tf - length), np.abs(h))
        return (*res, depth.reshape(shape), kind.reshape(shape), amount.reshape(shape))

    def contacts(self, a, b, tol: float) -> list[Touch]:
        return _touches(self, a, b, tol)

    def clearance(self, a, b, depth=None) -> np.ndarray:
        """dist(S, E) for segments that miss the ellipse, else ``-depth``: for disjoint convex
        sets the nearest points are an end of ``S`` or a point whose ellipse normal is
        perpendicular to ``S`` (the support point, at the line's gap ``h``)."""
        a1, b1, shape = _as_arrays(a, b)
        _d, length, u, k, _side, _nu, s, _xs, tf = self._frame(a1, b1)
        dep = self._depth(a1, b1, u, length, np.abs(k), s, tf) if depth is None else np.asarray(depth).ravel()
        h = np.abs(k) - s
        ends = np.minimum(self._outside(a1), self._outside(b1))
        gap = np.where((h > 0) & (tf >= 0) & (tf <= length), np.minimum(h, ends), ends)
        return np.where(dep > 0, -dep, gap).reshape(shape)

    def _outside(self, z) -> np.ndarray:
        return np.where(self.gauge(z) > 1.0, self.point_distance(z), 0.0)

    @staticmethod
    def contact_slack(tol: float) -> float:
        """How far a contact phalanx can be from the ellipse: the support point within ``tol`` of
        its line, its projection up to ``tol`` past the segment's end: ``sqrt(2) tol``."""
        return math.sqrt(2.0) * tol

    def distance_lower(self, p) -> np.ndarray:
        """A lower bound of the distance from points to the ellipse: to its bounding disc and
        to its bounding box."""
        q = self._local(p)
        box = np.hypot(np.maximum(np.abs(q.real) - self.a, 0.0), np.maximum(np.abs(q.imag) - self.b, 0.0))
        return np.maximum(np.maximum(0.0, modulus(q) - self.size), box)

    def boundary_point(self, normal: complex) -> complex:
        _s, xs = self._support(np.asarray([normal]))
        return complex(xs[0])

    @property
    def inner_radius(self) -> float:
        """The largest disc about the centre inside the ellipse: its small semi-axis."""
        return self.small

    def support(self, nu, t, tol: float):
        """For unit directions ``nu`` (arrays): ``s = min over the ellipse of nu . x`` and ``t . x*``
        at its one support point (twice: the range of a point)."""
        nu, t = np.asarray(nu, dtype=complex), np.asarray(t)
        sv, xs = self._support(nu)
        proj = _dot(t, xs)
        return _dot(nu, self.center) - sv, proj, proj
