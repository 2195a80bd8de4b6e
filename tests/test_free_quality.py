"""max_quality over a free centre (planner.solve.free_quality, docs/proofs.md, free pose): the
answer equals the best of every candidate pose decided one by one at a fixed pose, its bound
holds at every pose, and every returned grasp passes the verifier at its object."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import plan, verify
from planner.check.verify import Verifier
from planner.instances import soft_ring_hand
from planner.model.methods import make_backend
from planner.model.pose import moved
from planner.model.schema import parse_problem
from planner.model.status import Status
from planner.solve.backends.base import SolveOptions
from planner.solve.free_chains import hand_chains, region_of
from planner.solve.free_pose import _Search
from planner.solve.free_quality import QualityBound


class _Never:
    def expired(self) -> bool:
        return False


#: a triangle that the two-finger ring hand ``soft_ring_hand(2, 6, seed=18)`` grasps (bench.free_pose's)
TRIANGLE = [[0.18929403291143324, 0.31499844301857305], [-0.3674436702623458, 0.006434219776822395],
            [0.17814963735091255, -0.32143266279539534]]


def _instance(shape: str, friction: float, half_width: float) -> dict:
    data = soft_ring_hand(2, 6, seed=18)
    if shape == "triangle":
        data["object"] = {"shape": "polygon", "vertices": TRIANGLE, "offset": [-0.0347, 0.0991]}
    else:
        data["object"]["center"] = [-0.03, 0.09]
    data["object"]["free"] = {"center": half_width}
    data["options"] = {**data["options"], "friction": friction, "objective": "max_quality", "time_limit": 60,
                       "near_miss": False}
    return data


def _every_pose(problem):
    """The search's candidate poses (every pair pose and family point), without the deduplication."""
    region = region_of(problem)
    chains, _work = hand_chains(problem, region, _Never(), None)
    search = _Search(problem, region, chains)
    target = problem.object.center_c
    return region, chains, search.pair_poses(target, _Never()) + search.family_poses(target, problem.has_load,
                                                                                     _Never())


def _best_at(problem, centre: complex) -> tuple[float | None, list]:
    """The fixed-pose method's max_quality answer at one pose: (its best epsilon_l1, contacts)."""
    sub = problem.at(moved(problem.object, centre))
    verifier = Verifier(sub)
    out = make_backend("master", None).solve(sub, SolveOptions(objective="max_quality", verifier=verifier,
                                                               time_limit_s=60))
    assert out.status in (Status.OPTIMAL, Status.INFEASIBLE)
    best = max((verifier.quality(c)["epsilon_l1"] for c in out.candidates), default=None)
    return best, [verifier.contacts(c) for c in out.candidates]


CASES = [("triangle", 0.5, 0.1), ("triangle", 0.0, 0.1), ("circle", 0.5, 0.04), ("circle", 0.5, 0.1),
         ("circle", 0.0, 0.1)]


@pytest.mark.parametrize("shape,friction,half_width", CASES)
def test_free_max_quality_is_the_best_candidate_pose(shape, friction, half_width):
    data = _instance(shape, friction, half_width)
    problem = parse_problem(data)
    region, chains, poses = _every_pose(problem)
    assert poses
    bound = QualityBound(problem, region, chains)
    centres = np.array([p.center for p in poses])
    ext = np.array([2.0 * (abs(region.hi - region.lo) + region.reach) if p.direction is not None else 0.0
                    for p in poses])
    bounds = bound.bounds(centres, ext if ext.any() else None)
    best = -math.inf
    for p, b in zip(poses, bounds, strict=True):
        got, contacts = _best_at(problem, p.center)
        if got is not None:
            assert got <= b + 1e-9  # the bound holds at every pose
            if p.direction is None:  # and the tighter one, of one clear path per finger, at a point pose
                assert got <= bound.refined(p.center) + 1e-9
            best = max(best, got)
    res = plan(data)
    if best == -math.inf:
        assert res.status == Status.INFEASIBLE
        return
    assert res.status == Status.OPTIMAL, res.message
    top = res.grasps[0].quality["epsilon_l1"]
    assert top >= best - 1e-6
    assert top <= best + 1e-6
    for g in res.grasps:
        gd = g.to_dict()
        assert gd["object"] is not None
        assert verify(data, gd).valid  # the grasp at its object, which lies in the region


@pytest.mark.parametrize("knob,value", [("BOUND_SHARE", 0.0), ("INDEX_SECONDS_PER_ROW", 1e9)])
def test_unbounded_poses_are_decided_and_the_answer_stands(monkeypatch, knob, value):
    """With no time to bound (the bounds' share 0, or no time for their index), every pose is
    decided: the same answer."""
    import planner.solve.free_pose as free_pose

    data = _instance("circle", 0.5, 0.1)
    want = plan(data)
    monkeypatch.setattr(free_pose, knob, value)
    got = plan(data)
    assert got.status == want.status == Status.OPTIMAL
    assert got.stats["poses_bounded_out"] == 0
    assert abs(got.grasps[0].quality["epsilon_l1"] - want.grasps[0].quality["epsilon_l1"]) <= 1e-9


def test_max_solutions_floor_is_the_kth_best():
    """max_solutions 2: the two best over the region, by the one-by-one construction."""
    data = _instance("circle", 0.5, 0.1)
    data["options"]["max_solutions"] = 2
    problem = parse_problem(data)
    _region, _chains, poses = _every_pose(problem)
    scores = []
    for p in poses:
        sub = problem.at(moved(problem.object, p.center))
        verifier = Verifier(sub)
        out = make_backend("master", None).solve(sub, SolveOptions(objective="max_quality", max_solutions=2,
                                                                   verifier=verifier, time_limit_s=60))
        assert out.status in (Status.OPTIMAL, Status.INFEASIBLE)
        scores += [verifier.quality(c)["epsilon_l1"] for c in out.candidates]
    scores.sort(reverse=True)
    res = plan(data)
    assert res.status == Status.OPTIMAL
    got = [g.quality["epsilon_l1"] for g in res.grasps]
    assert len(got) == min(2, len(scores))
    for a, b in zip(got, scores, strict=False):
        assert abs(a - b) <= 1e-6


def test_score_ceiling_stops_a_fixed_pose_search_at_its_bound():
    """A fixed-pose search given the best score as its ceiling stops there, proven; a ceiling
    above every grasp changes nothing."""
    data = _instance("circle", 0.5, 0.1)
    res = plan(data)
    fixed = {**data, "object": res.grasps[0].to_dict()["object"]}
    problem = parse_problem(fixed)
    backend = make_backend("master", None)

    def solve(ceiling):
        verifier = Verifier(problem)
        out = backend.solve(problem, SolveOptions(objective="max_quality", verifier=verifier, time_limit_s=60,
                                                  score_ceiling=ceiling))
        return out.status, max(verifier.quality(c)["epsilon_l1"] for c in out.candidates)

    status, best = solve(None)
    assert status == Status.OPTIMAL
    assert solve(best) == (Status.OPTIMAL, best)
    assert solve(best + 1.0) == (Status.OPTIMAL, best)


@pytest.mark.parametrize("shape,friction", [("triangle", 0.5), ("circle", 0.0)])
def test_free_min_phalanges_is_the_fewest_over_every_candidate_pose(shape, friction):
    """min_phalanges over a free centre: every candidate pose is decided on its own (poses within
    tol of each other can differ in their contacts, so none is merged into a nearer one), and the
    answer's count equals the fewest of every pose decided one by one at a fixed pose."""
    data = _instance(shape, friction, 0.1)
    data["options"]["objective"] = "min_phalanges"
    problem = parse_problem(data)
    _region, _chains, poses = _every_pose(problem)
    fewest = math.inf
    for p in poses:
        sub = problem.at(moved(problem.object, p.center))
        out = make_backend("master", None).solve(sub, SolveOptions(objective="min_phalanges", verifier=Verifier(sub),
                                                                   time_limit_s=60))
        assert out.status in (Status.OPTIMAL, Status.INFEASIBLE)
        for c in out.candidates:
            fewest = min(fewest, sum(int(x > 0) for u, _v, _a in c.fingers.values() for x in u))
    res = plan(data)
    if fewest == math.inf:
        assert res.status == Status.INFEASIBLE
        return
    assert res.status == Status.OPTIMAL, res.message
    assert res.grasps[0].to_dict()["extended_phalanges"] == fewest
    assert verify(data, res.grasps[0].to_dict()).valid
