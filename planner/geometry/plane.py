"""Plane geometry on complex numbers: points, segments, lines (the primitives the rules use).

Every function accepts numpy arrays and broadcasts, so the same code serves the verifier
(one grasp) and the batch checks (all 4^K patterns at once).
"""

from __future__ import annotations

import numpy as np


def _cross(a, b):
    """z-component of the 2-D cross product of complex numbers a, b (plain real arithmetic, so
    that numpy arrays and Python scalars give the same bits: numpy's complex product may fuse)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.real * b.imag - a.imag * b.real


def _dot(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.real * b.real + a.imag * b.imag


def modulus(z):
    """|z| as ``sqrt(x^2 + y^2)``: correctly rounded operations only, so that arrays and Python
    scalars (planner.check.contact's one-segment path) give the same bits (numpy's and CPython's
    complex moduli differ in the last bit)."""
    z = np.asarray(z)
    return np.sqrt(z.real * z.real + z.imag * z.imag)


def foot_parameter(p, a, b):
    """Parameter t of the foot of the perpendicular from p to the line a + t (b - a).

    Unclamped: t in [0, 1] iff the foot lies on the segment. A degenerate segment gives t = 0.
    """
    d = np.asarray(b) - np.asarray(a)
    dd = d.real * d.real + d.imag * d.imag
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(dd > 0, _dot(d, np.asarray(p) - np.asarray(a)) / np.where(dd > 0, dd, 1.0), 0.0)
    return t


def point_segment_distance(p, a, b):
    """Distance from p to the segment [a, b]."""
    t = np.clip(foot_parameter(p, a, b), 0.0, 1.0)
    return modulus(np.asarray(a) + t * (np.asarray(b) - np.asarray(a)) - np.asarray(p))


def point_line_distance(p, a, b):
    """Distance from p to the line through a and b (a != b)."""
    d = np.asarray(b) - np.asarray(a)
    return np.abs(_cross(d, np.asarray(p) - np.asarray(a))) / np.abs(d)


#: orientations whose cross product is below this fraction of the product of the two lengths
#: are collinear: the sign of a rounding-level cross product means nothing (disjoint segments on
#: one line, common with v = 0 joints, otherwise "cross" by chance)
COLLINEAR_RTOL = 1e-13


def _orientation(p, q, r):
    """The side of ``r`` from the line ``p -> q``: -1, 0 (collinear, to :data:`COLLINEAR_RTOL`), 1."""
    cr = _cross(q - p, r - p)
    return np.where(np.abs(cr) <= COLLINEAR_RTOL * modulus(q - p) * modulus(r - p), 0.0, np.sign(cr))


def segments_intersect(a, b, c, d):
    """Whether the closed segments [a, b] and [c, d] share a point, by orientation tests
    (collinear to :data:`COLLINEAR_RTOL`).

    Includes collinear overlap and touching at an end point.
    """
    a, b, c, d = (np.asarray(x) for x in (a, b, c, d))
    o1 = _orientation(a, b, c)
    o2 = _orientation(a, b, d)
    o3 = _orientation(c, d, a)
    o4 = _orientation(c, d, b)
    proper = (o1 * o2 < 0) & (o3 * o4 < 0)

    def on_seg(p, q, r):  # r on [p, q], given collinear
        return (np.minimum(p.real, q.real) <= r.real) & (r.real <= np.maximum(p.real, q.real)) & (
            np.minimum(p.imag, q.imag) <= r.imag
        ) & (r.imag <= np.maximum(p.imag, q.imag))

    touching = (
        ((o1 == 0) & on_seg(a, b, c))
        | ((o2 == 0) & on_seg(a, b, d))
        | ((o3 == 0) & on_seg(c, d, a))
        | ((o4 == 0) & on_seg(c, d, b))
    )
    return proper | touching


def segment_segment_distance(a, b, c, d):
    """Euclidean distance between the closed segments [a, b] and [c, d] (0 when they meet)."""
    dist = np.minimum(
        np.minimum(point_segment_distance(a, c, d), point_segment_distance(b, c, d)),
        np.minimum(point_segment_distance(c, a, b), point_segment_distance(d, a, b)),
    )
    return np.where(segments_intersect(a, b, c, d), 0.0, dist)


def _point_segment_near(p, a, b):
    """:func:`point_segment_distance` measured from the segment's end nearer the point (the same
    value; the perpendicular's cross product taken from that end): exact to the rounding of the
    small vectors when the point lies within rounding of a long segment's size from its end."""
    p, a, b = np.asarray(p), np.asarray(a), np.asarray(b)
    e = b - a
    wa, wb = p - a, p - b
    da, db = modulus(wa), modulus(wb)
    near = np.where(db < da, wb, wa)
    le = modulus(e)
    with np.errstate(invalid="ignore", divide="ignore"):
        perp = np.abs(_cross(e, near)) / np.where(le > 0, le, 1.0)
    return np.where(_dot(wa, e) <= 0, da, np.where(_dot(wb, e) >= 0, db, perp))


def segment_distance_near(a, b, c, d):
    """:func:`segment_segment_distance` for two segments given near each other, each point-to-
    segment distance from the nearer end (:func:`_point_segment_near`): the rule two phalanges
    of one finger are judged by at the meet distance, their coordinates relative to a junction
    between them (planner.geometry.chain.relative_pair)."""
    dist = np.minimum(
        np.minimum(_point_segment_near(a, c, d), _point_segment_near(b, c, d)),
        np.minimum(_point_segment_near(c, a, b), _point_segment_near(d, a, b)),
    )
    return np.where(segments_intersect(a, b, c, d), 0.0, dist)


def line_intersection(p1, d1, p2, d2):
    """Intersection of the lines p1 + s d1 and p2 + t d2 (None if parallel)."""
    den = _cross(d1, d2)
    if abs(den) < 1e-300:
        return None
    s = _cross(p2 - p1, d2) / den
    return p1 + s * d1
