"""The planning facade: ``plan(problem) -> PlanResult``, the routing of ``auto`` and its fallback.

``method = "auto"`` goes straight to the fastest exact method for the hand (:func:`route`): one
interacting finger, the enumeration (its answer is a proof); several, the master (per-finger
enumeration of candidates, one per finger chosen by a MILP). The other exact method that
supports the problem's options (the direct MILP plans neither friction, loads nor
``max_quality``: then the master) is the fallback: it runs with the remaining time only when
the first is missing, raises, returns a grasp the verifier rejects, or stops with nothing
while time is left; ``fallback`` says from what and why. Every grasp a backend proposes is verified once (a memoising
:class:`~planner.check.verify.Verifier` shared with the backend); only verified grasps are
returned. Answers are deterministic: the route depends only on the problem.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from ..check.result import Candidate, PlannedGrasp, PlanResult, distinct_solutions
from ..check.verify import Verifier
from ..model.deadline import Deadline
from ..model.methods import AUTO, make_backend, method_info, route_for
from ..model.pose import angle_period, near_miss_regions, nearest_order, radius_change
from ..model.schema import Problem, parse_problem
from ..model.status import Status
from .backends.base import Backend, BackendOutcome, BackendUnavailable, SolveOptions
from .free_pose import solve_free

log = logging.getLogger("grasp_planner")

__all__ = ["plan", "route", "make_backend", "certify"]


def route(problem: Problem) -> list[str]:
    """The methods ``auto`` tries, in order: the fastest exact method first, then its fallback."""
    inter = sum(1 for f in problem.hand.fingers if problem.interacting(f))
    return route_for(inter, problem.options.objective, problem.has_friction, problem.has_load, problem.object.kind,
                     bool(problem.continuous), problem.free is not None, problem.free_keys)


#: scores (margin, epsilon_l1) rounded to this many digits when answers are ordered (the
#: contract's proof of a best score is within 1e-6)
SCORE_DIGITS = 9


def _score(problem: Problem, grasps: list[PlannedGrasp], objective: str, radius_first: bool = False
           ) -> list[PlannedGrasp]:
    # by the objective, then by pose distance (docs/contract.md, free pose: among equals the
    # nearer first; scores equal to SCORE_DIGITS digits are equal, float noise does not order)
    def near(g: PlannedGrasp) -> float:
        return g.candidate.pose_distance or 0.0

    if objective == "min_phalanges":
        return sorted(grasps, key=lambda g: (g.phalanges, near(g), -g.margin))
    if objective == "max_margin":
        return sorted(grasps, key=lambda g: (-round(g.margin, SCORE_DIGITS), near(g), g.phalanges))
    if objective == "max_quality":
        return sorted(grasps, key=lambda g: (-round(g.quality["epsilon_l1"], SCORE_DIGITS), near(g), g.phalanges))
    if objective == "nearest":  # the distance, a radius change within tol of it second (or the other way)
        keys = [(g.candidate.pose_distance or 0.0, radius_change(problem.object, g.candidate.pose)) for g in grasps]
        return [grasps[i] for i in nearest_order([k[::-1] if radius_first else k for k in keys], problem.tol)]
    return grasps


def certify(problem: Problem, cand: Candidate, verifier: Verifier | None = None) -> PlannedGrasp | None:
    """Verify a candidate; return it with its certificate and margin, or None if invalid."""
    verifier = verifier or Verifier(problem)
    report = verifier(cand)
    if not report.valid:
        return None
    return PlannedGrasp(cand, report, verifier.margin(cand), cand.extended(), verifier.quality(cand))


class _Garbage(RuntimeError):
    pass


#: a method asked again for more configurations when they were fewer solutions than asked:
#: this many times at most, each time asking ASK_FACTOR times as many
ASK_ROUNDS = 2
ASK_FACTOR = 4


def _run_solutions(problem: Problem, backend: Backend,
                   options: SolveOptions) -> tuple[BackendOutcome, list[PlannedGrasp]]:
    """:func:`_run` until its grasps hold ``max_solutions`` solutions (docs/contract.md,
    ``max_solutions``): a method's search counts configurations, so when it returned as many as
    asked and they are fewer solutions (controls that change nothing), it is asked again for more."""
    want = asked = options.max_solutions
    outcome, planned = _run(problem, backend, options)
    for _ in range(ASK_ROUNDS):
        if len(outcome.candidates) < asked or len(distinct_solutions(planned)) >= want or options.expired():
            break
        asked *= ASK_FACTOR
        outcome, planned = _run(problem, backend, replace(options, max_solutions=asked))
    return outcome, planned


def _run(problem: Problem, backend: Backend, options: SolveOptions) -> tuple[BackendOutcome, list[PlannedGrasp]]:
    ok, why = backend.available()
    if not ok:
        raise BackendUnavailable(why)
    if problem.free is not None and not getattr(backend, "solves_free", False):
        outcome = solve_free(problem, backend, options)  # the pose is decided too (planner.solve.free_pose)
    else:
        outcome = backend.solve(problem, options)
    planned = []
    rejected = 0
    for cand in outcome.candidates:
        g = certify(problem, cand, options.verifier)
        if g is None:
            rejected += 1
            log.error("backend %s returned a grasp the verifier rejects: %s", backend.name, cand)
        else:
            planned.append(g)
    if rejected and not planned:
        raise _Garbage(f"{rejected} grasp(s) from {backend.name} failed verification")
    if outcome.status.has_answer and not planned:
        raise _Garbage(f"{backend.name} claimed {outcome.status} without a grasp")
    return outcome, planned


def near_miss(problem: Problem, cancel: Callable[[], bool] | None = None) -> dict[str, Any] | None:
    """The near miss of an infeasible fixed-pose answer (docs/contract.md, near miss): the
    nearest graspable pose of the same size with its reference point within the object's size
    ``R`` of the given one (any angle where the shape has one), by ``auto``'s free-pose route
    whatever the problem's method, within ``options.near_miss_budget`` and
    ``options.near_miss_time_limit``. None when no method plans that free pose."""
    o = problem.options
    data = problem.model_dump(mode="json")
    data["options"] = {**data["options"], "method": AUTO, "objective": "nearest", "near_miss": False,
                       "approach": False, "max_solutions": 1, "time_limit": o.near_miss_time_limit}
    # any angle where the shape has one; where no method planned its angle, the centre at the
    # given angle, which proves nothing about the poses at other angles (near_miss_regions)
    for region in near_miss_regions(problem.object):
        data["object"]["free"] = region
        free = parse_problem(data)
        if free.auto_refusal() is None:
            break
    else:
        return None
    res = plan(free, cancel=cancel, work_budget=o.near_miss_budget)
    stopped_by = res.stats.get("stopped_by") or ("time_limit" if res.status == Status.TIMEOUT else "")
    whole = angle_period(problem.object) is None or "angle" in region  # the near miss's whole region (docs/contract.md)
    if res.grasps:
        g = res.grasps[0].to_dict()
        out = {"object": g["object"], "grasp": g, "pose_distance": g["pose_distance"],
               "proven": whole and res.status == Status.OPTIMAL}
    else:
        out = {"object": None, "grasp": None, "pose_distance": None,
               "proven": whole and res.status == Status.INFEASIBLE}
    if not out["proven"]:
        out["stopped_by"] = stopped_by or ("time_limit" if whole or res.status == Status.TIMEOUT else "angle")
    out["region"] = region
    out["method"] = res.method
    out["wall_time"] = res.wall_time
    return out


#: the nearest radius looks this far (relative) from the given one (docs/contract.md, nearest radius)
NEAREST_RADIUS_SPAN = 0.05


def nearest_radius(problem: Problem, cancel: Callable[[], bool] | None = None,
                   time_limit: float | None = None) -> dict[str, Any] | None:
    """The nearest radius of an infeasible circle or cylinder (docs/contract.md, nearest radius):
    the graspable radius nearest to ``r`` within ``NEAREST_RADIUS_SPAN r``, the centre in the
    region's box (a fixed pose: the near miss's, half-width ``R``), by ``auto``'s free-radius
    route with the near miss's budget, within ``time_limit`` (the near miss's cap, which the two
    share: what the near miss left of it). None when no method plans that region."""
    o, obj = problem.options, problem.object
    r = float(obj.radius)
    half = list(problem.free.half_widths) if problem.free is not None else [r, r]
    data = problem.model_dump(mode="json")
    data["object"]["free"] = {"center": half, "radius": NEAREST_RADIUS_SPAN * r}
    data["options"] = {**data["options"], "method": AUTO, "objective": "nearest", "near_miss": False,
                       "approach": False, "max_solutions": 1,
                       "time_limit": max(1e-3, o.near_miss_time_limit if time_limit is None else time_limit)}
    free = parse_problem(data)
    if free.auto_refusal() is not None:
        return None
    res = plan(free, cancel=cancel, work_budget=o.near_miss_budget, radius_first=True)
    if res.grasps:
        g = res.grasps[0].to_dict()
        out = {"radius": g["object"]["radius"], "object": g["object"], "grasp": g,
               "proven": res.status == Status.OPTIMAL}
    else:
        out = {"radius": None, "object": None, "grasp": None, "proven": res.status == Status.INFEASIBLE}
    if not out["proven"]:
        # a load leaves the free radius's search without a proof (planner.solve.free_radius)
        out["stopped_by"] = res.stats.get("stopped_by") or ("load" if free.has_load else "time_limit")
    out["method"] = res.method
    out["wall_time"] = res.wall_time
    return out


def plan(problem: Problem | dict[str, Any], *, cancel: Callable[[], bool] | None = None,
         work_budget: int | None = None, radius_first: bool = False, **overrides: Any) -> PlanResult:
    """Plan a grasp (docs/contract.md). ``overrides`` replace fields of ``problem.options``;
    ``cancel()`` True stops the search as the time limit would (a job's cancellation flag);
    ``work_budget``: a free pose's search stops after that much work (nodes: the near miss's budget);
    ``radius_first``: a free radius's search prefers the smaller radius change (the nearest radius).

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
        # the whole problem again: its cross-field rules (a method's hands and options, a
        # circle's planar load) hold for the overrides too
        problem = parse_problem({**problem.model_dump(), "options": opts})
    o = problem.options
    refusal = problem.auto_refusal() if o.method == AUTO else None
    if refusal:
        raise ValueError(refusal)
    # nearest on a fixed pose is feasible (its pose distance is 0)
    objective = o.objective if o.objective != "nearest" or problem.free is not None else "feasible"
    options = SolveOptions(
        objective=objective,
        max_solutions=o.max_solutions,
        time_limit_s=o.time_limit,
        solver=o.solver,
        deadline=Deadline(t0 + o.time_limit, cancel),
        verifier=Verifier(problem),
        subplan=plan,
        work_budget=work_budget,
        radius_first=radius_first,
    )
    # an explicit method is the whole answer unless it breaks while running (a solver error, a
    # grasp the verifier rejects): then the exact route takes over, and ``fallback`` says why
    auto = o.method == AUTO
    chain = route(problem) if auto else [o.method, *(m for m in route(problem) if m != o.method)]
    fallback: dict[str, str] | None = None
    last_error = ""
    for i, method in enumerate(chain):
        solver = o.solver if method_info(method).solvers else None
        try:
            backend = make_backend(method, solver)
            outcome, planned = _run_solutions(problem, backend, options)
        except Exception as exc:  # noqa: BLE001 - the chain must go on, whatever the backend raised
            reason = f"{type(exc).__name__}: {exc}"
            log.warning("backend %s failed: %s", method, reason)
            last_error = reason
            # an explicit method that is not installed is the user's answer; one that broke while
            # running (a solver error, a grasp the verifier rejects) hands over to the exact route
            if i + 1 < len(chain) and not options.expired() and (auto or not isinstance(exc, BackendUnavailable)):
                fallback = {"from": method, "reason": reason}
                continue
            return PlanResult(Status.TIMEOUT, method, solver or method, time.monotonic() - t0,
                              (), fallback, f"{method} failed: {reason}", {})
        # a free pose's search stopped by its work budget, by angles it does not search
        # (planner.solve.free_angle) or by families it cannot decide would stop the same way in
        # the next method
        budget_spent = outcome.stats.get("stopped_by") in ("budget", "angle", "family")
        if auto and outcome.status == Status.TIMEOUT and not planned and i + 1 < len(chain) and not options.expired() \
                and not budget_spent:
            fallback = {"from": method, "reason": f"stopped at its limit with nothing: {outcome.message}"}
            continue
        status = outcome.status
        if planned and not status.has_answer:
            status = Status.FEASIBLE
        if status == Status.INFEASIBLE and not method_info(method).proves_infeasibility:
            status = Status.TIMEOUT
        # max_solutions counts solutions: contact sets, not controls (docs/contract.md)
        planned = distinct_solutions(_score(problem, planned, o.objective, radius_first))[: o.max_solutions]
        if o.approach and planned:
            from .approach import attach

            planned = attach(problem, planned, o.approach_time_limit)
        stats = dict(outcome.stats)
        stats["verifier_runs"] = options.verifier.runs if options.verifier else 0
        t_miss = time.monotonic()
        miss = near_miss(problem, cancel) if status == Status.INFEASIBLE and o.near_miss and problem.free is None \
            else None
        left = o.near_miss_time_limit - (time.monotonic() - t_miss)  # the two share the near miss's cap
        radius = nearest_radius(problem, cancel, left) if status == Status.INFEASIBLE and o.near_miss \
            and problem.object.shape in ("circle", "cylinder") else None
        return PlanResult(
            status=status,
            method=method,
            solver=outcome.solver,
            wall_time=time.monotonic() - t0,
            grasps=tuple(planned),
            fallback=fallback,
            message=outcome.message,
            stats=stats,
            near_miss=miss,
            nearest_radius=radius,
        )
    return PlanResult(Status.TIMEOUT, chain[-1], "", time.monotonic() - t0, (), fallback, last_error, {})
