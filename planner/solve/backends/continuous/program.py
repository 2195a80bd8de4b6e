"""The nonlinear program of one start of method ``continuous`` (casadi symbols, solved by IPOPT):
the real controls of the continuous fingers, the start's contacts kept, the other phalanges
kept clear, the cones and the balance (the module docstring of
:mod:`planner.solve.backends.continuous` states it in full).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ....check.forces import wrench_rows
from ....check.quality import CONE_EDGES
from ....check.quiet import native_stdout_to_devnull
from ....geometry.kinematics import junctions, phalanx_directions, phalanx_lengths
from ....model.schema import Problem
from .starts import Start
from .support import Support

#: controls this close to 0 or 1 are snapped to it (a binary value reads as one)
SNAP = 1e-9
#: one program's limits: IPOPT iterations and seconds (a start that does not converge in them is dropped)
MAX_ITER = 150
PROGRAM_S = 0.3


class Program:
    """The symbolic program of one start (see the module docstring)."""

    def __init__(self, problem: Problem, start: Start) -> None:
        import casadi as ca

        self.ca = ca
        self.problem = problem
        obj = problem.object
        sec = obj.section
        cx, cy = float(sec.center.real), float(sec.center.imag)
        r = float(sec.radius) if sec.round else 0.0
        support = None if sec.round else Support(sec)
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
            raise NoProgram("the load has components that frictionless normals through the axis cannot balance")
        for i in rows:
            if ca.depends_on(total[i], self.x):
                self._cons(total[i], 0.0, 0.0)
            elif abs(float(ca.evalf(total[i]))) > 0:
                raise NoProgram("a balance row does not depend on the controls and is not zero")
        if not problem.has_load:
            self._cons(alpha_sum, 1.0, math.inf)
        self.n_base = len(self.g)

    def _touch(self, sup: Support, free: bool, px: Any, py: Any, dx: Any, dy: Any, nx: Any, ny: Any, length: Any,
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

    def _apart(self, sup: Support, px: Any, py: Any, dx: Any, dy: Any, length: Any, p0: complex, d0: complex,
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


class NoProgram(RuntimeError):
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
