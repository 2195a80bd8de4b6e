"""The bundled problems: each loads through the schema, each expected grasp passes the verifier,
and each expected infeasibility is PROVEN by enumerating all 4^K control patterns.

The proof uses the verifier's semantics (docs/conventions.md, what a grasp is) with its tolerances, relaxed where that
only enlarges the set of accepted grasps, so "no pattern survives" is a proof:
  * contact: extended, |dist(C, segment) - r| <= tol, foot within [-tol, L + tol];
  * rejected: penetration (an extended phalanx closer than r - tol), self-intersection
    (collision.self_intersecting_batch, the verifier's rule 4);
  * equilibrium: some alpha in [-tol, 1 + tol]^contacts with one alpha >= 1 - tol (the largest
    alpha must reach 1 - tol and non-contacts may carry at most tol) and every component of
    sum alpha_c n_c within 10 tol (a box containing the verifier's 2-norm ball): one LP per contact.
A pattern with fewer than two contacts fails the last rule (|alpha n| >= 1 - tol > 10 tol).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

import problems
from planner.check.contact import alphas_for
from planner.check.verify import verify
from planner.geometry import foot_parameter, point_segment_distance, self_intersecting_batch
from planner.geometry.kinematics import all_controls, junctions_batch
from planner.model.schema import Problem

REQUIRED = {
    "primary_2pi3_rho2", "primary_2pi5", "rhombus_pi2", "selfsimilar_depth2", "cylinder_five_fingers",
    "fibonacci_primary", "no_grasp_far_circle", "no_grasp_big_circle",
}
NAMES = problems.names()
INFEASIBLE = [n for n in NAMES if problems.load(n).get("expected", {}).get("status") == "infeasible"]
WITH_GRASP = [n for n in NAMES if problems.load(n).get("expected", {}).get("grasp")]


def surviving_patterns(problem: Problem) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every (u, v) of the single finger that the relaxed verifier rules above cannot exclude."""
    (f,) = problem.hand.fingers
    assert f.phalanges <= 6, "keep brute-force proofs small"
    tol, center, r = problem.tol, problem.object.center_c, problem.object.radius
    U, V = all_controls(f.phalanges)
    if not problem.interacting(f):
        return []  # no phalanx may carry force: the largest alpha is <= tol
    x = junctions_batch(f, U, V)
    a, b = x[:, :-1], x[:, 1:]
    extended = U.astype(bool)
    dist = point_segment_distance(center, a, b)
    length = np.abs(b - a)
    t = foot_parameter(center, a, b)
    penetrates = (extended & (dist < r - tol)).any(axis=1)
    contact = extended & (np.abs(dist - r) <= tol) & (t * length >= -tol) & (t * length <= length + tol)
    alive = ~penetrates & (contact.sum(axis=1) >= 2)
    alive[alive] &= ~self_intersecting_batch(f, U[alive], V[alive])
    out = []
    for i in np.nonzero(alive)[0]:
        ks = np.nonzero(contact[i])[0]
        p = a[i, ks] + t[i, ks] * (b[i, ks] - a[i, ks])
        n = (center - p) / np.abs(center - p)
        wrench = np.vstack([n.real, n.imag])
        for c in range(len(ks)):
            bounds = [(-tol, 1 + tol)] * len(ks)
            bounds[c] = (1 - tol, 1 + tol)
            res = linprog(np.zeros(len(ks)), A_ub=np.vstack([wrench, -wrench]), b_ub=np.full(4, 10 * tol),
                          bounds=bounds, method="highs")
            if res.status == 0:
                out.append((U[i], V[i]))
                break
    return out


def test_loader():
    assert REQUIRED <= set(NAMES)
    assert len(INFEASIBLE) >= 2
    assert problems.load("primary_2pi3_rho2.json") == problems.load("primary_2pi3_rho2")
    assert problems.path("rhombus_pi2").name == "rhombus_pi2.json"
    with pytest.raises(KeyError):
        problems.path("no_such_problem")


@pytest.mark.parametrize("name", NAMES)
def test_problem_validates(name):
    data = problems.load(name)
    problem = Problem.model_validate(data)
    assert problem.name == name
    assert problem.description
    assert data["expected"]["status"] in ("optimal", "infeasible")
    if data["expected"]["status"] == "optimal":
        assert "grasp" in data["expected"]


@pytest.mark.parametrize("name", WITH_GRASP)
def test_expected_grasp_verifies(name):
    data = problems.load(name)
    problem = Problem.model_validate(data)
    report = verify(problem, data["expected"]["grasp"])
    assert report.valid, str(report)
    if not problem.has_load:  # forces are normalised only without a load (docs/conventions.md, friction)
        assert report.max_alpha == pytest.approx(1.0)


@pytest.mark.parametrize("name", INFEASIBLE)
def test_infeasible_by_enumeration(name):
    problem = Problem.model_validate(problems.load(name))
    assert surviving_patterns(problem) == []


def test_enumeration_finds_known_grasps():
    """The enumeration is not vacuous: on the primary circle (K = 4) it keeps the primary pattern."""
    problem = Problem.model_validate(problems.load("primary_2pi3_rho2"))
    found = {(tuple(u.tolist()), tuple(v.tolist())) for u, v in surviving_patterns(problem)}
    assert ((1, 1, 1, 1), (1, 1, 1, 0)) in found
    for u, v in found:  # and each survivor is a grasp for the verifier with LP alphas
        alpha = alphas_for(problem, {"index": (list(u), list(v))})
        assert alpha is not None
        grasp = {"fingers": [{"name": "index", "u": list(u), "v": list(v), "alpha": alpha["index"]}]}
        assert verify(problem, grasp).valid


def test_cylinder_fingers_distinct_planes():
    problem = Problem.model_validate(problems.load("cylinder_five_fingers"))
    zs = [f.plane_z for f in problem.hand.fingers]
    assert len(zs) == 5 and len(set(zs)) == 5
    assert all(problem.interacting(f) for f in problem.hand.fingers)
    grasp = problems.load("cylinder_five_fingers")["expected"]["grasp"]
    assert all(g["u"] == [1, 1, 1, 1, 1] and g["v"] == [0, 1, 1, 1, 0] for g in grasp["fingers"])


def test_descriptions_cite_documents_the_repository_holds():
    """A description names docs/*.md (the contract, the conventions), never a document that is not here."""
    import json
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    files = sorted((root / "problems").rglob("*.json"))
    assert files
    for path in files:
        text = json.loads(path.read_text()).get("description", "")
        assert not re.search(r"\bSPEC\b", text), f"{path.name} cites SPEC (docs/contract.md is the contract)"
        for doc in re.findall(r"docs/[\w.]+\.md", text):
            assert (root / doc).is_file(), f"{path.name} cites {doc}"
