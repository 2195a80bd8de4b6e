"""What a review of the free angle's nearest-first search found (each answered wrong or not at
all before its fix), on the reviewer's constructed polygons among one-phalanx bars
(tests/free_angle_review.json). The reference values are those of the one-round search that
enumerated every candidate before deciding any (the review's oracle), equal within tol on the
641 instances where both found a grasp."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from test_free_pose import _check_grasps

from planner import plan

CASES = json.loads((Path(__file__).with_name("free_angle_review.json")).read_text())
TOL = 1e-6


@pytest.mark.parametrize("name", ["box_edge_a", "box_edge_b", "box_edge_c"])
def test_a_family_point_at_the_box_edge_passes_the_verifier(name):
    """A width angle's segment of centres clipped by the box with the tolerance put its point a
    rounding beyond the verifier's ``w + tol`` (the grasp rejected, the answer ``timeout``): the
    families' box now takes the band less the rounding margin, as their feet do."""
    res = plan(CASES[name], near_miss=False)
    assert res.status == "optimal" and not res.fallback, (res.message, res.fallback)
    _check_grasps(CASES[name], res)


@pytest.mark.parametrize(("name", "budget", "distance"), [("far_flush_angles", None, 0.2763994),
                                                          ("undecided_far_angle", None, 0.6888206),
                                                          ("budget_on_flush_angles", 200_000, 1.5161383)])
def test_far_flush_angles_do_not_cost_the_nearest(name, budget, distance):
    """Deciding every flush angle before the nearer widths and three-vertex poses spent the time
    (``timeout``), the budget, or left a far angle undecided (no proof): the search goes out in
    rings of pose distance, each decided before the next is built."""
    res = plan(CASES[name], near_miss=False, work_budget=budget)
    assert res.status == "optimal" and res.stats["proof"], (res.message, res.stats)
    assert res.grasps[0].to_dict()["pose_distance"] == pytest.approx(distance, abs=1e-6)
    _check_grasps(CASES[name], res)


def test_grasps_at_one_pose_count_once_in_the_nearest_bound():
    """``max_solutions`` 3: two grasps at one pose must not stand for two solutions in the bound
    that prunes farther candidates (the third solution, 0.2567 away, was lost)."""
    res = plan(CASES["three_solutions"], near_miss=False)
    assert res.status == "optimal"
    assert [round(g.to_dict()["pose_distance"], 4) for g in res.grasps] == [0.0392, 0.0837, 0.2567]
    _check_grasps(CASES["three_solutions"], res)


@pytest.mark.parametrize("name", ["ring_edge", "ring_edge_feasible"])
def test_a_pose_on_a_rings_edge_is_decided(name):
    """A three-vertex pose exactly at the first ring's distance: the ring's filter and the pose's
    bound, two computations of one distance, disagreed in the last bit and the pose was in no
    ring (``infeasible`` with a proof; the one-round search: optimal 0.43831887558358223)."""
    res = plan(CASES[name], near_miss=False)
    assert res.status == "optimal", (res.message, res.stats)
    assert res.grasps[0].to_dict()["pose_distance"] == pytest.approx(0.43831887558358223, abs=TOL)
    _check_grasps(CASES[name], res)


@pytest.mark.parametrize("name", ["sliver_angle", "sliver_centre"])
def test_a_family_only_in_the_boxs_rounding_sliver_is_no_proof_of_none(name):
    """A width family whose line of centres runs outside the box by between the band less its
    rounding margin and the band: the verifier accepts a grasp there (0.300000999 away), so the
    search, which picks its points inside the margin, must not claim ``infeasible``."""
    res = plan(CASES[name], near_miss=False)
    assert res.status != "infeasible" and not res.stats.get("proof"), (res.status, res.stats)
    assert res.stats["stopped_by"] in ("family", "angle")
