"""The grasps a picture draws: the accepted forms read as specs, every grasp verified anew.

Nothing drawn is taken from the input's coordinates: :func:`_grasp_geometry` verifies the grasp
(:func:`planner.check.verify.verify`) and recomputes every junction from the controls; without a
grasp, :func:`_idle_fingers` shows each finger fully extended (its reach).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..check.verify import MOTION_KINDS, Report, placed_problem, verify
from ..geometry import segment_phalanges
from ..geometry.kinematics import junctions
from ..model.pose import pose_distance
from ..model.schema import Finger, GraspSpec, Problem, parse_grasp
from .svg import caption_number

#: a motion frame's words for each of :data:`planner.check.verify.MOTION_KINDS`
_MOTION_WORDS = {"penetration": "penetrates the object", "self_intersection": "a finger meets itself",
                 "finger_crossing": "fingers cross"}


def _grasp_list(grasps: Any) -> list[Any]:
    """Accept one grasp, a sequence of grasps, a PlanResult or a result dict."""
    if grasps is None:
        return []
    if isinstance(grasps, GraspSpec):
        return [grasps]
    if isinstance(grasps, dict):
        if "fingers" in grasps:
            return [grasps]
        if isinstance(grasps.get("grasps"), list):
            return list(grasps["grasps"])
        raise ValueError('a grasp dict needs "fingers" (a result dict needs "grasps")')
    if hasattr(grasps, "candidate") and hasattr(grasps, "report"):  # a single PlannedGrasp
        return [grasps]
    if hasattr(grasps, "grasps") and hasattr(grasps, "status"):  # a PlanResult
        return list(grasps.grasps)
    return list(grasps)


def _to_spec(problem: Problem, grasp: Any) -> GraspSpec:
    if hasattr(grasp, "candidate") and hasattr(grasp, "report"):  # PlannedGrasp
        return grasp.candidate.spec(problem)
    return parse_grasp(grasp)


@dataclass
class _FingerGeom:
    index: int
    finger: Finger
    x: np.ndarray  # junctions x_0..x_K (complex)
    u: tuple[int, ...]
    interacting: bool

    @property
    def chain(self) -> list[complex]:
        """x_0 and the end of every extended phalanx: the drawn polyline."""
        return [complex(self.x[0])] + [complex(self.x[k + 1]) for k in range(len(self.u)) if self.u[k]]

    @property
    def extended(self) -> bool:
        return any(self.u)


@dataclass
class _GraspGeom:
    report: Report
    fingers: list[_FingerGeom]
    #: where the grasp holds the object (a free pose's, a near miss's), None: at the problem's pose
    placed: Any = None
    pose_distance: float | None = None


def _grasp_geometry(problem: Problem, spec: GraspSpec) -> _GraspGeom:
    """Verify the grasp and recompute every drawn point from the controls (nothing is trusted)."""
    report = verify(problem, spec)
    by_name = {fc.name: fc for fc in spec.fingers}
    out = []
    for i, f in enumerate(problem.hand.fingers):
        fc = by_name.get(f.name)
        if fc is None or f.name not in report.junctions:  # missing or malformed: the verdict says so
            continue
        segs = set(segment_phalanges(f, fc.u))
        u = tuple(int(k in segs) for k in range(len(fc.u)))  # which phalanges are drawn as segments
        out.append(_FingerGeom(i, f, junctions(f, fc.u, fc.v), u, problem.interacting(f)))
    placed = placed_problem(problem, spec)
    placed = placed.object if placed is not None else None
    distance = pose_distance(problem.object, placed) if placed is not None else None
    return _GraspGeom(report, out, placed, distance)


def _idle_fingers(problem: Problem) -> list[_FingerGeom]:
    """Without a grasp: every finger fully extended and un-rotated (drawn dashed, for scale)."""
    out = []
    for i, f in enumerate(problem.hand.fingers):
        k = f.phalanges
        out.append(_FingerGeom(i, f, junctions(f, [1] * k, [0] * k), (1,) * k, problem.interacting(f)))
    return out


def _verdict(report: Report) -> str:
    if report.valid:
        return f"valid, {len(report.contacts)} contacts"
    kinds = sorted(report.kinds())
    if kinds == ["trivial"]:  # nothing else wrong: a pose of the fingers (an approach frame), no force yet
        largest = 1 - report.violations[0].amount
        return f"fingers placed, no grasp force (largest alpha {caption_number(largest, 1)} < 1)"
    return "INVALID (" + ", ".join(kinds) + ")"


def _frame_verdict(report: Report, stage: int, stages: int) -> str:
    """A state of an approach (stage 0: rest): where the hand is, the rules every state keeps
    (:data:`planner.check.verify.MOTION_KINDS`), not whether it grasps (it has no forces yet)."""
    kinds = report.kinds()
    found = [_MOTION_WORDS[k] for k in MOTION_KINDS if k in kinds]
    if "structure" in kinds:  # a finger missing or the wrong number of controls: nothing to judge
        found.insert(0, "not the hand's state (structure)")
    where = "rest" if stage == 0 else f"stage {stage} of {stages}"
    return f"{where}: {', '.join(found) if found else 'clear'}"
