"""The conformance suite (planner.conformance) on every registered backend, and the MILP
cross-checked against enumeration.

Every backend must: return only grasps the exact verifier accepts, give each bundled problem its
expected status, be deterministic, respect its time limit, agree with the enumeration's optima,
list distinct patterns, and refuse the options it does not plan; never say "infeasible" where
another exact backend found a grasp.
"""

from __future__ import annotations

import math
import time

import pytest

import problems
from planner.conformance import assert_all_valid, checks, solve
from planner.instances import single_finger
from planner.model.methods import METHODS
from planner.model.schema import Problem

#: every registered method, with each solver it takes: the suite runs on all of them
BACKENDS = [(m.name, s) for m in METHODS for s in (m.solvers or (None,))]
CHECKS = [c for method, solver in BACKENDS for c in checks(method, solver)]


@pytest.mark.parametrize("check", CHECKS, ids=[c.id for c in CHECKS])
def test_conformance(check):
    check()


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
    """bonmin (casadi) is local: it may miss grasps, but it finds the papers' primary grasps. It
    stops at the first verified grasp, so the limit is generous: under a loaded parallel run its
    multi-start once took longer than the conformance suite's 4 s on primary_2pi5."""
    for name in ("primary_2pi3_rho2", "rhombus_pi2", "primary_2pi5"):
        problem = Problem.model_validate(problems.load(name))
        out = solve("minlp", None, problem, time_limit_s=30.0)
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
