"""Continuous fingers (docs/contract.md, continuous controls; docs/conventions.md, "Continuous controls"):
real ``u, v`` in [0, 1] everywhere a finger goes: kinematics, the verifier (contacts, self-intersection for
real angles), drawing, the API's requests; every binary-only method refuses them by name."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest
from fastapi.testclient import TestClient
from pydantic import ValidationError

import problems
from api.web.app import create_app
from planner.check.verify import verify
from planner.draw.render import render_problem
from planner.geometry.kinematics import junctions
from planner.instances import single_finger
from planner.model.controls import with_controls
from planner.model.schema import Finger, Problem
from planner.solve.plan import plan


def pinch(u: float, controls: str = "continuous") -> tuple[dict, dict]:
    """Two opposed one-phalanx fingers (length 1.25) along y = +-0.2 around the circle of radius
    0.2 at the origin: extended by ``u`` they reach x = -1 + 1.25 u; past x = 0 each touches."""
    fingers = [{"name": "a", "rho": 2.0, "omega": 1.0, "phalanges": 1, "scale": 2.5, "base": [-1.0, 0.2, 0.0],
                "heading": 0.0, "controls": controls},
               {"name": "b", "rho": 2.0, "omega": 1.0, "phalanges": 1, "scale": 2.5, "base": [1.0, -0.2, 0.0],
                "heading": math.pi, "controls": controls}]
    problem = {"name": "pinch", "hand": {"fingers": fingers},
               "object": {"shape": "circle", "center": [0.0, 0.0], "radius": 0.2},
               "options": {"tolerance": 1e-6, "time_limit": 5}}
    grasp = {"fingers": [{"name": n, "u": [u], "v": [0], "alpha": [1.0]} for n in ("a", "b")]}
    return problem, grasp


def test_a_hand_checked_continuous_grasp():
    problem, grasp = pinch(0.9)
    rep = verify(problem, grasp)
    assert rep.valid, str(rep)
    assert sorted(c.phalanx for c in rep.contacts) == [1, 1]
    assert rep.junctions["a"][1][:2] == pytest.approx([-1 + 1.25 * 0.9, 0.2])
    short = verify(*pinch(0.7))  # the tip stops at x = -0.125: the tangent point lies beyond it
    assert not short.valid and "foot_outside" in short.kinds()


def test_a_joint_at_half_its_angle():
    f = Finger.model_validate({"name": "f", "rho": 2.0, "omega": math.pi / 2, "phalanges": 2,
                               "controls": "continuous"})
    x = junctions(f, [1.0, 0.6], [0.0, 0.5])
    assert x[1] == pytest.approx(0.5)
    assert x[2] == pytest.approx(0.5 + 0.6 * 0.25 * cmath.exp(-1j * math.pi / 4))


def test_binary_controls_verify_identically_on_a_continuous_finger():
    """Every bundled problem's planned grasp, its fingers made continuous: the same verdict,
    contacts and residuals."""
    checked = 0
    for name in ("primary_2pi3_rho2", "pinch_friction", "cylinder_five_fingers", "hexagon_five_fingers"):
        data = problems.load(name)
        res = plan(data).to_dict()
        for g in res["grasps"]:
            spec = {"fingers": [{k: f[k] for k in ("name", "u", "v", "alpha")} for f in g["fingers"]]}
            cont = {**data, "hand": {"fingers": [{**f, "controls": "continuous"} for f in data["hand"]["fingers"]]}}
            a, b = verify(data, spec), verify(cont, spec)
            assert a.valid == b.valid and a.kinds() == b.kinds()
            assert [c.to_dict() for c in a.contacts] == [c.to_dict() for c in b.contacts]
            assert (a.force_residual, a.moment_residual) == (b.force_residual, b.moment_residual)
            checked += 1
    assert checked >= 3


def fold(v3: float) -> set[str]:
    """Phalanges 1 and 3 extended (2 retracted: they are consecutive segments), joints 2 and 3
    turning by omega and v3 omega (omega = 2pi/3): a turn of (1 + v3) omega between them."""
    data = {"name": "fold", "hand": {"fingers": [{"name": "f", "rho": 1.2, "omega": 2 * math.pi / 3, "phalanges": 3,
                                                  "controls": "continuous"}]},
            "object": {"shape": "circle", "center": [5.0, 5.0], "radius": 0.5}, "options": {"time_limit": 5}}
    grasp = {"fingers": [{"name": "f", "u": [1.0, 0.0, 1.0], "v": [0.0, 1.0, v3], "alpha": [0.0, 0.0, 0.0]}]}
    return verify(data, grasp).kinds()


def test_self_intersection_for_real_angles_is_the_fold_back_at_pi_only():
    assert "self_intersection" in fold(0.5)  # a turn of exactly pi: phalanx 3 lies back on phalanx 1
    assert "self_intersection" not in fold(0.49)
    assert "self_intersection" not in fold(0.0)


def test_a_phalanx_shorter_than_the_meet_distance_is_no_segment():
    problem, grasp = pinch(0.9)
    grasp["fingers"][0]["u"] = [1e-15]
    rep = verify(problem, grasp)
    assert "retracted_force" in rep.kinds()  # alpha 1 on what is no segment


def test_a_binary_finger_takes_0_or_1_only():
    problem, grasp = pinch(0.9, controls="binary")
    rep = verify(problem, grasp)
    assert not rep.valid and "structure" in rep.kinds()
    assert "u.0" in rep.violations[0].message
    with TestClient(create_app()) as client:
        r = client.post("/v1/verify", json={"problem": problem, "grasps": [grasp]})
    assert r.status_code == 422
    assert "grasps.0.fingers.0.u.0" in r.text and "binary" in r.text


def test_continuous_grasps_over_http_verify_and_draw():
    problem, grasp = pinch(0.9)
    with TestClient(create_app()) as client:
        r = client.post("/v1/verify", json={"problem": problem, "grasps": [grasp]})
        assert r.status_code == 200 and r.json()["reports"][0]["valid"]
        svg = client.post("/v1/render", json={"problem": problem, "grasps": [grasp]})
        assert svg.status_code == 200 and "<svg" in svg.text
        k = client.post("/v1/kinematics", json={"finger": problem["hand"]["fingers"][0], "u": [0.5], "v": [0.25]})
        end = complex(-1.0, 0.2) + 0.625 * cmath.exp(-0.25j)  # half the length, joint 1 at 0.25 omega (cw)
        assert k.status_code == 200 and k.json()["endpoint"][:2] == pytest.approx([end.real, end.imag])
    assert "<svg" in render_problem(Problem.model_validate(problem), [grasp])


@pytest.mark.parametrize("method", ["auto", "enumeration", "master", "milp", "minlp", "bruteforce"])
def test_binary_methods_refuse_a_continuous_finger_by_name(method):
    problem, _grasp = pinch(0.9)
    problem["options"]["method"] = method
    err: Exception
    if method == "auto":  # auto plans it with `continuous`, which does not optimise max_margin
        problem["options"]["objective"] = "max_margin"
        with pytest.raises(ValueError) as caught:
            plan(problem)
        err = caught.value
    else:
        with pytest.raises(ValidationError) as caught:
            Problem.model_validate(problem)
        err = caught.value
    assert "options.method" in str(err) and "continuous" in str(err)
    with TestClient(create_app()) as client:
        r = client.post("/v1/plan", json=problem)
    assert r.status_code == 422 and "options.method" in r.text and "continuous" in r.text


# ----------------------------------------------------------------------------------------------
# method `continuous` (casadi + IPOPT; planner.solve.backends.continuous)

def _continuous(data: dict) -> dict:
    return with_controls(data, "continuous")


def _instance(k: int, name: str) -> dict:
    return next(d for d in single_finger(k) if d["name"] == name)


def _valid_round_trip(problem: dict, result) -> None:
    """Every returned grasp, as the result's JSON gives it, passes the verifier on its own."""
    for g in result.grasps:
        d = g.to_dict()
        spec = {"fingers": [{k: f[k] for k in ("name", "u", "v", "alpha", "tangential", "ends") if k in f}
                            for f in d["fingers"]]}
        assert verify(problem, spec).valid


def test_auto_plans_a_continuous_finger_with_the_continuous_method():
    problem, _ = pinch(0.9)
    res = plan(problem)
    assert res.method == "continuous" and res.status == "optimal"
    g = res.grasps[0].to_dict()
    # a binary grasp is a continuous grasp: feasible returns the binary twin's grasp as it is
    assert g["start"]["source"] == "binary" and g["start"]["epsilon_l1_gain"] == 0.0
    assert [f["u"] for f in g["fingers"]] == [[1], [1]]
    _valid_round_trip(problem, res)


def test_continuous_grasps_a_circle_the_binary_finger_provably_cannot():
    data = _instance(4, "K4-tangent0+2%")
    binary = plan(data, method="enumeration")
    assert binary.status == "infeasible"  # the exhaustive enumeration's proof
    problem = _continuous(data)
    res = plan(problem, time_limit=20)
    assert res.status == "optimal" and res.grasps
    start = res.grasps[0].to_dict()["start"]
    assert start["source"] == "near" and start["tolerance"] > 1e-6 and start["epsilon_l1_gain"] is None
    assert any(isinstance(x, float) for f in res.grasps[0].to_dict()["fingers"] for x in f["u"] + f["v"])
    _valid_round_trip(problem, res)


def test_continuous_max_quality_gains_over_its_binary_start():
    data = _instance(6, "K6-child1")
    binary = plan(data, objective="max_quality", max_solutions=3)
    problem = _continuous(data)
    res = plan(problem, objective="max_quality", time_limit=20)
    assert res.status == "feasible"  # local: optimality is never claimed
    g = res.grasps[0].to_dict()
    start = g["start"]
    assert start["source"] == "binary"
    # the start is one of the binary planner's grasps, with its quality
    starts = {tuple(tuple(f["u"]) + tuple(f["v"]) for f in b.to_dict()["fingers"]): b.quality["epsilon_l1"]
              for b in binary.grasps}
    key = tuple(tuple(f["u"]) + tuple(f["v"]) for f in start["fingers"])
    assert starts[key] == pytest.approx(start["epsilon_l1"])
    assert start["epsilon_l1_gain"] == pytest.approx(g["quality"]["epsilon_l1"] - start["epsilon_l1"])
    assert start["epsilon_l1_gain"] > 0.05
    assert g["quality"]["epsilon_l1"] > binary.grasps[0].quality["epsilon_l1"] + 0.05
    _valid_round_trip(problem, res)


def test_continuous_min_phalanges_uses_no_more_than_the_binary_optimum():
    data = _instance(6, "K6-child0")
    binary = plan(data, objective="min_phalanges")
    assert binary.status == "optimal"
    problem = _continuous(data)
    res = plan(problem, objective="min_phalanges", time_limit=20)
    assert res.grasps and res.grasps[0].phalanges <= binary.grasps[0].phalanges
    _valid_round_trip(problem, res)


def test_continuous_never_claims_infeasible():
    data = _instance(4, "K4-random0")
    assert plan(data, method="enumeration").status == "infeasible"
    res = plan(_continuous(data), time_limit=10)
    assert res.status == "timeout" and not res.grasps and "not a proof" in res.message


@pytest.mark.parametrize("name", ["pinch_friction", "circle_push_sideways", "primary_2pi5"])
def test_continuous_max_quality_with_friction_and_loads_is_verified(name):
    problem = _continuous(problems.load(name))
    res = plan(problem, objective="max_quality", time_limit=8)
    assert res.grasps and res.method == "continuous"
    for g in res.grasps:
        assert g.to_dict()["start"]["epsilon_l1_gain"] >= 0.0  # never worse than the binary start
    _valid_round_trip(problem, res)


def test_continuous_refuses_what_it_does_not_plan():
    square = _continuous(problems.load("square_flush"))
    square["options"].update(method="continuous", objective="max_margin")
    with pytest.raises(ValidationError) as caught:
        Problem.model_validate(square)
    assert "options.method" in str(caught.value) and "max_margin" in str(caught.value)
    with pytest.raises(ValueError) as refused:
        plan({**square, "options": {**square["options"], "method": "auto"}})
    assert "options.method" in str(refused.value)


@pytest.mark.parametrize("name", ["square_flush", "triangle_flush", "ellipse_two_fingers", "card_outline_pinch"])
def test_continuous_plans_polygons_and_ellipses(name):
    """Convex objects (docs/conventions.md, "Convex objects"): the program's contacts on an ellipse (its line
    supporting the ellipse, the support point's foot on the segment) and on a polygon (the start's support
    vertices on the line, a flush phalanx's two ends), its other phalanges behind a separating line; every
    grasp verified, never worse than its binary start."""
    problem = _continuous(problems.load(name))
    for objective in ("feasible", "max_quality", "min_phalanges"):
        res = plan(problem, objective=objective, time_limit=8)
        assert res.grasps and res.method == "continuous", (objective, res.status, res.message)
        for g in res.grasps:
            assert g.to_dict()["start"]["epsilon_l1_gain"] >= 0.0
        _valid_round_trip(problem, res)


@pytest.mark.parametrize("name", ["shapeN-1-ellipse-3x3-mu0.50-load", "shapeN-6-polygon-3x3"])
def test_continuous_max_quality_gains_on_an_ellipse_and_a_polygon(name):
    """Three continuous fingers on an ellipse (friction, a load) and on a polygon: the program
    raises epsilon_l1 over the binary grasp it started from (measured: +0.11 and +0.058)."""
    from planner.instances import shape_multi_finger

    data = next(d for d in shape_multi_finger(count=8, seed=0) if d["name"] == name)
    problem = _continuous(data)
    res = plan(problem, objective="max_quality", time_limit=10)
    g = res.grasps[0].to_dict()
    assert g["start"]["source"] == "binary" and g["start"]["epsilon_l1_gain"] > 0.01, g["start"]
    _valid_round_trip(problem, res)


def test_continuous_plans_over_http():
    problem, _ = pinch(0.9)
    problem["options"]["objective"] = "max_quality"
    with TestClient(create_app()) as client:
        r = client.post("/v1/plan", json=problem)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["method"] == "continuous" and body["grasps"]
    assert body["grasps"][0]["start"]["fingers"][0]["name"] == "a"


@pytest.mark.parametrize("seed", range(3))
def test_every_continuous_result_on_random_fingers_passes_the_verifier(seed):
    """Random one-finger instances (the bench's generator, seeded), every objective: whatever
    the method returns verifies on its own, and nothing is ever claimed infeasible."""
    rng = np.random.default_rng(seed)
    pool = single_finger(5, per_kind=2, seed=seed, rho=float(rng.uniform(1.8, 2.4)),
                         omega=float(rng.uniform(1.6, 2.4)))
    found = 0
    for data in pool[:3]:
        problem = _continuous(data)  # each of them a valid problem (a ValidationError fails the test)
        for objective in ("feasible", "max_quality", "min_phalanges"):
            res = plan(problem, objective=objective, time_limit=5)
            assert res.status != "infeasible"
            _valid_round_trip(problem, res)
            found += bool(res.grasps)
    assert found >= 3  # the round trip checked grasps, not only empty answers
