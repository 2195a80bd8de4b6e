"""Result values (docs/contract.md): returned by value, never written back onto the problem."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..model.controls import control_value
from ..model.schema import GraspSpec, Problem
from ..model.status import Status
from .verify import Report


@dataclass(frozen=True)
class Candidate:
    """What a backend proposes: controls and alphas per finger, not yet trusted."""

    fingers: Mapping[str, tuple[tuple[int, ...], tuple[int, ...], tuple[float, ...]]]
    #: per finger, the [beta, gamma] pair of every phalanx (docs/conventions.md, friction); None: all zero
    tangential: Mapping[str, tuple[tuple[float, float], ...]] | None = None
    #: per finger, per phalanx: a line contact's two end forces ((a1, b1, g1), (a2, b2, g2)), or
    #: None (docs/contract.md, convex objects); None: no line contacts at all
    ends: Mapping[str, tuple[Any, ...]] | None = None
    #: where a local method started (planner.solve.backends.continuous: the binary grasp or near grasp
    #: it refined); not part of what the verifier looks at
    start: Mapping[str, Any] | None = None
    #: where the object is held (docs/contract.md, free pose): the problem's object placed (JSON,
    #: without free), its distance from the given pose, and for a straight segment of poses its
    #: two end objects; None: at the problem's pose
    pose: Mapping[str, Any] | None = None
    pose_distance: float | None = None
    pose_interval: tuple[Mapping[str, Any], Mapping[str, Any]] | None = None

    def spec(self, problem: Problem) -> GraspSpec:
        fingers = []
        for f in problem.hand.fingers:
            entry: dict[str, Any] = {"name": f.name, "u": list(self.fingers[f.name][0]),
                                     "v": list(self.fingers[f.name][1]), "alpha": list(self.fingers[f.name][2])}
            if self.tangential is not None:
                entry["tangential"] = [list(p) for p in self.tangential[f.name]]
            if self.ends is not None:
                entry["ends"] = self.ends_of(f.name)
            fingers.append(entry)
        if self.pose is None:
            return GraspSpec.model_validate({"fingers": fingers})
        return GraspSpec.model_validate({"fingers": fingers, "object": dict(self.pose),
                                         "pose_distance": self.pose_distance})

    def tangential_of(self, name: str) -> list[list[float]]:
        k = len(self.fingers[name][0])
        if self.tangential is None:
            return [[0.0, 0.0] for _ in range(k)]
        return [list(p) for p in self.tangential[name]]

    def ends_of(self, name: str) -> list[Any]:
        """A finger's ``ends`` list: None per phalanx, or a line contact's two end forces."""
        k = len(self.fingers[name][0])
        if self.ends is None:
            return [None] * k
        return [None if e is None else [list(p) for p in e] for e in self.ends[name]]

    def pattern(self) -> tuple:
        """The control pattern (u, v of every finger), what makes two grasps distinct."""
        return tuple(sorted((name, u, v) for name, (u, v, _a) in self.fingers.items()))

    def key(self) -> tuple:
        """Everything the verifier looks at: controls and forces of every finger, and the pose."""
        tang = None if self.tangential is None else tuple(sorted(self.tangential.items()))
        pose = self.pose_key()
        if self.ends is None:
            return tuple(sorted(self.fingers.items())), tang, pose
        return tuple(sorted(self.fingers.items())), tang, tuple(sorted(self.ends.items())), pose

    def pose_key(self) -> str | None:
        """The pose as a hashable key (None: the problem's pose)."""
        return None if self.pose is None else json.dumps(self.pose, sort_keys=True)

    def extended(self) -> int:
        """Extended phalanges: those with ``u_k > 0`` (binary: the sum of the u's)."""
        return sum(sum(1 for x in u if x > 0) for (u, _v, _a) in self.fingers.values())


def candidate_from(
    problem: Problem,
    controls: Mapping[str, tuple[Sequence[int], Sequence[int]]],
    alphas: Mapping[str, Sequence[float]],
    tangential: Mapping[str, Sequence[Sequence[float]]] | None = None,
    ends: Mapping[str, Sequence[Any]] | None = None,
) -> Candidate:
    tang = None
    if tangential is not None and any(any(p) for pairs in tangential.values() for p in pairs):
        tang = {f.name: tuple((float(p[0]), float(p[1])) for p in tangential[f.name]) for f in problem.hand.fingers}
    return Candidate(
        {
            f.name: (
                tuple(control_value(b) for b in controls[f.name][0]),
                tuple(control_value(b) for b in controls[f.name][1]),
                tuple(float(a) for a in alphas[f.name]),
            )
            for f in problem.hand.fingers
        },
        tang,
        _ends(problem, ends),
    )


def _ends(problem: Problem, ends: Mapping[str, Sequence[Any]] | None) -> dict[str, tuple[Any, ...]] | None:
    if ends is None or not any(e is not None for lst in ends.values() for e in lst):
        return None
    return {f.name: tuple(None if e is None else tuple(tuple(float(x) for x in p) for p in e) for e in ends[f.name])
            for f in problem.hand.fingers}


def candidate_with_forces(problem: Problem, config: Mapping[str, tuple[Sequence[int], Sequence[int]]],
                          contacts: Sequence[Any], forces: Any) -> Candidate:
    """A candidate from a configuration and the forces (alpha, beta, gamma) of its contacts."""
    from .forces import split_forces

    alphas, tang, ends = split_forces(problem, contacts, forces)
    return candidate_from(problem, config, alphas, tang, ends)


@dataclass(frozen=True)
class PlannedGrasp:
    """A verified grasp with its certificate and scores."""

    candidate: Candidate
    report: Report
    margin: float
    phalanges: int  # extended phalanges over the hand
    quality: dict[str, Any] = field(default_factory=dict)  # planner.check.quality (docs/conventions.md, friction)
    #: options.approach: the certified schedule from rest (planner.solve.approach), and what it is
    approach: list[dict[str, Any]] | None = None
    approach_info: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        rep = self.report
        return {
            "fingers": [
                {
                    "name": name,
                    "u": list(u),
                    "v": list(v),
                    "alpha": list(a),
                    "tangential": self.candidate.tangential_of(name),
                    "ends": self.candidate.ends_of(name) if self.candidate.ends is not None else None,
                    "junctions": rep.junctions.get(name, []),
                }
                for name, (u, v, a) in self.candidate.fingers.items()
            ],
            "contacts": [c.to_dict() for c in rep.contacts],
            "certificate": {
                "valid": rep.valid,
                "force_residual": rep.force_residual,
                "moment_residual": rep.moment_residual,
                "min_clearance": rep.min_clearance,
                "max_alpha": rep.max_alpha,
                "tolerance": rep.tolerance,
                "cone_residual": rep.cone_residual,
                "residual_limit": rep.residual_limit,
                "violations": [v.to_dict() for v in rep.violations],
            },
            "margin": self.margin,
            "quality": self.quality,
            "extended_phalanges": self.phalanges,
            "object": None if self.candidate.pose is None else dict(self.candidate.pose),
            "pose_distance": 0.0 if self.candidate.pose is None else self.candidate.pose_distance,
            "pose_interval": (None if self.candidate.pose_interval is None
                              else [dict(p) for p in self.candidate.pose_interval]),
            "start": self._start(),
            "approach": self.approach,
            "approach_info": self.approach_info,
        }

    def _start(self) -> dict[str, Any] | None:
        """The grasp a local method started from, with the gain in epsilon_l1 over it (None: no
        start, or a near grasp, which has no quality of the problem's)."""
        start = self.candidate.start
        if start is None:
            return None
        eps = start.get("epsilon_l1")
        gain = None if eps is None else float(self.quality.get("epsilon_l1", 0.0)) - float(eps)
        return {**start, "epsilon_l1_gain": gain}


@dataclass(frozen=True)
class PlanResult:
    status: Status
    method: str
    solver: str
    wall_time: float
    grasps: tuple[PlannedGrasp, ...] = ()
    fallback: dict[str, str] | None = None
    message: str = ""
    stats: dict[str, Any] = field(default_factory=dict)
    #: an infeasible fixed-pose answer's nearest graspable pose (docs/contract.md, near miss)
    near_miss: dict[str, Any] | None = None
    #: an infeasible circle's or cylinder's nearest graspable radius (docs/contract.md, nearest radius)
    nearest_radius: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "near_miss": self.near_miss,
            "nearest_radius": self.nearest_radius,
            "status": self.status,
            "method": self.method,
            "solver": self.solver,
            "wall_time": self.wall_time,
            "fallback": self.fallback,
            "grasps": [g.to_dict() for g in self.grasps],
            "message": self.message,
            "stats": self.stats,
        }

    def __str__(self) -> str:
        count = f"{len(self.grasps)} grasp(s)"
        extra = f": {self.message}" if self.message and self.message != count else ""
        # the solver names its method already ("master/highs", "enumeration"): once, not twice
        by = self.solver if self.solver.split("/")[0] == self.method else f"{self.method}/{self.solver}"
        return f"{self.status} by {by} in {self.wall_time:.3f} s, {count}{extra}"


#: a solution's segments and contact sides are compared rounded to this many decimals
SOLUTION_DIGITS = 9


def solution_key(grasp: PlannedGrasp) -> tuple[Any, ...]:
    """What one solution is (docs/contract.md, "Solutions"): the set of (finger, phalanx, side)
    in contact and every finger's extended segments. Controls that change neither (a rotation
    past the last extended phalanx) give the same key, and so do the poses of one contact set:
    the key holds no pose and no forces."""
    rep = grasp.report
    segments = []
    for name, (u, _v, _a) in grasp.candidate.fingers.items():
        x = rep.junctions.get(name, [])
        segments.append((name, tuple(
            tuple(round(float(c), SOLUTION_DIGITS) for c in (*x[k][:2], *x[k + 1][:2]))
            for k in range(min(len(u), len(x) - 1)) if u[k])))
    sides = set()
    for c in rep.contacts:
        x = rep.junctions.get(c.finger, [])
        if not 1 <= c.phalanx < len(x):
            continue
        tx, ty = x[c.phalanx][0] - x[c.phalanx - 1][0], x[c.phalanx][1] - x[c.phalanx - 1][1]
        cross = tx * c.normal[1] - ty * c.normal[0]
        sides.add((c.finger, c.phalanx, 1 if cross > 0 else -1))
    return tuple(segments), tuple(sorted(sides))


def first_of_each(items: Sequence[Any], key: Callable[[Any], Any]) -> list[Any]:
    """The first item of each ``key``, in the given order."""
    seen: set[Any] = set()
    out = []
    for item in items:
        k = key(item)
        if k not in seen:
            seen.add(k)
            out.append(item)
    return out


def distinct_solutions(grasps: Sequence[PlannedGrasp]) -> list[PlannedGrasp]:
    """The first grasp of each solution (:func:`solution_key`), in the given (ranked) order."""
    return first_of_each(grasps, solution_key)
