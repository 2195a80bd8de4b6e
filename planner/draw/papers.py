"""The papers' pictures of one finger: its primary grasped circle (seed 000 Figure 4), the
self-similar family of that circle (seed 000 Figure 7) and its reachable endpoints with their
asymptotic hull (seed 001 Figure 1).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from itertools import product
from typing import Any

import numpy as np

from ..geometry.kinematics import junctions
from ..model.schema import Finger
from .problem import _problem_tree
from .svg import (
    _FINGER_W,
    _GAP,
    _HEAD_H,
    _LEGEND_W,
    _PAD,
    _TITLE_H,
    DEPTH_PALETTE,
    INK,
    OBJECT_FILL,
    OBJECT_STROKE,
    PALETTE,
    _Box,
    _el,
    _f,
    _fit_scale,
    _Frame,
    _g,
    _legend,
    _panel,
    _scale_bar,
    _serialise,
    _svg_root,
    _text,
    _text_width,
)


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
