"""The exact grasp verifier (docs/conventions.md, what a grasp is).

It trusts nothing it is given but the controls: junctions are recomputed from (u, v), contacts
are found geometrically, and every rule is checked. The report lists every violation with the
finger, the phalanx, the kind and the amount, so a planner bug is diagnosable from the report.

Violation kinds:
    structure          the grasp does not list every finger once with K controls each
    alpha_range        alpha outside [0, 1]
    retracted_force    alpha > 0 on a retracted phalanx
    off_plane_force    alpha > 0 on a finger whose plane misses the object
    not_tangent        alpha > 0 on an extended phalanx whose line is not at distance r
    foot_outside       alpha > 0 on a phalanx tangent to the object beyond the segment's ends
    pose               the grasp's object is not the problem's moved within its free region, or its
                       pose_distance is not that object's (docs/contract.md, free pose)
    penetration        an extended phalanx enters the object (distance < r - tol; depth > tol)
    line_ends          a line contact's ends missing or not summing to its forces, or ends elsewhere
    self_intersection  two phalanges of a finger meet illegally (also fold-backs)
    finger_crossing    two coplanar fingers meet
    friction_cone      |(beta, gamma)| > mu alpha on a contact (docs/conventions.md, friction)
    tangential_force   a tangential force on a phalanx that is no contact, or gamma on a planar object
    force_balance      |sum F + load force| > the limit (10 tol; with a load 1e-6 (1 + |load|))
    moment_balance     |sum (p - C) x F + load moment| > the limit
    trivial            no load, and the largest alpha is not 1 (no force at full modulus)

Forces are ``F = alpha n + beta t + gamma e_z`` (docs/conventions.md, friction; ``tangential`` defaults to
zeros, so a frictionless grasp is checked exactly as docs/conventions.md, what a grasp is says). The contact rule and
the frame are :mod:`planner.check.contact`'s.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from ..geometry import ALPHA_EPS, hand_crossings, residual_limit, segment_phalanges, self_intersections
from ..geometry.kinematics import junctions
from ..model.pose import DISTANCE_RTOL, pose_distance, region_violation
from ..model.schema import (
    GraspSpec,
    Problem,
    controls_errors,
    parse_grasp,
    parse_problem,
)
from .contact import contacts_of_touch
from .forces import E_Z, wrench_of

#: what checking one phalanx against the object's section costs (its depth and contact rule),
#: in segment pairs: measured on heavy_check's grasps and all-extended ones (bench.verify), a
#: disc's and an ellipse's about 60-900 pair checks (an ellipse's deep cuts take a golden-section
#: search), a polygon's about 40
CONTACT_PAIRS = {"disc": 200, "ellipse": 200, "polygon": 50}

#: the kinds about where the hand is, whatever its forces: a phalanx in the object, a finger meeting
#: itself, two coplanar fingers meeting. What every state of an approach avoids
#: (:mod:`planner.check.certificate`), and all that a drawn state of one reports (``/v1/render``'s
#: ``frame``, :func:`planner.draw.render.render_problem`)
MOTION_KINDS = ("penetration", "self_intersection", "finger_crossing")

#: the default bound of :func:`work` per request (GRASP_PLANNER_MAX_ANALYSIS_WORK): the largest
#: request the schema allows, 50 grasps of 10 coplanar fingers of 40 phalanges around the object
#: (159,800 segment pairs a grasp), is within it
DEFAULT_WORK = 8_000_000


def work(problem: Problem, grasps: int) -> int:
    """What verifying (or drawing) ``grasps`` grasps of ``problem`` is estimated to cost, in
    segment pairs (one check of two phalanges against each other), from the hand alone: per
    grasp each finger's ``K (K - 1) / 2`` self-intersection pairs, ``K_a K_b`` crossing pairs of
    every two fingers in one plane (fingers in different planes are never compared), and
    :data:`CONTACT_PAIRS` for each phalanx of a finger whose plane meets the object
    (docs/contract.md, limits)."""
    fingers = problem.hand.fingers
    pairs = sum(f.phalanges * (f.phalanges - 1) // 2 for f in fingers)
    pairs += sum(a.phalanges * b.phalanges for i, a in enumerate(fingers) for b in fingers[i + 1:]
                 if abs(a.plane_z - b.plane_z) <= problem.tol)
    contact = CONTACT_PAIRS.get(problem.object.section.kind, max(CONTACT_PAIRS.values()))
    pairs += contact * sum(f.phalanges for f in fingers if problem.interacting(f))
    return max(grasps, 1) * pairs


@dataclass(frozen=True)
class Violation:
    kind: str
    finger: str | None
    phalanx: int | None
    amount: float
    message: str

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class Contact:
    finger: str
    phalanx: int  # 1-based
    point: tuple[float, float, float]
    normal: tuple[float, float, float]
    alpha: float
    tangential: tuple[float, float] = (0.0, 0.0)  # (beta, gamma), docs/conventions.md, friction
    mu: float = 0.0
    end: int = 0  # 1, 2: an end of a line contact (docs/contract.md, convex objects); 0: a point contact

    def to_dict(self) -> dict[str, Any]:
        out = {
            "finger": self.finger,
            "phalanx": self.phalanx,
            "point": list(self.point),
            "normal": list(self.normal),
            "alpha": self.alpha,
            "tangential": list(self.tangential),
            "mu": self.mu,
            "end": self.end,
        }
        return out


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
    cone_residual: float = 0.0  # the largest |(beta, gamma)| - mu alpha over contacts, 0 if inside
    residual_limit: float = 0.0  # the bound force_residual and moment_residual were held to
    #: the same contacts as planner.check.contact.ContactCandidate (frames, mu): margin, quality and
    #: load margin are computed from this one list (:class:`Verifier`), never re-derived
    contact_set: tuple[Any, ...] = field(default=(), repr=False, compare=False)
    #: the certification of the grasp's approach schedule (planner.check.certificate.check_schedule), if it has one
    approach: dict[str, Any] | None = None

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
            "cone_residual": self.cone_residual,
            "residual_limit": self.residual_limit,
            "junctions": self.junctions,
            "approach": self.approach,
        }

    def __str__(self) -> str:
        head = "valid grasp" if self.valid else f"INVALID grasp ({len(self.violations)} violations)"
        lines = [head, f"  contacts: {len(self.contacts)}, |sum F| = {self.force_residual:.3g}, "
                 f"|sum M| = {self.moment_residual:.3g}, min clearance = {self.min_clearance}"]
        lines += [f"  - {v.kind}: {v.message}" for v in self.violations]
        return "\n".join(lines)


def _line_parts(bad, name: str, ph: int, ends: Any, alpha: float, beta: float,
                gamma: float) -> list[tuple[float, float, float]]:
    """A line contact's two end forces, checked against the phalanx's totals (their sums are its
    alpha and tangential); none (no force) when the grasp gives no ``ends`` for it."""
    if ends is None:
        if abs(alpha) > ALPHA_EPS or abs(beta) > ALPHA_EPS or abs(gamma) > ALPHA_EPS:
            bad("line_ends", name, ph, abs(alpha),
                f"{name} phalanx {ph} is a line contact (flush with an edge): its force needs ends, the two end "
                "forces [[alpha1, beta1, gamma1], [alpha2, beta2, gamma2]]")
        return []
    parts = [tuple(float(x) for x in e) for e in ends]
    for i, (label, total) in enumerate((("alpha", alpha), ("beta", beta), ("gamma", gamma))):
        got = parts[0][i] + parts[1][i]
        if abs(got - total) > ALPHA_EPS:
            bad("line_ends", name, ph, abs(got - total),
                f"{name} phalanx {ph}: the ends' {label} sum to {got:.9g}, not the phalanx's {total:.9g}")
    return parts


def _pose_violation(problem: Problem, grasp: GraspSpec) -> str | None:
    """The ``pose`` check (docs/contract.md, free pose): the grasp's object is the problem's
    moved within its region (planner.model.pose.region_violation), and its pose_distance that
    object's within 1e-9; a grasp without an object is held at the problem's pose."""
    if grasp.object is None:
        if grasp.pose_distance not in (None, 0.0):
            return f"pose_distance {grasp.pose_distance:.9g} without an object: a grasp at the given pose has 0"
        return None
    why = region_violation(problem.object, grasp.object, problem.tol)
    if why is not None:
        return why
    if grasp.pose_distance is not None:
        true = pose_distance(problem.object, grasp.object)
        if abs(grasp.pose_distance - true) > DISTANCE_RTOL * max(1.0, problem.object.size):
            return (f"pose_distance {grasp.pose_distance:.12g} is not the object's distance from the given pose "
                    f"({true:.12g})")
    return None


def verify(problem: Problem | dict[str, Any], grasp: GraspSpec | dict[str, Any]) -> Report:
    """Decide whether ``grasp`` is a valid grasp of ``problem`` (docs/conventions.md, what a grasp
    is): first its pose (the ``pose`` check, docs/contract.md, free pose), then every rule at the
    grasp's ``object`` (the problem's pose when it has none; a pose that fails is still checked,
    at the grasp's object when it is of the problem's shape, so the report says all that is wrong)."""
    problem = parse_problem(problem)
    grasp = parse_grasp(grasp)
    why = _pose_violation(problem, grasp)
    placed = placed_problem(problem, grasp)
    report = _verify_at(placed or problem, grasp)
    if why is None:
        return report
    return replace(report, valid=False, violations=(Violation("pose", None, None, 1.0, why), *report.violations))


def placed_problem(problem: Problem, grasp: GraspSpec) -> Problem | None:
    """The problem at the grasp's object when that is an object of the problem's shape that
    the problem can hold (thicker than its tolerance), else None (the given pose)."""
    if grasp.object is None or grasp.object.shape != problem.object.shape:
        return None
    try:
        return problem.at(grasp.object)
    except ValueError:  # e.g. a radius within the tolerance: the pose check has said what is wrong
        return None


def _verify_at(problem: Problem, grasp: GraspSpec) -> Report:
    """Every rule of a grasp at the problem's pose."""
    tol = problem.tol
    obj = problem.object
    section = obj.section
    violations: list[Violation] = []
    contacts: list[Contact] = []
    contact_set: list[Any] = []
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
        wrong = controls_errors(f, fc.u, fc.v)
        if wrong:
            for path, rule in wrong:
                bad("structure", f.name, None, 1, f"{path}: {rule}")
            continue
        usable.append((f, fc))

    wrench = np.array(problem.options.load.vector, dtype=float)
    clearances: list[float] = []
    max_alpha = 0.0
    cone_res = 0.0
    planar = not obj.extruded
    xs = {f.name: junctions(f, fc.u, fc.v) for f, fc in usable}
    exts = {f.name: segment_phalanges(f, fc.u) for f, fc in usable}
    # the section's contact rule, every extended phalanx of every finger in the object's plane at once
    keys = [(f.name, k) for f, _fc in usable if problem.interacting(f) for k in exts[f.name]]
    all_touches = dict(zip(keys, section.contacts([complex(xs[n][k]) for n, k in keys],
                                                  [complex(xs[n][k + 1]) for n, k in keys], tol), strict=True))
    for f, fc in usable:
        x = xs[f.name]
        junction_out[f.name] = [[float(p.real), float(p.imag), f.plane_z] for p in x]
        meets = problem.interacting(f)
        mu = problem.friction_of(f)
        tangential = fc.tangential or [(0.0, 0.0)] * f.phalanges
        ends = fc.ends or [None] * f.phalanges
        segments = set(exts[f.name])
        touches = {k: all_touches[(f.name, k)] for k in exts[f.name] if (f.name, k) in all_touches}
        for k in range(f.phalanges):
            alpha = float(fc.alpha[k])
            beta, gamma = (float(t) for t in tangential[k])
            max_alpha = max(max_alpha, alpha)
            ph = k + 1
            if alpha < -ALPHA_EPS or alpha > 1 + ALPHA_EPS:
                bad("alpha_range", f.name, ph, alpha, f"{f.name} phalanx {ph}: alpha = {alpha} not in [0, 1]")
            extended = k in segments
            is_contact = False
            line = False
            touch = touches.get(k)
            if touch is not None:
                clearances.append(touch.clearance)
                if touch.penetrating:
                    bad("penetration", f.name, ph, touch.depth,
                        f"{f.name} phalanx {ph} enters the object by {touch.depth:.3g}")
                is_contact = touch.contact
                if is_contact:
                    ccs = contacts_of_touch(problem, f, ph, touch)  # their frames (planner.check.contact)
                    line = len(ccs) == 2
                    parts = [(alpha, beta, gamma)]
                    if line:
                        parts = _line_parts(bad, f.name, ph, ends[k], alpha, beta, gamma)
                    for cc, (pa, pb, pg) in zip(ccs, parts, strict=False):
                        point = (float(cc.point[0]), float(cc.point[1]), float(cc.point[2]))
                        normal = (float(cc.normal[0]), float(cc.normal[1]), 0.0)
                        contacts.append(Contact(f.name, ph, point, normal, pa, (pb, pg), mu, cc.end))
                        contact_set.append(cc)
                        force_vec = pa * cc.normal + pb * cc.tangent + pg * E_Z
                        wrench += wrench_of(problem, cc.point, force_vec)
                        if line and pa < -ALPHA_EPS:
                            bad("alpha_range", f.name, ph, pa,
                                f"{f.name} phalanx {ph}, end {cc.end}: alpha = {pa} is negative")
                        excess = float(np.hypot(pb, pg)) - mu * max(pa, 0.0)
                        if excess > ALPHA_EPS:
                            cone_res = max(cone_res, excess)
                            where = f" end {cc.end}" if line else ""
                            bad("friction_cone", f.name, ph, excess,
                                f"{f.name} phalanx {ph}{where}: |(beta, gamma)| = {np.hypot(pb, pg):.6g} exceeds "
                                f"mu alpha = {mu * pa:.6g} (mu = {mu})")
                    if planar and abs(gamma) > ALPHA_EPS:
                        bad("tangential_force", f.name, ph, abs(gamma),
                            f"{f.name} phalanx {ph}: gamma = {gamma} on a planar {obj.shape} (it takes no "
                            "force along z)")
            if ends[k] is not None and not line:
                bad("line_ends", f.name, ph, 1.0,
                    f"{f.name} phalanx {ph} carries ends, but it is no line contact (only a phalanx flush with a "
                    "polygon's edge has two end forces)")
            if not is_contact and (abs(beta) > ALPHA_EPS or abs(gamma) > ALPHA_EPS):
                bad("tangential_force", f.name, ph, float(np.hypot(beta, gamma)),
                    f"{f.name} phalanx {ph} is no contact but carries tangential = [{beta}, {gamma}]")
            if is_contact or abs(alpha) <= tol:
                continue
            if not extended:
                bad("retracted_force", f.name, ph, alpha, f"{f.name} phalanx {ph} is retracted but alpha = {alpha}")
            elif not meets:
                bad("off_plane_force", f.name, ph, alpha,
                    f"{f.name} lies in z = {f.plane_z}, off the object, but phalanx {ph} has alpha = {alpha}")
            else:
                kind, amount = touch.miss
                if kind == "foot_outside":
                    bad(kind, f.name, ph, amount,
                        f"{f.name} phalanx {ph}: the tangent point lies {amount:.3g} beyond the segment")
                else:
                    bad(kind, f.name, ph, amount,
                        f"{f.name} phalanx {ph} has alpha = {alpha} but is {amount:.3g} from tangency")
        for i, j in self_intersections(f, fc.u, fc.v):
            bad("self_intersection", f.name, j, 0.0, f"{f.name}: phalanges {i} and {j} meet")

    # every pair of coplanar fingers at once (planner.geometry.chain.hand_crossings)
    pairs = [(a, b) for a in range(len(usable)) for b in range(a + 1, len(usable))
             if abs(usable[a][0].plane_z - usable[b][0].plane_z) <= tol]
    chains = [(f, xs[f.name], exts[f.name]) for f, _fc in usable]
    for (a, b), hits in zip(pairs, hand_crossings(chains, pairs), strict=True):
        fa, fb = usable[a][0], usable[b][0]
        for i, j in hits:
            bad("finger_crossing", fa.name, i, 0.0, f"{fa.name} phalanx {i} meets {fb.name} phalanx {j}")

    force_res = float(np.linalg.norm(wrench[:3]))
    moment_res = float(np.linalg.norm(wrench[3:]))
    limit = residual_limit(problem)
    bound = "1e-6 (1 + |load|)" if problem.has_load else "10 tol"
    with_load = " with the load" if problem.has_load else ""
    if not np.isfinite(force_res) or force_res > limit:
        bad("force_balance", None, None, force_res,
            f"|sum of forces{with_load}| = {force_res:.3g} > {bound} = {limit:.3g}")
    if not np.isfinite(moment_res) or moment_res > limit:
        bad("moment_balance", None, None, moment_res,
            f"|sum of moments{with_load}| = {moment_res:.3g} > {bound} = {limit:.3g}")
    if usable and not problem.has_load and max_alpha < 1 - ALPHA_EPS:
        bad("trivial", None, None, 1 - max_alpha,
            f"the largest alpha is {max_alpha:.6g}: a grasp has a force at full modulus 1")

    approach = None
    if grasp.approach is not None and usable and len(usable) == len(problem.hand.fingers):
        from .certificate import check_schedule

        approach = check_schedule(problem, grasp)
        if not approach["certified"]:
            bad("approach", approach.get("finger"), None, float(approach.get("stage") or 0), approach["reason"])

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
        cone_residual=cone_res,
        residual_limit=limit,
        contact_set=tuple(contact_set),
        approach=approach,
    )


class Verifier:
    """:func:`verify` memoised per candidate, for one problem, with the scores of its contacts.

    The facade makes one per request and hands it to the backend (``SolveOptions.verifier``): a
    backend that must know whether a proposal is valid asks it, and the facade's final check of
    the same candidate is a dictionary look-up, so every returned grasp is verified exactly
    once. Margin and quality are computed from the report's own contact list (memoised per
    control pattern: contacts depend on the controls only), not from a second contact search.
    """

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self._poses: dict[str, Problem] = {}
        self._reports: dict[tuple, Report] = {}
        self._margins: dict[tuple, float] = {}
        self._qualities: dict[tuple, dict[str, Any]] = {}
        self.runs = 0

    def __call__(self, cand: Any) -> Report:
        key = cand.key()
        rep = self._reports.get(key)
        if rep is None:
            self.runs += 1
            rep = verify(self.problem, cand.spec(self.problem))
            self._reports[key] = rep
        return rep

    def adopt(self, cand: Any, report: Report) -> None:
        """Take the report of a candidate verified by this code elsewhere (a backend's forked
        child), so that it is not verified twice."""
        self._reports.setdefault(cand.key(), report)

    def reports(self, cands: Any) -> list[Report]:
        """The memoised reports of these candidates (to hand them to :meth:`adopt`)."""
        return [self(c) for c in cands]

    def problem_of(self, cand: Any) -> Problem:
        """The problem at the candidate's pose (its ``pose``: the object placed; None: as given)."""
        key = cand.pose_key()
        if key is None:
            return self.problem
        if key not in self._poses:
            self._poses[key] = self.problem.at(dict(cand.pose))
        return self._poses[key]

    def contacts(self, cand: Any) -> tuple[Any, ...]:
        """The verifier's contacts of a candidate (planner.check.contact.ContactCandidate)."""
        return self(cand).contact_set

    def margin(self, cand: Any) -> float:
        """The grasp margin (planner.check.contact.grasp_margin) of a candidate's contacts, memoised."""
        from .contact import grasp_margin

        key = (cand.pattern(), cand.pose_key())
        if key not in self._margins:
            self._margins[key] = grasp_margin(self.problem_of(cand), self.contacts(cand))
        return self._margins[key]

    def quality(self, cand: Any) -> dict[str, Any]:
        """The quality (planner.check.quality) of a candidate's contacts, load margin included, memoised."""
        from .quality import quality

        key = (cand.pattern(), cand.pose_key())
        if key not in self._qualities:
            self._qualities[key] = quality(self.problem_of(cand), self.contacts(cand))
        return self._qualities[key]
