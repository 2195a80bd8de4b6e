"""Where the program of method ``continuous`` starts: the binary grasps of the problem's
binary twin, near grasps at looser tolerances, and the catalog's circles nearest the object.

A :class:`Start` holds the controls of every finger and the contacts (finger, phalanx, side) a
program keeps; :func:`start_batches` yields them batch by batch, nearest first (the module
docstring of :mod:`planner.solve.backends.continuous` says why a binary grasp is a start).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any

import numpy as np

from ....check.result import Candidate
from ....geometry.kinematics import junctions, phalanx_directions, phalanx_lengths
from ....model.controls import with_controls
from ....model.methods import Objective
from ....model.schema import Problem, parse_problem
from ....model.status import Status
from ...catalog import TOL as CATALOG_TOL
from ..base import BackendUnavailable, SolveOptions
from .support import Support

#: binary grasps of the twin problem used as starts
BINARY_STARTS = 3
#: tolerances (absolute) of the near grasps, tried in order when the binary twin grasps nothing
NEAR_TOLERANCES = (1e-4, 1e-3, 1e-2)
#: the share of the remaining time the binary plans of the starts may take
START_SHARE = 0.5
#: max_quality: every start is also tried with one more contact, each of this many phalanges
#: nearest to touching (Start.widened)
WIDEN = 2
#: the catalog that gives starts when nothing nearer does: of the finger's first phalanges, up to
#: this many (0.45 s at K = 6, 1.3 s at K = 8 on this machine), cached per finger
CATALOG_K = 6
#: starts taken from the catalog: its circles nearest the object (centre distance + radius difference)
CATALOG_STARTS = 6


@dataclass(frozen=True)
class Start:
    """A start of the program: the controls of every finger and the contacts (finger, phalanx
    0-based, side) of a binary grasp of the problem or of a near grasp."""

    controls: dict[str, tuple[tuple[float, ...], tuple[float, ...]]]
    contacts: tuple[tuple[str, int, float], ...]
    alphas: dict[tuple[str, int], float]
    tolerance: float
    candidate: Candidate | None  # the binary grasp itself, when it is one of the problem
    epsilon_l1: float | None
    #: "binary" (a binary grasp of the problem), "near" (within a looser tolerance), "catalog"
    source: str = "binary"

    def widened(self, problem: Problem, count: int) -> list[Start]:
        """The start with one more contact: each of the ``count`` phalanges of continuous fingers
        nearest to touching (the distance of their line from ``r``, plus how far the foot is off
        the segment), on the side the centre lies; a fourth contact is how a three-contact
        grasp's epsilon_l1 rises."""
        sec = problem.object.section
        c = sec.center
        sup = None if sec.round else Support(sec)
        taken = {(n, k) for n, k, _s in self.contacts}
        near = []
        for f in problem.hand.fingers:
            if f.controls != "continuous" or not problem.interacting(f):
                continue
            u, v = self.controls[f.name]
            x = junctions(f, u, v)
            d = phalanx_directions(f, v)
            lengths = phalanx_lengths(f)
            for k in range(f.phalanges):
                if (f.name, k) in taken:
                    continue
                w = c - x[k]
                cr = d[k].real * w.imag - d[k].imag * w.real
                side = 1.0 if cr >= 0 else -1.0
                if sup is None:
                    t = d[k].real * w.real + d[k].imag * w.imag
                    off = abs(abs(cr) - float(sec.radius)) + max(0.0, -t) + max(0.0, t - lengths[k])
                else:  # the line's gap to the object, and how far its support point's foot is off
                    n = side * 1j * d[k]
                    gap = abs(sup.low(n) - (n.conjugate() * x[k]).real)
                    q = sup.point(n) if sup.kind == "ellipse" else sup.v[sup.support_set(n, 0.0)[0]]
                    t = float(((q - x[k]) * np.conjugate(d[k])).real)
                    off = gap + max(0.0, -t) + max(0.0, t - lengths[k] * float(u[k]))
                near.append((off, f.name, k, side))
        near.sort()
        return [replace(self, contacts=self.contacts + ((n, k, side),))
                for _off, n, k, side in near[:count]]

    def describe(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "tolerance": self.tolerance,
            "fingers": [{"name": n, "u": [int(x) for x in u], "v": [int(x) for x in v]}
                        for n, (u, v) in self.controls.items()],
            "epsilon_l1": self.epsilon_l1,
        }


def binary_twin(problem: Problem, tolerance: float | None = None) -> dict[str, Any]:
    """The problem with every finger binary (and another tolerance): what the starts come from."""
    data = with_controls(problem.model_dump(mode="json"), "binary")
    data["options"]["solver"] = None
    if tolerance is not None:
        data["options"]["tolerance"] = tolerance
    return data


def start_batches(problem: Problem, options: SolveOptions, stats: dict[str, Any]):
    """Batches of starts: the binary twin's grasps, then near grasps at looser tolerances."""
    plan = options.subplan
    if plan is None:
        raise BackendUnavailable("method continuous plans its binary twin through the facade: pass "
                                 "SolveOptions.subplan (planner.plan)")
    tols = [None] + [t for t in NEAR_TOLERANCES if t > problem.tol and _thicker(problem, t)]
    for i, tol in enumerate(tols):
        if i > 0 and not problem.continuous:
            return  # binary fingers cannot move: a near grasp of theirs is no grasp
        remaining = options.remaining()
        if remaining <= 0.02:
            return
        twin = binary_twin(problem, tol)
        res = plan(twin, cancel=options.stop.cancel, objective=options.objective, max_solutions=BINARY_STARTS,
                   time_limit=max(0.02, remaining * START_SHARE))
        if not res.grasps and res.status == Status.TIMEOUT and options.objective != Objective.FEASIBLE:
            # the objective's proof ran out of time with nothing: any grasps are starts
            res = plan(twin, cancel=options.stop.cancel, objective=Objective.FEASIBLE,
                       max_solutions=BINARY_STARTS, time_limit=max(0.02, options.remaining() * START_SHARE))
        twin_problem = parse_problem(twin)
        batch = []
        for g in res.grasps:
            cand = g.candidate
            controls = {n: (tuple(u), tuple(v)) for n, (u, v, _a) in cand.fingers.items()}
            sides = []
            alphas = {}
            for c in g.report.contact_set:  # a line contact's two ends: one contact phalanx
                k = c.phalanx - 1
                f = problem.hand.finger(c.finger)
                sides.append((c.finger, k, _side(twin_problem, f, controls[c.finger], k)))
                alphas[(c.finger, k)] = float(cand.fingers[c.finger][2][k])
            exact = tol is None
            batch.append(Start(controls, tuple(dict.fromkeys(sides)), alphas, tol or problem.tol,
                               cand if exact else None,
                               float(g.quality["epsilon_l1"]) if exact else None, "binary" if exact else "near"))
        if i == 0:
            stats["binary_starts"] = len(batch)
            stats["binary_status"] = str(res.status)
        elif batch:
            stats["near_tolerance"] = tol
        if batch:
            yield batch
    batch = catalog_starts(problem, options)
    stats["catalog_starts"] = len(batch)
    if batch:
        yield batch

def catalog_starts(problem: Problem, options: SolveOptions) -> list[Start]:
    """Starts from the catalog's circles nearest the object (one continuous finger and a
    circle): the graspable circles of the finger's first :data:`CATALOG_K` phalanges."""
    fingers = [f for f in problem.hand.fingers if problem.interacting(f)]
    if (len(fingers) != 1 or problem.object.extruded or not problem.object.section.round
            or options.remaining() <= 0.05):
        return []
    f = fingers[0]
    rows = _catalog_of(f.model_copy(update={"phalanges": min(f.phalanges, CATALOG_K), "controls": "binary"}
                                     ).model_dump_json())
    if not rows:
        return []
    c, r = problem.object.section.center, float(problem.object.section.radius)
    far = [abs(complex(row["center_x"], row["center_y"]) - c) + abs(row["radius"] - r) for row in rows]
    out = []
    for i in np.argsort(far, kind="stable")[:CATALOG_STARTS]:
        row = rows[int(i)]
        u = tuple(int(ch) for ch in row["u"].ljust(f.phalanges, "0"))
        v = tuple(int(ch) for ch in row["v"].ljust(f.phalanges, "0"))
        controls = {g.name: (u, v) if g.name == f.name else ((0,) * g.phalanges, (0,) * g.phalanges)
                    for g in problem.hand.fingers}
        row_problem = problem.model_copy(update={"object": problem.object.model_copy(
            update={"center": (row["center_x"], row["center_y"]), "radius": row["radius"]})})
        contacts = tuple((f.name, int(k) - 1, _side(row_problem, f, (u, v), int(k) - 1)) for k in row["contacts"])
        alphas = {(f.name, int(k) - 1): float(row["alpha"][int(k) - 1]) for k in row["contacts"]}
        out.append(Start(controls, contacts, alphas, CATALOG_TOL, None, None, "catalog"))
    return out


def _side(problem: Problem, finger: Any, controls: tuple, k: int) -> float:
    """The side of phalanx ``k``'s line the centre lies on: sign of ``cross(d_k, C - x_{k-1})``."""
    x = junctions(finger, *controls)
    d = x[k + 1] - x[k]
    w = problem.object.section.center - x[k]
    cr = d.real * w.imag - d.imag * w.real
    return 1.0 if cr >= 0 else -1.0


@lru_cache(maxsize=32)
def _catalog_of(finger_json: str) -> list[dict[str, Any]]:
    from ....model.schema import Finger
    from ...catalog import catalog

    finger = Finger.model_validate_json(finger_json)
    return catalog(finger, finger.phalanges)


def _thicker(problem: Problem, tol: float) -> bool:
    sec = problem.object.section
    return (float(sec.radius) if sec.round else 0.5 * float(sec.width)) > 2 * tol
