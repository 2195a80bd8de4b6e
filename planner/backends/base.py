"""The backend interface: a name, capability flags and ``solve(problem, options)``.

A backend proposes candidate grasps and claims a status; the facade (:mod:`planner.plan`)
re-verifies every candidate with the exact verifier and decides what to return.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Protocol

from ..result import Candidate
from ..schema import Problem

OBJECTIVES = ("feasible", "min_phalanges", "max_margin")


class BackendUnavailable(RuntimeError):
    """The backend cannot run here (solver missing); the fallback chain moves on."""


@dataclass(frozen=True)
class SolveOptions:
    objective: str = "feasible"  # "feasible" | "min_phalanges" | "max_margin"
    max_solutions: int = 1
    time_limit_s: float = 30.0
    solver: str | None = None  # MILP solver name ("highs", "scip")
    deadline: float = field(default=0.0)  # time.monotonic() value; 0 = now + time_limit_s

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise ValueError(f"unknown objective {self.objective!r} (one of {', '.join(OBJECTIVES)})")
        if self.deadline == 0.0:
            object.__setattr__(self, "deadline", time.monotonic() + self.time_limit_s)

    def remaining(self) -> float:
        return max(0.0, self.deadline - time.monotonic())

    def expired(self) -> bool:
        return time.monotonic() >= self.deadline


@dataclass
class BackendOutcome:
    status: str  # "optimal" | "feasible" | "infeasible" | "timeout"
    candidates: list[Candidate]
    solver: str
    message: str = ""
    stats: dict[str, Any] = field(default_factory=dict)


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
