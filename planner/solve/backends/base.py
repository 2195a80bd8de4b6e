"""The backend interface: a name, capability flags and ``solve(problem, options)``.

A backend proposes candidate grasps and claims a status; the facade (:mod:`planner.solve.plan`)
re-verifies every candidate with the exact verifier and decides what to return.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from ...check.result import Candidate, Status
from ...check.verify import Verifier
from ...model.deadline import Deadline
from ...model.methods import OBJECTIVES, Objective
from ...model.schema import Problem

#: a search holding grasps this close to its ``score_ceiling`` has nothing better to find (the
#: contract proves scores within 1e-6 absolute)
CEILING_SLACK = 1e-9


def kth_best(scores: list[float], nsol: int) -> float:
    """The ``nsol``-th best of these scores (-inf while fewer are held): what a new grasp must
    beat to be among the ``max_solutions`` best."""
    nsol = max(1, int(nsol))
    return -math.inf if len(scores) < nsol else sorted(scores, reverse=True)[nsol - 1]


def at_ceiling(options: SolveOptions, scores: list[float]) -> bool:
    """Whether ``max_solutions`` of these scores reach the options' ``score_ceiling`` (within
    :data:`CEILING_SLACK`): then no grasp of the problem scores higher, and the search is complete."""
    ceiling = options.score_ceiling
    return ceiling is not None and kth_best(scores, options.max_solutions) >= ceiling - CEILING_SLACK


def casadi_plugin(plugin: str) -> tuple[bool, str]:
    """Whether casadi's NLP plugin ``plugin`` (``ipopt``, ``bonmin``) runs here, and why not."""
    from ...check.quiet import native_stdout_to_devnull

    try:
        import casadi as ca

        with native_stdout_to_devnull():
            ca.nlpsol("probe", plugin, {"x": ca.SX.sym("x"), "f": 0})
    except Exception as exc:  # noqa: BLE001 - any failure means "cannot run here"
        return False, f"casadi with {plugin} is not available: {exc}"
    return True, ""


class BackendUnavailable(RuntimeError):
    """The backend cannot run here (solver missing, or options it does not plan); the fallback
    chain moves on."""


def require_support(method: str, problem: Problem, objective: str) -> None:
    """Raise :class:`BackendUnavailable` when ``method`` does not plan this problem's options
    (friction, a load, the objective: its registry entry), so that a direct call never answers
    a different model than the one asked (the schema gives the same rule as a 422)."""
    from ...model.methods import method_info

    why = method_info(method).supports(objective, problem.has_friction, problem.has_load)
    if why is not None:
        raise BackendUnavailable(why)


@dataclass(frozen=True)
class SolveOptions:
    objective: str = Objective.FEASIBLE  # one of planner.model.methods.OBJECTIVES
    max_solutions: int = 1
    time_limit_s: float = 30.0
    solver: str | None = None  # MILP solver name ("highs", "scip")
    #: the one termination condition; None = ``time_limit_s`` from now
    deadline: Deadline | None = None
    #: the facade's memoising verifier, so that every candidate is verified once per request
    verifier: Verifier | None = None
    #: the facade's ``plan`` (planner.solve.plan.plan), for a method that plans sub-problems
    #: (continuous: its binary twin's grasps are its starts); the facade passes it, so that the
    #: methods never import the facade above them
    subplan: Callable[..., Any] | None = None
    #: the free-pose search's work budget in nodes (planner.solve.free_pose: a prefix 1, a pose
    #: decided POSE_WORK); None: no budget but the time limit
    work_budget: int | None = None
    #: a free radius's search prefers the smaller radius change, then the nearer centre (the
    #: nearest radius, planner.solve.plan.nearest_radius); else the nearer centre first
    radius_first: bool = False
    #: a scored objective's upper bound of the score of every grasp of this problem, known to the
    #: caller (the free pose's bound at a pose, planner.solve.free_quality): a search that holds
    #: ``max_solutions`` grasps scoring at least ``score_ceiling - CEILING_SLACK`` is complete
    score_ceiling: float | None = None

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {self.objective!r} (one of {', '.join(OBJECTIVES)})")
        if self.deadline is None:
            object.__setattr__(self, "deadline", Deadline.after(self.time_limit_s))
        elif not isinstance(self.deadline, Deadline):
            raise TypeError(f"deadline must be a planner.model.deadline.Deadline (got {type(self.deadline).__name__})")

    @property
    def stop(self) -> Deadline:
        """The deadline object (typed: ``deadline`` is always a :class:`Deadline` after init)."""
        assert isinstance(self.deadline, Deadline)
        return self.deadline

    def remaining(self) -> float:
        return self.stop.remaining()

    def expired(self) -> bool:
        return self.stop.expired()

    def verifier_for(self, problem: Problem) -> Verifier:
        """The shared verifier when it was made for this problem, else a new one."""
        v = self.verifier
        if v is not None and v.problem is problem:
            return v
        return Verifier(problem)


@dataclass
class BackendOutcome:
    status: Status
    candidates: list[Candidate]
    solver: str
    message: str = ""
    stats: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.status = Status(self.status)  # one status type, whatever a caller passed


class Backend(Protocol):
    name: str
    #: its "infeasible" is a proof (exact model, relaxation, or exhaustive search)
    proves_infeasibility: bool
    #: its grasps are exact (no approximation of the geometry)
    exact: bool

    def available(self) -> tuple[bool, str]:
        """Whether it can run here, and why not."""
        ...

    def solve(self, problem: Problem, options: SolveOptions) -> BackendOutcome:
        ...
