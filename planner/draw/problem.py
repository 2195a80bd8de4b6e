"""The picture of a problem and its grasps (:func:`render_problem`): the layout of the panels
(one row of views a grasp, all at one scale), the headings and the legend.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

from ..model.pose import near_miss_regions
from ..model.schema import MAX_STAGES, Problem, parse_problem
from .grasps import (
    _FingerGeom,
    _frame_verdict,
    _grasp_geometry,
    _grasp_list,
    _GraspGeom,
    _idle_fingers,
    _to_spec,
    _verdict,
)
from .svg import (
    _GAP,
    _HEAD_H,
    _LEGEND_W,
    _TARGET,
    FORCE_COLOUR,
    INK,
    OBJECT_STROKE,
    REGION_STROKE,
    TANGENTIAL_COLOUR,
    _Box,
    _colour,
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
    caption_number,
)
from .views import (
    _draw_contacts,
    _draw_fingers,
    _draw_line_contacts,
    _draw_object,
    _draw_region,
    _draw_side,
    _planes,
    _region_corners,
    _shape_words,
    _x_extent,
)

_PER_ROW = 3  # circle problems: grasp panels per row
_SMALL = 0.5  # scale of the cylinder plane panels relative to the main view


def render_problem(problem: Problem | dict[str, Any], grasps: Any = (), title: str | None = None,
                   frame: tuple[int, int] | None = None) -> str:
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
    frame : (int, int), optional
        ``(stage, stages)``: the one grasp is a state of an approach of ``stages`` stages, at or
        in ``stage`` (0: rest, ``0 <= stage <= stages <= 64``), not a grasp: its panel's title says
        where the hand is (below) instead of the verifier's verdict. A ``ValueError`` otherwise,
        or with other than one grasp.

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
    dashed). Its title holds the verifier's verdict: ``valid, n contacts``, ``INVALID (kinds)``, or,
    when the only fault is that no force reaches full modulus (``trivial``: an approach frame, the
    rest pose), ``fingers placed, no grasp force``. A ``frame``'s title is ``stage s of n: clear``
    (``rest: clear`` at stage 0), or in place of ``clear`` what of
    :data:`planner.check.verify.MOTION_KINDS` the state breaks (``penetrates the object``, ``a finger
    meets itself``, ``fingers cross``); the forces are not judged (a state has none), nor the pose.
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
    root, _views = _problem_tree(problem, grasps, title, state_of=frame)
    return _serialise(root)


def _check_frame(frame: Any, grasps: int) -> tuple[int, int]:
    """``(stage, stages)`` of :func:`render_problem`'s ``frame``, or a ``ValueError`` saying why not."""
    if not (isinstance(frame, tuple | list) and len(frame) == 2
            and all(isinstance(n, int) and not isinstance(n, bool) for n in frame)):
        raise ValueError(f"frame: (stage, stages), two integers (got {frame!r})")
    stage, stages = frame
    if not 1 <= stages <= MAX_STAGES or not 0 <= stage <= stages:
        raise ValueError(f"frame: needs 0 <= stage <= stages and 1 <= stages <= {MAX_STAGES} (got {stage}, {stages})")
    if grasps != 1:
        raise ValueError(f"frame: a frame draws one state of the hand, one grasp (got {grasps})")
    return stage, stages


def _problem_tree(problem: Problem | dict[str, Any], grasps: Any, title: str | None, subtitle: str | None = None,
                  state_of: Any = None) -> tuple[ET.Element, list[tuple[ET.Element, _Frame, str]]]:
    """The SVG tree of :func:`render_problem` and its panels (group, frame, view); ``state_of``:
    :func:`render_problem`'s ``frame``."""
    problem = parse_problem(problem)
    miss = grasps.get("near_miss") if isinstance(grasps, dict) and not grasps.get("grasps") else None
    if miss and miss.get("grasp") is not None:  # a near miss is drawn as a free pose of its box
        data = problem.model_dump(mode="json")
        data["object"]["free"] = miss.get("region") or near_miss_regions(problem.object)[0]
        problem, grasps = parse_problem(data), [miss["grasp"]]
        if subtitle is None:
            subtitle = f"{problem.name}: no grasp at the given pose; its near miss"
    specs = [_to_spec(problem, g) for g in _grasp_list(grasps)]
    stage_of = _check_frame(state_of, len(specs)) if state_of is not None else None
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
        size = max(obj.size, abs(obj.center_c))
        cx, cy = caption_number(obj.center_c.real, size), caption_number(obj.center_c.imag, size)
        subtitle = (f"{problem.name}: {shape}, centre ({cx}, {cy}); "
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
        if gm is not None and stage_of is not None:
            label = _frame_verdict(gm.report, *stage_of)
        elif gm is not None and gm.pose_distance is not None:
            label += f", pose distance {gm.pose_distance:.3g}"
        extra = {"data-grasp": gi} if gm is not None else {}
        if gm is not None:
            extra["data-valid"] = "true" if gm.report.valid else "false"
        if gm is not None and stage_of is not None:
            extra["data-stage"] = stage_of[0]
        if view == "top":
            g = _panel(root, px, py, frame, "top", label if not cyl else f"{label} \u2014 top view", extra)
            if gm is not None and gm.placed is not None:  # the given pose dashed, the found one solid
                _draw_object(g, frame, gm.placed, "object")
                _draw_object(g, frame, obj, "given", {"stroke-dasharray": "4,3", "fill": "none"})
            else:
                _draw_object(g, frame, obj, "object")
            if region is not None:
                _draw_region(g, frame, region)
            if gm is not None:  # under the fingers
                _draw_line_contacts(g, frame, gm.report, {fg.finger.name for fg in fingers}, "")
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
            if gm is not None:  # under the fingers
                _draw_line_contacts(g, frame, gm.report, {fg.finger.name for fg in fingers}, "plane-")
            _draw_fingers(g, frame, fingers, "plane-", idle=gm is None)
            if gm is not None:
                _draw_contacts(g, frame, gm.report, obj.size, {fg.finger.name for fg in fingers}, "plane-", tol)
        _scale_bar(g, frame)
        views.append((g, frame, view))

    _legend(root, width, _HEAD_H, entries)
    return root, views
