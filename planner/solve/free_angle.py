"""Free angle (docs/contract.md, free pose; docs/proofs.md, free angle): a polygon's or prism's
angle planned with its centre, ``|wrap(phi' - phi)| <= wa``.

**Candidate angles.** An edge flush with a phalanx has the phalanx's heading, so every (heading
of a segment of a reachable configuration near the region, polygon edge, side) gives one angle
(:meth:`planner.geometry.shapes.PolygonSection.flush_turns`); the given angle is one more. Each
one in the range is solved exactly by the fixed-angle free-centre search
(planner.solve.free_pose.solve_centre: its candidate poses decided by the exact fixed-pose
method) -- nearest turn first, and for ``nearest`` no angle whose turn alone (``R |turn|``) is
farther than a grasp found. The hand's configurations are enumerated once: they depend on the
region's box and the section's size and inner radius about its reference point, which a turn
does not change.

**What is proven.** Every grasp returned is exact at its angle (flush, or the given one) and is
verified by the facade at the problem (its ``pose`` check: the angle in range). Grasps with
vertex contacts only exist at angles no edge fixes, and this search does not subdivide the
angle range, so it proves nothing over it: ``nearest`` and the best-of objectives are
``feasible`` at best (``stopped_by: "angle"``), nothing found is ``timeout`` -- except when no
segment of any configuration comes within the object's reach of the box (then no pose of the
region, at any angle, has a contact: ``infeasible``). ``feasible`` is ``optimal`` once found.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from ..check.verify import Verifier
from ..model.methods import Objective
from ..model.pose import moved, pose_distance, reference_point, turn_allowed
from ..model.schema import POSE_WORK, FreeRegion, Problem
from ..model.status import Status
from .backends.base import BackendOutcome, SolveOptions
from .free_chains import Chains, hand_chains, region_of

#: turns this close are one candidate angle
TURN_EPS = 1e-12


def candidate_turns(problem: Problem, chains: list[Chains]) -> list[float]:
    """The turns from the given angle that the search solves: 0 and every flush turn of the
    chains' segments near the region within the free angle range (with ``tol`` slack), nearest
    first."""
    obj = problem.object
    heads = [ch.q[ch.near] - ch.p[ch.near] for ch in chains if ch.near is not None and ch.near.any()]
    turns = [0.0]
    if heads:
        d = np.concatenate(heads)
        ang = np.sort(np.angle(d))
        ang = ang[np.concatenate([[True], np.diff(ang) > TURN_EPS])]  # each heading once, unrounded
        flush = obj.section.flush_turns(np.exp(1j * ang))
        turns += [float(t) for t in flush if abs(t) > TURN_EPS and turn_allowed(obj, float(t), problem.tol)]
    return sorted(turns, key=lambda t: (abs(t), t))


def at_turn(problem: Problem, turn: float) -> Problem:
    """The problem with its object turned by ``turn`` about its reference point, the centre box
    kept (a zero box: the fixed pose)."""
    obj = problem.object
    placed = problem.at(moved(obj, reference_point(obj), angle=float(obj.angle) + turn))
    wx, wy = obj.free.half_widths
    if (wx, wy) == (0.0, 0.0):
        return placed
    return placed.model_copy(update={"object": placed.object.model_copy(update={"free": FreeRegion(center=(wx, wy))})})


def solve_free_angle(problem: Problem, backend: Any, options: SolveOptions,
                     centre_search: Callable[..., BackendOutcome]) -> BackendOutcome:
    """The free pose of a polygon or prism with a free angle (module docstring); each candidate
    angle's centre by ``centre_search`` (planner.solve.free_pose.solve_centre)."""
    t0 = time.monotonic()
    obj = problem.object
    stop, budget = options.stop, options.work_budget
    chains, work = hand_chains(problem, region_of(problem), stop, budget)
    complete = all(ch.complete for ch in chains)
    reaches = any(ch.near is not None and ch.near.any() for ch in chains)
    turns = candidate_turns(problem, chains)
    objective = options.objective
    sub_objective = Objective.FEASIBLE if objective == Objective.NEAREST else objective
    found: list = []
    best = float("inf")
    stopped_by = "" if complete else ("time_limit" if stop.expired() else "budget")
    solved = pruned = left = 0
    for k, turn in enumerate(turns):
        if objective == Objective.NEAREST and found and obj.size * abs(turn) > best + problem.tol:
            pruned = len(turns) - k  # their turn alone is farther than a grasp found
            break
        if stop.expired() or (budget is not None and work + POSE_WORK > budget):
            stopped_by = stopped_by or ("time_limit" if stop.expired() else "budget")
            left = len(turns) - k
            break
        sub = at_turn(problem, turn)
        if sub.free is None:  # the centre is fixed: the pose itself
            work += POSE_WORK
            out = backend.solve(sub, replace(options, objective=sub_objective, verifier=Verifier(sub)))
            placed_of = {id(c): moved(sub.object, reference_point(sub.object)) for c in out.candidates}
        else:
            out = centre_search(sub, backend, options, chains, work)
            work = int(out.stats.get("work", work))
            placed_of = {id(c): c.pose for c in out.candidates}
        solved += 1
        if out.status not in (Status.OPTIMAL, Status.INFEASIBLE) and out.stats.get("stopped_by") in (
                "budget", "time_limit"):
            stopped_by = stopped_by or out.stats["stopped_by"]
        for c in out.candidates:
            placed = placed_of[id(c)]
            d = pose_distance(obj, problem.at(placed).object)
            found.append(replace(c, pose=placed, pose_distance=d))
            best = min(best, d)
        if objective == Objective.FEASIBLE and len(found) >= options.max_solutions:
            break
    stats: dict[str, Any] = {"prefixes": sum(len(c) for c in chains), "candidate_angles": len(turns),
                             "angles_solved": solved, "angles_pruned": pruned, "angles_left": left, "work": work,
                             "wall_time": time.monotonic() - t0}
    message = (f"{len(turns)} candidate angle(s) (the given one and those edges flush with phalanges fix), "
               f"{solved} solved")
    if found:
        found.sort(key=lambda c: c.pose_distance)
        if objective == Objective.FEASIBLE:
            stats["stopped_by"] = ""
            return BackendOutcome(Status.OPTIMAL, found, "free-pose", message, stats)
        stats["stopped_by"] = stopped_by or "angle"
        return BackendOutcome(Status.FEASIBLE, found, "free-pose",
                              message + "; angles that no edge fixes are not searched: not a proof", stats)
    if complete and not reaches:
        stats["stopped_by"] = ""
        return BackendOutcome(Status.INFEASIBLE, [], "free-pose", "no configuration's phalanx comes within the "
                              "object's reach of the region's box, at any angle: " + message, stats)
    stats["stopped_by"] = stopped_by or "angle"
    return BackendOutcome(Status.TIMEOUT, [], "free-pose",
                          message + "; angles that no edge fixes are not searched: not a proof", stats)
