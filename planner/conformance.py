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
  never claims ``infeasible``, finds nothing it should not, and finds the grasps
  :data:`LOCAL_FINDS` says it finds: a timeout there fails);
* be deterministic (a grasp both times; the same patterns twice, for exact methods);
* respect its time limit on hard instances (no runaway: the limit plus 3 s);
* agree with the enumeration's optimum for ``min_phalanges`` and ``max_margin``;
* return distinct patterns for ``max_solutions``;
* refuse (``BackendUnavailable``) the options its registry entry says it does not plan.

Only the checks that apply are made (:func:`checks`): none on a problem the method's registry
entry refuses, so every check that passes has run the backend and compared something.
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
#: what a local method (never a proof) is known to find: there a timeout fails its checks. bonmin's
#: multi-start finds these papers' grasps (measured on a loaded machine: 1.4 to 2.3 s for three,
#: primary_2pi5 more than 4 s); the continuous method starts from the exact methods' grasps, so it
#: finds every grasp they find ("*": all 15 bundled grasps, in 0.04 to 3 s)
LOCAL_FINDS: dict[str, tuple[str, ...] | str] = {
    "minlp": ("fibonacci_primary", "primary_2pi3_rho2", "primary_2pi5", "rhombus_pi2"),
    "continuous": "*",
}
#: the limit of a local method where it is known to find a grasp (it stops at its first verified
#: one, so the limit only bites when it fails)
FIND_LIMIT_S = 30.0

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


def finds(method: str, case: str, data: dict) -> bool:
    """Whether ``method`` must return a grasp on case ``case`` (its problem ``data`` has one): an
    exact method always, a local one where :data:`LOCAL_FINDS` says so."""
    if data.get("expected", {}).get("status", "optimal") != "optimal":
        return False
    if method_info(method).exact:
        return True
    known = LOCAL_FINDS.get(method, ())
    return known == "*" or case in known


def _bundled(method: str, solver: str | None, name: str) -> None:
    data = bundled.load(name)
    problem = Problem.model_validate(data)
    expected = Status(data["expected"]["status"])
    info = method_info(method)
    if finds(method, name, data):
        out = solve(method, solver, problem, **({} if info.exact else {"time_limit_s": FIND_LIMIT_S}))
        assert out.status == Status.OPTIMAL and out.candidates, (name, out.status, out.message)
    else:
        out = solve(method, solver, problem)
        if info.proves_infeasibility and info.exact:
            assert out.status == expected, (name, out.status, out.message)
        else:  # a local method: never a proof, and what it finds is right
            assert out.status in ({expected} - {Status.INFEASIBLE}) | {Status.TIMEOUT}, (name, out.status, out.message)
    assert_all_valid(problem, out)


def _deterministic(method: str, solver: str | None, case: str, data: dict) -> None:
    problem = Problem.model_validate(data)
    kw = {} if method_info(method).exact else {"time_limit_s": FIND_LIMIT_S}
    a = solve(method, solver, problem, max_solutions=3, **kw)
    b = solve(method, solver, problem, max_solutions=3, **kw)
    assert a.status == b.status == Status.OPTIMAL, (case, a.status, b.status)
    assert a.candidates and b.candidates
    if method_info(method).exact:  # bonmin is not bit-for-bit deterministic under load
        assert [c.pattern() for c in a.candidates] == [c.pattern() for c in b.candidates]
    assert_all_valid(problem, a)


def _time_limit(method: str, solver: str | None, data: dict) -> None:
    problem = Problem.model_validate(data)
    t0 = time.monotonic()
    out = solve(method, solver, problem, time_limit_s=0.5)
    elapsed = time.monotonic() - t0
    assert elapsed < 0.5 + OVERRUN_S, (problem.name, elapsed)
    assert isinstance(out.status, Status)
    assert_all_valid(problem, out)


def _objective(method: str, solver: str | None, objective: str, data: dict) -> None:
    problem = Problem.model_validate(data)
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
    out = solve(method, solver, problem, max_solutions=4)
    pats = [c.pattern() for c in out.candidates]
    assert 1 < len(pats) <= 4 and len(set(pats)) == len(pats), pats
    assert_all_valid(problem, out)


def _refuses(method: str, solver: str | None) -> None:
    data = bundled.load("pinch_friction")
    for options, objective in (({"friction": 0.3}, "feasible"), ({"friction": 0.0}, "max_quality")):
        problem = Problem.model_validate({**data, "options": options})
        try:
            solve(method, solver, problem, objective=objective)
        except BackendUnavailable:
            continue
        raise AssertionError(f"{method} planned {options} / {objective}, which its registry entry excludes")


def _plans(method: str, data: dict, objective: str | None = None) -> bool:
    """Whether ``method`` plans this problem (with ``objective``), by its registry entry."""
    if objective is not None:
        data = {**data, "options": {**data.get("options", {}), "objective": objective}}
    return refusal(method, Problem.model_validate(data)) is None


def checks(method: str, solver: str | None = None) -> Iterator[Check]:
    """Every conformance check that applies to one backend (with one of its solvers), not yet run.

    Only checks that test something are made: none on a problem the method's registry entry
    refuses, the optimum and distinct-pattern checks only for exact methods, the refusal check
    only for a method without friction; a local method's determinism on cases it is known to
    find (:data:`LOCAL_FINDS`)."""
    info = method_info(method)

    def make(name: str, fn: Callable[..., None], *args: Any) -> Check:
        return Check(name, method, solver, lambda: fn(method, solver, *args))

    yield make("flags", _flags)
    for name in bundled.names():
        if _plans(method, bundled.load(name)):
            yield make(f"bundled[{name}]", _bundled, name)
    repeat = {"selfsimilar_depth2": bundled.load("selfsimilar_depth2"), "two-K4-2": two_opposing()}
    repeat = {c: d for c, d in repeat.items() if finds(method, c, d) and _plans(method, d)}
    if not repeat:  # a local method that finds neither: the first bundled grasp it is known to find
        known = [n for n in bundled.names() if finds(method, n, bundled.load(n)) and _plans(method, bundled.load(n))]
        repeat = {n: bundled.load(n) for n in known[:1]}
    for case, data in repeat.items():
        yield make(f"deterministic[{case}]", _deterministic, case, data)
    hard = {"one-K12" if method == "bruteforce" else "one-K16": single_finger(12 if method == "bruteforce" else 16,
                                                                         seed=3)[-1],
            "ring-10x16": soft_ring_hand(10, 16, seed=1)}
    for case, data in hard.items():
        if _plans(method, data):
            yield make(f"time_limit[{case}]", _time_limit, data)
    if info.exact:
        cases = {"primary_2pi5": bundled.load("primary_2pi5"), "two-K4-2": two_opposing()}
        for objective in ("min_phalanges", "max_margin"):
            for case, data in cases.items():
                if _plans(method, data, objective):
                    yield make(f"objective[{objective},{case}]", _objective, objective, data)
        for case, data in (("primary_2pi3_rho2", bundled.load("primary_2pi3_rho2")), ("two-K4-2", two_opposing())):
            if _plans(method, data):
                yield make(f"distinct[{case}]", _distinct, data)
    if not info.friction:
        yield make("refuses_unplanned_options", _refuses)


def check_backend(method: str, solver: str | None = None) -> None:
    """Run every check of :func:`checks`; the first failure raises, naming its check."""
    for check in checks(method, solver):
        try:
            check()
        except AssertionError as exc:
            raise AssertionError(f"{check.id}: {exc}") from exc
