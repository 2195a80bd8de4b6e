"""A comparison method: the direct trigonometric MINLP solved by bonmin through casadi.

Binary u, v and contact indicators c; the accumulated angle of phalanx k is linear in v, and
junctions use its cos/sin, so the model is nonconvex:

    x_k = x_{k-1} + u_k l_k (cos a_k, sin a_k),  a_k = heading - s omega (v_1 + ... + v_k)
    c_k (cross(d_k, C - x_{k-1})^2 - r^2) = 0 (within tolerance), foot on the segment,
    sum alpha_k (C - p_k)/r = 0 (and 3-D moments), sum alpha >= 1, alpha_k <= c_k <= u_k,
    non-penetration sampled at five points of every extended phalanx.

bonmin's branch and bound solves local NLPs, so its "no solution" is not a proof: this backend
never returns "infeasible" (``proves_infeasibility = False``), and every grasp it finds goes
through the exact verifier like any other. It exists to be measured in the benchmark.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from typing import Any

import numpy as np

from ...check.contact import alphas_for
from ...check.quiet import native_stdout_to_devnull
from ...check.result import candidate_from
from ...geometry.kinematics import canonical_controls, phalanx_lengths
from ...model.methods import Objective, method_info
from ...model.schema import Problem
from ...model.status import Status, status_of
from .base import BackendOutcome, BackendUnavailable, SolveOptions, casadi_plugin, require_support

SAMPLES = (0.0, 0.25, 0.5, 0.75, 1.0)
#: bonmin's NLPs are local: a few starting points (all binaries and alphas at this value)
STARTS = (1.0, 0.5, 0.0)


class MinlpBackend:
    name = "minlp"
    proves_infeasibility = method_info("minlp").proves_infeasibility
    exact = method_info("minlp").exact

    def available(self) -> tuple[bool, str]:
        return casadi_plugin("bonmin")

    def solve(self, problem: Problem, options: SolveOptions) -> BackendOutcome:
        """Run the solve in a forked child and stop it at the deadline: bonmin's own time limit
        does not bound its NLP solves (seen: 56 s for a 10 s limit)."""
        require_support("minlp", problem, options.objective)
        ok, why = self.available()
        if not ok:
            raise BackendUnavailable(why)
        ctx = mp.get_context("fork")
        recv, send = ctx.Pipe(duplex=False)
        child = ctx.Process(target=_child, args=(self, problem, options, send), daemon=True)
        child.start()
        send.close()
        try:
            if recv.poll(options.remaining() + 0.2):  # a result found at the deadline still counts
                kind, value, reports = recv.recv()
                if kind == "error":
                    raise RuntimeError(value)
                verifier = options.verifier_for(problem)
                for cand, report in zip(value.candidates, reports, strict=True):
                    verifier.adopt(cand, report)  # the child verified them: not again here
                return value
        except EOFError:
            pass
        finally:
            if child.is_alive():
                child.kill()
            child.join(5)
            recv.close()
        return BackendOutcome(Status.TIMEOUT, [], "bonmin", "bonmin did not finish within the time limit (stopped)", {})

    def _solve_here(self, problem: Problem, options: SolveOptions) -> BackendOutcome:
        import casadi as ca

        t0 = time.monotonic()
        obj = problem.object
        tol = problem.tol
        cx, cy = obj.center
        r = obj.radius
        zc = obj.center_3d[2]
        fingers = [f for f in problem.hand.fingers if problem.interacting(f)]
        if not fingers:
            return BackendOutcome(Status.TIMEOUT, [], "bonmin", "no finger lies in a plane of the object")
        xs, lbx, ubx, discrete = [], [], [], []
        g, lbg, ubg = [], [], []
        fx = fy = mx = my = 0
        alpha_sum = 0
        n_ext = 0
        handles: dict[str, tuple[list[Any], list[Any]]] = {}

        def var(name: str, lo: float, hi: float, is_int: bool):
            v = ca.SX.sym(name)
            xs.append(v)
            lbx.append(lo)
            ubx.append(hi)
            discrete.append(is_int)
            return v

        def cons(expr, lo: float, hi: float) -> None:
            g.append(expr)
            lbg.append(lo)
            ubg.append(hi)

        for f in fingers:
            lengths = phalanx_lengths(f)
            px, py = f.base[0], f.base[1]
            m = 0
            us, vs = [], []
            for k in range(f.phalanges):
                u = var(f"u_{f.name}_{k}", 0, 1, True)
                v = var(f"v_{f.name}_{k}", 0, 1, True)
                c = var(f"c_{f.name}_{k}", 0, 1, True)
                a = var(f"a_{f.name}_{k}", 0, 1, False)
                us.append(u)
                vs.append(v)
                m = m + v
                ang = f.heading - f.sign * f.omega * m
                dx, dy = ca.cos(ang), ca.sin(ang)
                wx, wy = cx - px, cy - py
                t = dx * wx + dy * wy
                cr = dx * wy - dy * wx
                cons(c - u, -ca.inf, 0)
                cons(a - c, -ca.inf, 0)
                cons(c * (cr * cr - r * r), -2 * tol * r, 2 * tol * r)
                cons(c * t, -tol, ca.inf)
                cons(c * (t - lengths[k]), -ca.inf, tol)
                nx, ny = (wx - t * dx) / r, (wy - t * dy) / r
                fx = fx + a * nx
                fy = fy + a * ny
                dz = f.plane_z - zc
                mx = mx - dz * a * ny
                my = my + dz * a * nx
                alpha_sum = alpha_sum + a
                for s in SAMPLES:
                    qx = px + s * u * lengths[k] * dx
                    qy = py + s * u * lengths[k] * dy
                    cons(u * ((cx - qx) ** 2 + (cy - qy) ** 2 - r * r), -tol, ca.inf)
                px = px + u * lengths[k] * dx
                py = py + u * lengths[k] * dy
                n_ext = n_ext + u
            handles[f.name] = (us, vs)
        cons(fx, -tol, tol)
        cons(fy, -tol, tol)
        if obj.extruded:
            cons(mx, -tol, tol)
            cons(my, -tol, tol)
        cons(alpha_sum, 1.0, ca.inf)
        objective = n_ext if options.objective == Objective.MIN_PHALANGES else 0
        nlp = {"x": ca.vertcat(*xs), "f": objective, "g": ca.vertcat(*g)}
        index = {str(v): i for i, v in enumerate(xs)}
        stats: dict[str, Any] = {"variables": len(xs), "starts": []}
        for i, x_start in enumerate(STARTS):
            remaining = options.remaining()
            if remaining <= 0.05:
                break
            budget = remaining / (len(STARTS) - i)  # bonmin overruns its limit: share it out
            opts = {
                "discrete": discrete,
                "print_time": False,
                "bonmin": {"time_limit": budget, "max_cpu_time": budget, "bb_log_level": 0, "nlp_log_level": 0,
                           "print_level": 0, "sb": "yes"},
            }
            with native_stdout_to_devnull():
                solver = ca.nlpsol("grasp", "bonmin", nlp, opts)
                sol = solver(x0=[x_start] * len(xs), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            solver_stats = solver.stats()
            stats["starts"].append({"start": x_start, "return_status": str(solver_stats.get("return_status", ""))})
            if not solver_stats.get("success", False):
                continue
            xval = np.array(sol["x"]).ravel()
            controls = {}
            for f in problem.hand.fingers:
                if f.name in handles:
                    us, vs = handles[f.name]
                    controls[f.name] = canonical_controls([int(round(xval[index[str(u)]])) for u in us],
                                                          [int(round(xval[index[str(v)]])) for v in vs])
                else:
                    controls[f.name] = ((0,) * f.phalanges, (0,) * f.phalanges)
            alphas = alphas_for(problem, controls)
            if alphas is None:
                continue
            cand = candidate_from(problem, controls, alphas)
            if options.verifier_for(problem)(cand).valid:
                stats["solve_time"] = time.monotonic() - t0
                # a local method proves neither optimality for an objective nor anything else
                return BackendOutcome(status_of(True, False, options.objective), [cand], "bonmin", "", stats)
        stats["solve_time"] = time.monotonic() - t0
        return BackendOutcome(Status.TIMEOUT, [], "bonmin", "bonmin found no verified grasp; that is not a proof",
                              stats)


def _child(backend: MinlpBackend, problem: Problem, options: SolveOptions, conn) -> None:
    try:
        out = backend._solve_here(problem, options)
        conn.send(("ok", out, options.verifier_for(problem).reports(out.candidates)))
    except Exception as exc:  # noqa: BLE001 - reported to the parent, which raises it
        conn.send(("error", f"{type(exc).__name__}: {exc}", []))
    finally:
        conn.close()
