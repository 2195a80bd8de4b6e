"""A small incremental MILP interface over highspy and pyscipopt, for models built in rounds.

Each solve answers with a :class:`planner.model.status.Status`: ``OPTIMAL`` (solved), ``INFEASIBLE``
(proven), ``FEASIBLE`` (an incumbent at a limit) or ``TIMEOUT`` (a limit without one); each
solver's own codes are translated here, in one place per solver.

The master (:mod:`.master`) adds columns and rows between solves (lazy candidates, crossing
conflicts, no-good cuts); with highspy that is ``addCol`` / ``addRow`` on the live model, so a
cut round never rebuilds it. SCIP (pyscipopt) is the second, selectable solver: it needs
``freeTransform()`` before the model may change again.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..model.status import Status

#: coefficients below this are rounding noise of cos/sin (zero them: HiGHS drops them with a warning)
COEF_EPS = 1e-13

#: SCIP's own status names, translated (the limits: with an incumbent FEASIBLE, else TIMEOUT)
SCIP_STATUS: dict[str, Status] = {
    **dict.fromkeys(("optimal", "gaplimit"), Status.OPTIMAL),  # gaplimit: within the model's gap
    **dict.fromkeys(("infeasible", "inforunbd"), Status.INFEASIBLE),
    **dict.fromkeys(("timelimit", "userinterrupt", "nodelimit", "totalnodelimit", "stallnodelimit", "memlimit",
                     "sollimit", "bestsollimit", "restartlimit"), Status.TIMEOUT),
}


def _clean(idx: Sequence[int], val: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    i = np.asarray(idx, dtype=np.int32)
    v = np.asarray(val, dtype=float)
    keep = np.abs(v) > COEF_EPS
    return i[keep], v[keep]


class HighsModel:
    """Minimisation MILP on a live ``highspy.Highs`` object."""

    name = "highs"

    def __init__(self, gap: float = 0.0) -> None:
        import highspy

        from ..check.quiet import silence_highs_banner

        silence_highs_banner()
        self._hs = highspy
        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("threads", 1)
        h.setOptionValue("random_seed", 0)
        h.setOptionValue("mip_rel_gap", gap)
        h.setOptionValue("mip_abs_gap", 1e-9)
        h.setOptionValue("mip_feasibility_tolerance", 1e-7)
        self.h = h
        self.ncols = 0
        self.nrows = 0

    def add_col(self, cost: float, lb: float, ub: float, integer: bool = False) -> int:
        self.h.addCol(float(cost), float(lb), float(ub), 0, np.zeros(0, np.int32), np.zeros(0))
        col = self.ncols
        self.ncols += 1
        if integer:
            self.h.changeColIntegrality(col, self._hs.HighsVarType.kInteger)
        return col

    def add_row(self, lb: float, ub: float, idx: Sequence[int], val: Sequence[float]) -> None:
        i, v = _clean(idx, val)
        inf = self.h.getInfinity()
        lo = -inf if lb == -math.inf else float(lb)
        hi = inf if ub == math.inf else float(ub)
        self.h.addRow(lo, hi, int(i.size), i, v)
        self.nrows += 1

    def set_cost(self, col: int, cost: float) -> None:
        self.h.changeColCost(col, float(cost))

    def solve(self, time_limit: float) -> tuple[Status, np.ndarray | None]:
        hs = self._hs
        # HiGHS 1.x compares time_limit with the object's run clock, which accumulates over
        # every run() of the live model: the limit of this round is its clock now plus the budget
        self.h.setOptionValue("time_limit", self.h.getRunTime() + max(float(time_limit), 0.01))
        self.h.run()
        status = self.h.getModelStatus()
        ms = hs.HighsModelStatus
        if status == ms.kOptimal:
            return Status.OPTIMAL, np.asarray(self.h.getSolution().col_value, dtype=float)
        if status in (ms.kInfeasible, ms.kUnboundedOrInfeasible):
            # every column is bounded, so "unbounded or infeasible" is infeasible
            return Status.INFEASIBLE, None
        if status not in (ms.kTimeLimit, ms.kInterrupt, ms.kIterationLimit, ms.kSolutionLimit):
            raise RuntimeError(f"HiGHS stopped with model status {self.h.modelStatusToString(status)}")
        if self.h.getInfo().primal_solution_status == 2:  # a feasible incumbent at the limit
            return Status.FEASIBLE, np.asarray(self.h.getSolution().col_value, dtype=float)
        return Status.TIMEOUT, None


class ScipModel:
    """The same interface on pyscipopt (SCIP), the second selectable solver."""

    name = "scip"

    def __init__(self, gap: float = 0.0) -> None:
        import pyscipopt

        self._ps = pyscipopt
        m = pyscipopt.Model()
        m.hideOutput()
        m.setParam("limits/gap", gap)
        m.setParam("randomization/randomseedshift", 0)
        self.m = m
        self.vars: list = []
        self.ncols = 0
        self.nrows = 0
        self._solved = False

    def _editable(self) -> None:
        if self._solved:
            self.m.freeTransform()
            self._solved = False

    def add_col(self, cost: float, lb: float, ub: float, integer: bool = False) -> int:
        self._editable()
        var = self.m.addVar(lb=lb, ub=None if ub == math.inf else ub, obj=float(cost),
                            vtype="I" if integer else "C")
        self.vars.append(var)
        self.ncols += 1
        return self.ncols - 1

    def add_row(self, lb: float, ub: float, idx: Sequence[int], val: Sequence[float]) -> None:
        self._editable()
        i, v = _clean(idx, val)
        expr = self._ps.quicksum(float(c) * self.vars[int(j)] for j, c in zip(i, v, strict=True))
        lhs = None if lb == -math.inf else float(lb)
        rhs = None if ub == math.inf else float(ub)
        if i.size == 0:
            if (lhs is not None and lhs > 0) or (rhs is not None and rhs < 0):
                # an empty row that cannot hold: make the model infeasible explicitly
                z = self.m.addVar(lb=0.0, ub=0.0)
                self.m.addCons(z >= 1.0)
            self.nrows += 1
            return
        if lhs is not None and rhs is not None and lhs == rhs:
            self.m.addCons(expr == lhs)
        else:
            if lhs is not None:
                self.m.addCons(expr >= lhs)
            if rhs is not None:
                self.m.addCons(expr <= rhs)
        self.nrows += 1

    def set_cost(self, col: int, cost: float) -> None:
        self._editable()
        self.m.chgVarObj(self.vars[col], float(cost))

    def solve(self, time_limit: float) -> tuple[Status, np.ndarray | None]:
        self.m.setParam("limits/time", max(float(time_limit), 0.01))
        self.m.optimize()
        self._solved = True
        native = self.m.getStatus()
        status = SCIP_STATUS.get(native)
        if status is None:
            raise RuntimeError(f"SCIP stopped with status {native}")
        if status == Status.OPTIMAL:
            return status, np.array([self.m.getVal(v) for v in self.vars])
        if status == Status.TIMEOUT and self.m.getNSols() > 0:
            sol = self.m.getBestSol()
            return Status.FEASIBLE, np.array([self.m.getSolVal(sol, v) for v in self.vars])
        return status, None


def make_model(solver: str, gap: float = 0.0) -> HighsModel | ScipModel:
    if solver == "scip":
        return ScipModel(gap)
    if solver == "highs":
        return HighsModel(gap)
    raise ValueError(f"unknown MILP solver {solver!r} (highs or scip)")
