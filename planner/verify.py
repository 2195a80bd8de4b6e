"""The exact grasp verifier (SPEC section 3).

It trusts nothing it is given but the controls: junctions are recomputed from (u, v), contacts
are found geometrically, and every rule is checked. The report lists every violation with the
finger, the phalanx, the kind and the amount, so a planner bug is diagnosable from the report.

Violation kinds:
    structure          the grasp does not list every finger once with K controls each
    alpha_range        alpha outside [0, 1]
    retracted_force    alpha > 0 on a retracted phalanx
    off_plane_force    alpha > 0 on a finger whose plane misses the object
    not_tangent        alpha > 0 on an extended phalanx whose line is not at distance r
    foot_outside       alpha > 0 on a phalanx tangent to the circle beyond the segment's ends
    penetration        an extended phalanx enters the object (distance < r - tol)
    self_intersection  two phalanges of a finger meet illegally (also fold-backs)
    finger_crossing    two coplanar fingers meet
    force_balance      |sum F| > 10 tol
    moment_balance     |sum (p - C) x F| > 10 tol
    trivial            the largest alpha is not 1 (no force at full modulus)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .collision import fingers_cross, self_intersections
from .geometry import foot_parameter, point_line_distance, point_segment_distance
from .kinematics import junctions
from .schema import GraspSpec, Problem, parse_grasp, parse_problem

#: alphas are checked as SPEC section 3 states them (in [0, 1], the largest exactly 1) up to
#: floating-point noise, not up to the geometric tolerance: a planner's relaxation can then be
#: exact about them (the tolerance is for lengths and residuals)
ALPHA_EPS = 1e-9


@dataclass(frozen=True)
class Violation:
    kind: str
    finger: str | None
    phalanx: int | None
    amount: float
    message: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "finger": self.finger,
            "phalanx": self.phalanx,
            "amount": self.amount,
            "message": self.message,
        }


@dataclass(frozen=True)
class Contact:
    finger: str
    phalanx: int  # 1-based
    point: tuple[float, float, float]
    normal: tuple[float, float, float]
    alpha: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "finger": self.finger,
            "phalanx": self.phalanx,
            "point": list(self.point),
            "normal": list(self.normal),
            "alpha": self.alpha,
        }


@dataclass(frozen=True)
class Report:
    """The verifier's verdict on one grasp."""

    valid: bool
    violations: tuple[Violation, ...]
    contacts: tuple[Contact, ...]
    force_residual: float
    moment_residual: float
    min_clearance: float | None
    max_alpha: float
    tolerance: float
    junctions: dict[str, list[list[float]]] = field(default_factory=dict)

    def kinds(self) -> set[str]:
        return {v.kind for v in self.violations}

    def to_dict(self) -> dict[str, Any]:
        return {
            "valid": self.valid,
            "violations": [v.to_dict() for v in self.violations],
            "contacts": [c.to_dict() for c in self.contacts],
            "force_residual": self.force_residual,
            "moment_residual": self.moment_residual,
            "min_clearance": self.min_clearance,
            "max_alpha": self.max_alpha,
            "tolerance": self.tolerance,
            "junctions": self.junctions,
        }

    def __str__(self) -> str:
        head = "valid grasp" if self.valid else f"INVALID grasp ({len(self.violations)} violations)"
        lines = [head, f"  contacts: {len(self.contacts)}, |sum F| = {self.force_residual:.3g}, "
                 f"|sum M| = {self.moment_residual:.3g}, min clearance = {self.min_clearance}"]
        lines += [f"  - {v.kind}: {v.message}" for v in self.violations]
        return "\n".join(lines)


def verify(problem: Problem | dict[str, Any], grasp: GraspSpec | dict[str, Any]) -> Report:
    """Decide whether ``grasp`` is a valid grasp of ``problem`` (SPEC section 3)."""
    problem = parse_problem(problem)
    grasp = parse_grasp(grasp)
    tol = problem.tol
    obj = problem.object
    center = obj.center_c
    r = obj.radius
    c3 = np.array(obj.center_3d)
    violations: list[Violation] = []
    contacts: list[Contact] = []
    junction_out: dict[str, list[list[float]]] = {}

    def bad(kind: str, finger: str | None, phalanx: int | None, amount: float, message: str) -> None:
        violations.append(Violation(kind, finger, phalanx, float(amount), message))

    # structure: every finger exactly once, K controls each
    by_name: dict[str, Any] = {}
    for fc in grasp.fingers:
        if fc.name in by_name:
            bad("structure", fc.name, None, 1, f"finger {fc.name!r} is listed twice")
        by_name[fc.name] = fc
    known = {f.name for f in problem.hand.fingers}
    for name in by_name:
        if name not in known:
            bad("structure", name, None, 1, f"finger {name!r} is not in the hand")
    usable = []
    for f in problem.hand.fingers:
        fc = by_name.get(f.name)
        if fc is None:
            bad("structure", f.name, None, 1, f"finger {f.name!r} is missing from the grasp")
            continue
        k = f.phalanges
        if not (len(fc.u) == len(fc.v) == len(fc.alpha) == k):
            bad("structure", f.name, None, 1,
                f"finger {f.name!r} needs {k} entries in u, v and alpha "
                f"(got {len(fc.u)}, {len(fc.v)}, {len(fc.alpha)})")
            continue
        usable.append((f, fc))

    force = np.zeros(3)
    moment = np.zeros(3)
    clearances: list[float] = []
    max_alpha = 0.0
    for f, fc in usable:
        x = junctions(f, fc.u, fc.v)
        junction_out[f.name] = [[float(p.real), float(p.imag), f.plane_z] for p in x]
        meets = problem.interacting(f)
        for k in range(f.phalanges):
            alpha = float(fc.alpha[k])
            max_alpha = max(max_alpha, alpha)
            ph = k + 1
            if alpha < -ALPHA_EPS or alpha > 1 + ALPHA_EPS:
                bad("alpha_range", f.name, ph, alpha, f"{f.name} phalanx {ph}: alpha = {alpha} not in [0, 1]")
            a, b = x[k], x[k + 1]
            extended = bool(fc.u[k])
            is_contact = False
            if extended and meets:
                seg_dist = float(point_segment_distance(center, a, b))
                clearances.append(seg_dist - r)
                if seg_dist < r - tol:
                    bad("penetration", f.name, ph, r - seg_dist,
                        f"{f.name} phalanx {ph} enters the object by {r - seg_dist:.3g}")
                length = abs(b - a)
                t = float(foot_parameter(center, a, b))
                foot_ok = -tol <= t * length <= length + tol
                # a foot at the centre itself has no normal (only when r <= tol): not a contact
                is_contact = abs(seg_dist - r) <= tol and foot_ok and abs(center - (a + t * (b - a))) > 0
                if is_contact:
                    p = a + t * (b - a)
                    n = (center - p) / abs(center - p)
                    point = (float(p.real), float(p.imag), f.plane_z)
                    normal = (float(n.real), float(n.imag), 0.0)
                    contacts.append(Contact(f.name, ph, point, normal, alpha))
                    fvec = alpha * np.array(normal)
                    force += fvec
                    moment += np.cross(np.array(point) - c3, fvec)
            if is_contact or abs(alpha) <= tol:
                continue
            if not extended:
                bad("retracted_force", f.name, ph, alpha, f"{f.name} phalanx {ph} is retracted but alpha = {alpha}")
            elif not meets:
                bad("off_plane_force", f.name, ph, alpha,
                    f"{f.name} lies in z = {f.plane_z}, off the object, but phalanx {ph} has alpha = {alpha}")
            else:
                line_dist = float(point_line_distance(center, a, b))
                t = float(foot_parameter(center, a, b))
                length = abs(b - a)
                if abs(line_dist - r) <= tol and not (-tol <= t * length <= length + tol):
                    beyond = max(-t * length, t * length - length)
                    bad("foot_outside", f.name, ph, beyond,
                        f"{f.name} phalanx {ph}: the tangent point lies {beyond:.3g} beyond the segment")
                else:
                    gap = float(point_segment_distance(center, a, b)) - r
                    bad("not_tangent", f.name, ph, gap,
                        f"{f.name} phalanx {ph} has alpha = {alpha} but is {gap:.3g} from tangency")
        for i, j in self_intersections(f, fc.u, fc.v):
            bad("self_intersection", f.name, j, 0.0, f"{f.name}: phalanges {i} and {j} meet")

    for a_idx in range(len(usable)):
        fa, ca = usable[a_idx]
        for b_idx in range(a_idx + 1, len(usable)):
            fb, cb = usable[b_idx]
            if abs(fa.plane_z - fb.plane_z) > tol:
                continue
            for i, j in fingers_cross(fa, ca.u, ca.v, fb, cb.u, cb.v):
                bad("finger_crossing", fa.name, i, 0.0, f"{fa.name} phalanx {i} meets {fb.name} phalanx {j}")

    force_res = float(np.linalg.norm(force))
    moment_res = float(np.linalg.norm(moment))
    if not np.isfinite(force_res) or force_res > 10 * tol:
        bad("force_balance", None, None, force_res, f"|sum of forces| = {force_res:.3g} > 10 tol")
    if not np.isfinite(moment_res) or moment_res > 10 * tol:
        bad("moment_balance", None, None, moment_res, f"|sum of moments| = {moment_res:.3g} > 10 tol")
    if usable and max_alpha < 1 - ALPHA_EPS:
        bad("trivial", None, None, 1 - max_alpha,
            f"the largest alpha is {max_alpha:.6g}: a grasp has a force at full modulus 1")

    return Report(
        valid=not violations,
        violations=tuple(violations),
        contacts=tuple(contacts),
        force_residual=force_res,
        moment_residual=moment_res,
        min_clearance=min(clearances) if clearances else None,
        max_alpha=max_alpha,
        tolerance=tol,
        junctions=junction_out,
    )
