"""The object's section as the program of method ``continuous`` sees it beyond the disc
(docs/conventions.md, convex objects): the support function ``low(n)``, the support point(s),
the separating lines of a phalanx that must stay clear, as numbers at a start and as casadi
symbols.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


class Support:
    """The object's section as the program sees it beyond the disc (docs/conventions.md,
    convex objects): ``low(n)``, the smallest ``n . x`` over the section (a contact phalanx's
    line with force normal ``n`` through ``p`` has ``n . p = low(n)``), its support point(s), and
    the separating lines of a non-contact phalanx, numerically (at a start) and symbolically."""

    def __init__(self, section: Any) -> None:
        self.sec = section
        self.kind = section.kind
        if self.kind == "ellipse":  # for the symbolic support (the numeric one is the section's)
            rot = np.array([[section.rot.real, -section.rot.imag], [section.rot.imag, section.rot.real]])
            self.M = rot @ np.diag([section.a ** 2, section.b ** 2]) @ rot.T
        else:
            self.v = np.asarray(section.vertices)
            self.outward = np.asarray(section.outward)
            self.offset = np.asarray(section.offset, dtype=float)
        self.c = complex(section.center)

    # -- numbers, at a start (the section's own support: ``boundary_point``) ------------------
    def low(self, n: complex) -> float:
        return float((n.conjugate() * self.sec.boundary_point(n)).real)

    def support_set(self, n: complex, band: float) -> list[int]:
        """Polygon: the vertices within ``band`` of the support value in direction ``n``."""
        vals = (n.conjugate() * self.v).real
        return [int(i) for i in np.flatnonzero(vals <= vals.min() + band)]

    def point(self, n: complex) -> complex:
        """The support point (ellipse): where ``n . x`` is smallest."""
        return complex(self.sec.boundary_point(n))

    def separators(self) -> list[complex]:
        """Fixed unit normals ``w`` of the object's supporting lines tried as separators of a
        segment (beyond the line ``w . x = high(w)``): a polygon's edges (with the segment's own
        line, every separating axis of a segment and a convex polygon), 32 directions for an
        ellipse."""
        if self.kind == "ellipse":
            return [complex(math.cos(t), math.sin(t)) for t in np.linspace(0, 2 * math.pi, 32, endpoint=False)]
        return [complex(w) for w in self.outward]

    def high(self, w: complex) -> float:
        """The largest ``w . x`` over the section."""
        return -self.low(-w)

    # -- symbols ---------------------------------------------------------------------------
    def low_sx(self, ca: Any, nx: Any, ny: Any) -> tuple[Any, list[tuple[Any, Any]] | None]:
        """Ellipse: ``low(n)`` and its support point, symbolically."""
        m = self.M
        q = ca.sqrt(m[0, 0] * nx * nx + 2 * m[0, 1] * nx * ny + m[1, 1] * ny * ny)
        px = self.c.real - (m[0, 0] * nx + m[0, 1] * ny) / q
        py = self.c.imag - (m[0, 1] * nx + m[1, 1] * ny) / q
        return nx * self.c.real + ny * self.c.imag - q, [(px, py)]
