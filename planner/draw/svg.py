"""The SVG vocabulary of the pictures: colours, sizes, number formats, elements and the layout pieces.

What every picture of :mod:`planner.draw.render` shares: the palette, the screen sizes, the two
number formats (``_f`` screen coordinates, ``_g`` exact-ish numbers), element and text
builders, the problem -> screen ``_Frame`` of a panel with its ``_Box``, panels, scale bars,
arrows, legends, the document root and its serialisation. Coordinates are transformed here,
not by an SVG ``transform`` (y up in the problem, down on screen; one scale for both axes).
The underscored names are the package's own (its modules share them), not the public face.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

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


def _f(v: float) -> str:
    """A screen coordinate: two decimals, no ``-0.00``."""
    s = f"{v:.2f}"
    return "0.00" if s == "-0.00" else s


def _g(v: float) -> str:
    """An exact-ish number (radii, scales): 12 significant digits."""
    return f"{v:.12g}"


def caption_number(v: float, scale: float) -> str:
    """A number in a caption (``:g``, 6 significant digits): within ``1e-12 * scale`` of zero it
    is 0 (a computed centroid's ``-2.6e-17`` is zero up to rounding, not a coordinate)."""
    return "0" if abs(v) <= 1e-12 * abs(scale) else f"{v:g}"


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
