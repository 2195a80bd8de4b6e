"""The backend interface: a name, capability flags and ``solve(problem, options)``.

A backend proposes candidate grasps and claims a status; the facade (:mod:`planner.plan`)
re-verifies every candidate with the exact verifier and decides what to return.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Protocol

from ..deadline import Deadline
from ..result import Candidate, Status
from ..schema import Problem
from ..verify import Report, verify

OBJECTIVES = ("feasible", "min_phalanges", "max_margin", "max_quality")


class BackendUnavailable(RuntimeError):
    """The backend cannot run here (solver missing, or options it does not plan); the fallback
    chain moves on."""


def require_support(method: str, problem: Problem, objective: str) -> None:
    """Raise :class:`BackendUnavailable` when ``method`` does not plan this problem's options
    (friction, a load, the objective: its registry entry), so that a direct call never answers
    a different model than the one asked (the schema gives the same rule as a 422)."""
    from .registry import method_info

    why = method_info(method).supports(objective, problem.has_friction, problem.has_load)
    if why is not None:
        raise BackendUnavailable(why)


@dataclass(frozen=True)
class SolveOptions:
    objective: str = "feasible"  # "feasible" | "min_phalanges" | "max_margin"
    max_solutions: int = 1
    time_limit_s: float = 30.0
    solver: str | None = None  # MILP solver name ("highs", "scip")
    #: the one termination condition (a ``time.monotonic()`` value is accepted and wrapped);
    #: None = now + time_limit_s
    deadline: Deadline | float | None = None
    #: the facade's memoising verifier, so that every candidate is verified once per request
    verifier: Verifier | None = None

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {self.objective!r} (one of {', '.join(OBJECTIVES)})")
        d = self.deadline
        if d is None or (not isinstance(d, Deadline) and float(d) == 0.0):
            d = Deadline(time.monotonic() + self.time_limit_s)
        elif not isinstance(d, Deadline):
            d = Deadline(float(d))
        object.__setattr__(self, "deadline", d)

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


class Verifier:
    """:func:`planner.verify.verify` memoised per candidate, for one problem.

    The facade makes one per request and hands it to the backend in :class:`SolveOptions`: a
    backend that must know whether a proposal is valid (to cut it, or to stop) asks it, and the
    facade's final check of the same candidate is then a dictionary look-up, not a second run.
    """

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self._reports: dict[tuple, Report] = {}
        self._margins: dict[tuple, float] = {}
        self._qualities: dict[tuple, dict[str, Any]] = {}
        self._contacts: dict[tuple, list[Any]] = {}
        self.runs = 0

    def __call__(self, cand: Candidate) -> Report:
        key = cand.key()
        rep = self._reports.get(key)
        if rep is None:
            self.runs += 1
            rep = verify(self.problem, cand.spec(self.problem))
            self._reports[key] = rep
        return rep

    def contacts(self, cand: Candidate) -> list[Any]:
        """The verifier's contacts of a candidate's configuration (planner.contact), memoised."""
        from ..contact import contact_candidates

        key = cand.pattern()
        got = self._contacts.get(key)
        if got is None:
            cfg = {name: (u, v) for name, (u, v, _a) in cand.fingers.items()}
            got = self._contacts[key] = contact_candidates(self.problem, cfg)
        return got

    def margin(self, cand: Candidate) -> float:
        """The grasp margin (planner.contact.grasp_margin) of a candidate, memoised."""
        from ..contact import grasp_margin

        key = cand.pattern()
        if key not in self._margins:
            self._margins[key] = grasp_margin(self.problem, self.contacts(cand))
        return self._margins[key]

    def remember_margin(self, cand: Candidate, margin: float) -> None:
        self._margins[cand.pattern()] = margin

    def quality(self, cand: Candidate) -> dict[str, Any]:
        """The quality (planner.quality, SPEC section 7) of a candidate's contacts, memoised."""
        from ..quality import quality

        key = cand.pattern()
        if key not in self._qualities:
            self._qualities[key] = quality(self.problem, self.contacts(cand))
        return self._qualities[key]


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
