"""One conformance suite for every backend, and the MILP cross-checked against enumeration.

Every backend must: return only grasps the exact verifier accepts, give each bundled problem its
expected status, be deterministic, respect its time limit, and never say "infeasible" where
another exact backend found a grasp.
"""

from __future__ import annotations

import math
import time

import pytest

import problems
from bench.instances import single_finger
from planner.backends.base import SolveOptions
from planner.plan import make_backend
from planner.schema import Problem
from planner.verify import verify

BACKENDS = [("milp", "highs"), ("milp", "scip"), ("enumeration", None)]
IDS = ["milp-highs", "milp-scip", "enumeration"]


def backend(method, solver):
    return make_backend(method, solver)


def solve(method, solver, problem, **kw):
    return backend(method, solver).solve(problem, SolveOptions(**{"time_limit_s": 60.0, **kw}))


def assert_all_valid(problem, outcome):
    for cand in outcome.candidates:
        rep = verify(problem, cand.spec(problem))
        assert rep.valid, f"{outcome.solver} returned an invalid grasp: {rep}"


@pytest.mark.parametrize("method,solver", BACKENDS, ids=IDS)
@pytest.mark.parametrize("name", problems.names())
def test_bundled_problems_get_their_expected_status(method, solver, name):
    data = problems.load(name)
    problem = Problem.model_validate(data)
    out = solve(method, solver, problem)
    expected = data["expected"]["status"]
    assert out.status == expected, (out.status, out.message)
    assert_all_valid(problem, out)
    if expected == "optimal":
        assert out.candidates


@pytest.mark.parametrize("method,solver", BACKENDS, ids=IDS)
def test_backend_is_deterministic(method, solver):
    problem = Problem.model_validate(problems.load("selfsimilar_depth2"))
    a = solve(method, solver, problem, max_solutions=3)
    b = solve(method, solver, problem, max_solutions=3)
    assert a.status == b.status
    assert [c.pattern() for c in a.candidates] == [c.pattern() for c in b.candidates]


@pytest.mark.parametrize("method,solver", BACKENDS, ids=IDS)
def test_backend_respects_its_time_limit(method, solver):
    # a hard instance: two long fingers, a circle that only some configurations touch
    data = single_finger(16, seed=3)[-1]
    problem = Problem.model_validate(data)
    t0 = time.monotonic()
    out = solve(method, solver, problem, time_limit_s=0.5)
    elapsed = time.monotonic() - t0
    assert elapsed < 0.5 + 3.0  # the limit plus set-up slack (model build, one LP)
    assert out.status in ("optimal", "feasible", "infeasible", "timeout")
    assert_all_valid(problem, out)


@pytest.mark.parametrize("method,solver", BACKENDS, ids=IDS)
@pytest.mark.parametrize("objective", ["min_phalanges", "max_margin"])
def test_objectives_agree_across_backends(method, solver, objective):
    problem = Problem.model_validate(problems.load("primary_2pi5"))
    out = solve(method, solver, problem, objective=objective)
    assert out.status == "optimal"
    assert_all_valid(problem, out)
    ref = solve("enumeration", None, problem, objective=objective)
    if objective == "min_phalanges":
        assert out.candidates[0].extended() == ref.candidates[0].extended()
    else:
        from planner.plan import certify

        assert certify(problem, out.candidates[0]).margin == pytest.approx(
            certify(problem, ref.candidates[0]).margin, abs=1e-6)


@pytest.mark.parametrize("method,solver", BACKENDS, ids=IDS)
def test_max_solutions_returns_distinct_patterns(method, solver):
    problem = Problem.model_validate(problems.load("primary_2pi3_rho2"))
    out = solve(method, solver, problem, max_solutions=4)
    pats = [c.pattern() for c in out.candidates]
    assert 1 < len(pats) <= 4 and len(set(pats)) == len(pats)
    assert_all_valid(problem, out)


def cross_check_instances():
    out = []
    for rho, omega in ((2.0, 2 * math.pi / 3), (1.6, 2 * math.pi / 3), (2.0, math.pi / 2),
                       (2.2, 2 * math.pi / 5), (1.8, 1.1)):
        for k in range(2, 8):
            out += single_finger(k, per_kind=2, seed=11, rho=rho, omega=omega)
    return out


CROSS = cross_check_instances()


def test_cross_check_set_is_large_and_mixed():
    assert len(CROSS) >= 200


@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(8))
def test_milp_agrees_with_enumeration_on_random_instances(chunk):
    """>= 200 single-finger instances, K <= 7: grasp / no grasp agree, grasps all valid."""
    graspable = 0
    for data in CROSS[chunk::8]:
        problem = Problem.model_validate(data)
        a = solve("milp", "highs", problem, time_limit_s=30)
        b = solve("enumeration", None, problem, time_limit_s=30)
        assert_all_valid(problem, a)
        assert_all_valid(problem, b)
        if "timeout" in (a.status, b.status):
            continue
        assert (a.status == "infeasible") == (b.status == "infeasible"), (data["name"], a.status, b.status)
        graspable += a.status != "infeasible"
    assert graspable > 0


@pytest.mark.parametrize("name", problems.names())
def test_minlp_comparison_method_conforms(name):
    """bonmin (casadi) is local: it may miss grasps, but it never claims a proof, and what it
    returns is verified; it finds the papers' primary grasps."""
    data = problems.load(name)
    problem = Problem.model_validate(data)
    out = solve("minlp", None, problem, time_limit_s=4)
    assert out.status in ("optimal", "timeout")
    assert_all_valid(problem, out)
    if data["expected"]["status"] == "infeasible":
        assert out.status == "timeout" and not out.candidates
    if name in ("primary_2pi3_rho2", "rhombus_pi2", "primary_2pi5"):
        assert out.status == "optimal"


def test_minlp_repeats_its_answer():
    # bonmin is not bit-for-bit deterministic under load (seen: a different but equivalent grasp
    # when the machine is busy), so this checks the verdict, not the pattern
    problem = Problem.model_validate(problems.load("primary_2pi5"))
    a = solve("minlp", None, problem, time_limit_s=10)
    b = solve("minlp", None, problem, time_limit_s=10)
    assert a.status == b.status == "optimal"
    assert_all_valid(problem, a)
    assert_all_valid(problem, b)


def test_minlp_respects_its_time_limit():
    # bonmin's own limit does not bound its NLP solves; the backend stops the solve itself
    problem = Problem.model_validate(problems.load("cylinder_five_fingers"))
    t0 = time.monotonic()
    out = solve("minlp", None, problem, time_limit_s=1.0)
    assert time.monotonic() - t0 < 1.0 + 3.0
    assert out.status in ("optimal", "timeout")
    assert_all_valid(problem, out)
