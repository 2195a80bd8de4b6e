"""The region's membership and the nearest order as the contract states them (docs/contract.md,
free pose), on the cases a review of random instances found wrong:

* a graspable pose inside the region's `tol` band (outside its box, within `tol`) counts: the
  finger's prefixes were cut against the box without the band, and the answer was a false
  `infeasible`;
* among distances equal within `tol` the smaller radius change comes first: the facade sorted
  by distance alone;
* a free radius's line picked at the box's end stays inside the verifier's band after rounding
  (the nearest radius of an infeasible circle lost its grasp to a `pose` violation)."""

from __future__ import annotations

import copy
import math
import random

import pytest

from planner import plan, verify
from planner.model.schema import parse_problem
from planner.solve.catalog import catalog


def _finger_with_circles(rng: random.Random) -> tuple[dict, list[dict]]:
    while True:
        finger = {"name": "f", "rho": rng.uniform(1.3, 3.0), "omega": rng.uniform(math.pi / 4, 3 * math.pi / 4),
                  "phalanges": 4}
        circles = [r for r in catalog(finger, 4) if r["kind"] == "circle"]
        if circles:
            return finger, circles


@pytest.mark.parametrize("seed", range(4))
def test_a_pose_in_the_regions_tol_band_is_found(seed):
    """A catalog circle's centre placed 0.9 tol outside the box in x and in y (inside the band
    the verifier accepts): the nearest pose is at most that far, and its grasp verifies."""
    rng = random.Random(seed)
    finger, circles = _finger_with_circles(rng)
    row = rng.choice(circles)
    centre = complex(row["center_x"], row["center_y"])
    w = 1e-4
    problem = {"name": "band", "hand": {"fingers": [finger]},
               "object": {"shape": "circle", "center": [0.0, 0.0], "radius": row["radius"], "free": {"center": w}},
               "options": {"objective": "nearest"}}
    tol = parse_problem(problem).tol
    sx, sy = rng.choice((-1, 1)), rng.choice((-1, 1))
    target = centre - (w + 0.9 * tol) * complex(sx, sy)
    problem["object"]["center"] = [target.real, target.imag]
    res = plan(problem)
    assert res.status == "optimal", res.message
    assert res.grasps[0].candidate.pose_distance <= abs(centre - target) + 1e-9
    for g in res.grasps:
        assert verify(problem, g.to_dict()).valid


def test_the_reviews_pose_in_the_band_is_found():
    """The review's case: the finger's catalog circle at C lies 0.9e-6 outside the box in x and
    in y; its prefixes were cut against the box without the band (a false `infeasible`)."""
    finger = {"name": "f", "rho": 2.2676465871977607, "omega": 2.045593174596314, "phalanges": 4}
    r = 0.05934754855420426
    row = next(x for x in catalog(finger, 4) if x["kind"] == "circle" and abs(x["radius"] - r) <= 1e-12)
    centre = complex(row["center_x"], row["center_y"])
    target = complex(-0.2100324617111146, -0.27869741252367064)
    assert 0 < abs((centre - target).real) - 1e-4 < 1e-6 and 0 < abs((centre - target).imag) - 1e-4 < 1e-6
    problem = {"name": "band", "hand": {"fingers": [finger]},
               "object": {"shape": "circle", "center": [target.real, target.imag], "radius": r,
                          "free": {"center": 1e-4}}, "options": {"objective": "nearest"}}
    res = plan(problem)
    assert res.status == "optimal", res.message
    assert res.grasps[0].candidate.pose_distance <= abs(centre - target) + 1e-9
    assert verify(problem, res.grasps[0].to_dict()).valid


def test_among_distances_equal_within_tol_the_smaller_radius_change_comes_first():
    """Two graspable (centre, radius) whose distances differ by 2e-7 (less than tol): the one
    with the smaller radius change is the answer, and comes first among all of them."""
    problem = {"name": "tie", "hand": {"fingers": [{"name": "f", "rho": 2.183638918861941, "omega": 1.0604789657155405,
                                                    "phalanges": 7}]},
               "object": {"shape": "circle", "center": [0.11526404841829264, -0.5409120618662451],
                          "radius": 0.018125975912636785,
                          "free": {"center": 0.0006755927552418792, "radius": 0.0004315762247546519}},
               "options": {"objective": "nearest", "max_solutions": 3}}
    tol = parse_problem(problem).tol
    r0 = problem["object"]["radius"]
    every = plan(problem)
    assert every.status == "optimal"
    keys = [(g.candidate.pose_distance, abs(g.candidate.pose["radius"] - r0)) for g in every.grasps]
    least = min(k[0] for k in keys)
    tied = [k for k in keys if k[0] <= least + tol]
    assert len({round(k[1], 12) for k in tied}) > 1, keys  # a real tie: radius changes that differ
    assert keys[0][1] == min(k[1] for k in tied), keys
    one = copy.deepcopy(problem)
    one["options"]["max_solutions"] = 1
    res = plan(one)
    assert res.status == "optimal"
    assert abs(res.grasps[0].candidate.pose["radius"] - r0) == pytest.approx(keys[0][1], abs=1e-12)
    assert verify(one, res.grasps[0].to_dict()).valid


def test_the_nearest_radius_of_an_infeasible_circle_keeps_its_grasp_inside_the_band():
    """Two frictional fingers, a circle infeasible over a tiny box of centres: its nearest
    radius is found (no grasp lost to a `pose` violation at the box's end) and verifies in the
    nearest radius's own region."""
    problem = {"name": "nr", "hand": {"fingers": [
        {"name": "a", "rho": 2.572831997435938, "omega": 1.373253067297063, "phalanges": 4, "curl": "cw",
         "heading": 1.4735695347042173},
        {"name": "b", "rho": 2.572831997435938, "omega": 0.9201908816214976, "phalanges": 4, "curl": "ccw",
         "heading": 1.5471220960817185, "base": [0.7709950715417314, 0.0, 0.0]}]},
        "object": {"shape": "circle", "center": [0.23842232562628018, 0.5472909632400405],
                   "radius": 0.18410889439853412, "free": {"center": 0.00012217599658013095}},
        "options": {"friction": 0.7364855845622469, "objective": "nearest"}}
    res = plan(problem)
    assert res.status == "infeasible", res.message
    nr = res.to_dict()["nearest_radius"]
    assert nr["radius"] is not None, nr
    region = copy.deepcopy(problem)
    region["object"]["free"] = {"center": 0.00012217599658013095, "radius": 0.05 * problem["object"]["radius"]}
    assert verify(region, nr["grasp"]).valid


def _ring(seed: int, objective: str, solutions: int) -> dict:
    from planner.instances import soft_ring_hand

    d = soft_ring_hand(2, 5, seed=seed)
    d["options"].update(friction=0.3, objective=objective, near_miss=False, max_solutions=solutions)
    d["object"]["free"] = {"center": 0.1}
    return d


def test_nearest_counts_every_contact_set_at_the_nearest_pose():
    """max_solutions counts contact sets: the nearest pose holds three, so nearest with three
    asked returns three there (each pose was asked for one), as many as the fixed problem at
    that pose lists."""
    problem = _ring(0, "nearest", 3)
    res = plan(problem)
    assert res.status == "optimal", res.message
    dists = {round(g.candidate.pose_distance, 12) for g in res.grasps}
    assert len(res.grasps) == 3 and len(dists) == 1, [(g.candidate.pose_distance, g.phalanges) for g in res.grasps]
    fixed = copy.deepcopy(problem)
    del fixed["object"]["free"]
    fixed["object"]["center"] = res.grasps[0].candidate.pose["center"]
    fixed["options"]["objective"] = "feasible"
    assert len(plan(fixed).grasps) == 3
    for g in res.grasps:
        assert verify(problem, g.to_dict()).valid


def test_equal_scores_are_ordered_by_pose_distance():
    """Three max_quality answers whose epsilons agree to 1e-16: the nearer first (the contract:
    by the objective, then by pose distance), not by float noise."""
    res = plan(_ring(3, "max_quality", 3))
    assert res.status == "optimal" and len(res.grasps) == 3
    eps = [g.quality["epsilon_l1"] for g in res.grasps]
    assert max(eps) - min(eps) < 1e-12, eps
    dists = [g.candidate.pose_distance for g in res.grasps]
    assert dists == sorted(dists), dists
