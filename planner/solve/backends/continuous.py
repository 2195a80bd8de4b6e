"""Method ``continuous`` (docs/contract.md, continuous controls): a local nonlinear program over
the real controls of the continuous fingers, solved by IPOPT through casadi.

Starts. The problem's binary twin (every finger binary, everything else the same) is planned
by the exact route for the same objective, up to :data:`BINARY_STARTS` grasps: a binary grasp
is a continuous grasp, so each one is an answer already and the program can only improve it.
When the binary finger grasps nothing at the problem's tolerance, the twin is planned again at
the looser tolerances of :data:`NEAR_TOLERANCES` (a "near grasp": tangency, penetration and
balance within that band; the circles next to the object that the binary finger does grasp).

The program, per start (which phalanges touch, and on which side, is the start's):

* variables: ``u_k, v_k in [0, 1]`` of every continuous interacting finger (binary fingers keep
  the start's controls), the forces of the start's contacts (``alpha in [0, 1]``, with friction
  ``beta`` and on a cylinder ``gamma``);
* junctions by docs/conventions.md (fingers) with ``m_k`` real: ``d_k = exp(i (heading - s omega
  m_k))``, ``x_k = x_{k-1} + u_k l_k d_k``;
* a contact phalanx: its line at distance ``r`` on the start's side (``cross(d_k, C - x_{k-1}) =
  sigma r``), the foot on the segment (``0 <= t <= u_k l_k``); its normal is then ``sigma
  perp(d_k)`` and its point ``C - r n``;
* every other phalanx of a continuous finger: clear of the disc by the one of three sufficient
  conditions that holds best at the start (its line at distance ``>= r`` on its side; or the
  centre behind its start and the start outside; or beyond its end and the end outside), so a
  phalanx that grows from nothing is covered too;
* on an ellipse or a polygon (:class:`_Support`): a contact phalanx's line supports the section
  (an ellipse's support point with its foot on the segment; a polygon's support vertices of the
  start on the line, the other vertices on the object's side, a flush phalanx's two contact
  points at the vertices or the segment's ends), and every other phalanx of a continuous finger
  behind the separating line that clears it most at the start (its own line, or a fixed
  supporting line of the section with both its ends beyond);
* the cones (``|beta| <= mu alpha``, ``beta^2 + gamma^2 <= mu^2 alpha^2``), the balance of forces
  and moments with the load (the rows that the contact model makes non-trivial), ``sum alpha >= 1``
  without a load;
* objective: ``feasible`` the distance to the start; ``min_phalanges`` the sum of the ``u_k``
  (then the phalanges left below :data:`RETRACT` are retracted and the program solved again
  with them at 0); ``max_quality`` the largest ``eps`` below ``w . g_i(w)(x)`` for a fixed set of
  unit wrench directions ``w``, ``g_i(w)`` the primitive wrench (planner.check.quality) that supports
  ``w`` at the current point: a lower bound of the support function, so of epsilon_l1's
  surrogate; re-selected for :data:`QUALITY_ROUNDS` rounds.

Every solution is read back as controls only: the contacts are the verifier's
(:func:`planner.check.contact.contact_candidates`), the forces the exact force solver's
(:func:`planner.check.contact.solve_forces`), and the grasp is verified; the program's own forces
and normals are never returned. Self-intersection and crossing are not in the program: the
verifier rejects a solution that has them. ``max_quality`` keeps the start when the program
does not raise its exact epsilon_l1. A local method proves nothing: no grasp is ``timeout``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any

import numpy as np

from ...check.contact import contact_candidates, solve_forces, wrench_rows
from ...check.quality import CONE_EDGES, subspace
from ...check.quiet import native_stdout_to_devnull
from ...check.result import Candidate, candidate_with_forces
from ...geometry.kinematics import junctions, phalanx_directions, phalanx_lengths
from ...model.controls import with_controls
from ...model.methods import Objective, method_info
from ...model.schema import Problem, parse_problem
from ...model.status import Status, status_of
from ..catalog import TOL as CATALOG_TOL
from .base import BackendOutcome, BackendUnavailable, SolveOptions, casadi_plugin

#: binary grasps of the twin problem used as starts
BINARY_STARTS = 3
#: tolerances (absolute) of the near grasps, tried in order when the binary twin grasps nothing
NEAR_TOLERANCES = (1e-4, 1e-3, 1e-2)
#: the share of the remaining time the binary plans of the starts may take
START_SHARE = 0.5
#: max_quality: rounds of re-selecting the primitive that supports each direction
QUALITY_ROUNDS = 2
#: min_phalanges: a phalanx whose u the program leaves below this is retracted
RETRACT = 1e-4
#: controls this close to 0 or 1 are snapped to it (a binary value reads as one)
SNAP = 1e-9
#: max_quality: every start is also tried with one more contact, each of this many phalanges
#: nearest to touching (Start.widened)
WIDEN = 2
#: the catalog that gives starts when nothing nearer does: of the finger's first phalanges, up to
#: this many (0.45 s at K = 6, 1.3 s at K = 8 on this machine), cached per finger
CATALOG_K = 6
#: starts taken from the catalog: its circles nearest the object (centre distance + radius difference)
CATALOG_STARTS = 6
#: one program's limits: IPOPT iterations and seconds (a start that does not converge in them is dropped)
MAX_ITER = 150
PROGRAM_S = 0.3
#: unit wrench directions per subspace dimension (max_quality)
DIRECTIONS = {2: 64, 3: 120}
DIRECTIONS_HIGH = 160


@dataclass(frozen=True)
class Start:
    """A start of the program: the controls of every finger and the contacts (finger, phalanx
    0-based, side) of a binary grasp of the problem or of a near grasp."""

    controls: dict[str, tuple[tuple[float, ...], tuple[float, ...]]]
    contacts: tuple[tuple[str, int, float], ...]
    alphas: dict[tuple[str, int], float]
    tolerance: float
    candidate: Candidate | None  # the binary grasp itself, when it is one of the problem
    epsilon_l1: float | None
    #: "binary" (a binary grasp of the problem), "near" (within a looser tolerance), "catalog"
    source: str = "binary"

    def widened(self, problem: Problem, count: int) -> list[Start]:
        """The start with one more contact: each of the ``count`` phalanges of continuous fingers
        nearest to touching (the distance of their line from ``r``, plus how far the foot is off
        the segment), on the side the centre lies; a fourth contact is how a three-contact
        grasp's epsilon_l1 rises."""
        sec = problem.object.section
        c = sec.center
        sup = None if sec.round else _Support(sec)
        taken = {(n, k) for n, k, _s in self.contacts}
        near = []
        for f in problem.hand.fingers:
            if f.controls != "continuous" or not problem.interacting(f):
                continue
            u, v = self.controls[f.name]
            x = junctions(f, u, v)
            d = phalanx_directions(f, v)
            lengths = phalanx_lengths(f)
            for k in range(f.phalanges):
                if (f.name, k) in taken:
                    continue
                w = c - x[k]
                cr = d[k].real * w.imag - d[k].imag * w.real
                side = 1.0 if cr >= 0 else -1.0
                if sup is None:
                    t = d[k].real * w.real + d[k].imag * w.imag
                    off = abs(abs(cr) - float(sec.radius)) + max(0.0, -t) + max(0.0, t - lengths[k])
                else:  # the line's gap to the object, and how far its support point's foot is off
                    n = side * 1j * d[k]
                    gap = abs(sup.low(n) - (n.conjugate() * x[k]).real)
                    q = sup.point(n) if sup.kind == "ellipse" else sup.v[sup.support_set(n, 0.0)[0]]
                    t = float(((q - x[k]) * np.conjugate(d[k])).real)
                    off = gap + max(0.0, -t) + max(0.0, t - lengths[k] * float(u[k]))
                near.append((off, f.name, k, side))
        near.sort()
        return [replace(self, contacts=self.contacts + ((n, k, side),))
                for _off, n, k, side in near[:count]]

    def describe(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "tolerance": self.tolerance,
            "fingers": [{"name": n, "u": [int(x) for x in u], "v": [int(x) for x in v]}
                        for n, (u, v) in self.controls.items()],
            "epsilon_l1": self.epsilon_l1,
        }


def binary_twin(problem: Problem, tolerance: float | None = None) -> dict[str, Any]:
    """The problem with every finger binary (and another tolerance): what the starts come from."""
    data = with_controls(problem.model_dump(mode="json"), "binary")
    data["options"]["solver"] = None
    if tolerance is not None:
        data["options"]["tolerance"] = tolerance
    return data


def directions(d: int) -> np.ndarray:
    """Unit vectors spread over the sphere of R^d (rows), deterministic."""
    if d == 1:
        return np.array([[1.0], [-1.0]])
    if d == 2:
        a = np.linspace(0.0, 2 * math.pi, DIRECTIONS[2], endpoint=False)
        return np.column_stack([np.cos(a), np.sin(a)])
    if d == 3:
        n = DIRECTIONS[3]
        i = np.arange(n) + 0.5
        z = 1 - 2 * i / n
        phi = math.pi * (1 + math.sqrt(5)) * i
        s = np.sqrt(1 - z * z)
        return np.column_stack([s * np.cos(phi), s * np.sin(phi), z])
    w = np.random.default_rng(d).normal(size=(DIRECTIONS_HIGH, d))
    return w / np.linalg.norm(w, axis=1, keepdims=True)



class _Support:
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

class _Program:
    """The symbolic program of one start (see the module docstring)."""

    def __init__(self, problem: Problem, start: Start) -> None:
        import casadi as ca

        self.ca = ca
        self.problem = problem
        obj = problem.object
        sec = obj.section
        cx, cy = float(sec.center.real), float(sec.center.imag)
        r = float(sec.radius) if sec.round else 0.0
        support = None if sec.round else _Support(sec)
        c3 = np.array(obj.center_3d, dtype=float)
        size = float(obj.size)
        self.syms: list[Any] = []
        self.x0: list[float] = []
        self.lb: list[float] = []
        self.ub: list[float] = []
        self.g: list[Any] = []
        self.glb: list[float] = []
        self.gub: list[float] = []
        self.control_index: dict[str, tuple[list[int | None], list[int | None]]] = {}
        self.u_index: list[int] = []
        contacts = {(n, k): s for n, k, s in start.contacts}
        force = [ca.SX(0)] * 3
        moment = [ca.SX(0)] * 3
        alpha_sum = ca.SX(0)
        self.primitives: list[Any] = []  # symbolic 6-D wrenches (F, M / size) of the contacts' primitives
        pending = []  # clearance tests of the non-contact phalanges, decided at the start
        frictional = problem.has_friction
        for f in problem.hand.fingers:
            u0, v0 = start.controls[f.name]
            free = f.controls == "continuous" and problem.interacting(f)
            uix: list[int | None] = []
            vix: list[int | None] = []
            if not problem.interacting(f):
                self.control_index[f.name] = ([None] * f.phalanges, [None] * f.phalanges)
                continue
            lengths = phalanx_lengths(f)
            px, py = ca.SX(float(f.base[0])), ca.SX(float(f.base[1]))
            m = ca.SX(0)
            mu = problem.friction_of(f)
            if support is not None:  # the start's chain, to choose each phalanx's conditions
                x_start = junctions(f, u0, v0)
                d_start = phalanx_directions(f, v0)
            for k in range(f.phalanges):
                if free:
                    uix.append(len(self.syms))
                    self.u_index.append(len(self.syms))
                    u = self._var(f"u_{f.name}_{k}", float(u0[k]), 0.0, 1.0)
                    vix.append(len(self.syms))
                    v = self._var(f"v_{f.name}_{k}", float(v0[k]), 0.0, 1.0)
                else:
                    uix.append(None)
                    vix.append(None)
                    u, v = ca.SX(float(u0[k])), ca.SX(float(v0[k]))
                m = m + v
                ang = f.heading - f.sign * f.omega * m
                dx, dy = ca.cos(ang), ca.sin(ang)
                length = u * float(lengths[k])
                wx, wy = cx - px, cy - py
                t = dx * wx + dy * wy
                cr = dx * wy - dy * wx
                side = contacts.get((f.name, k))
                if side is not None:
                    nx, ny = -side * dy, side * dx
                    if support is None:
                        if free:
                            self._cons(cr - side * r, 0.0, 0.0)
                            self._cons(t, 0.0, math.inf)
                            self._cons(length - t, 0.0, math.inf)
                        points = [(cx - r * nx, cy - r * ny)]
                    else:
                        points = self._touch(support, free, px, py, dx, dy, nx, ny, length, x_start[k], d_start[k],
                                             side, float(lengths[k]) * float(u0[k]), problem.tol)
                    tx, ty = -ny, nx
                    for e, (qx, qy) in enumerate(points):
                        arm = [qx - c3[0], qy - c3[1], ca.SX(float(f.plane_z) - c3[2])]
                        key = f"{f.name}_{k}" + (f"_{e}" if len(points) > 1 else "")
                        a0 = start.alphas.get((f.name, k), 0.5) / len(points)
                        a = self._var(f"a_{key}", a0, 0.0, 1.0)
                        alpha_sum = alpha_sum + a
                        fvec = [a * nx, a * ny, ca.SX(0)]
                        if mu > 0:
                            b = self._var(f"b_{key}", 0.0, -mu, mu)
                            fvec = [fvec[0] + b * tx, fvec[1] + b * ty, fvec[2]]
                            if obj.extruded:
                                gz = self._var(f"g_{key}", 0.0, -mu, mu)
                                fvec[2] = gz
                                self._cons(b * b + gz * gz - mu * mu * a * a, -math.inf, 0.0)
                            else:
                                self._cons(b - mu * a, -math.inf, 0.0)
                                self._cons(b + mu * a, 0.0, math.inf)
                        mvec = _cross(arm, fvec)
                        force = [force[i] + fvec[i] for i in range(3)]
                        moment = [moment[i] + mvec[i] for i in range(3)]
                        for pf in _primitive_forces(mu, obj.extruded, (nx, ny), (tx, ty)):
                            pm = _cross(arm, pf)
                            self.primitives.append(ca.vertcat(*pf, *(q / size for q in pm)))
                elif free and support is None:
                    pending.append((t, cr, length, wx, wy, dx, dy))
                elif free:
                    self._apart(support, px, py, dx, dy, length, x_start[k], d_start[k],
                                float(lengths[k]) * float(u0[k]))
                px = px + length * dx
                py = py + length * dy
            self.control_index[f.name] = (uix, vix)
        self.x = ca.vertcat(*self.syms)
        self._clearances(pending, r)
        load = np.asarray(problem.options.load.vector, dtype=float)
        total = [force[i] + load[i] for i in range(3)] + [moment[i] + load[3 + i] for i in range(3)]
        rows = wrench_rows(problem) if frictional else ([0, 1, 3, 4] if obj.extruded else [0, 1])
        if any(load[i] != 0 for i in range(6) if i not in rows):
            raise _NoProgram("the load has components that frictionless normals through the axis cannot balance")
        for i in rows:
            if ca.depends_on(total[i], self.x):
                self._cons(total[i], 0.0, 0.0)
            elif abs(float(ca.evalf(total[i]))) > 0:
                raise _NoProgram("a balance row does not depend on the controls and is not zero")
        if not problem.has_load:
            self._cons(alpha_sum, 1.0, math.inf)
        self.n_base = len(self.g)

    def _touch(self, sup: _Support, free: bool, px: Any, py: Any, dx: Any, dy: Any, nx: Any, ny: Any, length: Any,
               p0: complex, d0: complex, side: float, l0: float, tol: float) -> list[tuple[Any, Any]]:
        """A contact phalanx on an ellipse or a polygon (force normal ``n = side perp(d)``, its
        start ``p``; at the program's start ``p0``, ``d0``, length ``l0``): the points where its
        forces act, and, for a continuous finger, the constraints that keep the start's contact.
        Ellipse: the line supports the ellipse (``n . p = low(n)``) and the support point's foot
        lies on the segment. Polygon: the start's support vertices (one: a point contact; two:
        the phalanx flush with an edge) lie on the line and every other vertex on the object's
        side; a vertex whose foot is on the segment at the start is a contact point, else the
        segment's end beyond which it lies (the ends of a line contact clipped to the segment),
        the vertex kept beyond that end."""
        ca = self.ca
        if sup.kind == "ellipse":
            low, points = sup.low_sx(ca, nx, ny)
            if free:
                qx, qy = points[0]
                t = dx * (qx - px) + dy * (qy - py)
                self._cons(nx * px + ny * py - low, 0.0, 0.0)
                self._cons(t, 0.0, math.inf)
                self._cons(length - t, 0.0, math.inf)
            return points
        on = sup.support_set(side * 1j * d0, 2 * tol)
        points = []
        for j, vj in enumerate(sup.v):
            vx, vy = float(vj.real), float(vj.imag)
            if free:  # on the line for a support vertex, on the object's side for the others
                self._cons(nx * (vx - px) + ny * (vy - py), 0.0, 0.0 if j in on else math.inf)
            if j not in on:
                continue
            t = dx * (vx - px) + dy * (vy - py)
            foot = float(((vj - p0) * np.conjugate(d0)).real)
            if len(on) == 1 or 0.0 <= foot <= l0:
                if free:
                    self._cons(t, 0.0, math.inf)
                    self._cons(length - t, 0.0, math.inf)
                points.append((ca.SX(vx), ca.SX(vy)))
            elif foot < 0.0:
                if free:
                    self._cons(t, -math.inf, 0.0)
                points.append((px, py))
            else:
                if free:
                    self._cons(t - length, 0.0, math.inf)
                points.append((px + length * dx, py + length * dy))
        return points

    def _apart(self, sup: _Support, px: Any, py: Any, dx: Any, dy: Any, length: Any, p0: complex, d0: complex,
               l0: float) -> None:
        """A non-contact phalanx of a continuous finger kept clear of an ellipse or a polygon by
        the separating line that clears it most at the start: its own line (the object on the
        side of its centre) or a fixed supporting line of the object (normal ``w``: both ends
        beyond it)."""
        ca = self.ca
        q0 = p0 + l0 * d0
        sigma = 1.0 if ((sup.c - p0) * np.conjugate(d0)).imag >= 0 else -1.0
        n0 = sigma * 1j * d0
        best, how = sup.low(n0) - (n0.conjugate() * p0).real, None
        for w in sup.separators():
            margin = min((w.conjugate() * p0).real, (w.conjugate() * q0).real) - sup.high(w)
            if margin > best:
                best, how = margin, w
        if how is None:
            nx, ny = -sigma * dy, sigma * dx
            if sup.kind == "ellipse":
                low, _pts = sup.low_sx(ca, nx, ny)
                self._cons(low - (nx * px + ny * py), 0.0, math.inf)
            else:
                for vj in sup.v:
                    self._cons(nx * (float(vj.real) - px) + ny * (float(vj.imag) - py), 0.0, math.inf)
            return
        w, h = how, sup.high(how)
        self._cons(w.real * px + w.imag * py - h, 0.0, math.inf)
        self._cons(w.real * (px + length * dx) + w.imag * (py + length * dy) - h, 0.0, math.inf)

    def _var(self, name: str, x0: float, lo: float, hi: float) -> Any:
        v = self.ca.SX.sym(name)
        self.syms.append(v)
        self.x0.append(min(max(x0, lo), hi))
        self.lb.append(lo)
        self.ub.append(hi)
        return v

    def _cons(self, expr: Any, lo: float, hi: float) -> None:
        self.g.append(expr)
        self.glb.append(lo)
        self.gub.append(hi)

    def _clearances(self, pending: list, r: float) -> None:
        if not pending:
            return
        ca = self.ca
        values = ca.Function("pre", [self.x], [ca.vertcat(*[ca.vertcat(*p) for p in pending])])
        vals = np.array(values(self.x0)).reshape(len(pending), 7)
        for (t, cr, length, wx, wy, dx, dy), (t0, cr0, l0, wx0, wy0, dx0, dy0) in zip(pending, vals, strict=True):
            sigma = 1.0 if cr0 >= 0 else -1.0
            side = sigma * cr0 - r
            before = min(-t0, math.hypot(wx0, wy0) - r)
            after = min(t0 - l0, math.hypot(wx0 - l0 * dx0, wy0 - l0 * dy0) - r)
            best = max(side, before, after)
            if best == side:
                self._cons(sigma * cr - r, 0.0, math.inf)
            elif best == before:
                self._cons(t, -math.inf, 0.0)
                self._cons(wx * wx + wy * wy - r * r, 0.0, math.inf)
            else:
                self._cons(t - length, 0.0, math.inf)
                ex, ey = wx - length * dx, wy - length * dy
                self._cons(ex * ex + ey * ey - r * r, 0.0, math.inf)

    def controls(self, x: np.ndarray, start: Start) -> dict[str, tuple[tuple[float, ...], tuple[float, ...]]]:
        """The controls of every finger at the point ``x`` (snapped to 0 and 1 within :data:`SNAP`)."""
        out = {}
        for name, (u0, v0) in start.controls.items():
            uix, vix = self.control_index[name]
            u = tuple(_snap(x[i]) if i is not None else float(u0[j]) for j, i in enumerate(uix))
            v = tuple(_snap(x[i]) if i is not None else float(v0[j]) for j, i in enumerate(vix))
            out[name] = (u, v)
        return out

    def solve(self, objective: Any, extra: list[tuple[Any, float, float]], x0: list[float], seconds: float,
              fixed: dict[int, float] | None = None, var: list[tuple[Any, float, float, float]] | None = None
              ) -> tuple[np.ndarray | None, str]:
        """IPOPT from ``x0`` with the extra constraints and variables; the point found, or None."""
        ca = self.ca
        xs = [self.x] + [v for v, *_ in (var or [])]
        x = ca.vertcat(*xs)
        lb = list(self.lb) + [lo for _, _, lo, _ in (var or [])]
        ub = list(self.ub) + [hi for _, _, _, hi in (var or [])]
        start = list(x0) + [s for _, s, _, _ in (var or [])]
        for i, value in (fixed or {}).items():
            lb[i] = ub[i] = start[i] = value
        g = self.g + [e for e, _, _ in extra]
        glb = np.concatenate([np.asarray(self.glb, dtype=float)] + [np.ravel(lo) for _, lo, _ in extra])
        gub = np.concatenate([np.asarray(self.gub, dtype=float)] + [np.ravel(hi) for _, _, hi in extra])
        nlp = {"x": x, "f": objective, "g": ca.vertcat(*g) if g else ca.SX(0, 1)}
        ipopt = {"print_level": 0, "sb": "yes", "max_wall_time": max(min(seconds, PROGRAM_S), 0.01),
                 "max_iter": MAX_ITER, "tol": 1e-10, "constr_viol_tol": 1e-10, "acceptable_tol": 1e-8}
        opts = {"print_time": False, "ipopt": ipopt}
        with native_stdout_to_devnull():
            solver = ca.nlpsol("continuous", "ipopt", nlp, opts)
            sol = solver(x0=start, lbx=lb, ubx=ub, lbg=glb, ubg=gub)
        status = str(solver.stats().get("return_status", ""))
        if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            return None, status
        return np.array(sol["x"]).ravel(), status

    def primitive_values(self, x: np.ndarray) -> np.ndarray:
        ca = self.ca
        fn = ca.Function("prims", [self.x], [ca.horzcat(*self.primitives)])
        return np.array(fn(x[: self.x.shape[0]])).T


class _NoProgram(RuntimeError):
    pass


def _cross(a: list[Any], b: list[Any]) -> list[Any]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _primitive_forces(mu: float, extruded: bool, n: tuple[Any, Any], t: tuple[Any, Any]) -> list[list[Any]]:
    """The primitive forces of a contact (planner.check.quality.primitive_wrenches' rule), symbolic."""
    nx, ny = n
    tx, ty = t
    if mu <= 0:
        return [[nx, ny, 0.0]]
    if not extruded:
        return [[nx + mu * tx, ny + mu * ty, 0.0], [nx - mu * tx, ny - mu * ty, 0.0]]
    out = []
    for k in range(CONE_EDGES):
        c, s = math.cos(k * 2 * math.pi / CONE_EDGES), math.sin(k * 2 * math.pi / CONE_EDGES)
        out.append([nx + mu * c * tx, ny + mu * c * ty, mu * s])
    return out


def _snap(value: float) -> float:
    if abs(value) <= SNAP:
        return 0.0
    if abs(value - 1.0) <= SNAP:
        return 1.0
    return float(min(max(value, 0.0), 1.0))


class ContinuousBackend:
    name = "continuous"
    proves_infeasibility = method_info("continuous").proves_infeasibility
    exact = method_info("continuous").exact

    def available(self) -> tuple[bool, str]:
        return casadi_plugin("ipopt")

    def solve(self, problem: Problem, options: SolveOptions) -> BackendOutcome:
        info = method_info(self.name)
        why = (info.supports(options.objective, problem.has_friction, problem.has_load)
               or info.plans(problem.object.kind, problem.object.shape))
        if why is not None:
            raise BackendUnavailable(why)
        ok, reason = self.available()
        if not ok:
            raise BackendUnavailable(reason)
        t0 = time.monotonic()
        stats: dict[str, Any] = {"starts": 0, "binary_starts": 0, "near_tolerance": None, "programs": 0,
                                 "ipopt": {}, "improved": 0, "widened": 0}
        verifier = options.verifier_for(problem)
        found: dict[tuple, Candidate] = {}
        moving = bool(problem.continuous)
        seen: set[tuple] = set()
        after_found = 0
        for starts in self._starts(problem, options, stats):
            for start in starts:
                if options.expired():
                    break
                key = (tuple(sorted(start.controls.items())), start.contacts)
                if key in seen:
                    continue
                seen.add(key)
                stats["starts"] += 1
                for cand in self._refine(problem, start, options, stats, moving):
                    found.setdefault(_pattern(cand), cand)
                if moving and options.objective == Objective.MAX_QUALITY and start.candidate is not None:
                    for wide in start.widened(problem, WIDEN):
                        if options.expired():
                            break
                        stats["widened"] += 1
                        for cand in self._refine(problem, wide, options, stats, moving):
                            found.setdefault(_pattern(cand), cand)
            if found:
                # feasible: any grasp; the other objectives: one more batch of starts, then stop
                if options.objective == Objective.FEASIBLE or not moving or after_found >= 1:
                    break
                after_found += 1
        stats["solve_time"] = time.monotonic() - t0
        cands = _ranked(problem, verifier, list(found.values()), options.objective)[: options.max_solutions]
        if not cands:
            return BackendOutcome(Status.TIMEOUT, [], "ipopt",
                                  "no continuous grasp from the starts within the limit; that is not a proof", stats)
        return BackendOutcome(status_of(True, False, options.objective), cands, "ipopt", "", stats)

    def _starts(self, problem: Problem, options: SolveOptions, stats: dict[str, Any]):
        """Batches of starts: the binary twin's grasps, then near grasps at looser tolerances."""
        plan = options.subplan
        if plan is None:
            raise BackendUnavailable("method continuous plans its binary twin through the facade: pass "
                                     "SolveOptions.subplan (planner.plan)")
        tols = [None] + [t for t in NEAR_TOLERANCES if t > problem.tol and _thicker(problem, t)]
        for i, tol in enumerate(tols):
            if i > 0 and not problem.continuous:
                return  # binary fingers cannot move: a near grasp of theirs is no grasp
            remaining = options.remaining()
            if remaining <= 0.02:
                return
            twin = binary_twin(problem, tol)
            res = plan(twin, cancel=options.stop.cancel, objective=options.objective, max_solutions=BINARY_STARTS,
                       time_limit=max(0.02, remaining * START_SHARE))
            if not res.grasps and res.status == Status.TIMEOUT and options.objective != Objective.FEASIBLE:
                # the objective's proof ran out of time with nothing: any grasps are starts
                res = plan(twin, cancel=options.stop.cancel, objective=Objective.FEASIBLE,
                           max_solutions=BINARY_STARTS, time_limit=max(0.02, options.remaining() * START_SHARE))
            twin_problem = parse_problem(twin)
            batch = []
            for g in res.grasps:
                cand = g.candidate
                controls = {n: (tuple(u), tuple(v)) for n, (u, v, _a) in cand.fingers.items()}
                sides = []
                alphas = {}
                for c in g.report.contact_set:  # a line contact's two ends: one contact phalanx
                    k = c.phalanx - 1
                    f = problem.hand.finger(c.finger)
                    sides.append((c.finger, k, _side(twin_problem, f, controls[c.finger], k)))
                    alphas[(c.finger, k)] = float(cand.fingers[c.finger][2][k])
                exact = tol is None
                batch.append(Start(controls, tuple(dict.fromkeys(sides)), alphas, tol or problem.tol,
                                   cand if exact else None,
                                   float(g.quality["epsilon_l1"]) if exact else None, "binary" if exact else "near"))
            if i == 0:
                stats["binary_starts"] = len(batch)
                stats["binary_status"] = str(res.status)
            elif batch:
                stats["near_tolerance"] = tol
            if batch:
                yield batch
        batch = self._catalog_starts(problem, options)
        stats["catalog_starts"] = len(batch)
        if batch:
            yield batch

    def _catalog_starts(self, problem: Problem, options: SolveOptions) -> list[Start]:
        """Starts from the catalog's circles nearest the object (one continuous finger and a
        circle): the graspable circles of the finger's first :data:`CATALOG_K` phalanges."""
        fingers = [f for f in problem.hand.fingers if problem.interacting(f)]
        if (len(fingers) != 1 or problem.object.extruded or not problem.object.section.round
                or options.remaining() <= 0.05):
            return []
        f = fingers[0]
        rows = _catalog_of(f.model_copy(update={"phalanges": min(f.phalanges, CATALOG_K), "controls": "binary"}
                                         ).model_dump_json())
        if not rows:
            return []
        c, r = problem.object.section.center, float(problem.object.section.radius)
        far = [abs(complex(row["center_x"], row["center_y"]) - c) + abs(row["radius"] - r) for row in rows]
        out = []
        for i in np.argsort(far, kind="stable")[:CATALOG_STARTS]:
            row = rows[int(i)]
            u = tuple(int(ch) for ch in row["u"].ljust(f.phalanges, "0"))
            v = tuple(int(ch) for ch in row["v"].ljust(f.phalanges, "0"))
            controls = {g.name: (u, v) if g.name == f.name else ((0,) * g.phalanges, (0,) * g.phalanges)
                        for g in problem.hand.fingers}
            row_problem = problem.model_copy(update={"object": problem.object.model_copy(
                update={"center": (row["center_x"], row["center_y"]), "radius": row["radius"]})})
            contacts = tuple((f.name, int(k) - 1, _side(row_problem, f, (u, v), int(k) - 1)) for k in row["contacts"])
            alphas = {(f.name, int(k) - 1): float(row["alpha"][int(k) - 1]) for k in row["contacts"]}
            out.append(Start(controls, contacts, alphas, CATALOG_TOL, None, None, "catalog"))
        return out

    def _refine(self, problem: Problem, start: Start, options: SolveOptions, stats: dict[str, Any],
                moving: bool) -> list[Candidate]:
        """The grasps one start gives: the start itself when it is one, and the program's."""
        verifier = options.verifier_for(problem)
        out: list[Candidate] = []
        base = None
        if start.candidate is not None:
            base = replace(start.candidate, start=start.describe())
            if verifier(base).valid:
                out.append(base)
        if not moving or (base is not None and options.objective == Objective.FEASIBLE):
            return out
        try:
            prog = _Program(problem, start)
        except _NoProgram:
            return out
        ca = prog.ca
        n = prog.x.shape[0]
        x0 = list(prog.x0)
        objective = options.objective
        if objective == Objective.MAX_QUALITY:
            cand = self._max_quality(problem, prog, start, options, stats, base)
            if cand is not None:
                out.append(cand)
            return out
        if objective == Objective.MIN_PHALANGES:
            f = ca.sum1(ca.vertcat(*[prog.x[i] for i in prog.u_index])) if prog.u_index else ca.SX(0)
        else:
            f = ca.sumsqr(prog.x - ca.DM(x0))
        x, status = self._run(prog, f, [], x0, options, stats)
        if x is None:
            return out
        fixed = None
        if objective == Objective.MIN_PHALANGES:
            fixed = {i: 0.0 for i in prog.u_index if x[i] < RETRACT}
            if fixed:
                x2, _ = self._run(prog, ca.sumsqr(prog.x - ca.DM(list(x[:n]))), [], list(x[:n]), options, stats,
                                  fixed)
                if x2 is not None:
                    x = x2
        cand = self._grasp(problem, prog, start, x, verifier)
        if cand is not None:
            out.append(cand)
        return out

    def _max_quality(self, problem: Problem, prog: _Program, start: Start, options: SolveOptions,
                     stats: dict[str, Any], base: Candidate | None) -> Candidate | None:
        ca = prog.ca
        verifier = options.verifier_for(problem)
        if not prog.primitives:
            return None
        basis = subspace(problem)
        dirs = directions(basis.shape[1])
        eps = ca.SX.sym("eps")
        prims = ca.horzcat(*prog.primitives)  # 6 x P
        proj = ca.mtimes(ca.DM(basis.T), prims)  # d x P
        x = np.array(prog.x0)
        best, best_q = base, (start.epsilon_l1 if base is not None else -1.0)
        if base is None:  # a near start: first a grasp at all (a cheap program), then its quality
            sol, _status = self._run(prog, ca.sumsqr(prog.x - ca.DM(prog.x0)), [], list(prog.x0), options, stats)
            first = None if sol is None else self._grasp(problem, prog, start, sol, verifier)
            if first is None:
                return None
            x, best, best_q = sol, first, float(verifier.quality(first)["epsilon_l1"])
        for _ in range(QUALITY_ROUNDS):
            if options.expired():
                break
            values = basis.T @ prog.primitive_values(x).T  # d x P
            support = np.argmax(dirs @ values, axis=1)
            chosen = proj[:, [int(i) for i in support]]  # d x J: the supporting primitive of each direction
            bound = ca.sum1(chosen * ca.DM(dirs.T)).T - eps  # J: w_j . g_{i(j)} - eps
            extra = [(bound, np.zeros(len(dirs)), np.full(len(dirs), math.inf))]
            sol, status = self._run(prog, -eps, extra, list(x), options, stats, var=[(eps, 0.0, -1.0, 1.0)])
            if sol is None:
                break
            x = sol[: prog.x.shape[0]]
            cand = self._grasp(problem, prog, start, x, verifier)
            if cand is None:
                break
            q = float(verifier.quality(cand)["epsilon_l1"])
            if q > best_q + 1e-9:
                best, best_q = cand, q
            else:
                break
        if best is not None and best is not base and start.candidate is not None:
            stats["improved"] += 1
        return best if best is not base else None

    def _run(self, prog: _Program, f: Any, extra: list, x0: list[float], options: SolveOptions,
             stats: dict[str, Any], fixed: dict[int, float] | None = None, var=None) -> tuple[np.ndarray | None, str]:
        stats["programs"] += 1
        x, status = prog.solve(f, extra, x0, options.remaining(), fixed, var)
        stats["ipopt"][status] = stats["ipopt"].get(status, 0) + 1
        return x, status

    def _grasp(self, problem: Problem, prog: _Program, start: Start, x: np.ndarray, verifier) -> Candidate | None:
        """The verified grasp of the controls at ``x`` (contacts and forces by the exact rules)."""
        controls = prog.controls(x, start)
        contacts = contact_candidates(problem, controls)
        forces = solve_forces(problem, contacts)
        if forces is None:
            return None
        cand = replace(candidate_with_forces(problem, controls, contacts, forces), start=start.describe())
        return cand if verifier(cand).valid else None


def _side(problem: Problem, finger: Any, controls: tuple, k: int) -> float:
    """The side of phalanx ``k``'s line the centre lies on: sign of ``cross(d_k, C - x_{k-1})``."""
    from ...geometry.kinematics import junctions

    x = junctions(finger, *controls)
    d = x[k + 1] - x[k]
    w = problem.object.section.center - x[k]
    cr = d.real * w.imag - d.imag * w.real
    return 1.0 if cr >= 0 else -1.0


@lru_cache(maxsize=32)
def _catalog_of(finger_json: str) -> list[dict[str, Any]]:
    from ...model.schema import Finger
    from ..catalog import catalog

    finger = Finger.model_validate_json(finger_json)
    return catalog(finger, finger.phalanges)


def _thicker(problem: Problem, tol: float) -> bool:
    sec = problem.object.section
    return (float(sec.radius) if sec.round else 0.5 * float(sec.width)) > 2 * tol


def _pattern(cand: Candidate) -> tuple:
    return tuple((n, tuple(round(x, 9) for x in u), tuple(round(x, 9) for x in v))
                 for n, (u, v, _a) in sorted(cand.fingers.items()))


def _ranked(problem: Problem, verifier, cands: list[Candidate], objective: str) -> list[Candidate]:
    if objective == Objective.MAX_QUALITY:
        return sorted(cands, key=lambda c: (-float(verifier.quality(c)["epsilon_l1"]), c.extended()))
    if objective == Objective.MIN_PHALANGES:
        return sorted(cands, key=lambda c: (c.extended(), -float(verifier.quality(c)["epsilon_l1"])))
    return cands
