"""One view of a problem drawn into a panel: the object's section, the free region, the fingers,
the contacts with their force arrows, and a cylinder's side elevation and finger planes.

The element classes are those of :mod:`planner.draw.render` (``object``, ``finger``,
``junction``, ``base``, ``heading``, ``contact``, ``force``, ``tangential``; a ``prefix`` such
as ``plane-`` for the cylinder's plane panels).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..check.verify import Report
from ..geometry import tangent
from ..geometry.kinematics import phalanx_lengths
from ..model.schema import Problem
from .grasps import _FingerGeom, _GraspGeom
from .svg import (
    _CONTACT_R,
    _FINGER_W,
    _JUNCTION_R,
    CONTACT_FILL,
    FORCE_COLOUR,
    INK,
    OBJECT_FILL,
    OBJECT_STROKE,
    REGION_STROKE,
    TANGENTIAL_COLOUR,
    _arrow,
    _colour,
    _el,
    _f,
    _Frame,
    _g,
    _text,
)


def _draw_object_circle(g: ET.Element, frame: _Frame, center: complex, radius: float, cls: str,
                        extra: dict[str, Any] | None = None) -> None:
    cx, cy = frame.c(center)
    rs = radius * frame.scale
    attrs: dict[str, Any] = {"class": cls, "fill": OBJECT_FILL, "stroke": OBJECT_STROKE, "stroke-width": "1.5"}
    attrs.update(extra or {})
    attrs.update({"cx": _f(cx), "cy": _f(cy), "r": _g(rs)})
    _el(g, "circle", attrs)
    _el(g, "path", {"class": "object-centre", "d": f"M{_f(cx - 4)},{_f(cy)}h8M{_f(cx)},{_f(cy - 4)}v8",
                    "stroke": OBJECT_STROKE, "stroke-width": "1", "fill": "none"})
    if rs < 6:  # a circle too small to see at this scale: ring it
        _el(g, "circle", {"class": "object-highlight", "cx": _f(cx), "cy": _f(cy), "r": _g(rs + 8), "fill": "none",
                          "stroke": OBJECT_STROKE, "stroke-width": "1", "stroke-dasharray": "2,2"})


def _outline(obj: Any) -> list[complex] | None:
    """The section's boundary as points (a polygon's vertices, an ellipse sampled), None for a disc."""
    sec = obj.section
    if sec.kind == "polygon":
        return [complex(z) for z in sec.vertices]
    if sec.kind == "ellipse":
        rot = sec.rot
        return [sec.center + rot * complex(sec.a * math.cos(t), sec.b * math.sin(t))
                for t in np.linspace(0.0, 2 * math.pi, 97)[:-1]]
    return None


def _draw_object(g: ET.Element, frame: _Frame, obj: Any, cls: str, extra: dict[str, Any] | None = None) -> None:
    """The object's section: a ``<circle>`` for a disc, else a closed ``<path>`` (``data-shape``)."""
    pts = _outline(obj)
    if pts is None:
        tag = {"data-radius": _g(obj.section.size)} if cls == "object" else {}
        _draw_object_circle(g, frame, obj.center_c, obj.section.size, cls, {**tag, **(extra or {})})
        return
    d = "M" + "L".join(f"{_f(a)},{_f(b)}" for a, b in (frame.c(p) for p in pts)) + "Z"
    attrs: dict[str, Any] = {"class": cls, "data-shape": obj.shape, "data-size": _g(obj.size),
                             "fill": OBJECT_FILL, "stroke": OBJECT_STROKE, "stroke-width": "1.5", **(extra or {})}
    attrs.update({"d": d, "stroke-linejoin": "round"})
    _el(g, "path", attrs)
    cx, cy = frame.c(obj.center_c)
    _el(g, "path", {"class": "object-centre", "d": f"M{_f(cx - 4)},{_f(cy)}h8M{_f(cx)},{_f(cy - 4)}v8",
                    "stroke": OBJECT_STROKE, "stroke-width": "1", "fill": "none"})


def _region_corners(obj: Any) -> list[complex] | None:
    """The corners of a free object's centre box (docs/contract.md, free pose), None when fixed."""
    if obj.free is None:
        return None
    wx, wy = obj.free.half_widths
    c = obj.center_c
    return [c + complex(sx * wx, sy * wy) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]


def _draw_region(g: ET.Element, frame: _Frame, corners: list[complex]) -> None:
    """The region where the object's reference point may be: a dashed box."""
    d = "M" + "L".join(f"{_f(a)},{_f(b)}" for a, b in (frame.c(p) for p in corners)) + "Z"
    _el(g, "path", {"class": "region", "d": d, "fill": "none", "stroke": REGION_STROKE, "stroke-width": "1",
                    "stroke-dasharray": "2,3"})


def _x_extent(obj: Any) -> tuple[float, float]:
    pts = _outline(obj)
    if pts is None:
        return obj.center_c.real - obj.section.size, obj.center_c.real + obj.section.size
    return min(p.real for p in pts), max(p.real for p in pts)


def _shape_words(obj: Any) -> str:
    """The object in a few words, for the subtitle."""
    z = f", z in [{obj.z_min:g}, {obj.z_max:g}]" if obj.extruded else ""
    if obj.shape in ("circle", "cylinder"):
        return f"{obj.shape} r = {obj.radius:g}{z}"
    if obj.shape in ("ellipse", "elliptic_cylinder"):
        return f"{obj.shape.replace('_', ' ')} a = {obj.semi_axes[0]:g}, b = {obj.semi_axes[1]:g}{z}"
    return f"{obj.shape} of {len(obj.vertices)} vertices{z}"


def _draw_fingers(g: ET.Element, frame: _Frame, fingers: Sequence[_FingerGeom], prefix: str,
                  idle: bool = False) -> None:
    for fg in fingers:
        f = fg.finger
        colour = _colour(fg.index)
        bx, by = frame.c(f.base_c)
        # heading: a thin dashed arrow along the un-rotated direction
        hl = max(14.0, min(28.0, 0.5 * float(phalanx_lengths(f, 1)[0]) * frame.scale))  # inside the padding
        hx, hy = bx + hl * math.cos(f.heading), by - hl * math.sin(f.heading)
        _arrow(g, bx, by, hx, hy, f"{prefix}heading", colour, width=1.0,
               attrs={"data-finger": f.name, "stroke-dasharray": "3,2", "opacity": "0.6"})
        if fg.extended:
            pts = fg.chain
            d = "M" + "L".join(f"{_f(a)},{_f(b)}" for a, b in (frame.c(p) for p in pts))
            attrs: dict[str, Any] = {"class": f"{prefix}finger", "data-finger": f.name, "d": d, "fill": "none",
                                     "stroke": colour, "stroke-width": _g(_FINGER_W), "stroke-linecap": "round",
                                     "stroke-linejoin": "round"}
            if idle or not fg.interacting:
                attrs["stroke-dasharray"] = "6,4"
                attrs["stroke-opacity"] = "0.55"
            if idle:
                attrs["class"] = f"{prefix}finger idle"
            _el(g, "path", attrs)
            if not idle:
                for p in pts[1:]:
                    jx, jy = frame.c(p)
                    _el(g, "circle", {"class": f"{prefix}junction", "data-finger": f.name, "cx": _f(jx),
                                      "cy": _f(jy), "r": _g(_JUNCTION_R), "fill": colour})
        _el(g, "rect", {"class": f"{prefix}base", "data-finger": f.name, "x": _f(bx - 4.5), "y": _f(by - 4.5),
                        "width": "9", "height": "9", "fill": "#ffffff", "stroke": colour, "stroke-width": "2"})


def _draw_line_contacts(g: ET.Element, frame: _Frame, report: Report, names: set[str], prefix: str) -> None:
    """Each line contact's overlap, end to end, as a band wider than a finger: drawn before the
    fingers, so it is a halo around the phalanx and never hides it."""
    contacts = [c for c in report.contacts if c.finger in names]
    for c1, c2 in zip(contacts, contacts[1:], strict=False):
        if c1.end == 1 and c2.end == 2 and (c1.finger, c1.phalanx) == (c2.finger, c2.phalanx):
            (ax, ay), (bx, by) = frame.xy(c1.point[0], c1.point[1]), frame.xy(c2.point[0], c2.point[1])
            _el(g, "path", {"class": f"{prefix}line-contact", "data-finger": c1.finger, "data-phalanx": c1.phalanx,
                            "d": f"M{_f(ax)},{_f(ay)}L{_f(bx)},{_f(by)}", "stroke": CONTACT_FILL,
                            "stroke-width": _g(_FINGER_W + 5), "stroke-linecap": "round", "opacity": "0.6",
                            "fill": "none"})


def _draw_contacts(g: ET.Element, frame: _Frame, report: Report, radius: float, names: set[str],
                   prefix: str, tol: float) -> None:
    rs = radius * frame.scale
    inside = rs >= 60.0  # room for inward arrows; else they push onto the contact from outside
    contacts = [c for c in report.contacts if c.finger in names]
    for c in contacts:  # arrows first, markers on top
        if c.alpha <= tol:
            continue
        px, py = frame.xy(c.point[0], c.point[1])
        a = float(c.alpha)
        beta, gamma = (float(t) for t in c.tangential)
        # the in-plane force alpha n + beta t (geometry.tangent: the contact frame); screen y points down
        t = tangent(c.normal)
        fx = a * c.normal[0] + beta * t[0]
        fy = -(a * c.normal[1] + beta * t[1])
        mag = math.hypot(fx, fy)
        ux, uy = fx / mag, fy / mag
        attrs = {"data-finger": c.finger, "data-phalanx": c.phalanx, "data-alpha": _g(a), "opacity": "0.85"}
        if beta or gamma:
            attrs.update({"data-beta": _g(beta), "data-gamma": _g(gamma)})
        if inside:  # from the contact into the object
            length = mag * 0.7 * rs
            x1, y1, x2, y2 = px, py, px + ux * length, py + uy * length
        else:  # pushing onto the contact from outside
            length = mag * 32.0
            x1, y1, x2, y2 = px - ux * length, py - uy * length, px, py
        _arrow(g, x1, y1, x2, y2, f"{prefix}force", FORCE_COLOUR, attrs=attrs)
        if abs(beta) > tol:  # the friction part alone, along the tangent from the contact
            tx, ty = t[0] * beta, -t[1] * beta
            scale = 0.7 * rs if inside else 32.0
            _arrow(g, px, py, px + tx * scale, py + ty * scale, f"{prefix}tangential", TANGENTIAL_COLOUR,
                   width=1.5, attrs={"data-finger": c.finger, "data-phalanx": c.phalanx, "data-beta": _g(beta)})
    for c in contacts:
        px, py = frame.xy(c.point[0], c.point[1])
        _el(g, "circle", {"class": f"{prefix}contact", "data-finger": c.finger, "data-phalanx": c.phalanx,
                          "data-alpha": _g(float(c.alpha)), "cx": _f(px), "cy": _f(py), "r": _g(_CONTACT_R),
                          "fill": CONTACT_FILL, "stroke": INK, "stroke-width": "1.2"})


def _draw_side(g: ET.Element, frame: _Frame, problem: Problem, geom: _GraspGeom | None,
               fingers: Sequence[_FingerGeom]) -> None:
    """Elevation on the x-z plane ("x" right, "z" up): the cylinder and every finger's plane."""
    obj = problem.object
    xa, xb = _x_extent(obj)
    x0, y0 = frame.xy(xa, obj.z_max)  # type: ignore[union-attr]
    x1, y1 = frame.xy(xb, obj.z_min)  # type: ignore[union-attr]
    _el(g, "rect", {"class": "object-side", "x": _f(x0), "y": _f(y0), "width": _f(x1 - x0),
                    "height": _f(max(y1 - y0, 1.0)), "fill": OBJECT_FILL, "stroke": OBJECT_STROKE,
                    "stroke-width": "1.5"})
    for fg in fingers:
        z = fg.finger.plane_z
        xs = [p.real for p in fg.chain]
        a = frame.xy(min(xs), z)
        b = frame.xy(max(xs), z)
        attrs: dict[str, Any] = {"class": "side-finger", "data-finger": fg.finger.name,
                                 "d": f"M{_f(a[0])},{_f(a[1])}H{_f(max(b[0], a[0] + 0.5))}",
                                 "stroke": _colour(fg.index), "stroke-width": _g(_FINGER_W), "fill": "none",
                                 "stroke-linecap": "round"}
        if not fg.interacting or geom is None:
            attrs["stroke-dasharray"] = "6,4"
        _el(g, "path", attrs)
        _text(g, max(b[0], a[0]) + 6, a[1] + 4, f"z = {z:g}", size=10)
    if geom is not None:
        for c in geom.report.contacts:
            px, py = frame.xy(c.point[0], c.point[2])
            _el(g, "circle", {"class": "side-contact", "cx": _f(px), "cy": _f(py), "r": "3", "fill": CONTACT_FILL,
                              "stroke": INK, "stroke-width": "1"})
    _text(g, frame.width - 12, frame.height - 14, "x \u2192, z \u2191", size=10, anchor="end")


def _planes(problem: Problem) -> list[tuple[float, list[int]]]:
    """Distinct finger planes (within the tolerance), lowest first: (z, finger indices)."""
    tol = problem.tol
    out: list[tuple[float, list[int]]] = []
    for i, f in sorted(enumerate(problem.hand.fingers), key=lambda t: (t[1].plane_z, t[0])):
        if out and abs(f.plane_z - out[-1][0]) <= tol:
            out[-1][1].append(i)
        else:
            out.append((f.plane_z, [i]))
    return out
