"""The plan() facade: the result JSON of docs/contract.md, and the auto fallback forced through each failure."""

from __future__ import annotations

import itertools
import json
import sys

import pytest

import problems
from planner import plan
from planner.check.result import Candidate
from planner.model.schema import parse_problem
from planner.model.status import Status
from planner.solve.backends import enumeration as enum_mod
from planner.solve.backends import master as master_mod
from planner.solve.backends import milp as milp_mod
from planner.solve.backends.base import BackendOutcome
from planner.solve.plan import route


def test_plan_accepts_a_dict_and_returns_spec_json():
    res = plan(problems.load("primary_2pi3_rho2"))
    d = json.loads(json.dumps(res.to_dict()))
    assert set(d) >= {"status", "method", "solver", "wall_time", "fallback", "grasps", "message"}
    assert d["status"] == "optimal" and d["method"] == "enumeration" and d["fallback"] is None
    g = d["grasps"][0]
    assert g["certificate"]["valid"] is True
    assert {"name", "u", "v", "alpha", "junctions"} <= set(g["fingers"][0])
    assert {"finger", "phalanx", "point", "normal", "alpha"} <= set(g["contacts"][0])
    assert len(g["fingers"][0]["junctions"]) == len(g["fingers"][0]["u"]) + 1


def test_plan_accepts_the_schema_object_and_overrides():
    from planner.model.schema import Problem

    p = Problem.model_validate(problems.load("primary_2pi3_rho2"))
    res = plan(p, method="enumeration", max_solutions=2)
    assert res.method == "enumeration" and res.status == "optimal" and len(res.grasps) == 2


def test_infeasible_is_a_proof_from_every_exact_method():
    for method in ("milp", "enumeration", "master", "auto"):
        res = plan(problems.load("no_grasp_above_threshold"), method=method)
        assert res.status == "infeasible" and not res.grasps


@pytest.mark.parametrize("name,method", [("primary_2pi3_rho2", "enumeration"), ("cylinder_five_fingers", "master")])
def test_auto_routes_to_the_fastest_exact_method(name, method):
    problem = parse_problem(problems.load(name))
    assert route(problem)[0] == method
    res = plan(problem)
    assert res.method == method and res.fallback is None and res.status == "optimal"


def test_every_grasp_is_verified_once(monkeypatch):
    verify_mod = sys.modules["planner.check.verify"]  # the module (planner.verify is the function on the face)

    calls = []
    real = verify_mod.verify
    monkeypatch.setattr(verify_mod, "verify", lambda p, g: calls.append(1) or real(p, g))
    res = plan(problems.load("cylinder_five_fingers"))
    assert res.status == "optimal" and res.grasps[0].report.valid
    assert len(calls) == res.stats["verifier_runs"] == 1


def test_a_grasp_verified_in_minlps_child_is_not_verified_again(monkeypatch):
    """minlp solves in a forked child, which verifies what it returns; the parent adopts those
    reports instead of verifying the same grasp a second time."""
    verify_mod = sys.modules["planner.check.verify"]  # the module (planner.verify is the function on the face)

    calls = []
    real = verify_mod.verify
    monkeypatch.setattr(verify_mod, "verify", lambda p, g: calls.append(1) or real(p, g))
    res = plan(problems.load("primary_2pi5"), method="minlp", time_limit=10)
    assert res.status == "optimal" and res.grasps[0].report.valid
    assert calls == [] and res.stats["verifier_runs"] == 0  # the child's run, not the parent's


def _expect_fallback(res, frm, needle, to):
    assert res.fallback is not None and res.fallback["from"] == frm and needle in res.fallback["reason"]
    assert res.method == to
    assert res.status == "optimal" and res.grasps and all(g.report.valid for g in res.grasps)


def test_one_finger_falls_back_to_the_milp_when_the_enumeration_raises(monkeypatch):
    def boom(self, *a, **k):
        raise RuntimeError("enumeration exploded")

    monkeypatch.setattr(enum_mod.EnumerationBackend, "_single", boom)
    _expect_fallback(plan(problems.load("primary_2pi3_rho2")), "enumeration", "exploded", "milp")


def test_many_fingers_fall_back_when_the_master_solver_is_missing(monkeypatch):
    monkeypatch.setattr(master_mod.MasterBackend, "available", lambda self: (False, "highspy is not installed"))
    _expect_fallback(plan(problems.load("cylinder_five_fingers")), "master", "not installed", "enumeration")


def test_many_fingers_fall_back_when_the_master_stops_with_nothing(monkeypatch):
    monkeypatch.setattr(master_mod._Master, "solve", lambda self, t: (Status.TIMEOUT, None))
    _expect_fallback(plan(problems.load("cylinder_five_fingers")), "master", "limit", "enumeration")


def test_many_fingers_fall_back_when_the_master_returns_garbage(monkeypatch):
    def garbage(self, problem, options):
        k = problem.hand.fingers[0].phalanges
        bogus = Candidate({f.name: ((1,) * k, (0,) * k, (1.0,) * k) for f in problem.hand.fingers})
        return BackendOutcome("optimal", [bogus], "master/highs")

    monkeypatch.setattr(master_mod.MasterBackend, "solve", garbage)
    _expect_fallback(plan(problems.load("cylinder_five_fingers")), "master", "failed verification", "enumeration")


def test_a_milp_that_stops_with_nothing_is_a_timeout(monkeypatch):
    monkeypatch.setattr(milp_mod.MilpBackend, "_solve_once", lambda self, m, o, r: (Status.TIMEOUT, None))
    res = plan(problems.load("primary_2pi3_rho2"), method="milp")
    assert res.status == "timeout" and not res.grasps


def test_a_non_integral_milp_solution_is_refused(monkeypatch):
    real = milp_mod.MilpBackend._solve_once

    def fractional(self, m, o, r):
        status, vals = real(self, m, o, r)
        if vals is not None:
            vals = vals.copy()
            vals[[i for i, b in enumerate(m.binary) if b][:1]] = 0.5
        return status, vals

    monkeypatch.setattr(milp_mod.MilpBackend, "_solve_once", fractional)
    res = plan(problems.load("primary_2pi3_rho2"), method="milp")
    _expect_fallback(res, "milp", "non-integral", "enumeration")


def test_a_solver_error_falls_back_with_the_solvers_reason(monkeypatch):
    """A MILP solver that reports an error of its own (HiGHS 1.16.1 once set "Solve error" on a
    model whose improvement row sat at its feasibility tolerance) is neither a proof nor a
    timeout: the exact route answers, and the fallback names the solver's status."""
    def broken(self, prob, t_lim):
        raise milp_mod.SolverFailed("HiGHS ended with model status kSolveError (Solver 'HIGHS' failed)")

    monkeypatch.setattr(milp_mod.MilpBackend, "_call_solver", broken)
    res = plan(problems.load("primary_2pi3_rho2"), method="milp")
    _expect_fallback(res, "milp", "kSolveError", "enumeration")
    assert res.fallback["reason"].startswith("SolverFailed: HiGHS")


def test_the_milp_improvement_step_stays_above_the_solver_tolerance():
    """max_margin asks each round for a margin above the best found; a step at the solver's own
    feasibility tolerance made HiGHS 1.16.1 fail on the third solve (two-K4-2)."""
    assert milp_mod.IMPROVE_STEP >= 10 * milp_mod.FEAS_TOL


def test_explicit_method_does_not_fall_back(monkeypatch):
    monkeypatch.setattr(milp_mod.MilpBackend, "available", lambda self: (False, "HiGHS is not installed"))
    res = plan(problems.load("primary_2pi3_rho2"), method="milp")
    assert res.status == "timeout" and not res.grasps and "not installed" in res.message


def test_tiny_time_limit_gives_a_status_not_an_error():
    from planner.instances import single_finger

    res = plan(single_finger(20, seed=5)[-1], time_limit=0.05)
    assert res.status in ("optimal", "feasible", "infeasible", "timeout")
    assert res.wall_time < 3.0


def test_objective_and_max_solutions_rank_grasps():
    res = plan(problems.load("primary_2pi3_rho2"), objective="min_phalanges", max_solutions=3)
    counts = [g.phalanges for g in res.grasps]
    assert counts == sorted(counts) and counts[0] == 3
    res = plan(problems.load("primary_2pi3_rho2"), objective="max_margin", max_solutions=3)
    margins = [g.margin for g in res.grasps]
    # by margin (equal to 1e-9: equal, then by pose distance and phalanges, not by float noise)
    assert all(b <= a + 1e-9 for a, b in itertools.pairwise(margins)), margins


@pytest.mark.parametrize("name", problems.names())
def test_every_bundled_problem_through_auto(name):
    data = problems.load(name)
    res = plan(data)
    assert res.status == data["expected"]["status"]
    assert all(g.report.valid for g in res.grasps)


def test_the_summary_line_names_the_method_once():
    res = plan(problems.load("primary_2pi3_rho2"))
    assert str(res).startswith("optimal by enumeration in ")
    assert "master/master" not in str(plan(problems.load("cylinder_five_fingers"))).replace("  ", " ")


@pytest.mark.parametrize("name", ["cylinder_five_fingers", "square_flush", "hexagon_five_fingers"])
def test_the_master_names_itself_and_its_milp_solver_on_every_shape(name):
    """``solver`` is ``master/highs`` whether the object is round (groups) or not (one MILP over the
    columns): the CLI's JSON, its summary line and the HTTP answer all carry this one field."""
    res = plan(problems.load(name))
    assert (res.method, res.solver) == ("master", "master/highs")
    assert f"{res.status} by master/highs in " in str(res)


# -- max_solutions counts solutions: contact sets (docs/contract.md, "Solutions") ---------------


def test_a_rotation_past_the_last_extended_phalanx_is_the_same_solution():
    from planner.check.result import candidate_from, solution_key
    from planner.solve.plan import certify

    data = problems.load("primary_2pi3_rho2")
    problem = parse_problem(data)
    (grasp,) = plan(data, method="enumeration", near_miss=False).grasps
    ((name, (u, v, alpha)),) = grasp.candidate.fingers.items()
    assert u[-1] == 0  # the primary grasp leaves the fourth phalanx retracted
    turned = certify(problem, candidate_from(problem, {name: (u, (*v[:-1], 1 - v[-1]))}, {name: alpha}))
    assert turned is not None and turned.candidate.fingers[name][1] != v
    assert solution_key(turned) == solution_key(grasp)
    longer = candidate_from(problem, {name: ((1, 1, 1, 1), (1, 1, 1, 0))}, {name: (1.0, 1.0, 1.0, 0.0)})
    other = certify(problem, longer)
    assert other is not None and solution_key(other) != solution_key(grasp)  # one more segment


@pytest.mark.parametrize("name", ["primary_2pi3_rho2", "cylinder_five_fingers"])
def test_max_solutions_are_distinct_contact_sets_and_the_methods_agree(name):
    """The brute force returned the primary grasp twice (its fourth phalanx's rotation, which
    moves nothing, either way); every method now returns each contact set once, the same ones."""
    from planner.check.result import solution_key

    data = problems.load(name)
    found = {}
    for method in ("enumeration", "master", "bruteforce"):
        if method == "bruteforce" and len(data["hand"]["fingers"]) > 1:
            continue  # one finger only
        res = plan(data, method=method, max_solutions=8, near_miss=False)
        keys = [solution_key(g) for g in res.grasps]
        assert len(set(keys)) == len(keys) and all(g.report.valid for g in res.grasps), method
        found[method] = set(keys)
    if name == "primary_2pi3_rho2":  # fewer than 8 exist: each method lists them all
        assert found["enumeration"] == found["master"] == found["bruteforce"] and len(found["master"]) == 2


def test_a_method_is_asked_again_when_its_configurations_are_fewer_solutions():
    """The brute force's first two configurations of the primary circle are one solution (the
    fourth phalanx's rotation either way): asked for two solutions it is asked again for more
    configurations, so both solutions come back, as every method gives them."""
    from planner.check.result import solution_key

    data = problems.load("primary_2pi3_rho2")
    keys = {m: {solution_key(g) for g in plan(data, method=m, max_solutions=2, near_miss=False).grasps}
            for m in ("bruteforce", "enumeration", "master")}
    assert len(keys["bruteforce"]) == 2 and keys["bruteforce"] == keys["enumeration"] == keys["master"]
