"""Regressions from a correctness review: each was a wrong answer before its fix."""

from __future__ import annotations

import copy

import pytest

import problems
from planner import plan, verify
from planner.model.schema import Problem


def test_deepening_never_reports_a_cut_down_hand_as_infeasible():
    # the first 6 phalanges are tiny: the 6-phalanx sub-hand has no grasp, the 10-phalanx hand has
    data = copy.deepcopy(problems.load("primary_2pi3_rho2"))
    f = data["hand"]["fingers"][0]
    f["phalanges"] = 10
    f["lengths"] = [1e-3] * 6 + [0.5, 0.25, 0.125, 0.0625]
    for limit in (0.05, 0.3):
        for method in ("milp", "auto"):
            res = plan(data, method=method, time_limit=limit)
            assert res.status != "infeasible", (method, limit, res.message)
    full = plan(data, method="milp", time_limit=60)
    assert full.status == "optimal" and full.grasps[0].report.valid


NEAR = {
    "name": "near-balanced",
    "hand": {"fingers": [{"name": "index", "rho": 2.0, "omega": 1.5708, "phalanges": 4}]},
    "object": {"shape": "circle", "center": [-0.12500084484054688, -0.3649999999968967],
               "radius": 0.12499950411984088},
}
NEAR_GRASP = {"fingers": [{"name": "index", "u": [1, 1, 1, 1], "v": [1, 1, 1, 0], "alpha": [1, 0, 0, 1]}]}


def test_near_balanced_grasp_accepted_by_the_verifier_is_found():
    # omega = pi/2 typed as 1.5708: the two contact normals miss being opposite by ~7e-6 rad,
    # within the verifier's 10 tol residual; neither exact backend may call it infeasible
    rep = verify(NEAR, NEAR_GRASP)
    assert rep.valid and 0 < rep.force_residual <= 1e-5
    for method in ("milp", "enumeration", "auto"):
        res = plan(NEAR, method=method, time_limit=30)
        assert res.status == "optimal", (method, res.status, res.message)
        assert all(g.report.valid for g in res.grasps)


def test_radius_must_exceed_the_tolerance():
    data = copy.deepcopy(NEAR)
    data["object"]["radius"] = 1e-7
    with pytest.raises(ValueError, match="object.radius must be larger than options.tolerance"):
        Problem.model_validate(data)


def test_verifier_rejects_non_finite_residuals():
    # a contact whose foot is the centre has no normal; with r > tol it can never be a contact
    data = {"hand": {"fingers": [{"name": "f", "rho": 2.0, "omega": 2.0, "phalanges": 1}]},
            "object": {"shape": "circle", "center": [0.25, 0.0], "radius": 2e-9},
            "options": {"tolerance": 1e-9}}
    rep = verify(data, {"fingers": [{"name": "f", "u": [1], "v": [0], "alpha": [1.0]}]})
    assert not rep.valid


def test_the_bench_family_is_made_of_valid_problems():
    """A circle tangent to three nearly parallel phalanx lines has its centre beyond the schema's
    +-1e9 (K = 10, seed 0: 1.5e13), and ``python -m bench`` stopped there with a ValidationError."""
    from planner.instances import single_finger
    from planner.model.schema import Problem

    for k in (3, 4, 6, 8, 10, 12, 16, 20, 32):
        for data in single_finger(k):
            Problem.model_validate(data)
