"""The conformance suite every planning backend must pass (like scikit-learn's ``check_estimator``).

A new backend is registered in :mod:`planner.model.methods` and checked by calling
:func:`check_backend` (or iterating :func:`checks` to run them one by one, as the project's own
tests do with ``pytest.mark.parametrize``)::

    from planner.conformance import check_backend
    check_backend("master", "highs")   # raises AssertionError naming the failed check

What every backend must do:

* carry its registry flags (name, ``proves_infeasibility``, ``exact``);
* return only grasps the exact verifier accepts, with the bundled problems' expected statuses
  (an exact method that proves infeasibility gives exactly the expected status; a local one
  never claims ``infeasible`` and finds nothing it should not);
* be deterministic (the same patterns twice, for exact methods);
* respect its time limit on hard instances (no runaway: the limit plus 3 s);
* agree with the enumeration's optimum for ``min_phalanges`` and ``max_margin``;
* return distinct patterns for ``max_solutions``;
* refuse (``BackendUnavailable``) the options its registry entry says it does not plan.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import problems as bundled

from .check.verify import verify
from .instances import single_finger, soft_ring_hand, two_fingers
from .model.methods import method_info
from .model.schema import Problem
from .model.status import Status
from .solve.backends.base import BackendOutcome, BackendUnavailable, SolveOptions
from .solve.plan import certify, plan

#: local methods get a short limit (bonmin is slow and never proves anything)
LIMIT_S = {"minlp": 4.0}
#: the overrun a backend may have past its limit before it counts as a runaway
OVERRUN_S = 3.0


@dataclass(frozen=True)
class Check:
    """One named check of one backend; call it to run it (it raises AssertionError)."""

    name: str
    method: str
    solver: str | None
    run: Callable[[], None]

    def __call__(self) -> None:
        self.run()

    @property
    def id(self) -> str:
        return f"{self.method}-{self.solver}-{self.name}" if self.solver else f"{self.method}-{self.name}"


def solve(method: str, solver: str | None, problem: Problem, **kw: Any) -> BackendOutcome:
    """One direct backend call (not through the facade), with the suite's default limit."""
    kw = {"time_limit_s": LIMIT_S.get(method, 60.0), **kw}
    return method_info(method).make(solver).solve(problem, SolveOptions(subplan=plan, **kw))


def refusal(method: str, problem: Problem) -> str | None:
    """Why ``method`` does not plan ``problem`` (its registry entry), or None."""
    return problem.unfit(method_info(method))


def assert_all_valid(problem: Problem, outcome: BackendOutcome) -> None:
    for cand in outcome.candidates:
        rep = verify(problem, cand.spec(problem))
        assert rep.valid, f"{outcome.solver} returned a grasp the verifier rejects: {rep}"


def two_opposing() -> dict:
    """A many-finger case every method answers quickly: two opposing fingers sharing a base."""
    return two_fingers(4, count=6)[2]


def _flags(method: str, solver: str | None) -> None:
    info, b = method_info(method), method_info(method).make(solver)
    assert (b.name, b.proves_infeasibility, b.exact) == (info.name, info.proves_infeasibility, info.exact)


def _bundled(method: str, solver: str | None, name: str) -> None:
    data = bundled.load(name)
    problem = Problem.model_validate(data)
    if refusal(method, problem):
        return
    out = solve(method, solver, problem)
    expected = Status(data["expected"]["status"])
    info = method_info(method)
    assert_all_valid(problem, out)
    if info.proves_infeasibility and info.exact:
        assert out.status == expected, (name, out.status, out.message)
        if expected == Status.OPTIMAL:
            assert out.candidates, name
    else:  # a local method: never a proof, and what it finds is right
        assert out.status in ({expected} - {Status.INFEASIBLE}) | {Status.TIMEOUT}, (name, out.status, out.message)


def _deterministic(method: str, solver: str | None) -> None:
    for data in (bundled.load("selfsimilar_depth2"), two_opposing()):
        problem = Problem.model_validate(data)
        if refusal(method, problem):
            continue
        a = solve(method, solver, problem, max_solutions=3)
        b = solve(method, solver, problem, max_solutions=3)
        assert a.status == b.status
        if method_info(method).exact:  # bonmin is not bit-for-bit deterministic under load
            assert [c.pattern() for c in a.candidates] == [c.pattern() for c in b.candidates]


def _time_limit(method: str, solver: str | None) -> None:
    hard = [single_finger(12 if method == "bruteforce" else 16, seed=3)[-1], soft_ring_hand(10, 16, seed=1)]
    for problem in (Problem.model_validate(d) for d in hard):
        if refusal(method, problem):
            continue
        t0 = time.monotonic()
        out = solve(method, solver, problem, time_limit_s=0.5)
        elapsed = time.monotonic() - t0
        assert elapsed < 0.5 + OVERRUN_S, (problem.name, elapsed)
        assert isinstance(out.status, Status)
        assert_all_valid(problem, out)


def _objective(method: str, solver: str | None, objective: str, data: dict) -> None:
    problem = Problem.model_validate(data)
    if refusal(method, problem) or not method_info(method).exact:
        return
    out = solve(method, solver, problem, objective=objective)
    assert out.status == Status.OPTIMAL, (out.status, out.message)
    assert_all_valid(problem, out)
    ref = solve("enumeration", None, problem, objective=objective)
    if objective == "min_phalanges":
        assert out.candidates[0].extended() == ref.candidates[0].extended()
    else:
        got, want = certify(problem, out.candidates[0]).margin, certify(problem, ref.candidates[0]).margin
        assert abs(got - want) <= 1e-6, (got, want)


def _distinct(method: str, solver: str | None, data: dict) -> None:
    problem = Problem.model_validate(data)
    if refusal(method, problem) or not method_info(method).exact:
        return
    out = solve(method, solver, problem, max_solutions=4)
    pats = [c.pattern() for c in out.candidates]
    assert 1 < len(pats) <= 4 and len(set(pats)) == len(pats), pats
    assert_all_valid(problem, out)


def _refuses(method: str, solver: str | None) -> None:
    info = method_info(method)
    if info.friction:
        return
    data = bundled.load("pinch_friction")
    for options, objective in (({"friction": 0.3}, "feasible"), ({"friction": 0.0}, "max_quality")):
        problem = Problem.model_validate({**data, "options": options})
        try:
            solve(method, solver, problem, objective=objective)
        except BackendUnavailable:
            continue
        raise AssertionError(f"{method} planned {options} / {objective}, which its registry entry excludes")


def checks(method: str, solver: str | None = None) -> Iterator[Check]:
    """Every conformance check of one backend (with one of its solvers), not yet run."""

    def make(name: str, fn: Callable[..., None], *args: Any) -> Check:
        return Check(name, method, solver, lambda: fn(method, solver, *args))

    yield make("flags", _flags)
    for name in bundled.names():
        yield make(f"bundled[{name}]", _bundled, name)
    yield make("deterministic", _deterministic)
    yield make("time_limit", _time_limit)
    cases = {"primary_2pi5": bundled.load("primary_2pi5"), "two-K4-2": two_opposing()}
    for objective in ("min_phalanges", "max_margin"):
        for case, data in cases.items():
            yield make(f"objective[{objective},{case}]", _objective, objective, data)
    for case, data in (("primary_2pi3_rho2", bundled.load("primary_2pi3_rho2")), ("two-K4-2", two_opposing())):
        yield make(f"distinct[{case}]", _distinct, data)
    yield make("refuses_unplanned_options", _refuses)


def check_backend(method: str, solver: str | None = None) -> None:
    """Run every check of :func:`checks`; the first failure raises, naming its check."""
    for check in checks(method, solver):
        try:
            check()
        except AssertionError as exc:
            raise AssertionError(f"{check.id}: {exc}") from exc
