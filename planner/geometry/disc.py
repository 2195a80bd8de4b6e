"""The object's section as the rules see it: a disc (a circle, or a cylinder's section).

Every rule about one segment and the object lives here: the contact rule (:func:`touch`), the
no-penetration rule (:func:`penetrates`), the segment's depth, the normal of a contact and
the band of arms a contact's foot can have. The verifier, every backend, the catalog and the
renderer call these; none re-derives them. :class:`Disc` bundles them per shape, the interface
a new shape (ellipse, polygon) implements. All broadcast over numpy arrays (centres and radii
too, as the catalog tests many circles at once), except the one-segment fast path of
:func:`touch`, which is bit-identical to the array path (tested).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .plane import _cross, _dot, foot_parameter, modulus, point_line_distance, point_segment_distance


def touch(center, r, tol: float, a, b, dist=None):
    """The contact rule, element-wise over segments ``[a, b]``: a segment is a contact when its
    distance from ``center`` is ``r`` within ``tol`` and the foot of the perpendicular from the
    centre to its line lies on it within ``tol`` (a tangent point exactly at a tip or junction
    counts).

    Returns ``(is_contact, foot, dist)``: whether each segment is a contact, the foot, and the
    segment's distance from ``center`` (``dist``, when the caller has it already, is not
    recomputed). A foot at the centre itself has no normal (only possible when ``r <= 2 tol``):
    no contact.
    """
    if isinstance(a, complex) and isinstance(b, complex) and isinstance(center, complex):
        return _touch_one(center, float(r), tol, a, b)
    a = np.asarray(a)
    b = np.asarray(b)
    if dist is None:
        dist = point_segment_distance(center, a, b)
    length = modulus(b - a)
    t = foot_parameter(center, a, b)
    tl = t * length
    foot = a + t * (b - a)
    ok = (np.abs(dist - r) <= tol) & (tl >= -tol) & (tl <= length + tol) & (np.abs(center - foot) > 0)
    return ok, foot, dist


def _touch_one(center: complex, r: float, tol: float, a: complex, b: complex) -> tuple[bool, complex, float]:
    """:func:`touch` for one segment in plain complex arithmetic (the verifier's hot path; the
    same operations as plane.foot_parameter and point_segment_distance, bit for bit: tested)."""
    d = b - a
    dd = d.real * d.real + d.imag * d.imag
    length = math.sqrt(dd)
    w = center - a
    t = (d.real * w.real + d.imag * w.imag) / dd if dd > 0 else 0.0
    tc = min(max(t, 0.0), 1.0)
    e = a + tc * d - center
    dist = math.sqrt(e.real * e.real + e.imag * e.imag)
    tl = t * length
    foot = a + t * d
    ok = abs(dist - r) <= tol and -tol <= tl <= length + tol and abs(center - foot) > 0
    return ok, foot, dist


def contact_miss(center: complex, r: float, tol: float, a: complex, b: complex) -> tuple[str, float]:
    """Why one segment is not a contact, for a report: ``("foot_outside", beyond)`` when its line
    is tangent within ``tol`` but the tangent point lies ``beyond`` past an end (more than
    ``tol``), else ``("not_tangent", gap)`` with ``gap = dist(C, [a, b]) - r``."""
    line_dist = float(point_line_distance(center, a, b))
    t = float(foot_parameter(center, a, b))
    length = abs(b - a)
    if abs(line_dist - r) <= tol and not (-tol <= t * length <= length + tol):
        return "foot_outside", max(-t * length, t * length - length)
    return "not_tangent", float(point_segment_distance(center, a, b)) - r


def penetrates(center, r, tol: float, a=None, b=None, dist=None):
    """The no-penetration rule, element-wise: a segment enters the object when its distance from
    the centre is below ``r - tol`` (its depth ``r - dist`` exceeds ``tol``). Give the segment
    ``[a, b]`` or its distance ``dist``."""
    if dist is None:
        dist = point_segment_distance(center, np.asarray(a), np.asarray(b))
    return dist < r - tol


def penetration_interval(m0: complex, d: complex, a: complex, b: complex, r: float,
                         tol: float) -> tuple[float, float] | None:
    """The no-penetration rule for a disc of radius ``r`` whose centre moves on the line
    ``m0 + s d`` (``|d| = 1``): the open interval of ``s`` at which the segment ``[a, b]``
    penetrates it, or None. One element of :func:`penetration_intervals` (the one rule)."""
    lo, hi, cut = penetration_intervals(m0, d, a, b, r, tol)
    return (float(lo), float(hi)) if bool(cut) else None


def penetration_intervals(m0, d, a, b, r, tol: float):
    """The no-penetration rule along a line of centres, element-wise: a disc of radius ``r``
    whose centre is ``m0 + s d`` (``|d| = 1``) is penetrated by the segment ``[a, b]`` (its
    distance from the centre below ``r - tol``) for ``s`` in an open interval. The centres within
    ``r - tol`` of a segment form a convex stadium (two discs and a rectangle), which a line cuts
    in one open interval. Returns ``(lo, hi, cut)``: the interval where ``cut`` (else no ``s``
    penetrates). The catalog's family rows are the intervals that no segment cuts."""
    m0, d, a, b, r = np.broadcast_arrays(*(np.asarray(x) for x in (m0, d, a, b, r)))
    # plain real arithmetic (plane._dot, _cross, modulus): arrays and scalars give the same bits
    rho = r - tol
    lo = np.full(m0.shape, np.inf)
    hi = np.full(m0.shape, -np.inf)
    with np.errstate(invalid="ignore", divide="ignore"):
        for q in (a, b):  # the two discs
            s0, perp = _dot(d, q - m0), np.abs(_cross(d, q - m0))
            inside = perp < rho
            h = np.sqrt(np.where(inside, rho * rho - perp * perp, 0.0))
            lo = np.where(inside, np.minimum(lo, s0 - h), lo)
            hi = np.where(inside, np.maximum(hi, s0 + h), hi)
        seg = b - a
        length = modulus(seg)
        valid = length > 0
        safe = np.where(valid, length, 1.0)
        dk = seg.real / safe + 1j * (seg.imag / safe)
        nk = -dk.imag + 1j * dk.real
        rlo = np.full(m0.shape, -np.inf)
        rhi = np.full(m0.shape, np.inf)
        # the rectangle: |n_k . (c - a)| < rho and 0 <= d_k . (c - a) <= L, both linear in s
        for w, lo_b, hi_b, closed in ((nk, -rho, rho, False), (dk, np.zeros(m0.shape), length, True)):
            base = _dot(w, m0 - a)
            slope = _dot(w, d)
            flat = np.abs(slope) < 1e-15
            within = ((lo_b < base) & (base < hi_b)) | (closed & (lo_b <= base) & (base <= hi_b))
            valid &= ~flat | within
            step = np.where(flat, 1.0, slope)
            s1, s2 = (lo_b - base) / step, (hi_b - base) / step
            rlo = np.where(flat, rlo, np.maximum(rlo, np.minimum(s1, s2)))
            rhi = np.where(flat, rhi, np.minimum(rhi, np.maximum(s1, s2)))
        rect = valid & (rlo < rhi)
        lo = np.where(rect, np.minimum(lo, rlo), lo)
        hi = np.where(rect, np.maximum(hi, rhi), hi)
    return lo, hi, (rho > 0) & (lo < hi)


def depth(center, r, a, b):
    """How far a segment enters the disc: ``max(0, r - dist(C, [a, b]))``."""
    return np.maximum(0.0, r - point_segment_distance(center, np.asarray(a), np.asarray(b)))


def normal_angle(center, foot):
    """Angle of the contact normal ``n = (C - p) / |C - p|`` at feet ``p`` (element-wise): the
    direction of the force a phalanx exerts on the object."""
    return np.angle(np.asarray(center) - np.asarray(foot))


def contact_normal(center: complex, foot: complex) -> complex:
    """The unit contact normal ``(C - p) / |C - p|`` of one contact, as a complex number."""
    return (center - foot) / abs(center - foot)


def tangent(normal):
    """The in-plane unit tangent of a contact frame: the normal ``(n_x, n_y)`` turned by +90
    degrees, ``(-n_y, n_x)`` (a sequence of at least two components; a third stays 0)."""
    return np.array([-float(normal[1]), float(normal[0]), 0.0])


def arm_interval(r: float, tol: float) -> tuple[float, float]:
    """The distances ``|C - p|`` that the foot ``p`` of a valid contact can have from the centre.

    The contact rule accepts a segment at distance ``dist`` in ``[r - tol, r + tol]`` from ``C``
    whose foot lies on it within ``tol``: the foot is on the line, at distance ``d <= dist`` from
    ``C``, and ``dist^2 = d^2 + e^2`` with ``e <= tol`` the foot's distance to the segment. So
    ``d`` lies in ``[sqrt(max(0, (r - tol)^2 - tol^2)), r + tol]``. With friction the moment of a
    tangential force depends on ``d``: a relaxation must allow the whole interval.
    """
    lo2 = (r - tol) ** 2 - tol * tol if r > tol else 0.0
    return (math.sqrt(lo2) if lo2 > 0.0 else 0.0, r + tol)


@dataclass(frozen=True)
class Disc:
    """A disc section (centre ``C``, radius ``r``; arrays broadcast): the rules above bound to it.

    The section interface every caller uses (planner.geometry.shapes has the ellipse and the
    polygon): the contact rule per segment (:meth:`contacts`) and over arrays (:meth:`arrays`),
    penetration and depth, distance bounds, the arm band. A disc's contacts are point contacts
    at the foot, normal ``(C - p) / |C - p|``: the papers' rule, bit for bit."""

    center: complex
    radius: float

    round = True
    kind = "disc"

    @property
    def size(self) -> float:
        return float(self.radius)

    @property
    def width(self) -> float:
        return 2.0 * float(self.radius)

    def penetrates(self, a, b, tol: float, dist=None):
        return penetrates(self.center, self.radius, tol, a, b, dist)

    def depth(self, a, b):
        return depth(self.center, self.radius, a, b)

    def contacts(self, a, b, tol: float) -> list:
        """The contact rule per segment (:class:`planner.geometry.shapes.Touch`), in plain complex
        arithmetic (the verifier's path; :func:`touch`'s one-segment path, bit for bit)."""
        from .shapes import Touch

        out = []
        r = float(self.radius)
        for ai, bi in zip(np.ravel(a).tolist(), np.ravel(b).tolist(), strict=True):
            ok, foot, dist = _touch_one(complex(self.center), r, tol, complex(ai), complex(bi))
            pen = bool(dist < r - tol)  # the rule of penetrates(), on the same distance
            if ok:
                out.append(Touch(True, contact_normal(self.center, foot), (foot,), max(0.0, r - dist), dist - r, pen))
            else:
                out.append(Touch(False, None, (), max(0.0, r - dist), dist - r, pen,
                                 contact_miss(self.center, r, tol, complex(ai), complex(bi))))
        return out

    def arrays(self, a, b, tol: float, full: bool = False):
        """The contact rule over arrays: ``(contact, normal, p1, p2, line)`` (a disc has no line
        contacts: ``p2 = p1`` and ``line`` is all False)."""
        ok, foot, _dist = touch(self.center, self.radius, tol, a, b)
        rel = self.center - foot
        normal = np.where(ok, rel / np.where(ok, modulus(rel), 1.0), 0.0)
        return ok, normal, foot, foot, np.zeros(np.shape(ok), dtype=bool)

    def clearance(self, a, b, depth=None):
        return point_segment_distance(self.center, np.asarray(a), np.asarray(b)) - self.radius

    @staticmethod
    def contact_slack(tol: float) -> float:
        """How far a contact phalanx can be from the disc: within ``tol`` of its circle."""
        return tol

    def distance_lower(self, p):
        """The distance from points to the disc (0 inside)."""
        return np.maximum(0.0, modulus(np.asarray(p) - self.center) - self.radius)

    def boundary_point(self, normal: complex) -> complex:
        """Where a contact whose force has direction ``normal`` touches: ``C - r n``."""
        return self.center - self.radius * normal

    @property
    def inner_radius(self) -> float:
        """The largest disc about the centre inside the section: the disc itself."""
        return float(self.radius)

    def support(self, nu, t, tol: float):
        """For unit directions ``nu`` (arrays): ``s = min over the disc of nu . x`` and the range
        ``[lo, hi]`` of ``t . x`` over its support set (the point ``C - r nu``): the line
        ``nu . x = s`` touches the disc on its ``nu`` side (the free pose's contact lines)."""
        nu, t = np.asarray(nu), np.asarray(t)
        x = self.center - self.radius * nu
        proj = _dot(t, x)
        return _dot(nu, self.center) - self.radius, proj, proj
