"""The planning facade: ``plan(problem) -> PlanResult`` with the auto fallback chain.

``method = "auto"`` runs the MILP first; if its solver is missing, raises, returns garbage (a
grasp the verifier rejects, non-integral controls) or stops at its limit with nothing, the
enumeration runs with the remaining time and ``fallback`` says from what and why. Every grasp
a backend proposes is verified again here; only verified grasps are returned.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace
from typing import Any

from .backends.base import Backend, BackendOutcome, BackendUnavailable, SolveOptions
from .equilibrium import contact_candidates, grasp_margin
from .result import FEASIBLE, INFEASIBLE, OPTIMAL, TIMEOUT, Candidate, PlannedGrasp, PlanResult
from .schema import Problem, parse_problem
from .verify import verify

log = logging.getLogger("grasp_planner")

#: in method "auto", the MILP may use this share of the time limit, and at most AUTO_FIRST_MAX_S
#: seconds; the fallback gets the rest (the enumeration is exact too, and often much faster)
AUTO_FIRST_SHARE = 0.75
AUTO_FIRST_MAX_S = 5.0


def make_backend(method: str, solver: str | None = None) -> Backend:
    """The backend object for a method name ("milp", "enumeration", "bruteforce", "minlp")."""
    if method == "milp":
        from .backends.milp import MilpBackend

        return MilpBackend(solver=solver or "highs")
    if method == "enumeration":
        from .backends.enumeration import EnumerationBackend

        return EnumerationBackend()
    if method == "bruteforce":
        from .backends.bruteforce import BruteForceBackend

        return BruteForceBackend()
    if method == "minlp":
        from .backends.minlp import MinlpBackend

        return MinlpBackend()
    raise ValueError(f"unknown method {method!r}")


def _score(problem: Problem, grasps: list[PlannedGrasp], objective: str) -> list[PlannedGrasp]:
    if objective == "min_phalanges":
        return sorted(grasps, key=lambda g: (g.phalanges, -g.margin))
    if objective == "max_margin":
        return sorted(grasps, key=lambda g: (-g.margin, g.phalanges))
    return grasps


def certify(problem: Problem, cand: Candidate) -> PlannedGrasp | None:
    """Verify a candidate; return it with its certificate and margin, or None if invalid."""
    report = verify(problem, cand.spec(problem))
    if not report.valid:
        return None
    cfg = {name: (u, v) for name, (u, v, _a) in cand.fingers.items()}
    margin = grasp_margin(problem, contact_candidates(problem, cfg))
    return PlannedGrasp(cand, report, margin, cand.extended())


class _Garbage(RuntimeError):
    pass


def _run(problem: Problem, backend: Backend, options: SolveOptions) -> tuple[BackendOutcome, list[PlannedGrasp]]:
    ok, why = backend.available()
    if not ok:
        raise BackendUnavailable(why)
    outcome = backend.solve(problem, options)
    planned = []
    rejected = 0
    for cand in outcome.candidates:
        g = certify(problem, cand)
        if g is None:
            rejected += 1
            log.error("backend %s returned a grasp the verifier rejects: %s", backend.name, cand)
        else:
            planned.append(g)
    if rejected and not planned:
        raise _Garbage(f"{rejected} grasp(s) from {backend.name} failed verification")
    if outcome.status in (OPTIMAL, FEASIBLE) and not planned:
        raise _Garbage(f"{backend.name} claimed {outcome.status} without a grasp")
    return outcome, planned


def plan(problem: Problem | dict[str, Any], **overrides: Any) -> PlanResult:
    """Plan a grasp (SPEC section 5). ``overrides`` replace fields of ``problem.options``.

    Examples
    --------
    >>> from planner import plan
    >>> result = plan(problems.load("primary_2pi3_rho2"))   # doctest: +SKIP
    >>> result.status, result.grasps[0].report.valid          # doctest: +SKIP
    ('optimal', True)
    """
    t0 = time.monotonic()
    problem = parse_problem(problem)
    if overrides:
        opts = problem.options.model_dump()
        opts.update({k: v for k, v in overrides.items() if v is not None})
        problem = problem.model_copy(update={"options": type(problem.options).model_validate(opts)})
    o = problem.options
    options = SolveOptions(
        objective=o.objective,
        max_solutions=o.max_solutions,
        time_limit_s=o.time_limit,
        solver=o.solver,
        deadline=t0 + o.time_limit,
    )
    chain = ["milp", "enumeration"] if o.method == "auto" else [o.method]
    fallback: dict[str, str] | None = None
    last_error = ""
    for i, method in enumerate(chain):
        backend = make_backend(method, o.solver)
        step = options
        if i + 1 < len(chain):
            # keep a share of the time for the fallback
            step = replace(options, deadline=t0 + min(AUTO_FIRST_SHARE * o.time_limit, AUTO_FIRST_MAX_S))
        try:
            outcome, planned = _run(problem, backend, step)
        except Exception as exc:  # noqa: BLE001 - the chain must go on, whatever the backend raised
            reason = f"{type(exc).__name__}: {exc}"
            log.warning("backend %s failed: %s", method, reason)
            last_error = reason
            if i + 1 < len(chain):
                fallback = {"from": method, "reason": reason}
                continue
            return PlanResult(TIMEOUT, method, getattr(backend, "solver", method), time.monotonic() - t0,
                              (), fallback, f"{method} failed: {reason}", {})
        if outcome.status == TIMEOUT and not planned and i + 1 < len(chain) and not options.expired():
            fallback = {"from": method, "reason": f"stopped at its limit with nothing: {outcome.message}"}
            continue
        status = outcome.status
        if planned and status not in (OPTIMAL, FEASIBLE):
            status = FEASIBLE
        if status == INFEASIBLE and not backend.proves_infeasibility:
            status = TIMEOUT
        planned = _score(problem, planned, o.objective)[: o.max_solutions]
        return PlanResult(
            status=status,
            method=method,
            solver=outcome.solver,
            wall_time=time.monotonic() - t0,
            grasps=tuple(planned),
            fallback=fallback,
            message=outcome.message,
            stats=outcome.stats,
        )
    return PlanResult(TIMEOUT, chain[-1], "", time.monotonic() - t0, (), fallback, last_error, {})
