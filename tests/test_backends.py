"""The conformance suite (planner.conformance) on every registered backend, and the MILP
cross-checked against enumeration.

Every backend must: return only grasps the exact verifier accepts, give each bundled problem its
expected status (a local method: a grasp where it is known to find one), be deterministic,
respect its time limit, agree with the enumeration's optima, list distinct patterns, and refuse
the options it does not plan; never say "infeasible" where another exact backend found a grasp.
"""

from __future__ import annotations

import math
import time

import pytest
from conftest import DEEP

import problems
from planner.conformance import LOCAL_FINDS, assert_all_valid, checks, refusal, solve
from planner.instances import single_finger
from planner.model.methods import METHODS
from planner.model.schema import Problem

#: every registered method, with each solver it takes: the suite runs on all of them
BACKENDS = [(m.name, s) for m in METHODS for s in (m.solvers or (None,))]
CHECKS = [c for method, solver in BACKENDS for c in checks(method, solver)]


@pytest.mark.parametrize("check", CHECKS, ids=[c.id for c in CHECKS])
def test_conformance(check):
    check()


def test_every_conformance_check_applies_to_its_backend():
    """The suite makes only checks that run the backend: a bundled check for each problem the
    method plans and none other; what a local method is known to find is a bundled grasp it
    plans (a stale name there would let a timeout pass)."""
    for method, solver in BACKENDS:
        made = {c.name for c in checks(method, solver)}
        planned = {n for n in problems.names() if refusal(method, Problem.model_validate(problems.load(n))) is None}
        assert {n[len("bundled["):-1] for n in made if n.startswith("bundled[")} == planned, method
        assert any(n.startswith("deterministic[") for n in made), method
        known = LOCAL_FINDS.get(method, ())
        for name in () if known == "*" else known:
            assert name in planned and problems.load(name)["expected"]["status"] == "optimal", (method, name)
    assert len(CHECKS) == 181  # 232 before, 56 of which checked nothing (a refused problem, a local method)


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
@pytest.mark.parametrize("chunk", range(8 if DEEP else 4))
def test_milp_agrees_with_enumeration_on_random_instances(chunk):
    """>= 200 single-finger instances, K <= 7 (half of them, every K and finger kind, unless
    GRASP_PLANNER_DEEP_TESTS=1): grasp / no grasp agree, grasps all valid."""
    graspable = compared = 0
    part = CROSS[chunk::8]
    for data in part:
        problem = Problem.model_validate(data)
        a = solve("milp", "highs", problem, time_limit_s=30)
        b = solve("enumeration", None, problem, time_limit_s=30)
        assert_all_valid(problem, a)
        assert_all_valid(problem, b)
        if "timeout" in (a.status, b.status):
            continue
        assert (a.status == "infeasible") == (b.status == "infeasible"), (data["name"], a.status, b.status)
        compared += 1
        graspable += a.status != "infeasible"
    # a timeout (either side, 30 s on K <= 7) is rare: nearly every instance is compared
    assert compared >= len(part) - 2 and graspable > 0, (compared, len(part), graspable)


def test_minlp_respects_its_time_limit():
    # bonmin's own limit does not bound its NLP solves; the backend stops the solve itself
    problem = Problem.model_validate(problems.load("cylinder_five_fingers"))
    t0 = time.monotonic()
    out = solve("minlp", None, problem, time_limit_s=1.0)
    assert time.monotonic() - t0 < 1.0 + 3.0
    assert out.status in ("optimal", "timeout")
    assert_all_valid(problem, out)
