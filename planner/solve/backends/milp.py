"""The mixed-integer LINEAR grasp model, built with cvxpy, solved by HiGHS (default) or SCIP.

Formulation (per interacting finger; docs/conventions.md):

* Kinematics as a layered graph. The orientation state after phalanx k is m_k (mod q when
  omega = 2 pi p / q, else m_k in 0..k). Each phalanx has one binary arc per
  (state before, u, v); flow conservation makes exactly one arc per layer active. u_k, v_k and
  the indicator e_{k,m} "phalanx k extended with orientation m" are sums of arcs, so every
  trigonometric quantity is a constant and junctions X_k, Y_k are linear (one equality each).
* Contact of phalanx k with orientation m on side sigma: binary c <= e_{k,m}, and when c = 1 the
  line of the phalanx is at distance r from the centre (|sigma cross(d_m, C - x_{k-1}) - r| <=
  2 tol) with the foot on the segment (dot(d_m, C - x_{k-1}) in [-2 tol, l_k + 2 tol]). The
  normal is the constant sigma i d_m, so forces alpha n and equilibrium (forces, and 3-D
  moments for a cylinder) are linear; alpha <= c, sum alpha >= 1.
* Non-penetration, relaxed: every extended phalanx avoids the regular N-gon inscribed in the
  disc of radius r - tol, written exactly by the separating-axis theorem (polygon edge normals,
  or the phalanx's own normal) as a disjunction of big-M rows. Since the polygon lies inside the
  disc, every valid grasp satisfies the model: infeasibility is a proof.
* Self-intersection and crossing of coplanar fingers are not modelled; they, and penetration
  of the true disc, are caught by the exact verifier and removed by LOCAL no-good cuts on the
  sub-pattern that causes them (the geometry of phalanges i..j depends only on u_i..u_j and
  v_{i+1}..v_j up to a rigid motion; a prefix determines absolute positions). Then re-solve.
* Big-M constants come from exact per-layer, per-state support functions of the reachable set
  (dynamic programming), inflated by 0.1 % + 1e-6 (docs/milp.md pitfall 1); rows and contacts that
  the bounds rule out are dropped before solving.
* Symmetry breaking: inside a block of retracted phalanges rotations come first
  (v_{k+1} <= v_k + u_k), and there is no rotation after the last extended phalanx.

Geometry is scaled to unit reach before it reaches the solver, so solver tolerances are
relative; the verifier works in the problem's own units.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from ...check.contact import alphas_for
from ...check.quiet import silence_highs_banner
from ...check.result import Candidate, candidate_from
from ...geometry import balanced, fingers_cross, gap_eps, penetrates, proof_limit, self_intersections, verifier_noise
from ...geometry.kinematics import junctions, orientation_period, phalanx_lengths
from ...model.methods import SOLVERS as METHOD_SOLVERS
from ...model.methods import Objective, method_info
from ...model.schema import Finger, Problem
from ...model.status import Status, status_of
from .base import BackendOutcome, BackendUnavailable, SolveOptions, require_support

#: cvxpy's name of each MILP solver (planner.model.methods.SOLVERS)
SOLVERS = {s: s.upper() for s in METHOD_SOLVERS}
MAX_PERIOD = 64
BIG_M_INFLATE = 1.001
BIG_M_ABS = 1e-6
#: HiGHS's and SCIP's feasibility tolerance for this model (docs/milp.md pitfall 2)
FEAS_TOL = 1e-7
#: a ``max_margin`` round asks for a margin at least this much above the best true margin found.
#: It must be well above ``FEAS_TOL``: a step equal to the tolerance lets the solver return the
#: previous solution again, violating the new row by exactly the tolerance plus round-off, which
#: HiGHS 1.16.1 and later reject after postsolve ("MIP solver claims optimality, but with primal
#: infeasibilities" -> model status "Solve error"). Optimality is thus proven within this step.
IMPROVE_STEP = 100.0 * FEAS_TOL


def _cvxpy_status() -> dict[str, Status]:
    """cvxpy's statuses, translated: an inaccurate infeasibility is no proof (TIMEOUT); every
    column is bounded, so "infeasible or unbounded" is infeasible."""
    from cvxpy import settings as s

    return {s.OPTIMAL: Status.OPTIMAL, s.OPTIMAL_INACCURATE: Status.FEASIBLE, s.USER_LIMIT: Status.FEASIBLE,
            s.INFEASIBLE: Status.INFEASIBLE, s.INFEASIBLE_OR_UNBOUNDED: Status.INFEASIBLE,
            s.INFEASIBLE_INACCURATE: Status.TIMEOUT}


class SolverFailed(RuntimeError):
    """The MILP solver reported an error of its own (not a status of the model): no answer, and
    no proof; the facade falls back to another exact method with this reason."""


class MilpGarbage(RuntimeError):
    """The solver returned something that is not a solution (non-integral, missing values)."""


class _Rows:
    """Sparse rows ``lo <= a x <= hi`` over one variable vector, built as COO triplets."""

    def __init__(self) -> None:
        self.lb: list[float] = []
        self.ub: list[float] = []
        self.binary: list[bool] = []
        self.ri: list[int] = []
        self.ci: list[int] = []
        self.vals: list[float] = []
        self.rlo: list[float] = []
        self.rhi: list[float] = []

    def var(self, lb: float, ub: float, binary: bool = False) -> int:
        self.lb.append(lb)
        self.ub.append(ub)
        self.binary.append(binary)
        return len(self.lb) - 1

    def row(self, coefs: dict[int, float], lo: float, hi: float) -> None:
        r = len(self.rlo)
        for j, c in coefs.items():
            if abs(c) > 1e-13:  # docs/milp.md pitfall 4: no round-off coefficients
                self.ri.append(r)
                self.ci.append(j)
                self.vals.append(float(c))
        self.rlo.append(lo)
        self.rhi.append(hi)

    @property
    def n(self) -> int:
        return len(self.lb)


def _merge(*terms: dict[int, float]) -> dict[int, float]:
    out: dict[int, float] = {}
    for t in terms:
        for j, c in t.items():
            out[j] = out.get(j, 0.0) + c
    return out


@dataclass
class _FingerModel:
    finger: Finger
    q: int  # number of orientation states used (period, or K + 1)
    periodic: bool
    dirs: np.ndarray  # direction of each state (scaled frame)
    lengths: np.ndarray  # scaled
    u: list[int] = field(default_factory=list)
    v: list[int] = field(default_factory=list)
    X: list[int] = field(default_factory=list)
    Y: list[int] = field(default_factory=list)
    # contact variables: (k, m, sigma) -> (c index, alpha index, normal complex)
    contacts: dict[tuple[int, int, int], tuple[int, int, complex]] = field(default_factory=dict)


class MilpBackend:
    """Mixed-integer model with verify-and-cut (see module docstring)."""

    proves_infeasibility = method_info("milp").proves_infeasibility
    exact = method_info("milp").exact

    def __init__(self, solver: str = "highs", polygon_sides: int = 16, max_cuts: int = 200,
                 nonpen: bool = True, highs_options: dict[str, Any] | None = None,
                 deepening: int = 6) -> None:
        if solver not in SOLVERS:
            raise ValueError(f"solver must be one of {sorted(SOLVERS)} (got {solver!r})")
        self.solver = solver
        self.polygon_sides = polygon_sides
        self.max_cuts = max_cuts
        self.nonpen = nonpen
        self.deepening = deepening
        self.highs_options = dict(highs_options or {})
        self.name = "milp"

    def available(self) -> tuple[bool, str]:
        try:
            import cvxpy as cp
        except ImportError as exc:  # pragma: no cover - cvxpy is a dependency
            return False, f"cvxpy is not installed: {exc}"
        if SOLVERS[self.solver] not in cp.installed_solvers():
            return False, f"the MILP solver {self.solver!r} is not installed"
        return True, ""

    # ------------------------------------------------------------------ model building
    def _build(self, problem: Problem, objective: str) -> tuple[_Rows, list[_FingerModel], dict[str, Any]]:
        tol = problem.tol
        obj = problem.object
        fingers = [f for f in problem.hand.fingers if problem.interacting(f)]
        reach = max(float(np.sum(phalanx_lengths(f))) for f in fingers) if fingers else 1.0
        unit = max(reach, obj.radius)
        c = obj.center_c / unit
        r = obj.radius / unit
        tol_s = tol / unit
        tol_c = 2.0 * tol_s  # contact: relaxation of the verifier's rule (see module docstring)
        rp = r - tol_s  # inscribed polygon radius (verifier allows distance >= r - tol)
        n_sides = self.polygon_sides
        theta = 2 * math.pi * np.arange(n_sides) / n_sides
        poly = rp * np.exp(1j * theta)  # vertices relative to C
        edge_normals = np.exp(1j * (theta + math.pi / n_sides))
        edge_h = rp * math.cos(math.pi / n_sides)

        m = _Rows()
        fms: list[_FingerModel] = []
        force_terms: list[dict[int, float]] = [{}, {}, {}, {}]  # Fx, Fy, Mx, My
        alpha_vars: list[int] = []
        zc = obj.center_3d[2]
        stats: dict[str, Any] = {"contact_vars": 0, "nonpen_rows": 0}

        def proj(w: complex, z: complex) -> float:
            return (np.conj(w) * z).real

        def add_finger(f: Finger) -> None:
            k_max = f.phalanges
            period = orientation_period(f.omega, MAX_PERIOD)
            periodic = period is not None and period <= k_max
            q = period if periodic else k_max + 1
            states = np.arange(q)
            dirs = np.exp(1j * (f.heading - f.sign * f.omega * states))
            lengths = phalanx_lengths(f) / unit
            base = f.base_c / unit
            fm = _FingerModel(f, q, periodic, dirs, lengths)
            fms.append(fm)

            # exact support functions of {x_k : m_k = s} for the directions the model needs
            dir_list = [1, -1, 1j, -1j]
            for d in dirs:
                dir_list += [d, -d, 1j * d, -1j * d]
            dir_list += list(edge_normals) + list(-edge_normals)
            D = np.array(dir_list, dtype=complex)
            nd = len(D)
            sup = np.full((k_max + 1, q, nd), -np.inf)
            sup[0, 0] = proj(D, base)
            for k in range(1, k_max + 1):
                gain = np.maximum(0.0, lengths[k - 1] * proj(D[None, :], dirs[:, None]))  # (q, nd)
                for s in range(q):
                    if not np.isfinite(sup[k - 1, s, 0]):
                        continue
                    for vv in (0, 1):
                        s2 = (s + vv) % q if periodic else s + vv
                        if s2 >= q:
                            continue
                        np.maximum(sup[k, s2], sup[k - 1, s] + gain[s2], out=sup[k, s2])
            dir_index = {complex(w): i for i, w in enumerate(D)}

            def bound_max(k: int, w: complex, states_sel=None) -> float:
                """max of proj_w(x_k) over reachable x_k (with state in states_sel)."""
                i = dir_index[complex(w)]
                col = sup[k, :, i] if states_sel is None else sup[k, list(states_sel), i]
                return float(np.max(col))

            # junction variables (x_0 fixed)
            fm.X.append(m.var(base.real, base.real))
            fm.Y.append(m.var(base.imag, base.imag))
            for k in range(1, k_max + 1):
                fm.X.append(m.var(-bound_max(k, -1), bound_max(k, 1)))
                fm.Y.append(m.var(-bound_max(k, -1j), bound_max(k, 1j)))

            # arcs, flow, u, v, e
            arcs_prev_into: dict[int, list[int]] = {0: []}
            reach_prev = {0}
            e_terms: list[dict[int, dict[int, float]]] = []  # per k: state -> {arc: 1}
            for k in range(1, k_max + 1):
                uk = m.var(0, 1, True)
                vk = m.var(0, 1, True)
                fm.u.append(uk)
                fm.v.append(vk)
                u_sum: dict[int, float] = {}
                v_sum: dict[int, float] = {}
                into: dict[int, list[int]] = {}
                e_k: dict[int, dict[int, float]] = {}
                jx: dict[int, float] = {fm.X[k]: 1.0, fm.X[k - 1]: -1.0}
                jy: dict[int, float] = {fm.Y[k]: 1.0, fm.Y[k - 1]: -1.0}
                for s in sorted(reach_prev):
                    out_arcs = []
                    for uu in (0, 1):
                        for vv in (0, 1):
                            s2 = (s + vv) % q if periodic else s + vv
                            a = m.var(0, 1, True)
                            out_arcs.append(a)
                            into.setdefault(s2, []).append(a)
                            if uu:
                                u_sum[a] = 1.0
                                e_k.setdefault(s2, {})[a] = 1.0
                                step = lengths[k - 1] * dirs[s2]
                                jx[a] = -step.real
                                jy[a] = -step.imag
                            if vv:
                                v_sum[a] = 1.0
                    inflow = dict.fromkeys(arcs_prev_into.get(s, []), -1.0)
                    if k == 1:
                        m.row(dict.fromkeys(out_arcs, 1.0), 1.0, 1.0)
                    else:
                        m.row(_merge(dict.fromkeys(out_arcs, 1.0), inflow), 0.0, 0.0)
                m.row(_merge(u_sum, {uk: -1.0}), 0.0, 0.0)
                m.row(_merge(v_sum, {vk: -1.0}), 0.0, 0.0)
                m.row(jx, 0.0, 0.0)
                m.row(jy, 0.0, 0.0)
                e_terms.append(e_k)
                arcs_prev_into = into
                reach_prev = set(into)

            # symmetry breaking
            for k in range(k_max - 1):
                m.row({fm.v[k + 1]: 1.0, fm.v[k]: -1.0, fm.u[k]: -1.0}, -np.inf, 0.0)
            for k in range(k_max):
                m.row(_merge({fm.v[k]: 1.0}, {fm.u[j]: -1.0 for j in range(k, k_max)}), -np.inf, 0.0)

            def implication(b: int, coefs: dict[int, float], w: complex, k: int, const: float,
                            rhs: float) -> bool:
                """Add "b = 1 => const + sign * proj_w(x_k) <= rhs" where coefs = w's X/Y coefficients.

                Returns False when the bound shows b can never be 1 (caller drops b)."""
                hi = const + bound_max(k, w)
                lo = const - bound_max(k, -w)
                if lo > rhs:
                    return False
                if hi <= rhs:
                    return True
                big = (hi - rhs) * BIG_M_INFLATE + BIG_M_ABS
                m.row(_merge(coefs, {b: big}), -np.inf, rhs - const + big)
                return True

            def xy(k: int, w: complex) -> dict[int, float]:
                return {fm.X[k]: w.real, fm.Y[k]: w.imag}

            dz = f.plane_z - zc
            for k in range(1, k_max + 1):
                e_k = e_terms[k - 1]
                lk = lengths[k - 1]
                for s2, arcs in e_k.items():
                    d = dirs[s2]
                    prev = {s2, (s2 - 1) % q if periodic else s2 - 1} & set(range(q))
                    for sigma in (1, -1):
                        # g = sigma cross(d, C - x) = sigma cross(d, C) - proj_{sigma i d}(x)
                        w = sigma * 1j * d
                        gc = sigma * (np.conj(d) * c).imag
                        g_hi = gc + bound_max(k - 1, -w, prev)
                        g_lo = gc - bound_max(k - 1, w, prev)
                        t_c = proj(d, c)
                        t_hi = t_c + bound_max(k - 1, -d, prev)
                        t_lo = t_c - bound_max(k - 1, d, prev)
                        if g_hi < r - tol_c or g_lo > r + tol_c or t_hi < -tol_c or t_lo > lk + tol_c:
                            continue
                        cv = m.var(0, 1, True)
                        ok = (
                            implication(cv, xy(k - 1, -w), -w, k - 1, gc, r + tol_c)  # g <= r + tol
                            and implication(cv, xy(k - 1, w), w, k - 1, -gc, -r + tol_c)  # -g <= -r + tol
                            and implication(cv, xy(k - 1, -d), -d, k - 1, t_c, lk + tol_c)  # t <= l + tol
                            and implication(cv, xy(k - 1, d), d, k - 1, -t_c, tol_c)  # -t <= tol
                        )
                        if not ok:
                            m.ub[cv] = 0.0
                            continue
                        m.row(_merge({cv: 1.0}, dict.fromkeys(arcs, -1.0)), -np.inf, 0.0)
                        av = m.var(0.0, 1.0)
                        m.row({av: 1.0, cv: -1.0}, -np.inf, 0.0)
                        n = sigma * 1j * d
                        fm.contacts[(k, s2, sigma)] = (cv, av, complex(n))
                        alpha_vars.append(av)
                        force_terms[0][av] = n.real
                        force_terms[1][av] = n.imag
                        force_terms[2][av] = -dz * n.imag / unit
                        force_terms[3][av] = dz * n.real / unit
                        stats["contact_vars"] += 1

                # non-penetration of phalanx k (relaxed to the inscribed polygon)
                lo_x = min(-bound_max(k - 1, -1), -bound_max(k, -1))
                hi_x = max(bound_max(k - 1, 1), bound_max(k, 1))
                lo_y = min(-bound_max(k - 1, -1j), -bound_max(k, -1j))
                hi_y = max(bound_max(k - 1, 1j), bound_max(k, 1j))
                gap = abs(complex(min(max(c.real, lo_x), hi_x), min(max(c.imag, lo_y), hi_y)) - c)
                if gap >= rp or not self.nonpen:
                    continue  # the phalanx can never reach the polygon
                cover: dict[int, float] = {fm.u[k - 1]: -1.0}
                for ne in edge_normals:
                    # both endpoints beyond edge e: proj_ne(x) >= proj_ne(C) + h  <=>  -proj_ne(x) <= ...
                    rhs = -(proj(ne, c) + edge_h) + 0.5 * tol_s
                    if bound_max(k - 1, ne) < -rhs or bound_max(k, ne) < -rhs:
                        continue
                    wv = m.var(0, 1, True)
                    if implication(wv, xy(k - 1, -ne), -ne, k - 1, 0.0, rhs) and implication(
                        wv, xy(k, -ne), -ne, k, 0.0, rhs
                    ):
                        cover[wv] = 1.0
                        stats["nonpen_rows"] += 2
                    else:
                        m.ub[wv] = 0.0
                for s2, arcs in e_k.items():
                    d = dirs[s2]
                    for sigma in (1, -1):
                        nu = sigma * 1j * d
                        h_poly = float(np.max((np.conj(-nu) * poly).real))
                        # sigma cross(d, C - x) >= h_poly  <=>  proj_nu(x) - proj_nu(C) <= -h_poly
                        zv = m.var(0, 1, True)
                        if implication(zv, xy(k - 1, nu), nu, k - 1, -proj(nu, c), -h_poly + 0.5 * tol_s):
                            m.row(_merge({zv: 1.0}, dict.fromkeys(arcs, -1.0)), -np.inf, 0.0)
                            cover[zv] = 1.0
                            stats["nonpen_rows"] += 1
                        else:
                            m.ub[zv] = 0.0
                m.row(cover, 0.0, np.inf)

        for f in fingers:
            add_finger(f)

        # equilibrium and non-triviality
        rows = 4 if obj.extruded else 2
        # the verifier accepts residuals up to 10 tol (2-norm): each component within that bound
        # (and float noise, geometry.proof_limit) is its relaxation (moment rows in scaled units)
        # and the verifier's per-contact alpha slack for as many contacts as phalanges (scaled arms <= 1)
        lim = proof_limit(problem) + verifier_noise(sum(f.phalanges for f in fingers), 0.0, 1.0)
        slack = [lim, lim, lim / unit, lim / unit]
        for i in range(rows):
            if force_terms[i]:
                m.row(force_terms[i], -slack[i], slack[i])
        stats["n_alpha"] = len(alpha_vars)
        eps_var = None
        if objective == Objective.MAX_MARGIN and alpha_vars:
            eps_var = m.var(0.0, 1e3)
            for wx, wy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
                blk: dict[int, int] = {}
                for fm in fms:
                    for cv, av, _n in fm.contacts.values():
                        b = m.var(0.0, 1.0)
                        blk[av] = b
                        m.row({b: 1.0, cv: -1.0}, -np.inf, 0.0)
                for i in range(rows):
                    terms = {blk[av]: coef for av, coef in force_terms[i].items()}
                    if i == 0:
                        terms[eps_var] = wx
                    elif i == 1:
                        terms[eps_var] = wy
                    m.row(terms, 0.0, 0.0)
        stats["eps_var"] = eps_var
        stats["unit"] = unit
        return m, fms, {"alpha_vars": alpha_vars, **stats}

    # ------------------------------------------------------------------ solving
    def _solve_once(self, m: _Rows, objective_vec: np.ndarray, remaining: float) -> tuple[Status, np.ndarray | None]:
        import cvxpy as cp

        n = m.n
        binary = np.array(m.binary)
        idx_b = np.flatnonzero(binary)
        idx_c = np.flatnonzero(~binary)
        a = sp.csr_matrix((m.vals, (m.ri, m.ci)), shape=(len(m.rlo), n))
        lo = np.array(m.rlo)
        hi = np.array(m.rhi)
        xb = cp.Variable(len(idx_b), boolean=True) if len(idx_b) else None
        lbc = np.array(m.lb)[idx_c]
        ubc = np.array(m.ub)[idx_c]
        xc = cp.Variable(len(idx_c), bounds=[lbc, ubc]) if len(idx_c) else None
        cons = []
        ab = a[:, idx_b]
        ac = a[:, idx_c]
        expr = 0
        if xb is not None:
            expr = expr + ab @ xb
        if xc is not None:
            expr = expr + ac @ xc
        eq = np.isfinite(lo) & np.isfinite(hi) & (lo == hi)
        le = np.isfinite(hi) & ~eq
        ge = np.isfinite(lo) & ~eq
        if eq.any():
            cons.append(_rows_of(ab, ac, xb, xc, eq) == lo[eq])
        if le.any():
            cons.append(_rows_of(ab, ac, xb, xc, le) <= hi[le])
        if ge.any():
            cons.append(_rows_of(ab, ac, xb, xc, ge) >= lo[ge])
        if xb is not None:
            ubb = np.array(m.ub)[idx_b]
            fixed0 = np.flatnonzero(ubb < 0.5)
            if len(fixed0):
                cons.append(xb[fixed0] == 0)
        obj_expr = 0
        if xb is not None and np.any(objective_vec[idx_b]):
            obj_expr = obj_expr + objective_vec[idx_b] @ xb
        if xc is not None and np.any(objective_vec[idx_c]):
            obj_expr = obj_expr + objective_vec[idx_c] @ xc
        prob = cp.Problem(cp.Minimize(obj_expr), cons)
        t_lim = max(remaining, 0.01)
        if self.solver == "highs":
            silence_highs_banner()
        t_call = time.monotonic()
        try:
            self._call_solver(prob, t_lim)
        except SolverFailed:
            raise
        except cp.error.SolverError as exc:
            # SCIP stopping at its time limit without an incumbent raises (docs/milp.md pitfall 5)
            if "time" in str(exc).lower() or time.monotonic() - t_call >= 0.95 * t_lim:
                return Status.TIMEOUT, None
            raise SolverFailed(f"SCIP failed: {exc}") from exc
        native = prob.status
        status = _cvxpy_status().get(native)
        if status is None:
            raise MilpGarbage(f"solver status {native!r}")
        if not status.has_answer:
            return status, None
        vals = np.zeros(n)
        for var, idx in ((xb, idx_b), (xc, idx_c)):
            if var is not None:
                if var.value is None:
                    return Status.TIMEOUT, None
                vals[idx] = var.value
        return status, vals


    def _call_solver(self, prob: Any, t_lim: float) -> None:
        """Solve ``prob`` in place. HiGHS goes through cvxpy's data path (``get_problem_data``,
        ``solve_via_data``, ``unpack_results``) so that a failure carries HiGHS's own model
        status: :class:`SolverFailed`, which the facade turns into a fallback with that reason."""
        import cvxpy as cp

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "solution may be inaccurate": everything is verified
            if self.solver == "highs":
                opts = {
                    "time_limit": t_lim,
                    "threads": 1,  # docs/milp.md pitfall 5: pass it on every solve
                    "mip_feasibility_tolerance": FEAS_TOL,
                    "mip_rel_gap": 1e-6,
                    "random_seed": 0,
                    "output_flag": False,
                    **self.highs_options,
                }
                data, chain, inverse = prob.get_problem_data(cp.HIGHS)
                raw = chain.solve_via_data(prob, data, False, False, opts)
                try:
                    prob.unpack_results(raw, chain, inverse)
                except cp.error.SolverError as exc:
                    native = raw.get("model_status") if isinstance(raw, dict) else None
                    raise SolverFailed(f"HiGHS ended with model status {native} ({exc})") from exc
            else:
                prob.solve(
                    solver=cp.SCIP,
                    scip_params={"limits/time": t_lim, "numerics/feastol": FEAS_TOL,
                                 "randomization/randomseedshift": 0},
                )

    def solve(self, problem: Problem, options: SolveOptions) -> BackendOutcome:
        require_support("milp", problem, options.objective)
        ok, why = self.available()
        if not ok:
            raise BackendUnavailable(why)
        if self.deepening and options.objective == Objective.FEASIBLE and options.max_solutions == 1:
            kmax = max(f.phalanges for f in problem.hand.fingers)
            for k_step in range(self.deepening, kmax, self.deepening):
                sub = _truncated(problem, k_step)
                if sub is None:
                    break
                out = self._solve_full(sub, options)
                if out.candidates:
                    out.candidates = [_padded(problem, c) for c in out.candidates]
                    out.stats["deepening"] = k_step
                    return out
                if options.expired():  # a cut-down hand's "infeasible" says nothing of this one
                    return BackendOutcome(Status.TIMEOUT, [], out.solver, "time limit reached while deepening",
                                          {**out.stats, "deepening": k_step})
        return self._solve_full(problem, options)

    def _solve_full(self, problem: Problem, options: SolveOptions) -> BackendOutcome:
        t0 = time.monotonic()
        solver_name = self.solver
        inter = [f for f in problem.hand.fingers if problem.interacting(f)]
        stats: dict[str, Any] = {"solves": 0, "cuts": 0, "cut_kinds": {}}
        if not inter:
            return BackendOutcome(Status.INFEASIBLE, [], solver_name, "no finger lies in a plane of the object", stats)
        objective = options.objective
        m, fms, info = self._build(problem, objective)
        stats.update({k: v for k, v in info.items() if k not in ("alpha_vars", "eps_var", "unit")})
        stats["variables"] = m.n
        stats["binaries"] = int(sum(m.binary))
        stats["rows"] = len(m.rlo)
        stats["build_time"] = time.monotonic() - t0
        alpha_vars = info["alpha_vars"]
        if not _normals_can_balance(fms, problem.tol):
            return BackendOutcome(Status.INFEASIBLE, [], solver_name,
                                  "no contact set that geometry allows can be in equilibrium", stats)
        # not trivial: the verifier needs max alpha >= 1 - tol (non-empty by the check above)
        m.row(dict.fromkeys(alpha_vars, 1.0), 1.0 - problem.tol, np.inf)
        # valid inequality: frictionless equilibrium needs at least two contacts
        m.row({cv: 1.0 for fm in fms for (cv, _a, _n) in fm.contacts.values()}, 2.0, np.inf)

        objective_vec = np.zeros(m.n + 0)
        if objective == Objective.MIN_PHALANGES:
            for fm in fms:
                for uk in fm.u:
                    objective_vec[uk] = 1.0
        elif objective == Objective.MAX_MARGIN:
            objective_vec[info["eps_var"]] = -1.0

        found: list[Candidate] = []
        seen: set[tuple] = set()
        proven = False
        limited = False
        message = ""
        while True:
            remaining = options.remaining()
            if remaining <= 0.0:
                limited = True
                break
            if len(objective_vec) < m.n:
                objective_vec = np.concatenate([objective_vec, np.zeros(m.n - len(objective_vec))])
            status, vals = self._solve_once(m, objective_vec, remaining)
            stats["solves"] += 1
            if status == Status.INFEASIBLE:
                proven = True
                break
            if status == Status.TIMEOUT or vals is None:
                limited = True
                break
            controls = _extract(fms, vals)
            full = {f.name: controls.get(f.name, ((0,) * f.phalanges, (0,) * f.phalanges))
                    for f in problem.hand.fingers}
            cuts = _local_cuts(problem, fms, controls)
            if not cuts:
                alphas = alphas_for(problem, full)
                if alphas is not None:
                    cand = candidate_from(problem, full, alphas)
                    report = options.verifier_for(problem)(cand)
                    if report.valid:
                        if cand.pattern() not in seen:
                            seen.add(cand.pattern())
                            found.append(cand)
                        if status == Status.FEASIBLE:  # an incumbent at the solver's limit
                            limited = True
                            break
                        if objective == Objective.MAX_MARGIN:
                            # the model's eps may count contacts the verifier does not: prove the
                            # best by asking for more than the n-th best true margin found so far
                            verifier = options.verifier_for(problem)
                            margins = sorted((verifier.margin(c) for c in found), reverse=True)
                            if len(margins) >= options.max_solutions:
                                m.row({info["eps_var"]: 1.0}, margins[options.max_solutions - 1] + IMPROVE_STEP, np.inf)
                        elif len(found) >= options.max_solutions:
                            break
                        cuts = [("solution", _no_good(fms, controls))]
                    else:
                        cuts = [("invalid:" + ",".join(sorted(report.kinds())), _no_good(fms, controls))]
                else:
                    cuts = [("no_equilibrium", _no_good(fms, controls))]
            for kind, (coefs, rhs_hi) in cuts:
                m.row(coefs, -np.inf, rhs_hi)
                if kind != "solution":
                    stats["cuts"] += 1
                    key = kind.split(":")[0]
                    stats["cut_kinds"][key] = stats["cut_kinds"].get(key, 0) + 1
            if stats["cuts"] > self.max_cuts:
                message = f"gave up after {stats['cuts']} verify-and-cut rounds"
                if not found:
                    raise MilpGarbage(message)
                limited = True
                break
        stats["solve_time"] = time.monotonic() - t0
        # a solve that ended without hitting a limit proves its optimum (the MILP minimises)
        status = status_of(bool(found), proven or not limited, objective)
        if found:
            found = _rank(found, objective, options.verifier_for(problem))
            return BackendOutcome(status, found[: options.max_solutions], solver_name, message, stats)
        message = {Status.INFEASIBLE: "the MILP relaxation is infeasible"}.get(
            status, "time limit reached before a grasp or a proof")
        return BackendOutcome(status, [], solver_name, message, stats)


def _truncated(problem: Problem, k: int) -> Problem | None:
    """The same problem with every finger cut to at most k phalanges (None if a length list
    cannot be cut consistently: explicit lists are cut too, they are prefixes)."""
    fingers = []
    for f in problem.hand.fingers:
        kk = min(k, f.phalanges)
        upd: dict[str, Any] = {"phalanges": kk}
        if isinstance(f.lengths, list):
            upd["lengths"] = f.lengths[:kk]
        fingers.append(f.model_copy(update=upd))
    return problem.model_copy(update={"hand": problem.hand.model_copy(update={"fingers": fingers})})


def _padded(problem: Problem, cand: Candidate) -> Candidate:
    """A grasp of a truncated hand as a grasp of the full hand: extra phalanges retracted."""
    out = {}
    for f in problem.hand.fingers:
        u, v, a = cand.fingers[f.name]
        pad = f.phalanges - len(u)
        out[f.name] = (u + (0,) * pad, v + (0,) * pad, a + (0.0,) * pad)
    return Candidate(out)


def _rows_of(ab, ac, xb, xc, mask):
    expr = 0
    if xb is not None:
        expr = expr + ab[mask] @ xb
    if xc is not None:
        expr = expr + ac[mask] @ xc
    return expr


def _normals_can_balance(fms: list[_FingerModel], tol: float) -> bool:
    """The half-plane test (geometry.balanced, with its slack for the verifier's tolerance) on
    every contact normal the model allows: False when they all lie in one open half plane."""
    normals = [n for fm in fms for (_c, _a, n) in fm.contacts.values()]
    if len(normals) < 2:
        return False
    return bool(balanced(np.angle(np.array(normals))[None, :], eps=gap_eps(tol))[0])


def _extract(fms: list[_FingerModel], vals: np.ndarray) -> dict[str, tuple[tuple[int, ...], tuple[int, ...]]]:
    out = {}
    for fm in fms:
        uu = vals[fm.u]
        vv = vals[fm.v]
        if np.any(np.abs(uu - np.round(uu)) > 1e-3) or np.any(np.abs(vv - np.round(vv)) > 1e-3):
            raise MilpGarbage("the solver returned non-integral controls")
        out[fm.finger.name] = (tuple(int(round(x)) for x in uu), tuple(int(round(x)) for x in vv))
    return out


def _literal_cut(pairs: list[tuple[int, int]]) -> tuple[dict[int, float], float]:
    """Exclude the assignment var_i = bit_i for all (var, bit): sum of matching literals <= n - 1."""
    coefs: dict[int, float] = {}
    ones = 0
    for var, bit in pairs:
        if bit:
            coefs[var] = coefs.get(var, 0.0) + 1.0
            ones += 1
        else:
            coefs[var] = coefs.get(var, 0.0) - 1.0
    return coefs, float(ones - 1)


def _no_good(fms: list[_FingerModel], controls) -> tuple[dict[int, float], float]:
    pairs = []
    for fm in fms:
        u, v = controls[fm.finger.name]
        pairs += list(zip(fm.u, u, strict=True)) + list(zip(fm.v, v, strict=True))
    return _literal_cut(pairs)


def _prefix_pairs(fm: _FingerModel, controls, k: int) -> list[tuple[int, int]]:
    u, v = controls[fm.finger.name]
    return [(fm.u[j], u[j]) for j in range(k)] + [(fm.v[j], v[j]) for j in range(k)]


def _local_cuts(
    problem: Problem, fms: list[_FingerModel], controls
) -> list[tuple[str, tuple[dict[int, float], float]]]:
    """Cuts for what the model relaxes: true-disc penetration, self-intersection, crossing."""
    cuts = []
    obj = problem.object
    for fm in fms:
        f = fm.finger
        u, v = controls[f.name]
        x = junctions(f, u, v)
        for k in range(f.phalanges):
            if u[k] and penetrates(obj.center_c, obj.radius, problem.tol, x[k], x[k + 1]):
                cuts.append(("penetration", _literal_cut(_prefix_pairs(fm, controls, k + 1))))
                break
        for i, j in self_intersections(f, u, v):
            pairs = [(fm.u[t], u[t]) for t in range(i - 1, j)] + [(fm.v[t], v[t]) for t in range(i, j)]
            cuts.append(("self_intersection", _literal_cut(pairs)))
            break
    for a in range(len(fms)):
        for b in range(a + 1, len(fms)):
            fa, fb = fms[a], fms[b]
            if abs(fa.finger.plane_z - fb.finger.plane_z) > problem.tol:
                continue
            ua, va = controls[fa.finger.name]
            ub, vb = controls[fb.finger.name]
            hits = fingers_cross(fa.finger, ua, va, fb.finger, ub, vb)
            if hits:
                i, j = hits[0]
                pairs = _prefix_pairs(fa, controls, i) + _prefix_pairs(fb, controls, j)
                cuts.append(("finger_crossing", _literal_cut(pairs)))
    return cuts


def _rank(cands: list[Candidate], objective: str, verifier) -> list[Candidate]:
    """Found (verified) candidates best first; margins from the verifier's memo."""
    if objective == Objective.MIN_PHALANGES:
        return sorted(cands, key=lambda c: c.extended())
    if objective == Objective.MAX_MARGIN:
        return sorted(cands, key=verifier.margin, reverse=True)
    return cands
