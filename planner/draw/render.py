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

The modules behind this face, one idea each: :mod:`planner.draw.svg` (the SVG vocabulary:
palette, sizes, frames, panels, legends), :mod:`planner.draw.grasps` (grasps read and verified),
:mod:`planner.draw.views` (one view of fingers and an object), :mod:`planner.draw.problem`
(:func:`render_problem`'s layout) and :mod:`planner.draw.papers` (the one-finger pictures).
"""

from __future__ import annotations

from .papers import render_family, render_primary, render_reachable
from .problem import render_problem
from .svg import PALETTE

__all__ = ["render_problem", "render_primary", "render_family", "render_reachable", "PALETTE"]
