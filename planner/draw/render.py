"""SVG pictures of problems, grasps and the papers' constructions (pure text, no browser).

Every function returns the SVG document as a ``str`` (no XML declaration, so
``xml.etree.ElementTree.fromstring`` parses it directly). Drawings are deterministic: a fixed
palette, fixed sizes and coordinates printed with a fixed precision.

Coordinates are transformed to screen units here, not by an SVG ``transform``: a point
``(x, y)`` of the problem is drawn at ``(X0 + (x - x_min) s, Y0 + (y_max - y) s)`` with one scale
``s`` (SVG units per problem unit) for both axes, so the y axis points up and the aspect ratio is
equal. Stroke widths, marker sizes and arrow heads are in screen units, so a problem whose whole
size is ``1e-3`` is drawn as large and as legible as one of size 1. The main scale is recorded in
the root ``<svg data-scale="...">``; every panel group also carries its own ``data-scale``.

Public functions
----------------
render_problem(problem, grasps=(), title=None)
    The object, fingers, junctions, contacts, force arrows, bases, headings, legend, scale bar.
render_primary(finger)
    The primary grasped circle and its minimal configuration (seed 000 Figure 4).
render_family(finger, depth)
    The primary circle and its images under the prefix maps (seed 000 Figure 7).
render_reachable(finger, k)
    The reachable endpoints R_K and the convex hull of R_infinity (seed 001 Figure 1).

Element classes (what tests and style sheets can select)
--------------------------------------------------------
``object`` (the object's circle in the main view), ``finger`` (one ``<path>`` per finger with
an extended phalanx, ``data-finger`` = its name), ``junction``, ``base``, ``heading``,
``contact`` (one per verified contact), ``force`` (one per contact with ``alpha > 0``),
``legend``, ``scale-bar`` (``data-length`` = its length in problem units), ``title``.
Cylinder plane panels use ``section``, ``plane-finger``, ``plane-contact``, ``plane-force`` so
the main view's counts stay one per finger / contact. Panels are ``<g class="panel">`` with
``data-view`` (``top``, ``side``, ``plane``, ``primary``, ``family``, ``reachable``) and, in
:func:`render_problem`, ``data-grasp`` (0-based index, absent without grasps).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from itertools import product
from typing import Any

import numpy as np

from ..check.verify import Report, placed_problem, verify
from ..geometry import segment_phalanges, tangent
from ..geometry.kinematics import junctions, phalanx_lengths
from ..model.pose import pose_distance
from ..model.schema import Finger, GraspSpec, Problem, parse_grasp, parse_problem

__all__ = ["render_problem", "render_primary", "render_family", "render_reachable", "PALETTE"]

SVG_NS = "http://www.w3.org/2000/svg"

#: finger colours, in hand order (cycled beyond ten fingers)
PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e",
           "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f")
#: colours of the depths of the self-similar family (depth 0 = the primary circle)
DEPTH_PALETTE = ("#222222", "#1f77b4", "#2ca02c", "#ff7f0e", "#d62728", "#9467bd", "#8c564b")

OBJECT_FILL = "#dde6ef"
OBJECT_STROKE = "#46586b"
REGION_STROKE = "#8a6d3b"
#: the dash pattern of a legend entry drawn dashed
LEGEND_DASH = {"idle": "5,4", "invalid": "3,2", "given": "4,3"}
CONTACT_FILL = "#ffd400"
FORCE_COLOUR = "#111111"
TANGENTIAL_COLOUR = "#c2410c"  # the friction part of a force (docs/conventions.md, friction)
INK = "#222222"
FONT = "sans-serif"

_TARGET = 480.0  # screen size of the main view's larger side
_PAD = 40.0  # padding around a panel's drawing (holds outside force arrows and the scale bar)
_TITLE_H = 30.0
_HEAD_H = 56.0  # document heading (title line and subtitle line) above the panels
_GAP = 16.0
_LEGEND_W = 190.0
_FINGER_W = 3.0
_JUNCTION_R = 2.6
_CONTACT_R = 4.5
_PER_ROW = 3  # circle problems: grasp panels per row
_SMALL = 0.5  # scale of the cylinder plane panels relative to the main view


# --------------------------------------------------------------------------------------------
# low-level helpers
# --------------------------------------------------------------------------------------------


def _f(v: float) -> str:
    """A screen coordinate: two decimals, no ``-0.00``."""
    s = f"{v:.2f}"
    return "0.00" if s == "-0.00" else s


def _g(v: float) -> str:
    """An exact-ish number (radii, scales): 12 significant digits."""
    return f"{v:.12g}"


def _el(parent: ET.Element, tag: str, attrs: dict[str, Any] | None = None, text: str | None = None) -> ET.Element:
    e = ET.SubElement(parent, tag, {k: str(v) for k, v in (attrs or {}).items()})
    if text is not None:
        e.text = text
    return e


def _text(parent: ET.Element, x: float, y: float, text: str, size: float = 12, cls: str | None = None,
          anchor: str = "start", weight: str | None = None, fill: str = INK) -> ET.Element:
    attrs: dict[str, Any] = {"x": _f(x), "y": _f(y), "font-family": FONT, "font-size": _g(size), "fill": fill}
    if anchor != "start":
        attrs["text-anchor"] = anchor
    if weight:
        attrs["font-weight"] = weight
    if cls:
        attrs = {"class": cls, **attrs}
    return _el(parent, "text", attrs, text)


def _text_width(text: str, size: float) -> float:
    """A generous estimate of a text's width (sans-serif, average glyph 0.6 em) plus margins."""
    return 0.56 * size * len(text) + 2 * _GAP


def _colour(i: int) -> str:
    return PALETTE[i % len(PALETTE)]


@dataclass
class _Box:
    """An axis-aligned box in problem units."""

    xmin: float = math.inf
    xmax: float = -math.inf
    ymin: float = math.inf
    ymax: float = -math.inf

    def add(self, x: float, y: float) -> None:
        self.xmin, self.xmax = min(self.xmin, x), max(self.xmax, x)
        self.ymin, self.ymax = min(self.ymin, y), max(self.ymax, y)

    def add_points(self, pts: Iterable[complex]) -> None:
        for p in pts:
            self.add(p.real, p.imag)

    def add_circle(self, c: complex, r: float) -> None:
        self.add(c.real - r, c.imag - r)
        self.add(c.real + r, c.imag + r)

    @property
    def empty(self) -> bool:
        return not self.xmin <= self.xmax

    def padded(self, rel: float = 0.05) -> _Box:
        """The box grown by ``rel`` of its larger side (a point gets a unit-free size 1e-9)."""
        if self.empty:
            return _Box(-1.0, 1.0, -1.0, 1.0)
        w, h = self.xmax - self.xmin, self.ymax - self.ymin
        m = max(w, h)
        if not m > 0:
            m = max(abs(self.xmin), abs(self.ymin), 1e-9)
        d = rel * m
        out = _Box(self.xmin - d, self.xmax + d, self.ymin - d, self.ymax + d)
        # keep a sliver from collapsing to zero height or width
        if out.xmax - out.xmin < 0.2 * m:
            cx = 0.5 * (out.xmin + out.xmax)
            out.xmin, out.xmax = cx - 0.1 * m, cx + 0.1 * m
        if out.ymax - out.ymin < 0.2 * m:
            cy = 0.5 * (out.ymin + out.ymax)
            out.ymin, out.ymax = cy - 0.1 * m, cy + 0.1 * m
        return out

    @property
    def w(self) -> float:
        return self.xmax - self.xmin

    @property
    def h(self) -> float:
        return self.ymax - self.ymin


def _fit_scale(box: _Box, target: float = _TARGET) -> float:
    return target / max(box.w, box.h)


@dataclass
class _Frame:
    """Problem -> panel-local screen coordinates (y up in the problem, down on screen)."""

    box: _Box
    scale: float

    def xy(self, x: float, y: float) -> tuple[float, float]:
        return _PAD + (x - self.box.xmin) * self.scale, _TITLE_H + _PAD + (self.box.ymax - y) * self.scale

    def c(self, p: complex) -> tuple[float, float]:
        return self.xy(p.real, p.imag)

    @property
    def width(self) -> float:
        return self.box.w * self.scale + 2 * _PAD

    @property
    def height(self) -> float:
        return self.box.h * self.scale + 2 * _PAD + _TITLE_H


def _panel(parent: ET.Element, x: float, y: float, frame: _Frame, view: str, title: str,
           extra: dict[str, Any] | None = None) -> ET.Element:
    attrs: dict[str, Any] = {"class": "panel", "data-view": view, "data-scale": _g(frame.scale)}
    attrs.update(extra or {})
    attrs["transform"] = f"translate({_f(x)},{_f(y)})"
    g = _el(parent, "g", attrs)
    _el(g, "rect", {"class": "frame", "x": "0.50", "y": "0.50", "width": _f(frame.width - 1),
                    "height": _f(frame.height - 1), "fill": "#ffffff", "stroke": "#c8c8c8", "stroke-width": "1"})
    _text(g, 10, 20, title, size=13, cls="title", weight="bold")
    return g


def _nice_length(target: float) -> float:
    """The largest 1, 2 or 5 times a power of ten not above ``target``."""
    if not target > 0:
        return 1.0
    p = 10.0 ** math.floor(math.log10(target))
    for m in (5.0, 2.0, 1.0):
        if m * p <= target * (1 + 1e-12):
            return m * p
    return p  # pragma: no cover


def _scale_bar(g: ET.Element, frame: _Frame) -> None:
    length = _nice_length(0.25 * frame.box.w)
    px = length * frame.scale
    x0, y0 = 12.0, frame.height - 14.0
    sb = _el(g, "g", {"class": "scale-bar", "data-length": _g(length)})
    _el(sb, "path", {"d": f"M{_f(x0)},{_f(y0 - 5)}v5h{_f(px)}v-5", "fill": "none", "stroke": INK,
                     "stroke-width": "1.5"})
    _text(sb, x0 + px / 2, y0 - 8, f"{length:g}", size=11, anchor="middle")


def _arrow(parent: ET.Element, x1: float, y1: float, x2: float, y2: float, cls: str, colour: str,
           width: float = 1.8, attrs: dict[str, Any] | None = None) -> ET.Element:
    """One ``<path>``: the shaft (stroked) and a filled head at (x2, y2)."""
    dx, dy = x2 - x1, y2 - y1
    n = math.hypot(dx, dy)
    ux, uy = (dx / n, dy / n) if n > 0 else (1.0, 0.0)
    hl = min(9.0, 0.5 * n)
    hw = 0.45 * hl
    bx, by = x2 - ux * hl, y2 - uy * hl
    d = (f"M{_f(x1)},{_f(y1)}L{_f(bx)},{_f(by)}"
         f"M{_f(x2)},{_f(y2)}L{_f(bx - uy * hw)},{_f(by + ux * hw)}L{_f(bx + uy * hw)},{_f(by - ux * hw)}Z")
    a: dict[str, Any] = {"class": cls}
    a.update(attrs or {})
    a.update({"d": d, "fill": colour, "stroke": colour, "stroke-width": _g(width), "stroke-linejoin": "round"})
    return _el(parent, "path", a)


def _svg_root(width: float, height: float, scale: float, title: str, kind: str) -> ET.Element:
    root = ET.Element("svg", {
        "xmlns": SVG_NS,
        "version": "1.1",
        "width": _f(width),
        "height": _f(height),
        "viewBox": f"0 0 {_f(width)} {_f(height)}",
        "data-scale": _g(scale),
        "data-kind": kind,
    })
    _el(root, "title", None, title)
    _el(root, "rect", {"class": "background", "x": "0", "y": "0", "width": _f(width), "height": _f(height),
                       "fill": "#fafafa"})
    return root


def _serialise(root: ET.Element) -> str:
    ET.indent(root, space=" ")
    return ET.tostring(root, encoding="unicode") + "\n"


def _legend(parent: ET.Element, x: float, y: float, entries: Sequence[tuple[str, str, str]]) -> float:
    """A legend box at (x, y); ``entries`` are (kind, colour, label). Returns its height."""
    row = 20.0
    h = 30.0 + row * len(entries)
    g = _el(parent, "g", {"class": "legend", "transform": f"translate({_f(x)},{_f(y)})"})
    _el(g, "rect", {"x": "0.50", "y": "0.50", "width": _f(_LEGEND_W - 1), "height": _f(h - 1), "fill": "#ffffff",
                    "stroke": "#c8c8c8", "stroke-width": "1"})
    _text(g, 10, 19, "legend", size=12, weight="bold")
    for i, (kind, colour, label) in enumerate(entries):
        cy = 36.0 + row * i
        item = _el(g, "g", {"class": f"legend-item legend-{kind}"})
        if kind in ("finger", "parent", "idle"):
            a: dict[str, Any] = {"d": f"M10,{_f(cy)}h26", "stroke": colour, "stroke-width": _g(_FINGER_W),
                                 "fill": "none", "stroke-linecap": "round"}
            if kind in LEGEND_DASH:
                a["stroke-dasharray"] = LEGEND_DASH[kind]
            if kind == "parent":
                a["stroke-opacity"] = "0.4"
            _el(item, "path", a)
        elif kind == "contact":
            _el(item, "circle", {"cx": "23", "cy": _f(cy), "r": _g(_CONTACT_R), "fill": CONTACT_FILL,
                                 "stroke": INK, "stroke-width": "1.2"})
        elif kind in ("force", "tangential"):
            _arrow(item, 8, cy, 38, cy, "legend-arrow", colour, width=1.8 if kind == "force" else 1.5)
        elif kind in ("object", "circle", "invalid", "hull", "given"):
            a = {"cx": "23", "cy": _f(cy), "r": "7", "fill": OBJECT_FILL if kind in ("object", "hull") else "none",
                 "stroke": colour, "stroke-width": "1.5"}
            if kind in LEGEND_DASH:
                a["stroke-dasharray"] = LEGEND_DASH[kind]
            _el(item, "circle", a)
        elif kind == "region":
            _el(item, "rect", {"x": "14", "y": _f(cy - 7), "width": "18", "height": "14", "fill": "none",
                               "stroke": colour, "stroke-width": "1", "stroke-dasharray": "2,3"})
        elif kind == "points":
            _el(item, "rect", {"x": "20", "y": _f(cy - 2), "width": "4", "height": "4", "fill": colour})
        elif kind == "base":
            _el(item, "rect", {"x": "18", "y": _f(cy - 5), "width": "10", "height": "10", "fill": "#ffffff",
                               "stroke": colour, "stroke-width": "2"})
        _text(item, 46, cy + 4, label, size=11)
    return h


# --------------------------------------------------------------------------------------------
# grasps: normalisation and verified geometry
# --------------------------------------------------------------------------------------------


def _grasp_list(grasps: Any) -> list[Any]:
    """Accept one grasp, a sequence of grasps, a PlanResult or a result dict."""
    if grasps is None:
        return []
    if isinstance(grasps, GraspSpec):
        return [grasps]
    if isinstance(grasps, dict):
        if "fingers" in grasps:
            return [grasps]
        if isinstance(grasps.get("grasps"), list):
            return list(grasps["grasps"])
        raise ValueError('a grasp dict needs "fingers" (a result dict needs "grasps")')
    if hasattr(grasps, "candidate") and hasattr(grasps, "report"):  # a single PlannedGrasp
        return [grasps]
    if hasattr(grasps, "grasps") and hasattr(grasps, "status"):  # a PlanResult
        return list(grasps.grasps)
    return list(grasps)


def _to_spec(problem: Problem, grasp: Any) -> GraspSpec:
    if hasattr(grasp, "candidate") and hasattr(grasp, "report"):  # PlannedGrasp
        return grasp.candidate.spec(problem)
    return parse_grasp(grasp)


@dataclass
class _FingerGeom:
    index: int
    finger: Finger
    x: np.ndarray  # junctions x_0..x_K (complex)
    u: tuple[int, ...]
    interacting: bool

    @property
    def chain(self) -> list[complex]:
        """x_0 and the end of every extended phalanx: the drawn polyline."""
        return [complex(self.x[0])] + [complex(self.x[k + 1]) for k in range(len(self.u)) if self.u[k]]

    @property
    def extended(self) -> bool:
        return any(self.u)


@dataclass
class _GraspGeom:
    report: Report
    fingers: list[_FingerGeom]
    #: where the grasp holds the object (a free pose's, a near miss's), None: at the problem's pose
    placed: Any = None
    pose_distance: float | None = None


def _grasp_geometry(problem: Problem, spec: GraspSpec) -> _GraspGeom:
    """Verify the grasp and recompute every drawn point from the controls (nothing is trusted)."""
    report = verify(problem, spec)
    by_name = {fc.name: fc for fc in spec.fingers}
    out = []
    for i, f in enumerate(problem.hand.fingers):
        fc = by_name.get(f.name)
        if fc is None or f.name not in report.junctions:  # missing or malformed: the verdict says so
            continue
        segs = set(segment_phalanges(f, fc.u))
        u = tuple(int(k in segs) for k in range(len(fc.u)))  # which phalanges are drawn as segments
        out.append(_FingerGeom(i, f, junctions(f, fc.u, fc.v), u, problem.interacting(f)))
    placed = placed_problem(problem, spec)
    placed = placed.object if placed is not None else None
    distance = pose_distance(problem.object, placed) if placed is not None else None
    return _GraspGeom(report, out, placed, distance)


def _idle_fingers(problem: Problem) -> list[_FingerGeom]:
    """Without a grasp: every finger fully extended and un-rotated (drawn dashed, for scale)."""
    out = []
    for i, f in enumerate(problem.hand.fingers):
        k = f.phalanges
        out.append(_FingerGeom(i, f, junctions(f, [1] * k, [0] * k), (1,) * k, problem.interacting(f)))
    return out


def _verdict(report: Report) -> str:
    if report.valid:
        return f"valid, {len(report.contacts)} contacts"
    kinds = sorted(report.kinds())
    return "INVALID (" + ", ".join(kinds) + ")"


# --------------------------------------------------------------------------------------------
# drawing a view of fingers and an object
# --------------------------------------------------------------------------------------------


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
    for c1, c2 in zip(contacts, contacts[1:], strict=False):  # a line contact: the overlap, end to end
        if c1.end == 1 and c2.end == 2 and (c1.finger, c1.phalanx) == (c2.finger, c2.phalanx):
            (ax, ay), (bx, by) = frame.xy(c1.point[0], c1.point[1]), frame.xy(c2.point[0], c2.point[1])
            _el(g, "path", {"class": f"{prefix}line-contact", "data-finger": c1.finger, "data-phalanx": c1.phalanx,
                            "d": f"M{_f(ax)},{_f(ay)}L{_f(bx)},{_f(by)}", "stroke": CONTACT_FILL,
                            "stroke-width": "5", "stroke-linecap": "round", "opacity": "0.8", "fill": "none"})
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


# --------------------------------------------------------------------------------------------
# render_problem
# --------------------------------------------------------------------------------------------


def render_problem(problem: Problem | dict[str, Any], grasps: Any = (), title: str | None = None) -> str:
    """Draw a problem and zero or more grasps as an SVG document.

    Parameters
    ----------
    problem : Problem or dict
        The problem (validated with :func:`planner.model.schema.parse_problem`).
    grasps : optional
        Zero or more grasps: :class:`planner.check.result.PlannedGrasp` (e.g. ``result.grasps``), grasp
        dicts of the result JSON (``{"fingers": [{"name", "u", "v", "alpha", ...}]}``; extra keys
        such as ``junctions`` or ``contacts`` are ignored) or :class:`planner.model.schema.GraspSpec`.
        A single grasp, a :class:`planner.check.result.PlanResult` or a whole result dict are accepted
        too. Every grasp is checked with :func:`planner.check.verify.verify`: junctions are recomputed
        from ``(u, v)`` and contacts, normals and alphas come from its report, never from input
        coordinates.
    title : str, optional
        The document's heading (default: the problem's name).

    Returns
    -------
    str
        The SVG document.

    Notes
    -----
    Layout: one panel per grasp, all at the same scale (fitted to everything drawn in every
    panel) so they compare directly; circle problems put up to three panels side by side per
    row, cylinder problems one row of views per grasp. To draw only one grasp, pass only it.
    Without grasps the row shows the object, the bases and headings, and each finger fully
    extended and un-rotated as a dashed outline (class ``finger idle``) for its reach.

    A row is a ``top`` view of the plane (every finger; a finger whose plane misses the object is
    dashed). Its title holds the verifier's verdict: ``valid, n contacts`` or ``INVALID (kinds)``.
    For a cylinder the row also holds a ``side`` view (elevation on the x-z plane: the cylinder
    as a rectangle, each finger as a segment at its height, contacts as dots) and one small
    ``plane`` panel (half the scale) per distinct finger plane: the circular section at that
    height with only that plane's fingers, contacts and forces.

    In the top view each finger with an extended phalanx is one ``<path class="finger">``
    through ``x_0`` and the ends of its extended phalanges (retracted phalanges do not move the
    tip, so this is the chain of extended segments), junctions are dots, the base a square and
    the heading a dashed arrow. Contacts are ``<circle class="contact">``; forces on the object
    are ``<path class="force">`` arrows along the in-plane force ``alpha n + beta t``, of length
    its modulus times 0.7 radius, from the contact into the object, or, for a circle under 60
    screen units of radius, that modulus times 32 screen units pushing onto the contact from
    outside; with friction, ``<path class="tangential">`` draws the part ``beta t`` alone from
    the contact (docs/conventions.md, friction). The object is
    ``<circle class="object" r="radius * data-scale">``. One legend and, per panel, a scale
    bar (``data-length`` in problem units).
    """
    root, _views = _problem_tree(problem, grasps, title)
    return _serialise(root)


def _problem_tree(problem: Problem | dict[str, Any], grasps: Any, title: str | None, subtitle: str | None = None
                  ) -> tuple[ET.Element, list[tuple[ET.Element, _Frame, str]]]:
    """The SVG tree of :func:`render_problem` and its panels (group, frame, view)."""
    problem = parse_problem(problem)
    miss = grasps.get("near_miss") if isinstance(grasps, dict) and not grasps.get("grasps") else None
    if miss and miss.get("grasp") is not None:  # a near miss is drawn as a free pose of its box
        data = problem.model_dump(mode="json")
        data["object"]["free"] = {"center": float(problem.object.size)}
        problem, grasps = parse_problem(data), [miss["grasp"]]
        if subtitle is None:
            subtitle = f"{problem.name}: no grasp at the given pose; its near miss"
    specs = [_to_spec(problem, g) for g in _grasp_list(grasps)]
    geoms = [_grasp_geometry(problem, s) for s in specs]
    obj = problem.object
    cyl = obj.extruded
    tol = problem.tol

    rows: list[tuple[_GraspGeom | None, list[_FingerGeom]]]
    rows = [(gm, gm.fingers) for gm in geoms] if geoms else [(None, _idle_fingers(problem))]

    # one scale for every main and side view: fit the union of everything drawn
    top_box = _Box()
    top_box.add_circle(obj.center_c, obj.size)
    region = _region_corners(obj)
    if region is not None:
        top_box.add_points(region)
    for gm in geoms:
        if gm.placed is not None:
            top_box.add_circle(gm.placed.center_c, gm.placed.size)
    side_box = _Box()
    for _gm, fingers in rows:
        for fg in fingers:
            top_box.add_points(fg.chain)
            if cyl:
                for p in fg.chain:
                    side_box.add(p.real, fg.finger.plane_z)
    top_box = top_box.padded()
    scale = _fit_scale(top_box)
    if cyl:
        xa, xb = _x_extent(obj)
        side_box.add(xa, obj.z_min)  # type: ignore[union-attr]
        side_box.add(xb, obj.z_max)  # type: ignore[union-attr]
        side_box = side_box.padded()
        side_box.xmin, side_box.xmax = top_box.xmin, top_box.xmax
        side_scale = min(scale, _TARGET / side_box.h)
    planes = _planes(problem) if cyl else []

    # lay the rows out
    panels: list[tuple[float, float, Any]] = []  # (x, y, drawer)
    y = _HEAD_H
    width = 0.0
    x, row_h = _GAP, 0.0
    for gi, (gm, fingers) in enumerate(rows):
        top = _Frame(top_box, scale)
        if cyl or (gi and gi % _PER_ROW == 0):  # a new row: every grasp of a cylinder, else every third
            if gi:
                y += row_h + _GAP
            x, row_h = _GAP, 0.0
        row_h = max(row_h, top.height)
        panels.append((x, y, ("top", gi, gm, fingers, top)))
        x += top.width + _GAP
        if cyl:
            side = _Frame(side_box, side_scale)
            panels.append((x, y, ("side", gi, gm, fingers, side)))
            x += side.width + _GAP
            row_h = max(row_h, side.height)
            # small plane panels in columns that fit the row's height
            col_y, col_w = y, 0.0
            for z, idx in planes:
                pf = [fg for fg in fingers if fg.index in idx]
                box = _Box()
                if obj.meets_plane(z, tol):
                    box.add_circle(obj.center_c, obj.size)
                for fg in pf:
                    box.add_points(fg.chain)
                frame = _Frame(box.padded(), scale * _SMALL)
                if col_y > y and col_y + frame.height > y + row_h:
                    x += col_w + _GAP
                    col_y, col_w = y, 0.0
                panels.append((x, col_y, ("plane", gi, gm, pf, frame, z)))
                col_y += frame.height + _GAP
                col_w = max(col_w, frame.width)
                row_h = max(row_h, col_y - _GAP - y)
            x += col_w + _GAP
        width = max(width, x)
    y += row_h + _GAP

    finger_entries = [("finger", _colour(i), f.name) for i, f in enumerate(problem.hand.fingers)]
    entries = [("object", OBJECT_STROKE, "object" if not cyl else "object (section)"), *finger_entries,
               ("base", INK, "base (heading dashed)")]
    if region is not None or any(gm.placed is not None for gm in geoms):
        entries += [("region", REGION_STROKE, "free region (centre box)"), ("given", OBJECT_STROKE, "given pose")]
    if geoms:
        entries += [("contact", INK, "contact"), ("force", FORCE_COLOUR, "force, length \u221d |F|")]
        if any(abs(c.tangential[0]) > problem.tol for g in geoms for c in g.report.contacts):
            entries += [("tangential", TANGENTIAL_COLOUR, "friction (tangential) part")]
    else:
        entries += [("idle", INK, "reach (all extended)")]
    legend_h = 30.0 + 20.0 * len(entries)
    heading = title if title is not None else problem.name
    shape = _shape_words(obj)
    if subtitle is None:
        subtitle = (f"{problem.name}: {shape}, centre ({obj.center_c.real:g}, {obj.center_c.imag:g}); "
                    f"{len(problem.hand.fingers)} finger(s); tolerance {tol:g}")
    total_w = max(width + _LEGEND_W + _GAP, _text_width(heading, 16), _text_width(subtitle or "", 11))
    total_h = max(y, _HEAD_H + legend_h + _GAP)

    root = _svg_root(total_w, total_h, scale, heading, "problem")
    root.set("data-grasps", str(len(geoms)))
    _text(root, _GAP, 26, heading, size=16, cls="title", weight="bold")
    _text(root, _GAP, 44, subtitle, size=11, cls="subtitle")

    views: list[tuple[ET.Element, _Frame, str]] = []
    for px, py, spec in panels:
        view, gi = spec[0], spec[1]
        gm: _GraspGeom | None = spec[2]
        fingers: list[_FingerGeom] = spec[3]
        frame: _Frame = spec[4]
        label = f"grasp {gi + 1}: {_verdict(gm.report)}" if gm is not None else "problem (no grasp)"
        if gm is not None and gm.pose_distance is not None:
            label += f", pose distance {gm.pose_distance:.3g}"
        extra = {"data-grasp": gi} if gm is not None else {}
        if gm is not None:
            extra["data-valid"] = "true" if gm.report.valid else "false"
        if view == "top":
            g = _panel(root, px, py, frame, "top", label if not cyl else f"{label} \u2014 top view", extra)
            if gm is not None and gm.placed is not None:  # the given pose dashed, the found one solid
                _draw_object(g, frame, gm.placed, "object")
                _draw_object(g, frame, obj, "given", {"stroke-dasharray": "4,3", "fill": "none"})
            else:
                _draw_object(g, frame, obj, "object")
            if region is not None:
                _draw_region(g, frame, region)
            _draw_fingers(g, frame, fingers, "", idle=gm is None)
            if gm is not None:
                _draw_contacts(g, frame, gm.report, obj.size, {fg.finger.name for fg in fingers}, "", tol)
        elif view == "side":
            g = _panel(root, px, py, frame, "side", "side view (x, z)", extra)
            _draw_side(g, frame, problem, gm, fingers)
        else:
            z = spec[5]
            meets = obj.meets_plane(z, tol)
            g = _panel(root, px, py, frame, "plane", f"z = {z:g}" + ("" if meets else " (misses object)"),
                       {**extra, "data-z": _g(z)})
            if meets:
                _draw_object(g, frame, obj, "section")
            _draw_fingers(g, frame, fingers, "plane-", idle=gm is None)
            if gm is not None:
                _draw_contacts(g, frame, gm.report, obj.size, {fg.finger.name for fg in fingers}, "plane-", tol)
        _scale_bar(g, frame)
        views.append((g, frame, view))

    _legend(root, width, _HEAD_H, entries)
    return root, views


# --------------------------------------------------------------------------------------------
# the papers' pictures
# --------------------------------------------------------------------------------------------


def render_primary(finger: Finger | dict[str, Any]) -> str:
    """The primary grasped circle of a finger with its minimal configuration (seed 000 Fig. 4).

    Parameters
    ----------
    finger : Finger or dict
        Any finger (:func:`planner.theory.primary_circle` handles every law, base and heading).

    Returns
    -------
    str
        The SVG of :func:`render_problem` for the circle and the minimal primary configuration
        (``K = min_phalanges``), so contacts and forces are the verifier's; the lines of the
        contact phalanges are prolonged as thin dashed lines (class ``prolongation``). When the
        circle does not exist (Theorem 15) but its construction is defined, the circle is drawn
        with the configuration of ``K = J + 1`` phalanges and the title says why; otherwise
        ``ValueError``.
    """
    from ..theory import circle_problem, primary_circle, primary_controls, with_phalanges

    finger = finger if isinstance(finger, Finger) else Finger.model_validate(finger)
    pc = primary_circle(finger)
    if pc.center is None or pc.radius is None:
        raise ValueError(f"no primary grasped circle: {pc.message}")
    if pc.exists:
        k = pc.min_phalanges or finger.phalanges
        u, v, alpha = pc.u, pc.v, pc.alpha
        heading = f"primary grasped circle of {finger.name}"
        law = finger.lengths if isinstance(finger.lengths, str) else "explicit"
        alphas = tuple(round(a, 6) for a in pc.alphas)
        note = (f"rho = {finger.rho:g}, omega = {finger.omega:.6g}, {law} lengths: r = {pc.radius:.6g}, "
                f"J = {pc.J}, minimal K = {k}, contact phalanges {pc.contacts}, alphas {alphas}")
        if pc.message:
            note += f"; {pc.message}"
    else:
        k = pc.J + 1
        u, v = primary_controls(finger.omega, k)
        alpha = tuple([0.0] * k)
        heading = f"no primary grasped circle for {finger.name}"
        note = pc.message
    kf = with_phalanges(finger, k)
    problem = circle_problem([kf], pc.center, pc.radius, name="primary")
    grasp = {"fingers": [{"name": finger.name, "u": list(u), "v": list(v), "alpha": list(alpha)}]}
    root, views = _problem_tree(problem, [grasp], heading, note)
    root.set("data-kind", "primary")
    g, frame, _view = views[0]
    g.set("data-view", "primary")
    contacts = pc.contacts if pc.exists and pc.contacts else (1, pc.J, pc.J + 1)
    x = junctions(kf, u, v)
    reach = 2.0 * max(frame.box.w, frame.box.h)
    group = ET.Element("g", {"class": "prolongations", "clip-path": "url(#clip-primary)"})
    for ph in contacts:
        a, b = complex(x[ph - 1]), complex(x[ph])
        if not 1 <= ph <= len(u) or abs(b - a) == 0:
            continue
        dvec = (b - a) / abs(b - a)
        p, q = frame.c(a - dvec * reach), frame.c(b + dvec * reach)
        _el(group, "path", {"class": "prolongation", "data-phalanx": ph,
                            "d": f"M{_f(p[0])},{_f(p[1])}L{_f(q[0])},{_f(q[1])}", "fill": "none",
                            "stroke": "#9aa5b1", "stroke-width": "0.8", "stroke-dasharray": "4,3"})
    clip = ET.SubElement(ET.SubElement(g, "defs"), "clipPath", {"id": "clip-primary"})
    _el(clip, "rect", {"x": _f(_PAD / 2), "y": _f(_TITLE_H), "width": _f(frame.width - _PAD),
                       "height": _f(frame.height - _TITLE_H - _PAD / 2)})
    g.insert(2, group)  # under the object and the finger
    return _serialise(root)


def render_family(finger: Finger | dict[str, Any], depth: int) -> str:
    """The primary circle and its self-similar family (seed 000 Proposition 19, Figure 7).

    Parameters
    ----------
    finger : Finger or dict
        A finger with the geometric law whose primary grasped circle exists.
    depth : int
        ``0..6``: draw the images of the primary circle under every prefix map
        ``g_{p_1} o ... o g_{p_n}`` (:func:`planner.theory.prepend_map`) with ``n <= depth``,
        each ``p in {0,1}^2``: ``4 + 16 + ... + 4^depth`` child circles.

    Returns
    -------
    str
        The SVG: the primary configuration faintly (``<path class="parent">``), the primary
        circle (``<circle class="primary">``), and one ``<circle class="child">`` per image with
        ``data-depth`` and ``data-prefix`` (e.g. ``"10 11"``: the prepended ``(u, v)`` pairs,
        first phalanx first), coloured by depth. A child whose configuration (prefix + primary
        configuration, alphas 0 on the prefix) is not a valid grasp per
        :func:`planner.theory.self_similar_family` gets the class ``child invalid`` and a dashed
        outline (Remark 20: none for ``omega = 2 pi/3, 2 <= rho < 3``).
    """
    from ..theory import prepend_map, primary_circle, self_similar_family

    finger = finger if isinstance(finger, Finger) else Finger.model_validate(finger)
    if not 0 <= int(depth) <= 6:
        raise ValueError(f"depth must be 0..6 (got {depth})")
    depth = int(depth)
    if finger.lengths != "geometric":
        raise ValueError("the self-similar family needs the geometric law (lengths='geometric')")
    pc = primary_circle(finger)
    if not pc.exists or pc.center is None or pc.radius is None:
        raise ValueError(f"no primary grasped circle: {pc.message}")
    kids = self_similar_family(finger, pc.u, pc.v, pc.alpha, pc.center, pc.radius, depth)
    valid = {c.prefix for c in kids}
    circles: list[tuple[tuple[tuple[int, int], ...], complex, float]] = []
    for n in range(1, depth + 1):
        for prefix in product(((0, 0), (0, 1), (1, 0), (1, 1)), repeat=n):
            c = complex(pc.center)
            for pu, pv in reversed(prefix):
                c = complex(prepend_map(finger, pu, pv, c))
            circles.append((prefix, c, pc.radius / finger.rho**n))
    from ..theory import with_phalanges

    kf = with_phalanges(finger, len(pc.u))
    x = junctions(kf, pc.u, pc.v)
    chain = [complex(x[0])] + [complex(x[k + 1]) for k in range(len(pc.u)) if pc.u[k]]
    box = _Box()
    box.add_points(chain)
    box.add_circle(pc.center, pc.radius)
    for _p, c, r in circles:
        box.add_circle(c, r)
    frame = _Frame(box.padded(), _fit_scale(box.padded(), 560.0))
    n_valid = sum(1 for p, _c, _r in circles if p in valid)
    heading = (f"self-similar family of {finger.name} (rho = {finger.rho:g}, omega = {finger.omega:.6g}): "
               f"depth \u2264 {depth}")
    entries = [("parent", "#7f7f7f", "primary configuration"), ("circle", DEPTH_PALETTE[0], "primary circle")]
    entries += [("circle", DEPTH_PALETTE[n % len(DEPTH_PALETTE)], f"depth {n}: {4 ** n} circles")
                for n in range(1, depth + 1)]
    if n_valid < len(circles):
        entries.append(("invalid", INK, "not a grasp"))
    legend_h = 30.0 + 20.0 * len(entries)
    w = max(_GAP + frame.width + _GAP + _LEGEND_W + _GAP, _text_width(heading, 15))
    h = max(_HEAD_H + frame.height + _GAP, _HEAD_H + legend_h + _GAP)
    root = _svg_root(w, h, frame.scale, heading, "family")
    root.set("data-depth", str(depth))
    root.set("data-circles", str(len(circles)))
    root.set("data-valid", str(n_valid))
    _text(root, _GAP, 26, heading, size=15, cls="title", weight="bold")
    g = _panel(root, _GAP, _HEAD_H, frame, "family",
               f"{len(circles)} child circles, {n_valid} grasped (Proposition 19)")
    d = "M" + "L".join(f"{_f(a)},{_f(b)}" for a, b in (frame.c(p) for p in chain))
    _el(g, "path", {"class": "parent", "data-finger": finger.name, "d": d, "fill": "none", "stroke": "#7f7f7f",
                    "stroke-opacity": "0.4", "stroke-width": _g(_FINGER_W), "stroke-linecap": "round",
                    "stroke-linejoin": "round"})
    cx, cy = frame.c(pc.center)
    _el(g, "circle", {"class": "primary", "cx": _f(cx), "cy": _f(cy), "r": _g(pc.radius * frame.scale),
                      "fill": OBJECT_FILL, "fill-opacity": "0.6", "stroke": DEPTH_PALETTE[0], "stroke-width": "1.5"})
    for prefix, c, r in circles:
        n = len(prefix)
        cx, cy = frame.c(c)
        ok = prefix in valid
        attrs: dict[str, Any] = {"class": "child" if ok else "child invalid", "data-depth": n,
                                 "data-prefix": " ".join(f"{pu}{pv}" for pu, pv in prefix),
                                 "cx": _f(cx), "cy": _f(cy), "r": _g(r * frame.scale), "fill": "none",
                                 "stroke": DEPTH_PALETTE[n % len(DEPTH_PALETTE)],
                                 "stroke-width": _g(max(0.6, 1.4 - 0.2 * n))}
        if not ok:
            attrs["stroke-dasharray"] = "3,2"
        _el(g, "circle", attrs)
    return _finish_single(root, g, frame, finger, entries)


def render_reachable(finger: Finger | dict[str, Any], k: int, max_points: int = 20000) -> str:
    """The reachable endpoints R_K and the convex hull of R_infinity (seed 001 Figure 1).

    Parameters
    ----------
    finger : Finger or dict
        Any finger; its own ``phalanges`` is ignored, ``k`` is used.
    k : int
        ``0..12``: the 4^k endpoints of :func:`planner.theory.reachable_endpoints`.
    max_points : int
        At most this many points are drawn. Endpoints are first merged on a half screen unit
        grid (coincident points, e.g. from invisible rotations, are drawn once); if more remain,
        an evenly spaced deterministic subset of the sorted grid cells is kept.

    Returns
    -------
    str
        The SVG: one ``<path class="points">`` holding one small square per drawn point
        (``data-points`` = how many, ``data-total`` = 4^k, ``data-distinct`` = grid cells), the
        hull of the asymptotic set as ``<polygon class="hull">`` (``data-vertices``) with one
        ``<circle class="hull-vertex">`` per vertex, and the base. For a law without an
        asymptotic hull (explicit lengths; fibonacci with ``rho <= phi``) the hull is omitted and
        the title says so.
    """
    from ..theory import asymptotic_hull, reachable_endpoints

    finger = finger if isinstance(finger, Finger) else Finger.model_validate(finger)
    k = int(k)
    if isinstance(finger.lengths, list) and k > len(finger.lengths):
        raise ValueError(f"an explicit length list of {len(finger.lengths)} entries cannot give K = {k}")
    pts = reachable_endpoints(finger, k)
    try:
        hull = asymptotic_hull(finger).vertices
        hull_note = f"conv(R\u221e): {len(hull)} vertices"
    except ValueError as exc:
        hull = None
        hull_note = f"no asymptotic hull ({exc})"
    box = _Box()
    box.add(float(pts.real.min()), float(pts.imag.min()))
    box.add(float(pts.real.max()), float(pts.imag.max()))
    if hull is not None:
        box.add_points(hull)
    box.add_points([finger.base_c])
    pbox = box.padded()
    frame = _Frame(pbox, _fit_scale(pbox, 560.0))
    # merge on a half-unit screen grid, then thin evenly
    qx = np.floor((pts.real - pbox.xmin) * frame.scale * 2).astype(np.int64)
    qy = np.floor((pbox.ymax - pts.imag) * frame.scale * 2).astype(np.int64)
    cells = np.unique(qx * (1 << 31) + qy)
    distinct = len(cells)
    if distinct > max_points:
        cells = cells[np.linspace(0, distinct - 1, max_points).round().astype(np.int64)]
    cx = (cells >> 31) / 2.0 + _PAD
    cy = (cells & ((1 << 31) - 1)) / 2.0 + _PAD + _TITLE_H
    heading = (f"reachable endpoints R_{k} of {finger.name} (rho = {finger.rho:g}, omega = {finger.omega:.6g}, "
               f"{finger.lengths if isinstance(finger.lengths, str) else 'explicit'})")
    entries = [("points", PALETTE[0], f"R_{k} ({len(cells)} drawn)")]
    if hull is not None:
        entries.append(("hull", OBJECT_STROKE, "hull of R\u221e"))
    entries.append(("base", INK, "base"))
    w = max(_GAP + frame.width + _GAP + _LEGEND_W + _GAP, _text_width(heading, 15))
    h = max(_HEAD_H + frame.height + _GAP, _HEAD_H + 30.0 + 20.0 * len(entries) + _GAP)
    root = _svg_root(w, h, frame.scale, heading, "reachable")
    _text(root, _GAP, 26, heading, size=15, cls="title", weight="bold")
    g = _panel(root, _GAP, _HEAD_H, frame, "reachable", f"{distinct} distinct cells; {hull_note}")
    if hull is not None:
        poly = " ".join(f"{_f(a)},{_f(b)}" for a, b in (frame.c(p) for p in hull))
        _el(g, "polygon", {"class": "hull", "data-vertices": len(hull), "points": poly, "fill": OBJECT_FILL,
                           "fill-opacity": "0.5", "stroke": OBJECT_STROKE, "stroke-width": "1.5",
                           "stroke-linejoin": "round"})
    d = "".join(f"M{x:.1f},{y:.1f}h1.2v1.2h-1.2z" for x, y in zip(cx.tolist(), cy.tolist(), strict=True))
    _el(g, "path", {"class": "points", "data-points": len(cells), "data-total": 4**k, "data-distinct": distinct,
                    "d": d, "fill": PALETTE[0], "stroke": "none"})
    if hull is not None:
        for p in hull:
            hx, hy = frame.c(p)
            _el(g, "circle", {"class": "hull-vertex", "cx": _f(hx), "cy": _f(hy), "r": "3", "fill": OBJECT_STROKE})
    return _finish_single(root, g, frame, finger, entries)


def _finish_single(root, g, frame, finger: Finger, entries) -> str:
    """Base marker, scale bar and legend of a one-finger picture; the SVG text."""
    bx, by = frame.c(finger.base_c)
    _el(g, "rect", {"class": "base", "x": _f(bx - 4.5), "y": _f(by - 4.5), "width": "9", "height": "9",
                    "fill": "#ffffff", "stroke": INK, "stroke-width": "2"})
    _scale_bar(g, frame)
    _legend(root, _GAP + frame.width + _GAP, _HEAD_H, entries)
    return _serialise(root)
