"""The one list of planning methods, objectives, solvers and the routing order of ``auto``.

The schema, the facade, the CLI, the bench, the API and the conformance suite read it; a
method is added here and in its own module, nowhere else. It sits low in the house: it imports
no backend (each entry names its class, imported only when the method is used), so the schema
reads it without pulling the backends in. Capability flags follow OMPL's ``PlannerSpecs``:
whether a method's ``infeasible`` is a proof, whether its grasps are exact, which solvers it
takes, the hands and options it plans (the schema turns anything outside them into a 422
naming ``options.method``).
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any


class Objective(StrEnum):
    """What a plan optimises (docs/contract.md); a ``str``: it compares as its value."""

    FEASIBLE = "feasible"  # any grasp
    MIN_PHALANGES = "min_phalanges"  # fewest extended phalanges
    MAX_MARGIN = "max_margin"  # the frictionless force-space margin
    MAX_QUALITY = "max_quality"  # epsilon_l1
    NEAREST = "nearest"  # the grasp of the smallest pose distance (a free pose; on a fixed one: feasible)


#: every objective a problem may ask for
OBJECTIVES: tuple[str, ...] = tuple(o.value for o in Objective)
#: what each objective means, in a few words (GET /v1/methods, the viewer's choices)
OBJECTIVE_SUMMARIES: dict[str, str] = {
    Objective.FEASIBLE: "any grasp",
    Objective.MIN_PHALANGES: "fewest extended phalanges",
    Objective.MAX_MARGIN: "largest frictionless force margin",
    Objective.MAX_QUALITY: "largest epsilon quality (epsilon_l1, with friction and load)",
    Objective.NEAREST: "the graspable pose nearest the given one (object.free; on a fixed pose: any grasp)",
}
#: the object sections (planner.geometry) a method can plan
SECTIONS: tuple[str, ...] = ("disc", "ellipse", "polygon")
_SECTION_WORDS = {"disc": "circular sections", "ellipse": "elliptic sections", "polygon": "polygonal sections"}
#: the sections on which the exact methods plan a free pose (planner.solve.free_pose), and the
#: keys of object.free they plan
FREE_SECTIONS: tuple[str, ...] = ("disc", "ellipse", "polygon")
#: (a disc's radius too: planner.solve.free_radius; a polygon's or ellipse's angle: planner.solve.free_angle)
FREE_KEYS_PLANNED: dict[str, tuple[str, ...]] = {"disc": ("center", "radius"), "ellipse": ("center", "angle"),
                                                 "polygon": ("center", "angle")}
#: the MILP solvers, the first the default
SOLVERS: tuple[str, ...] = ("highs", "scip")
#: "auto" is not a backend: the facade routes it through :func:`route`
AUTO = "auto"


@dataclass(frozen=True)
class MethodInfo:
    name: str
    target: str  # "module:Class", relative to planner.solve.backends
    summary: str
    proves_infeasibility: bool
    exact: bool
    solvers: tuple[str, ...] = ()
    #: the hands it accepts: at most this many interacting fingers, this many phalanges each
    max_fingers: int | None = None
    max_phalanges: int | None = None
    #: plans with Coulomb friction and external loads
    friction: bool = True
    objectives: tuple[str, ...] = OBJECTIVES
    #: the sections it plans (planner.geometry): ``disc`` (circle, cylinder, ellipse with a = b),
    #: ``ellipse``, ``polygon`` (and their extrusions)
    sections: tuple[str, ...] = SECTIONS
    #: the finger controls it plans (docs/contract.md, continuous controls): ``binary`` only
    #: (a continuous finger is never planned as binary), or ``continuous`` too
    controls: tuple[str, ...] = ("binary",)
    #: the sections on which it plans a free pose (docs/contract.md, free pose: the object's
    #: pose decided with the controls); () : fixed poses only
    free_sections: tuple[str, ...] = ()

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

    def plans(self, section: str, shape: str = "") -> str | None:
        """None when the method plans objects with this section, else why not."""
        if section not in self.sections:
            what = shape or section
            return (f"{self.name} plans {', '.join(_SECTION_WORDS[s] for s in self.sections)} only, "
                    f"not a {what} (an object with {_SECTION_WORDS[section]})")
        return None

    def takes(self, continuous: Sequence[str]) -> str | None:
        """None when the method plans fingers with these controls (``continuous``: the names of
        the continuous interacting fingers), else why not (never planned as binary)."""
        if continuous and "continuous" not in self.controls:
            names = ", ".join(repr(n) for n in continuous)
            return f"{self.name} plans binary fingers only, not the continuous finger(s) {names}"
        return None

    def frees(self, free: bool, section: str, shape: str = "", keys: Sequence[str] = ()) -> str | None:
        """None when the method plans this pose (``free``: a free region on this section, its
        half-widths above 0 in ``keys``), else why not."""
        if not free:
            return None
        if not self.free_sections:
            return f"{self.name} plans fixed poses only, not a free region (object.free)"
        if section in self.free_sections:
            extra = [k for k in keys if k not in FREE_KEYS_PLANNED[section]]
            if extra:
                planned = " and ".join(FREE_KEYS_PLANNED[section])
                return (f"{self.name} plans a free {planned} of {_SECTION_WORDS[section]} so far, not a free "
                        f"{extra[0]} (object.free.{extra[0]})")
            return None
        return (f"{self.name} plans a free pose of {', '.join(_SECTION_WORDS[s] for s in self.free_sections)} only, "
                f"not of a {shape or section}")

    def why_not(self, fingers: int, phalanges: int, objective: str, friction: bool, load: bool, section: str,
                shape: str = "", continuous: Sequence[str] = (), free: bool = False,
                free_keys: Sequence[str] = ()) -> str | None:
        """Why the method does not plan a problem with these features (hand, options, object), or
        None: the one rule the schema (a 422 on ``options.method``) and the conformance suite use."""
        return (self.accepts(fingers, phalanges) or self.supports(objective, friction, load)
                or self.plans(section, shape) or self.takes(continuous)
                or self.frees(free, section, shape, free_keys))

    def make(self, solver: str | None = None) -> Any:
        module, cls = self.target.split(":")
        backend_cls = getattr(importlib.import_module(f"planner.solve.backends.{module}"), cls)
        if self.solvers:
            return backend_cls(solver=solver or self.solvers[0])
        return backend_cls()


METHODS: tuple[MethodInfo, ...] = (
    MethodInfo("enumeration", "enumeration:EnumerationBackend",
               "exact pruned enumeration; one finger: the fastest exact method; several: a combination search",
               proves_infeasibility=True, exact=True, free_sections=FREE_SECTIONS),
    MethodInfo("master", "master:MasterBackend",
               "per-finger enumeration of candidate configurations, one per finger chosen by a MILP "
               "master (highspy, rows added between rounds); the many-finger method",
               proves_infeasibility=True, exact=True, solvers=SOLVERS, free_sections=FREE_SECTIONS),
    MethodInfo("milp", "milp:MilpBackend",
               "the direct mixed-integer model of controls and forces (cvxpy); a cross-check",
               proves_infeasibility=True, exact=True, solvers=SOLVERS, friction=False,
               objectives=(Objective.FEASIBLE, Objective.MIN_PHALANGES, Objective.MAX_MARGIN, Objective.NEAREST),
               sections=("disc",)),
    MethodInfo("bruteforce", "bruteforce:BruteForceBackend",
               "all 4^K patterns of one finger, vectorised; an independent oracle for small K",
               proves_infeasibility=True, exact=True, max_fingers=1, max_phalanges=14, free_sections=FREE_SECTIONS),
    MethodInfo("minlp", "minlp:MinlpBackend",
               "casadi + bonmin on the trigonometric model, multi-start; local, never a proof",
               proves_infeasibility=False, exact=False, friction=False,
               objectives=(Objective.FEASIBLE, Objective.MIN_PHALANGES, Objective.MAX_MARGIN, Objective.NEAREST),
               sections=("disc",)),
    MethodInfo("continuous", "continuous:ContinuousBackend",
               "continuous fingers: IPOPT (casadi) on the real controls, started from the best binary grasps "
               "and near grasps; local, never a proof",
               proves_infeasibility=False, exact=False,
               objectives=(Objective.FEASIBLE, Objective.MIN_PHALANGES, Objective.MAX_QUALITY, Objective.NEAREST),
               controls=("binary", "continuous"), free_sections=FREE_SECTIONS),
)

#: the order ``auto`` tries the exact methods in, by the number of interacting fingers: the
#: fastest first, then its fallback; methods that do not plan a problem's options are skipped
ROUTES: dict[str, tuple[str, ...]] = {
    "one finger": ("enumeration", "milp", "master"),
    "several fingers": ("master", "enumeration"),
    #: a hand with a continuous interacting finger: no exact method plans it
    "continuous fingers": ("continuous",),
}
#: how many methods of the route ``auto`` uses (the first and its fallback)
ROUTE_LENGTH = 2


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


def route_for(fingers: int, objective: str, friction: bool, load: bool, section: str = "disc",
              continuous: bool = False, free: bool = False, free_keys: Sequence[str] = ()) -> list[str]:
    """The methods ``auto`` tries for a hand of ``fingers`` interacting fingers (``continuous``:
    some of them continuous; ``free``: a free region), in order."""
    label = "continuous fingers" if continuous else "one finger" if fingers <= 1 else "several fingers"
    chain = ROUTES[label]
    return [m for m in chain if method_info(m).supports(objective, friction, load) is None
            and method_info(m).plans(section) is None
            and method_info(m).frees(free, section, "", free_keys) is None][:ROUTE_LENGTH]


def describe_auto() -> str:
    """What ``auto`` does, in words, read off :data:`ROUTES` (``GET /v1/methods``)."""
    parts = []
    for label in ROUTES:
        cont = label == "continuous fingers"
        plain = route_for(1 if label == "one finger" else 2, Objective.FEASIBLE, False, False, continuous=cont)
        rich = route_for(1 if label == "one finger" else 2, Objective.FEASIBLE, True, True, continuous=cont)
        text = f"{label}: {plain[0]}" + (f" ({plain[1]} as the fallback)" if len(plain) > 1 else "")
        if rich != plain:
            text += (f"; with friction, a load or max_quality: {rich[0]}"
                     + (f" ({rich[1]} as the fallback)" if len(rich) > 1 else ""))
        parts.append(text)
    return "; ".join(parts)
