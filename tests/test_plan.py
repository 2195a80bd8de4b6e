"""The plan() facade: SPEC result JSON, and the auto fallback forced through each failure."""

from __future__ import annotations

import json

import pytest

import problems
from planner import plan
from planner.backends import milp as milp_mod
from planner.backends.base import BackendOutcome
from planner.result import Candidate


def test_plan_accepts_a_dict_and_returns_spec_json():
    res = plan(problems.load("primary_2pi3_rho2"))
    d = json.loads(json.dumps(res.to_dict()))
    assert set(d) >= {"status", "method", "solver", "wall_time", "fallback", "grasps", "message"}
    assert d["status"] == "optimal" and d["method"] == "milp" and d["fallback"] is None
    g = d["grasps"][0]
    assert g["certificate"]["valid"] is True
    assert {"name", "u", "v", "alpha", "junctions"} <= set(g["fingers"][0])
    assert {"finger", "phalanx", "point", "normal", "alpha"} <= set(g["contacts"][0])
    assert len(g["fingers"][0]["junctions"]) == len(g["fingers"][0]["u"]) + 1


def test_plan_accepts_the_schema_object_and_overrides():
    from planner.schema import Problem

    p = Problem.model_validate(problems.load("primary_2pi3_rho2"))
    res = plan(p, method="enumeration", max_solutions=2)
    assert res.method == "enumeration" and res.status == "optimal" and len(res.grasps) == 2


def test_infeasible_is_a_proof_from_either_method():
    for method in ("milp", "enumeration", "auto"):
        res = plan(problems.load("no_grasp_above_threshold"), method=method)
        assert res.status == "infeasible" and not res.grasps


def _expect_fallback(res, frm, needle):
    assert res.fallback is not None and res.fallback["from"] == frm and needle in res.fallback["reason"]
    assert res.method == "enumeration"
    assert res.status == "optimal" and res.grasps and all(g.report.valid for g in res.grasps)


def test_fallback_when_the_solver_raises(monkeypatch):
    def boom(self, *a, **k):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(milp_mod.MilpBackend, "_solve_once", boom)
    _expect_fallback(plan(problems.load("primary_2pi3_rho2")), "milp", "solver exploded")


def test_fallback_when_the_solver_is_missing(monkeypatch):
    monkeypatch.setattr(milp_mod.MilpBackend, "available", lambda self: (False, "HiGHS is not installed"))
    _expect_fallback(plan(problems.load("primary_2pi3_rho2")), "milp", "not installed")


def test_fallback_when_the_milp_stops_at_its_limit_with_nothing(monkeypatch):
    monkeypatch.setattr(milp_mod.MilpBackend, "_solve_once", lambda self, m, o, r: ("timeout", None))
    _expect_fallback(plan(problems.load("primary_2pi3_rho2")), "milp", "limit")


def test_fallback_when_the_milp_returns_garbage(monkeypatch):
    def garbage(self, problem, options):
        f = problem.hand.fingers[0]
        k = f.phalanges
        bogus = Candidate({f.name: ((1,) * k, (0,) * k, (1.0,) * k)})
        return BackendOutcome("optimal", [bogus], "highs")

    monkeypatch.setattr(milp_mod.MilpBackend, "solve", garbage)
    _expect_fallback(plan(problems.load("primary_2pi3_rho2")), "milp", "failed verification")


def test_fallback_on_non_integral_solution(monkeypatch):
    real = milp_mod.MilpBackend._solve_once

    def fractional(self, m, o, r):
        status, vals = real(self, m, o, r)
        if vals is not None:
            vals = vals.copy()
            vals[[i for i, b in enumerate(m.binary) if b][:1]] = 0.5
        return status, vals

    monkeypatch.setattr(milp_mod.MilpBackend, "_solve_once", fractional)
    _expect_fallback(plan(problems.load("primary_2pi3_rho2")), "milp", "non-integral")


def test_explicit_method_does_not_fall_back(monkeypatch):
    monkeypatch.setattr(milp_mod.MilpBackend, "available", lambda self: (False, "HiGHS is not installed"))
    res = plan(problems.load("primary_2pi3_rho2"), method="milp")
    assert res.status == "timeout" and not res.grasps and "not installed" in res.message


def test_tiny_time_limit_gives_a_status_not_an_error():
    from bench.instances import single_finger

    res = plan(single_finger(20, seed=5)[-1], time_limit=0.05)
    assert res.status in ("optimal", "feasible", "infeasible", "timeout")
    assert res.wall_time < 3.0


def test_objective_and_max_solutions_rank_grasps():
    res = plan(problems.load("primary_2pi3_rho2"), objective="min_phalanges", max_solutions=3)
    counts = [g.phalanges for g in res.grasps]
    assert counts == sorted(counts) and counts[0] == 3
    res = plan(problems.load("primary_2pi3_rho2"), objective="max_margin", max_solutions=3)
    margins = [g.margin for g in res.grasps]
    assert margins == sorted(margins, reverse=True)


@pytest.mark.parametrize("name", problems.names())
def test_every_bundled_problem_through_auto(name):
    data = problems.load(name)
    res = plan(data)
    assert res.status == data["expected"]["status"]
    assert all(g.report.valid for g in res.grasps)
