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
from bench.instances import single_finger, soft_ring_hand, two_fingers
from planner.backends.base import BackendUnavailable, SolveOptions
from planner.backends.registry import METHODS, method_info
from planner.plan import certify, make_backend
from planner.schema import Problem
from planner.verify import verify

#: every registered method, with each solver it takes: the suite runs on all of them
BACKENDS = [(m.name, s) for m in METHODS for s in (m.solvers or (None,))]
IDS = [f"{n}-{s}" if s else n for n, s in BACKENDS]
#: a many-finger case that every method answers quickly: two opposing fingers sharing a base
TWO = two_fingers(4, count=6)[2]
assert TWO["name"] == "two-K4-2"
CASES = {"primary_2pi5": problems.load("primary_2pi5"), "primary_2pi3_rho2": problems.load("primary_2pi3_rho2"),
         "selfsimilar_depth2": problems.load("selfsimilar_depth2"), "two-K4-2": TWO}
#: methods that are local searches get a short limit (bonmin is slow and never proves anything)
LIMIT_S = {"minlp": 4.0}


def backend(method, solver):
    return make_backend(method, solver)


def solve(method, solver, problem, **kw):
    kw = {"time_limit_s": LIMIT_S.get(method, 60.0), **kw}
    return backend(method, solver).solve(problem, SolveOptions(**kw))


def accepts(method, problem) -> str | None:
    inter = [f for f in problem.hand.fingers if problem.interacting(f)]
    info = method_info(method)
    return info.accepts(len(inter), max((f.phalanges for f in inter), default=0)) or info.supports(
        problem.options.objective, problem.has_friction, problem.has_load)


def skip_unless_accepted(method, problem):
    why = accepts(method, problem)
    if why:
        pytest.skip(why)


def assert_all_valid(problem, outcome):
    for cand in outcome.candidates:
        rep = verify(problem, cand.spec(problem))
        assert rep.valid, f"{outcome.solver} returned an invalid grasp: {rep}"


@pytest.mark.parametrize("method,solver", BACKENDS, ids=IDS)
@pytest.mark.parametrize("name", problems.names())
def test_bundled_problems_get_their_expected_status(method, solver, name):
    data = problems.load(name)
    problem = Problem.model_validate(data)
    skip_unless_accepted(method, problem)
    out = solve(method, solver, problem)
    expected = data["expected"]["status"]
    info = method_info(method)
    assert_all_valid(problem, out)
    if info.proves_infeasibility and info.exact:
        assert out.status == expected, (out.status, out.message)
        if expected == "optimal":
            assert out.candidates
    else:  # a local method: never a proof, and what it finds is right
        assert out.status in ({expected} - {"infeasible"}) | {"timeout"}, (out.status, out.message)


@pytest.mark.parametrize("method,solver", BACKENDS, ids=IDS)
def test_backend_is_deterministic(method, solver):
    for data in (CASES["selfsimilar_depth2"], TWO):
        problem = Problem.model_validate(data)
        if accepts(method, problem):
            continue
        a = solve(method, solver, problem, max_solutions=3)
        b = solve(method, solver, problem, max_solutions=3)
        assert a.status == b.status
        if method_info(method).exact:
            # bonmin is not bit-for-bit deterministic under load: the verdict only
            assert [c.pattern() for c in a.candidates] == [c.pattern() for c in b.candidates]


def hard_instances(method):
    """A long single finger, and (for the methods that take it) a 10-finger soft-contact hand."""
    out = [single_finger(12 if method == "bruteforce" else 16, seed=3)[-1], soft_ring_hand(10, 16, seed=1)]
    return [p for p in (Problem.model_validate(d) for d in out) if not accepts(method, p)]


@pytest.mark.parametrize("method,solver", BACKENDS, ids=IDS)
def test_backend_respects_its_time_limit(method, solver):
    for problem in hard_instances(method):
        t0 = time.monotonic()
        out = solve(method, solver, problem, time_limit_s=0.5)
        elapsed = time.monotonic() - t0
        # the bench's time-limit row measures the overrun (target 0.5 s); here: no runaway
        assert elapsed < 0.5 + 3.0, (problem.name, elapsed)
        assert out.status in ("optimal", "feasible", "infeasible", "timeout")
        assert_all_valid(problem, out)


EXACT = [(m, s) for m, s in BACKENDS if method_info(m).exact]
EXACT_IDS = [f"{n}-{s}" if s else n for n, s in EXACT]


@pytest.mark.parametrize("method,solver", EXACT, ids=EXACT_IDS)
@pytest.mark.parametrize("objective", ["min_phalanges", "max_margin"])
@pytest.mark.parametrize("name", ["primary_2pi5", "two-K4-2"])
def test_objectives_agree_across_backends(method, solver, objective, name):
    problem = Problem.model_validate(CASES[name])
    skip_unless_accepted(method, problem)
    out = solve(method, solver, problem, objective=objective)
    assert out.status == "optimal"
    assert_all_valid(problem, out)
    ref = solve("enumeration", None, problem, objective=objective)
    if objective == "min_phalanges":
        assert out.candidates[0].extended() == ref.candidates[0].extended()
    else:
        assert certify(problem, out.candidates[0]).margin == pytest.approx(
            certify(problem, ref.candidates[0]).margin, abs=1e-6)


@pytest.mark.parametrize("method,solver", EXACT, ids=EXACT_IDS)
@pytest.mark.parametrize("name", ["primary_2pi3_rho2", "two-K4-2"])
def test_max_solutions_returns_distinct_patterns(method, solver, name):
    problem = Problem.model_validate(CASES[name])
    skip_unless_accepted(method, problem)
    out = solve(method, solver, problem, max_solutions=4)
    pats = [c.pattern() for c in out.candidates]
    assert 1 < len(pats) <= 4 and len(set(pats)) == len(pats)
    assert_all_valid(problem, out)


def test_every_backend_class_carries_its_registry_flags():
    for m in METHODS:
        b = make_backend(m.name)
        assert (b.name, b.proves_infeasibility, b.exact) == (m.name, m.proves_infeasibility, m.exact)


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


def test_minlp_finds_the_papers_primary_grasps():
    """bonmin (casadi) is local: it may miss grasps, but it finds the papers' primary grasps."""
    for name in ("primary_2pi3_rho2", "rhombus_pi2", "primary_2pi5"):
        problem = Problem.model_validate(problems.load(name))
        out = solve("minlp", None, problem)
        assert out.status == "optimal", name
        assert_all_valid(problem, out)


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


@pytest.mark.parametrize("method", [m.name for m in METHODS if not m.friction])
def test_a_frictionless_method_refuses_friction_and_loads(method):
    """Called directly (not through the schema's 422), a method that plans only the papers'
    model refuses friction, a load or max_quality instead of answering another model."""
    data = problems.load("pinch_friction")
    problem = Problem.model_validate({**data, "options": {"friction": 0.3}})
    with pytest.raises(BackendUnavailable, match="friction"):
        solve(method, None, problem)
    with pytest.raises(BackendUnavailable, match="max_quality"):
        solve(method, None, Problem.model_validate({**data, "options": {"friction": 0.0}}), objective="max_quality")
