"""SVG pictures of batch outputs (docs/contract.md, batch work): a sweep as a status map, a catalog as circles.

* :func:`sweep_svg`: one cell per grid point over the sweep's first two axes (a strip for one
  axis): grasped cells coloured by ``epsilon_l1`` on a colour bar (a dot: feasible, not proven
  optimal), the others by status (infeasible, timeout, error). Cells are ``<rect class="cell"
  data-status=... data-point=...>``.
* :func:`catalog_svg`: every ``circle`` row drawn as a circle and every ``family`` row as the
  segment of its centres (with the circles at both ends, faint), coloured by radius on a log
  scale, over the finger's base (a square at the origin of its frame, ``x_0``); the
  self-similar structure shows as nested copies. Elements ``<circle class="catalog-circle">``,
  ``<path class="catalog-family">``.
* :func:`design_svg`: a designs table (hand design) as coverage against actuators, coloured by
  ``epsilon_min``, with the Pareto front drawn and labelled.
* :func:`atlas_svg`: the self-intersection atlas, one cell per ``(rho, omega)`` (rho across,
  omega up), coloured by the fraction of configurations that self-intersect (white 0, then a
  sequential scale to dark red at the table's largest), with the exact zero cells outlined,
  axes with their values, and a colour bar. Cells are ``<rect class="atlas-cell"
  data-rho=... data-omega=... data-fraction=...>``.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from typing import Any

STATUS_COLOURS = {"optimal": "#2e7d32", "feasible": "#81c784", "infeasible": "#bdbdbd", "timeout": "#ffb74d",
                  "error": "#e53935"}
FIXED = ("point", "status", "method", "wall_time", "margin", "epsilon_l1", "extended_phalanges", "grasp", "error")


def _svg(width: float, height: float, title: str) -> ET.Element:
    root = ET.Element("svg", {"xmlns": "http://www.w3.org/2000/svg", "width": f"{width:.0f}", "height": f"{height:.0f}",
                              "viewBox": f"0 0 {width:.0f} {height:.0f}", "font-family": "sans-serif",
                              "font-size": "12"})
    ET.SubElement(root, "title").text = title
    ET.SubElement(root, "rect", {"x": "0", "y": "0", "width": f"{width:.0f}", "height": f"{height:.0f}",
                                 "fill": "#ffffff"})
    return root


def _text(parent: ET.Element, x: float, y: float, s: str, **kw: str) -> None:
    ET.SubElement(parent, "text", {"x": f"{x:.1f}", "y": f"{y:.1f}", **kw}).text = s


def _value(v: Any) -> Any:
    if isinstance(v, str):
        try:
            return json.loads(v)
        except ValueError:
            return v
    return v


def _label(v: Any) -> str:
    v = _value(v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return json.dumps(v) if isinstance(v, list) else str(v)


def _scale_colour(v: float, lo: float, hi: float) -> str:
    """A value's colour on a colour bar from ``lo`` to ``hi`` (:func:`_ramp`; its middle when they
    are equal): the one rule of the cells and of their bar."""
    return _ramp(0.5 if hi <= lo else (v - lo) / (hi - lo))


def _colour_bar(root: ET.Element, x: float, top: float, height: float, label: str, lo: float, hi: float) -> None:
    """A vertical bar of 11 stops ``<rect class="bar-stop" data-value=...>`` from ``lo`` (at the
    bottom) to ``hi``, each coloured by :func:`_scale_colour` at its value, under its label, its
    ends numbered (one stop's colour when every value is equal, as the cells are)."""
    step = height / 11
    _text(root, x, top + 4, label)
    for n in range(11):
        v = lo + (hi - lo) * n / 10
        ET.SubElement(root, "rect", {"class": "bar-stop", "data-value": repr(v), "x": f"{x:.1f}",
                                     "y": f"{top + 12 + height - step * (n + 1):.1f}", "width": "16",
                                     "height": f"{step:.1f}", "fill": _scale_colour(v, lo, hi)})
    _text(root, x + 22, top + 10 + height, f"{lo:.3g}")
    if f"{hi:.3g}" != f"{lo:.3g}":
        _text(root, x + 22, top + 12 + step + 4, f"{hi:.3g}")
    else:
        _text(root, x + 22, top + 12 + step + 4, "(every one equal)", **{"font-size": "10", "fill": "#555555"})


def _tick_step(labels: list[str], spacing: float, font: float = 11.0) -> int:
    """Every how many'th of evenly spaced labels (``spacing`` apart) to write so that none overlap:
    the widest label's estimated width (0.6 em a glyph) and a 6 px gap between neighbours."""
    widest = max((len(t) for t in labels), default=0) * 0.6 * font + 6.0
    return max(1, math.ceil(widest / spacing))


def _hashable(v: Any) -> Any:
    """A cell as a dictionary key (a list or object cell by its JSON text)."""
    return json.dumps(v, sort_keys=True) if isinstance(v, (list, dict)) else v


def sweep_svg(rows: list[dict[str, Any]], title: str = "sweep") -> str:
    """The status map of a sweep table: grasped points coloured by ``epsilon_l1`` (a colour bar),
    the others by status (swatches); a point whose grasp is not proven optimal is marked with a
    dot; the first axis up, the second across, each with its name and values outside the grid."""
    axes = [k for k in rows[0] if k not in FIXED] if rows else []
    if not axes:
        raise ValueError("not a sweep table: no axis column")
    xs = list(dict.fromkeys(_hashable(r[axes[-1]]) for r in rows))
    ys = list(dict.fromkeys(_hashable(r[axes[0]]) for r in rows)) if len(axes) >= 2 else [None]
    cell = max(6.0, min(40.0, 560.0 / max(len(xs), len(ys))))
    left, top = 110.0, 48.0
    gw, gh = cell * len(xs), cell * len(ys)
    width = left + gw + 200
    height = top + gh + 70
    root = _svg(width, height, title)
    _text(root, left, 22, title, **{"font-size": "14", "font-weight": "bold"})
    _text(root, left, 38, f"{len(rows)} points; grasps coloured by epsilon_l1", **{"font-size": "11",
                                                                                  "fill": "#555555"})
    eps = [float(r["epsilon_l1"]) for r in rows if r["status"] in ("optimal", "feasible")
           and r.get("epsilon_l1") is not None]
    e0, e1 = (min(eps), max(eps)) if eps else (0.0, 1.0)
    seen: dict[tuple, bool] = {}
    for r in rows:
        key = (_hashable(r[axes[0]]) if len(axes) >= 2 else None, _hashable(r[axes[-1]]))
        if key in seen:
            continue  # axes beyond the first two: the first point of each cell is drawn
        seen[key] = True
        i = xs.index(key[1])
        j = ys.index(key[0]) if len(axes) >= 2 else 0
        status = r["status"] or "error"
        x, y = left + i * cell, top + (len(ys) - 1 - j) * cell
        fill = STATUS_COLOURS.get(status, "#000000")
        if status in ("optimal", "feasible"):
            e = r.get("epsilon_l1")
            fill = _ramp(0.5) if e is None else _scale_colour(float(e), e0, e1)
        ET.SubElement(root, "rect", {"class": "cell", "data-status": status, "data-point": str(r["point"]),
                                     "x": f"{x:.2f}", "y": f"{y:.2f}", "width": f"{cell:.2f}",
                                     "height": f"{cell:.2f}", "fill": fill, "stroke": "#ffffff",
                                     "stroke-width": "0.5"})
        if status == "feasible":  # grasped, optimality not proven
            ET.SubElement(root, "circle", {"cx": f"{x + cell / 2:.2f}", "cy": f"{y + cell / 2:.2f}",
                                           "r": f"{max(1.0, cell / 8):.2f}", "fill": "#ffffff"})
    # the axes: names and values outside the grid
    xlabels = [_label(x)[:10] for x in xs]
    for i in range(0, len(xs), _tick_step(xlabels, cell)):
        _text(root, left + cell * (i + 0.5), top + gh + 16, xlabels[i], **{"text-anchor": "middle",
                                                                            "font-size": "11", "class": "x-tick"})
    _text(root, left + gw / 2, top + gh + 36, axes[-1], **{"text-anchor": "middle"})
    if len(axes) >= 2:
        step = max(1, len(ys) // 8)
        for j in range(0, len(ys), step):
            _text(root, left - 6, top + cell * (len(ys) - j - 0.5) + 4, _label(ys[j])[:10],
                  **{"text-anchor": "end", "font-size": "11"})
        _text(root, 18, top + gh / 2, axes[0], transform=f"rotate(-90 18 {top + gh / 2:.1f})",
              **{"text-anchor": "middle"})
    lx = left + gw + 24
    _colour_bar(root, lx, top, 132, "epsilon_l1 of the grasp", e0, e1)
    counts = {k: sum(1 for r in rows if (r["status"] or "error") == k) for k in STATUS_COLOURS}
    _text(root, lx, top + 166, f"grasped: {counts['optimal'] + counts['feasible']}")
    ET.SubElement(root, "rect", {"x": f"{lx:.1f}", "y": f"{top + 176:.1f}", "width": "14", "height": "14",
                                 "fill": _ramp(0.5)})
    ET.SubElement(root, "circle", {"cx": f"{lx + 7:.1f}", "cy": f"{top + 183:.1f}", "r": "2", "fill": "#ffffff"})
    _text(root, lx + 20, top + 188, f"not proven best ({counts['feasible']})")
    for n, status in enumerate(("infeasible", "timeout", "error")):
        y = top + 198 + 20 * n
        ET.SubElement(root, "rect", {"x": f"{lx:.1f}", "y": f"{y:.1f}", "width": "14", "height": "14",
                                     "fill": STATUS_COLOURS[status]})
        _text(root, lx + 20, y + 12, f"{status} ({counts[status]})")
    return ET.tostring(root, encoding="unicode")


def _radius_colour(r: float, lo: float, hi: float) -> str:
    t = 0.0 if hi <= lo else (math.log(r) - math.log(lo)) / (math.log(hi) - math.log(lo))
    # small radii purple, large yellow (a viridis-like ramp)
    stops = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)]
    x = min(max(t, 0.0), 1.0) * (len(stops) - 1)
    i = min(int(x), len(stops) - 2)
    f = x - i
    c = [round(a + (b - a) * f) for a, b in zip(stops[i], stops[i + 1], strict=True)]
    return f"#{c[0]:02x}{c[1]:02x}{c[2]:02x}"


def catalog_svg(rows: list[dict[str, Any]], title: str = "catalog", base: tuple[float, float] = (0.0, 0.0)) -> str:
    """The catalog's circles and families over the finger's base."""
    if not rows:
        raise ValueError("the catalog is empty: nothing to draw")
    xs, ys = [base[0]], [base[1]]
    for r in rows:
        for cx, cy in ((r["center_x"], r["center_y"]), (r.get("center_x2"), r.get("center_y2"))):
            if cx is None:
                continue
            xs += [float(cx) - float(r["radius"]), float(cx) + float(r["radius"])]
            ys += [float(cy) - float(r["radius"]), float(cy) + float(r["radius"])]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    span = max(x1 - x0, y1 - y0, 1e-9)
    scale = 600.0 / span
    pad, left, top = 20.0, 70.0, 56.0
    pw, ph = (x1 - x0) * scale + 2 * pad, (y1 - y0) * scale + 2 * pad
    width, height = left + pw + 190, top + ph + 60

    def pt(x: float, y: float) -> tuple[float, float]:
        return left + pad + (x - x0) * scale, top + pad + (y1 - y) * scale

    k = max((len(str(r.get("u") or "")) for r in rows), default=0)
    root = _svg(width, height, title)
    _text(root, left, 22, f"{title}: every circle the finger grasps with K = {k} phalanges",
          **{"font-size": "14", "font-weight": "bold"})
    _text(root, left, 40, "frictionless, no load, tolerance 1e-6, in the problem's coordinates; colour: radius "
          "(log scale)", **{"font-size": "11", "fill": "#555555"})
    ET.SubElement(root, "rect", {"x": f"{left:.1f}", "y": f"{top:.1f}", "width": f"{pw:.1f}", "height": f"{ph:.1f}",
                                 "fill": "none", "stroke": "#9e9e9e"})
    tick = _nice(span / 5)
    for t in _ticks(x0, x1, tick):
        x, _ = pt(t, y0)
        ET.SubElement(root, "line", {"x1": f"{x:.1f}", "x2": f"{x:.1f}", "y1": f"{top + ph:.1f}",
                                     "y2": f"{top + ph + 5:.1f}", "stroke": "#616161"})
        _text(root, x, top + ph + 18, f"{t:.4g}", **{"text-anchor": "middle", "font-size": "11"})
    for t in _ticks(y0, y1, tick):
        _, y = pt(x0, t)
        ET.SubElement(root, "line", {"x1": f"{left - 5:.1f}", "x2": f"{left:.1f}", "y1": f"{y:.1f}",
                                     "y2": f"{y:.1f}", "stroke": "#616161"})
        _text(root, left - 8, y + 4, f"{t:.4g}", **{"text-anchor": "end", "font-size": "11"})
    _text(root, left + pw / 2, top + ph + 38, "x", **{"text-anchor": "middle"})
    _text(root, 16, top + ph / 2, "y", **{"text-anchor": "middle"})
    radii = [float(r["radius"]) for r in rows]
    lo, hi = min(radii), max(radii)
    for r in sorted(rows, key=lambda r: -float(r["radius"])):
        colour = _radius_colour(float(r["radius"]), lo, hi)
        cx, cy = pt(float(r["center_x"]), float(r["center_y"]))
        rad = float(r["radius"]) * scale
        if r["kind"] == "circle":
            ET.SubElement(root, "circle", {"class": "catalog-circle", "cx": f"{cx:.2f}", "cy": f"{cy:.2f}",
                                           "r": f"{max(rad, 0.3):.3f}", "fill": "none", "stroke": colour,
                                           "stroke-width": "0.8", "data-radius": f"{float(r['radius']):.6g}",
                                           "data-u": r["u"], "data-v": r["v"]})
        else:
            ex, ey = pt(float(r["center_x2"]), float(r["center_y2"]))
            ET.SubElement(root, "path", {"class": "catalog-family", "d": f"M{cx:.2f},{cy:.2f}L{ex:.2f},{ey:.2f}",
                                         "stroke": colour, "stroke-width": "1.2",
                                         "data-radius": f"{float(r['radius']):.6g}"})
            for px, py in ((cx, cy), (ex, ey)):
                ET.SubElement(root, "circle", {"cx": f"{px:.2f}", "cy": f"{py:.2f}", "r": f"{max(rad, 0.3):.3f}",
                                               "fill": "none", "stroke": colour, "stroke-width": "0.4",
                                               "stroke-opacity": "0.4"})
    bx, by = pt(*base)
    ET.SubElement(root, "rect", {"class": "base", "x": f"{bx - 4:.1f}", "y": f"{by - 4:.1f}", "width": "8",
                                 "height": "8", "fill": "#ffffff", "stroke": "#111111", "stroke-width": "1.5"})
    lx = left + pw + 24
    n_c = sum(r["kind"] == "circle" for r in rows)
    ET.SubElement(root, "circle", {"cx": f"{lx + 7:.1f}", "cy": f"{top + 8:.1f}", "r": "6", "fill": "none",
                                   "stroke": "#424242", "stroke-width": "1"})
    _text(root, lx + 20, top + 12, f"{n_c} circles")
    ET.SubElement(root, "path", {"d": f"M{lx:.1f},{top + 32:.1f}h14", "stroke": "#424242", "stroke-width": "1.5"})
    _text(root, lx + 20, top + 36, f"{len(rows) - n_c} families")
    _text(root, lx + 20, top + 50, "(segments of centres)", **{"font-size": "10", "fill": "#555555"})
    ET.SubElement(root, "rect", {"x": f"{lx + 3:.1f}", "y": f"{top + 62:.1f}", "width": "8", "height": "8",
                                 "fill": "#ffffff", "stroke": "#111111", "stroke-width": "1.5"})
    _text(root, lx + 20, top + 71, "the finger's base x_0")
    _text(root, lx, top + 100, "radius")
    for n, t in enumerate((0.0, 0.5, 1.0)):
        rr = math.exp(math.log(lo) + t * (math.log(hi) - math.log(lo))) if hi > lo else lo
        ET.SubElement(root, "circle", {"cx": f"{lx + 7:.1f}", "cy": f"{top + 116 + 22 * n:.1f}", "r": "6",
                                       "fill": "none", "stroke": _radius_colour(rr, lo, hi), "stroke-width": "2"})
        _text(root, lx + 20, top + 120 + 22 * n, f"r = {rr:.3g}")
    bar = _nice(span / 4)  # the scale bar
    ET.SubElement(root, "path", {"class": "scale-bar", "d": f"M{lx:.1f},{top + 200:.1f}h{bar * scale:.1f}",
                                 "stroke": "#111111", "stroke-width": "3"})
    _text(root, lx, top + 218, f"{bar:g} (length units)")
    return ET.tostring(root, encoding="unicode")


def _nice(x: float) -> float:
    """1, 2 or 5 times a power of ten, at most ``x``."""
    p = 10 ** math.floor(math.log10(x))
    return max(m * p for m in (1, 2, 5) if m * p <= x * (1 + 1e-12))


def _ticks(a: float, b: float, step: float) -> list[float]:
    first = math.ceil(a / step) * step
    return [first + i * step for i in range(int((b - first) / step + 1e-9) + 1)]


def _heat(t: float) -> str:
    """0 -> white, 1 -> dark red (a sequential scale)."""
    stops = ((1.0, 1.0, 1.0), (0.99, 0.73, 0.45), (0.89, 0.29, 0.2), (0.5, 0.0, 0.05))
    t = min(1.0, max(0.0, t)) * (len(stops) - 1)
    i = min(int(t), len(stops) - 2)
    a, b = stops[i], stops[i + 1]
    f = t - i
    return "#" + "".join(f"{round(255 * (x + (y - x) * f)):02x}" for x, y in zip(a, b, strict=True))


def atlas_svg(rows: list[dict[str, Any]], title: str = "atlas") -> str:
    """The heat map of an atlas table (rho across, omega up)."""
    rhos = sorted({float(r["rho"]) for r in rows})
    omegas = sorted({float(r["omega"]) for r in rows})
    if not rows:
        raise ValueError("not an atlas table: no rows")
    top = max(float(r["fraction"]) for r in rows) or 1.0
    cell = max(8.0, min(40.0, 560.0 / max(len(rhos), len(omegas))))
    x0, y0 = 90.0, 50.0
    width, height = x0 + cell * len(rhos) + 190, y0 + cell * len(omegas) + 80
    ks = sorted({int(r["phalanges"]) for r in rows})
    root = _svg(width, height, title)
    _text(root, x0, 22, f"{title}: self-intersecting share of the 4^K configurations (K = "
          f"{', '.join(map(str, ks))})", **{"font-size": "14", "font-weight": "bold"})
    for r in rows:
        i, j = rhos.index(float(r["rho"])), omegas.index(float(r["omega"]))
        x, y = x0 + cell * i, y0 + cell * (len(omegas) - 1 - j)
        frac = float(r["fraction"])
        attrs = {"class": "atlas-cell", "data-rho": f"{float(r['rho']):.6g}", "data-omega": f"{float(r['omega']):.6g}",
                 "data-fraction": f"{frac:.6g}", "x": f"{x:.2f}", "y": f"{y:.2f}", "width": f"{cell:.2f}",
                 "height": f"{cell:.2f}", "fill": _heat(frac / top), "stroke": "#ffffff", "stroke-width": "0.5"}
        if int(r["self_intersecting"]) == 0:  # exactly none: outlined
            attrs.update({"stroke": "#1565c0", "stroke-width": "1.5"})
        rect = ET.SubElement(root, "rect", attrs)
        ET.SubElement(rect, "title").text = (f"rho {float(r['rho']):.4g}, omega {float(r['omega']):.4g}: "
                                             f"{int(r['self_intersecting'])} of {int(r['configurations'])}")
    ybot = y0 + cell * len(omegas)
    step = max(1, len(rhos) // 6)
    for i in range(0, len(rhos), step):
        _text(root, x0 + cell * (i + 0.5), ybot + 16, f"{rhos[i]:.3g}", **{"text-anchor": "middle"})
    _text(root, x0 + cell * len(rhos) / 2, ybot + 36, "rho", **{"text-anchor": "middle"})
    step = max(1, len(omegas) // 8)
    for j in range(0, len(omegas), step):
        _text(root, x0 - 6, y0 + cell * (len(omegas) - j - 0.5) + 4, f"{omegas[j]:.3g}", **{"text-anchor": "end"})
    _text(root, 14, y0 + cell * len(omegas) / 2, "omega (rad)",
          transform=f"rotate(-90 14 {y0 + cell * len(omegas) / 2:.1f})", **{"text-anchor": "middle"})
    lx = x0 + cell * len(rhos) + 30
    for n in range(11):  # the colour bar, 0 at the bottom
        ET.SubElement(root, "rect", {"x": f"{lx:.1f}", "y": f"{y0 + 200 - 20 * (n + 1):.1f}", "width": "16",
                                     "height": "20", "fill": _heat(n / 10)})
    _text(root, lx + 22, y0 + 200, "0")
    _text(root, lx + 22, y0 + 12, f"{top:.3g}")
    _text(root, lx, y0 + 222, "self-intersecting")
    ET.SubElement(root, "rect", {"x": f"{lx:.1f}", "y": f"{y0 + 236:.1f}", "width": "16", "height": "16",
                                 "fill": "#ffffff", "stroke": "#1565c0", "stroke-width": "1.5"})
    _text(root, lx + 22, y0 + 249, "exactly none")
    return ET.tostring(root, encoding="unicode")


def _ramp(t: float) -> str:
    """0 -> purple, 1 -> yellow (the catalog's viridis-like ramp, linear in t)."""
    return _radius_colour(math.exp(min(max(t, 0.0), 1.0)), 1.0, math.e)


#: designs of the front listed under the plot
MAX_FRONT_LISTED = 20
DESIGN_FIXED = ("design", "fingers", "actuators", "coverage", "proven", "epsilon_min", "epsilon_mean",
                "self_intersecting", "pareto", "error")


def design_label(row: dict[str, Any], axes: list[str], long: dict[str, list[Any]] | None = None,
                 width: int = 24) -> str:
    """A design's axis values, short: ``rho=2, phalanges=5``. A value longer than ``width`` is
    named by what it is and its place among the column's values (``long``: each such column's
    distinct values in order): a finger list by its fingers' names, ``fingers=top+bottom (2 of
    3)`` (the place only when another value has the same names), another by ``#2 of 3``."""
    parts = []
    for a in axes:
        text = _label(row[a])
        if len(text) > width:
            values, key = (long or {}).get(a, []), _hashable(row[a])
            names = _finger_names(_value(row[a]))
            place = f"{values.index(key) + 1} of {len(values)}" if key in values else None
            if names is not None:
                same = sum(1 for v in values if _finger_names(_value(v)) == names)
                text = "+".join(names) + (f" ({place})" if place and same > 1 else "")
            else:
                text = f"#{place}" if place else text[:width - 1] + "\u2026"
        parts.append(f"{a.rsplit('.', 1)[-1]}={text}")
    return ", ".join(parts)


def _finger_names(value: Any) -> list[str] | None:
    """A list of finger objects' names (a ``hand.fingers`` axis value), else None."""
    if isinstance(value, list) and value and all(isinstance(f, dict) and isinstance(f.get("name"), str)
                                                 for f in value):
        return [f["name"] for f in value]
    return None


def _typed_design(row: dict[str, Any]) -> dict[str, Any]:
    """A designs row with its own columns typed (a CSV table gives every cell as text)."""
    out = dict(row)
    for k in ("design", "fingers", "actuators"):
        if isinstance(out.get(k), str):
            out[k] = int(float(out[k]))
    for k in ("coverage", "proven", "epsilon_min", "epsilon_mean", "self_intersecting"):
        if isinstance(out.get(k), str):
            out[k] = float(out[k])
    if isinstance(out.get("pareto"), str):
        out["pareto"] = out["pareto"] == "True"
    return out


def design_svg(rows: list[dict[str, Any]], title: str = "design") -> str:
    """The designs table: coverage against actuators, epsilon_min as colour (grey: no covered
    target), the Pareto front drawn as a staircase through its designs, each labelled with its
    axis values. Points are ``<circle class="design-point" data-design=... data-pareto=...>``."""
    rows = [_typed_design(r) for r in rows]
    good = [r for r in rows if not r.get("error") and r.get("actuators") is not None]
    if not good:
        raise ValueError("the designs table has no design without an error: nothing to draw")
    axes = [k for k in rows[0] if k not in DESIGN_FIXED]
    long = {a: list(dict.fromkeys(_hashable(r[a]) for r in rows)) for a in axes}
    acts = [int(r["actuators"]) for r in good]
    pad = max(1.0, 0.06 * (max(acts) - min(acts)))  # points on the frame's edge keep their labels inside
    a0, a1 = min(acts) - pad, max(acts) + pad
    eps = [float(r["epsilon_min"]) for r in good if r["epsilon_min"] is not None]
    e0, e1 = (min(eps), max(eps)) if eps else (0.0, 1.0)
    top_cov = max(float(r["coverage"]) for r in good)
    # the coverage axis: the smallest of these tops above the best design (its quarters are round)
    c1 = next(c for c in (0.04, 0.08, 0.12, 0.2, 0.4, 0.6, 0.8, 1.0) if c >= min(1.0, top_cov * 1.02))
    front_rows = sorted((r for r in good if r["pareto"]), key=lambda r: (int(r["actuators"]), -float(r["coverage"])))
    listed = front_rows[:MAX_FRONT_LISTED]
    left, top, pw, ph = 70.0, 62.0, 560.0, 340.0
    width = left + pw + 230
    height = top + ph + 62 + 18 * (len(listed) + 1) + (18 if len(front_rows) > len(listed) else 0)
    root = _svg(width, height, title)
    _text(root, left, 24, f"{title}: {len(rows)} designs, {len(front_rows)} on the Pareto front",
          **{"font-size": "14", "font-weight": "bold"})
    _text(root, left, 42, "coverage up, actuators down, epsilon_min up (the worst covered target's epsilon_l1)",
          **{"font-size": "11", "fill": "#555555"})

    def pt(a: float, c: float) -> tuple[float, float]:
        return left + (a - a0) / (a1 - a0) * pw, top + (1.0 - c / c1) * ph

    ET.SubElement(root, "rect", {"x": f"{left:.1f}", "y": f"{top:.1f}", "width": f"{pw:.1f}", "height": f"{ph:.1f}",
                                 "fill": "none", "stroke": "#616161"})
    for c in [c1 * i / 4 for i in range(5)]:
        _, y = pt(a0, c)
        ET.SubElement(root, "line", {"x1": f"{left:.1f}", "x2": f"{left + pw:.1f}", "y1": f"{y:.1f}", "y2": f"{y:.1f}",
                                     "stroke": "#eeeeee"})
        _text(root, left - 6, y + 4, f"{c:.0%}", **{"text-anchor": "end"})
    ticks = sorted(set(acts))
    step = max(1, len(ticks) // 10)
    for a in ticks[::step]:
        x, _ = pt(a, 0.0)
        _text(root, x, top + ph + 16, str(a), **{"text-anchor": "middle"})
    _text(root, left + pw / 2, top + ph + 38, "actuators (2 x phalanges over all fingers)", **{"text-anchor": "middle"})
    _text(root, 16, top + ph / 2, "coverage (targets grasped)", transform=f"rotate(-90 16 {top + ph / 2:.1f})",
          **{"text-anchor": "middle"})
    front = front_rows
    if front:  # the staircase: the best coverage reachable with at most so many actuators
        d, best = "", -1.0
        for r in front:
            x, y = pt(int(r["actuators"]), float(r["coverage"]))
            if best < 0:
                d = f"M{x:.1f},{y:.1f}"
            elif float(r["coverage"]) > best:
                d += f"L{x:.1f},{pt(0, best)[1]:.1f}L{x:.1f},{y:.1f}"
            best = max(best, float(r["coverage"]))
        d += f"L{left + pw:.1f},{pt(0, best)[1]:.1f}"
        ET.SubElement(root, "path", {"class": "pareto-front", "d": d, "fill": "none", "stroke": "#d81b60",
                                     "stroke-width": "1.5", "stroke-dasharray": "5,3"})
    placed: list[tuple[float, float]] = []
    for r in sorted(good, key=lambda r: bool(r["pareto"])):  # the front on top
        x, y = pt(int(r["actuators"]), float(r["coverage"]))
        e = r["epsilon_min"]
        fill = "#9e9e9e" if e is None else _scale_colour(float(e), e0, e1)
        attrs = {"class": "design-point", "data-design": str(r["design"]),
                 "data-pareto": str(bool(r["pareto"])).lower(), "cx": f"{x:.1f}", "cy": f"{y:.1f}",
                 "r": "6" if r["pareto"] else "4", "fill": fill,
                 "stroke": "#d81b60" if r["pareto"] else "#ffffff", "stroke-width": "2" if r["pareto"] else "0.5"}
        dot = ET.SubElement(root, "circle", attrs)
        ET.SubElement(dot, "title").text = (f"design {r['design']} ({design_label(r, axes, long)}): coverage "
                                            f"{float(r['coverage']):.1%}, {r['actuators']} actuators, epsilon_min "
                                            f"{'none' if e is None else f'{float(e):.3g}'}")
        if r["pareto"]:  # its number beside it; the list below the plot says what it is
            ly = y - 9
            while any(abs(ly - py) < 12 and abs(x - px) < 30 for px, py in placed):
                ly -= 12
            placed.append((x, ly))
            _text(root, x + 7, ly, f"#{r['design']}", **{"font-size": "11", "class": "pareto-label"})
    ly = top + ph + 62
    _text(root, left, ly, "The Pareto front (fewest actuators first):", **{"font-weight": "bold"})
    for r in listed:
        ly += 18
        e = r["epsilon_min"]
        _text(root, left, ly, f"#{r['design']}  {design_label(r, axes, long)}: coverage {float(r['coverage']):.1%}, "
              f"{r['actuators']} actuators, epsilon_min {'none' if e is None else f'{float(e):.3g}'}",
              **{"class": "pareto-entry"})
    if len(front_rows) > len(listed):
        _text(root, left, ly + 18, f"... and {len(front_rows) - len(listed)} more on the front (the table has them)")
    lx = left + pw + 30
    _colour_bar(root, lx, top, 220, "epsilon_min", e0, e1)
    for n, (shape, label) in enumerate((({"r": "5", "fill": "#9e9e9e"}, "nothing covered"),
                                        ({"r": "6", "fill": "#ffffff", "stroke": "#d81b60", "stroke-width": "2"},
                                         "on the Pareto front"))):
        ET.SubElement(root, "circle", {"cx": f"{lx + 8:.1f}", "cy": f"{top + 256 + 24 * n:.1f}", **shape})
        _text(root, lx + 22, top + 260 + 24 * n, label)
    ET.SubElement(root, "path", {"d": f"M{lx:.1f},{top + 304:.1f}h16", "stroke": "#d81b60", "stroke-width": "1.5",
                                 "stroke-dasharray": "5,3"})
    _text(root, lx + 22, top + 308, "the front")
    errors = len(rows) - len(good)
    if errors:
        _text(root, lx, top + 334, f"{errors} design(s) with an error (not drawn)")
    return ET.tostring(root, encoding="unicode")


def table_svg(rows: list[dict[str, Any]], title: str, base: tuple[float, float] = (0.0, 0.0)) -> str:
    """A sweep, a catalog (its finger's ``base``), an atlas or a designs table, whichever it is."""
    if rows and "pareto" in rows[0] and "coverage" in rows[0]:
        return design_svg(rows, title)
    if rows and "kind" in rows[0]:
        return catalog_svg(rows, title, base)
    if rows and "self_intersecting" in rows[0] and "configurations" in rows[0]:
        return atlas_svg(rows, title)
    if rows and "point" not in rows[0]:
        raise ValueError("not a sweep, catalog, atlas or designs table (a design's evaluations table has no "
                         "picture: render its designs table)")
    return sweep_svg(rows, title)
