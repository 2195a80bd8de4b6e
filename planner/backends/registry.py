"""The one list of planning methods: the schema, the CLI, the bench and the conformance suite read it.

A method is added here and in its own module, nowhere else. Each entry names the backend class
(imported only when the method is used, so that importing the schema stays light) and its
capability flags (OMPL's ``PlannerSpecs``): whether its ``infeasible`` is a proof, whether its
grasps are exact, which solvers it takes, and the hands it accepts (the schema turns a hand
outside them into a 422 naming ``options.method``).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class MethodInfo:
    name: str
    target: str  # "module:Class", relative to planner.backends
    summary: str
    proves_infeasibility: bool
    exact: bool
    solvers: tuple[str, ...] = ()
    #: the hands it accepts: at most this many interacting fingers, this many phalanges each
    max_fingers: int | None = None
    max_phalanges: int | None = None
    #: plans with Coulomb friction and external loads (SPEC section 7)
    friction: bool = True
    objectives: tuple[str, ...] = ("feasible", "min_phalanges", "max_margin", "max_quality")

    def accepts(self, fingers: int, phalanges: int) -> str | None:
        """None when a hand of ``fingers`` interacting fingers of up to ``phalanges`` fits, else why."""
        if self.max_fingers is not None and fingers > self.max_fingers:
            return f"{self.name} plans hands of at most {self.max_fingers} interacting finger(s), got {fingers}"
        if self.max_phalanges is not None and phalanges > self.max_phalanges:
            return f"{self.name} accepts K <= {self.max_phalanges} phalanges per finger, got K = {phalanges}"
        return None

    def supports(self, objective: str, friction: bool, load: bool) -> str | None:
        """None when the method plans this objective with these options, else why not."""
        if objective not in self.objectives:
            return f"{self.name} does not optimise objective {objective!r} (it takes {', '.join(self.objectives)})"
        if (friction or load) and not self.friction:
            what = " and ".join(w for w, on in (("friction", friction), ("an external load", load)) if on)
            return f"{self.name} plans the frictionless, load-free model only, not {what}"
        return None

    def make(self, solver: str | None = None) -> Any:
        module, cls = self.target.split(":")
        backend_cls = getattr(importlib.import_module(f"planner.backends.{module}"), cls)
        if self.solvers:
            return backend_cls(solver=solver or self.solvers[0])
        return backend_cls()


METHODS: tuple[MethodInfo, ...] = (
    MethodInfo("enumeration", "enumeration:EnumerationBackend",
               "exact pruned enumeration; one finger: the fastest exact method; several: a combination search",
               proves_infeasibility=True, exact=True),
    MethodInfo("master", "master:MasterBackend",
               "per-finger enumeration of candidate configurations, one per finger chosen by a MILP "
               "master (highspy, rows added between rounds); the many-finger method",
               proves_infeasibility=True, exact=True, solvers=("highs", "scip")),
    MethodInfo("milp", "milp:MilpBackend",
               "the direct mixed-integer model of controls and forces (cvxpy); a cross-check",
               proves_infeasibility=True, exact=True, solvers=("highs", "scip"), friction=False,
               objectives=("feasible", "min_phalanges", "max_margin")),
    MethodInfo("bruteforce", "bruteforce:BruteForceBackend",
               "all 4^K patterns of one finger, vectorised; an independent oracle for small K",
               proves_infeasibility=True, exact=True, max_fingers=1, max_phalanges=14),
    MethodInfo("minlp", "minlp:MinlpBackend",
               "casadi + bonmin on the trigonometric model, multi-start; local, never a proof",
               proves_infeasibility=False, exact=False, friction=False,
               objectives=("feasible", "min_phalanges", "max_margin")),
)

#: "auto" is not a backend: the facade routes it (planner.plan.route)
AUTO = "auto"


def method_names() -> tuple[str, ...]:
    return tuple(m.name for m in METHODS)


def method_info(name: str) -> MethodInfo:
    for m in METHODS:
        if m.name == name:
            return m
    raise ValueError(f"unknown method {name!r} (one of {', '.join((AUTO,) + method_names())})")


def make_backend(name: str, solver: str | None = None) -> Any:
    """The backend object for a registered method name."""
    return method_info(name).make(solver)
